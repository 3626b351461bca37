//! `hair-lookdev tables`: CSV shape on every shipped look, and clear errors on bad fibre files.

use std::process::Command;

fn tables(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_hair-lookdev"))
        .arg("tables")
        .args(args)
        .output()
        .expect("run hair-lookdev")
}

#[test]
fn every_shipped_look_bakes_to_csv() {
    let dir = hair_lookdev::package_dir().join("assets/presets");
    let mut looks = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if !path.to_string_lossy().ends_with(".fiber.ron") {
            continue;
        }
        looks += 1;
        let out = tables(&["--fiber", path.to_str().unwrap(), "--dims", "16", "--csv"]);
        assert!(
            out.status.success(),
            "{}: {}",
            path.display(),
            String::from_utf8_lossy(&out.stderr)
        );
        let text = String::from_utf8(out.stdout).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some(hair_lookdev::cli::tables::CSV_HEADER));
        let rows: Vec<Vec<f64>> = lines
            .map(|l| l.split(',').skip(2).map(|x| x.parse().unwrap()).collect())
            .collect();
        assert_eq!(rows.len(), 16 * 3, "{}", path.display());
        for r in &rows {
            assert_eq!(r.len(), 11);
            assert!(r.iter().all(|x| x.is_finite()));
            assert!(
                (0.0..=1.0).contains(&r[1]) && (0.0..=1.0).contains(&r[2]),
                "a_f, a_b in [0, 1]: {r:?}"
            );
        }
    }
    assert!(looks >= 9, "the paper's four absorptions and five melanin looks ship");
}

fn bad_file(name: &str, text: &str) -> String {
    let dir = std::env::temp_dir().join(format!("hair-lookdev-tables-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    let out = tables(&["--fiber", path.to_str().unwrap(), "--csv"]);
    assert!(!out.status.success(), "{name} must fail");
    assert!(out.stdout.is_empty(), "{name}: nothing printed on stdout");
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains(name), "{name}: the error names the file: {err}");
    assert!(!err.contains("panicked"), "{err}");
    err
}

#[test]
fn bad_fibre_files_name_the_field_and_exit_non_zero() {
    let e = bad_file(
        "missing.fiber.ron",
        "(model: Marschner((alpha_r_deg: -5.0)), absorption: SigmaA((0.1, 0.2, 0.3)))",
    );
    assert!(e.contains("beta_r_deg"), "{e}");
    let e = bad_file(
        "nan.fiber.ron",
        "(model: Chiang((beta_m: NaN)), absorption: SigmaA((0.1, 0.2, 0.3)))",
    );
    assert!(e.contains("model.beta_m") && e.contains("NaN"), "{e}");
    let e = bad_file(
        "negative.fiber.ron",
        "(model: Marschner((alpha_r_deg: -5.0, beta_r_deg: -2.0)), absorption: SigmaA((0.1, 0.2, 0.3)))",
    );
    assert!(e.contains("model.beta_r_deg") && e.contains("-2"), "{e}");
    let e = bad_file(
        "absorb.fiber.ron",
        "(model: Chiang(()), absorption: SigmaA((0.1, -0.2, 0.3)))",
    );
    assert!(e.contains("absorption.sigma_a.g"), "{e}");
    let e = bad_file(
        "typo.fiber.ron",
        "(model: Chiang((beta_mm: 0.3)), absorption: SigmaA((0.1, 0.2, 0.3)))",
    );
    assert!(e.contains("beta_mm"), "{e}");
    let out = tables(&["--fiber", "/nonexistent/look.fiber.ron", "--csv"]);
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("/nonexistent/look.fiber.ron"));
}
