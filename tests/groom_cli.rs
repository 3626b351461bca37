//! The `groom` subcommand through its library entry point: stats, exports and their round trips, errors.

use std::collections::BTreeMap;
use std::path::PathBuf;

use hair_lookdev::cli::groom::{GroomArgs, run_to};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hair-lookdev-groom-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn stats(file: PathBuf) -> BTreeMap<String, String> {
    let mut out = Vec::new();
    run_to(
        &GroomArgs {
            file,
            stats: true,
            export_hair: None,
            export_gltf: None,
        },
        &mut out,
    )
    .unwrap();
    String::from_utf8(out)
        .unwrap()
        .lines()
        .map(|l| {
            let (k, v) = l.split_once(": ").unwrap();
            (k.to_string(), v.to_string())
        })
        .collect()
}

#[test]
fn stats_and_exports_round_trip() {
    let recipe = scratch("small.groom.ron");
    std::fs::write(&recipe, "(seed: 3, style: Curly(radius: 0.005, pitch: 0.02), strands: 200, points_per_strand: 12, length: 0.2, radius: 4e-5)").unwrap();
    let (hair, gltf) = (scratch("small.hair"), scratch("small.gltf"));
    let mut out = Vec::new();
    let args = GroomArgs {
        file: recipe.clone(),
        stats: true,
        export_hair: Some(hair.clone()),
        export_gltf: Some(gltf.clone()),
    };
    run_to(&args, &mut out).unwrap();
    let from_recipe = stats(recipe);
    for key in [
        "strands",
        "points",
        "segments",
        "bounds_min",
        "bounds_max",
        "memory_bytes",
    ] {
        assert!(from_recipe.contains_key(key), "missing {key}");
    }
    assert_eq!(
        (
            from_recipe["strands"].as_str(),
            from_recipe["points"].as_str(),
            from_recipe["segments"].as_str()
        ),
        ("200", "2400", "2200")
    );
    assert_eq!(from_recipe["bounds_min"].split(' ').count(), 3);
    assert_eq!(stats(hair), from_recipe);
    assert_eq!(stats(gltf), from_recipe);
}

#[test]
fn shipped_default_scene_loads_its_groom() {
    let scene = hair_lookdev::package_dir().join("assets/scenes/default.scene.ron");
    let s = stats(scene);
    assert_eq!(s["strands"], "15000");
}

#[test]
fn bad_files_fail_with_the_file_named() {
    let bad = scratch("bad.hair");
    std::fs::write(&bad, b"HAIR\xff\xff\xff\xff").unwrap();
    let args = GroomArgs {
        file: bad.clone(),
        stats: true,
        export_hair: None,
        export_gltf: None,
    };
    let e = run_to(&args, &mut Vec::new()).unwrap_err().to_string();
    assert!(e.contains("bad.hair") && e.contains("truncated"), "{e}");
    let args = GroomArgs {
        file: scratch("missing.gltf"),
        ..args
    };
    assert!(
        run_to(&args, &mut Vec::new())
            .unwrap_err()
            .to_string()
            .contains("missing.gltf")
    );
    let args = GroomArgs {
        file: scratch("notes.txt"),
        ..args
    };
    assert!(
        run_to(&args, &mut Vec::new())
            .unwrap_err()
            .to_string()
            .contains("unknown groom format")
    );
}
