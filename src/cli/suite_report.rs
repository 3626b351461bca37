//! The suite's reports: the CSV, the README-ready Markdown tables and the heat map of bias by scene and method.

use std::fmt::Write as _;

use super::suite::{SuiteArgs, SuiteRow};
use crate::reference::attribution::{EVENT_NAMES, TERM_NAMES};

/// One row per scene and method.
pub fn csv(rows: &[SuiteRow]) -> String {
    let mut s = String::from("scene,method,bias,bias_r,bias_g,bias_b,block_rmse,rel_rmse,reference_noise,seconds");
    for t in TERM_NAMES {
        let _ = write!(s, ",{t}_share,{t}_ratio");
    }
    for e in EVENT_NAMES {
        let _ = write!(s, ",{e}_share");
    }
    s.push_str(",lit_multiple_light_side_share,bias_vs_dual,block_rmse_vs_dual\n");
    for r in rows {
        let _ = write!(
            s,
            "{},{},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5},{:.4}",
            r.scene,
            r.method,
            r.bias,
            r.bias_rgb.x,
            r.bias_rgb.y,
            r.bias_rgb.z,
            r.block_rmse,
            r.rel_rmse,
            r.reference_noise,
            r.seconds
        );
        for (share, ratio) in r.terms {
            let _ = write!(s, ",{share:.5},{ratio:.5}");
        }
        for share in r.events {
            let _ = write!(s, ",{share:.5}");
        }
        let _ = write!(s, ",{:.5}", r.lit_light_side);
        match r.against_dual {
            Some((bias, block)) => _ = write!(s, ",{bias:.5},{block:.5}"),
            None => s.push_str(",,"),
        }
        s.push('\n');
    }
    s
}

/// Scenes ordered worst first by the largest |bias| of method `worst_of` (or of any method).
fn scenes_worst_first(rows: &[SuiteRow], worst_of: &str) -> Vec<String> {
    let mut scenes: Vec<(String, f32)> = Vec::new();
    for r in rows
        .iter()
        .filter(|r| r.method == worst_of || !rows.iter().any(|q| q.method == worst_of))
    {
        match scenes.iter_mut().find(|(s, _)| *s == r.scene) {
            Some((_, w)) => *w = w.max(r.bias.abs()),
            None => scenes.push((r.scene.clone(), r.bias.abs())),
        }
    }
    scenes.sort_by(|a, b| b.1.total_cmp(&a.1));
    scenes.into_iter().map(|(s, _)| s).collect()
}

/// The README tables: mean bias / 8×8-block RMSE per scene and method (worst first by dual), then each
/// term's share of the path-traced light and dual's ratio to it.
pub fn markdown(rows: &[SuiteRow], args: &SuiteArgs) -> String {
    let methods: Vec<&str> = args.methods.iter().map(|m| m.name()).collect();
    let scenes = scenes_worst_first(rows, "dual");
    let cell = |s: &str, m: &str| rows.iter().find(|r| r.scene == s && r.method == m);
    let mut md = format!(
        "Mean bias / 8×8-block relative RMSE against a {}-spp path trace ({} spp per method), worst first:\n\n| scene | reference noise |",
        args.reference_spp, args.spp
    );
    for m in &methods {
        let _ = write!(md, " {m} |");
    }
    md.push_str("\n|---|---|");
    md.push_str(&"---|".repeat(methods.len()));
    md.push('\n');
    for s in &scenes {
        let noise = rows
            .iter()
            .find(|r| &r.scene == s)
            .map_or(f32::NAN, |r| r.reference_noise);
        let _ = write!(md, "| {s} | {:.1} % |", 100.0 * noise);
        for m in &methods {
            match cell(s, m) {
                Some(r) => _ = write!(md, " {:+.1} % / {:.1} % |", 100.0 * r.bias, 100.0 * r.block_rmse),
                None => md.push_str(" – |"),
            }
        }
        md.push('\n');
    }
    let _ = write!(md, "| **worst** | |");
    for m in &methods {
        let worst = |f: fn(&SuiteRow) -> f32| rows.iter().filter(|r| r.method == *m).map(f).fold(0.0f32, f32::max);
        let _ = write!(
            md,
            " {:.1} % / {:.1} % |",
            100.0 * worst(|r| r.bias.abs()),
            100.0 * worst(|r| r.block_rmse)
        );
    }
    md.push_str("\n\nEach term's share of the path-traced hair radiance, and dual's term over the path's (1 = exact):\n\n| scene |");
    for t in TERM_NAMES {
        let _ = write!(md, " {t} |");
    }
    md.push_str(" path events 1 / 2 / 3 / ≥4 | lit_multiple from the light's side |\n|---|---|---|---|---|---|---|\n");
    for s in &scenes {
        if let Some(r) = cell(s, "dual") {
            let _ = write!(md, "| {s} |");
            for (share, ratio) in r.terms {
                let _ = write!(md, " {:.0} % · {ratio:.2} |", 100.0 * share);
            }
            let e = r.events.map(|x| (100.0 * x).round());
            let _ = writeln!(
                md,
                " {} / {} / {} / {} % | {:.0} % |",
                e[0],
                e[1],
                e[2],
                e[3],
                100.0 * r.lit_light_side
            );
        }
    }
    against_dual(&mut md, rows, &scenes);
    md
}

/// The table of the deep-opacity-map methods (`dual-maps`, `realtime`) against offline dual, where the suite
/// has both: the error the maps and the rasteriser add to the model's own.
fn against_dual(md: &mut String, rows: &[SuiteRow], scenes: &[String]) {
    let methods: Vec<&str> = ["dual-maps", "realtime"]
        .into_iter()
        .filter(|m| rows.iter().any(|r| r.method == *m && r.against_dual.is_some()))
        .collect();
    if methods.is_empty() {
        return;
    }
    let cell = |s: &str, m: &str| rows.iter().find(|r| r.scene == s && r.method == m)?.against_dual;
    let _ = write!(
        md,
        "\n\nAgainst offline dual (mean bias / 8×8-block relative RMSE):\n\n| scene |{}\n|---|{}\n",
        methods.iter().map(|m| format!(" {m} vs dual |")).collect::<String>(),
        "---|".repeat(methods.len())
    );
    for s in scenes {
        let _ = write!(md, "| {s} |");
        for m in &methods {
            match cell(s, m) {
                Some((bias, block)) => write!(md, " {:+.1} % / {:.1} % |", 100.0 * bias, 100.0 * block),
                None => write!(md, " – |"),
            }
            .unwrap_or_default();
        }
        md.push('\n');
    }
    md.push_str("| **worst** |");
    for m in &methods {
        let pairs: Vec<(f32, f32)> = scenes.iter().filter_map(|s| cell(s, m)).collect();
        let worst = |f: fn(&(f32, f32)) -> f32| pairs.iter().map(f).fold(0.0f32, f32::max);
        let _ = write!(
            md,
            " {:.1} % / {:.1} % |",
            100.0 * worst(|p| p.0.abs()),
            100.0 * worst(|p| p.1)
        );
    }
    md.push('\n');
}

/// |bias| by scene (rows, worst first) and method (columns), white 0 to red ≥ 50 %, with the values written in.
pub fn heat_map(rows: &[SuiteRow]) -> String {
    let mut methods: Vec<&str> = Vec::new();
    for r in rows {
        if !methods.contains(&r.method.as_str()) {
            methods.push(&r.method);
        }
    }
    let scenes = scenes_worst_first(rows, "dual");
    let (left, top, cw, ch) = (190.0, 40.0, 110.0, 22.0);
    let (w, h) = (
        left + cw * methods.len() as f64 + 10.0,
        top + ch * scenes.len() as f64 + 10.0,
    );
    let mut svg = format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12"><rect width="100%" height="100%" fill="white"/><text x="8" y="16">mean bias vs path tracing (block RMSE)</text>"#
    );
    for (j, m) in methods.iter().enumerate() {
        let _ = write!(
            svg,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{m}</text>"#,
            left + cw * (j as f64 + 0.5),
            top - 6.0
        );
    }
    for (i, s) in scenes.iter().enumerate() {
        let y = top + ch * i as f64;
        let _ = write!(
            svg,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="end">{s}</text>"#,
            left - 6.0,
            y + 15.0
        );
        for (j, m) in methods.iter().enumerate() {
            let Some(r) = rows.iter().find(|r| &r.scene == s && r.method == *m) else {
                continue;
            };
            let k = (r.bias.abs() / 0.5).clamp(0.0, 1.0);
            let (g, b) = ((255.0 * (1.0 - k)) as u8, (255.0 * (1.0 - k)) as u8);
            let x = left + cw * j as f64;
            let _ = write!(
                svg,
                r##"<rect x="{x:.1}" y="{y:.1}" width="{cw}" height="{ch}" fill="rgb(255,{g},{b})" stroke="#fff"/><text x="{:.1}" y="{:.1}" text-anchor="middle">{:+.0} % ({:.0} %)</text>"##,
                x + 0.5 * cw,
                y + 15.0,
                100.0 * r.bias,
                100.0 * r.block_rmse
            );
        }
    }
    svg.push_str("</svg>\n");
    svg
}
