//! The real-time renderer measured as the chart and the temporal sweeps measure it: a headless session moved
//! and converged again and again (`render::session`), on a real adapter (lavapipe in CI).

use std::path::PathBuf;

use hair_lookdev::cli::chart::{ChartArgs, realtime_configs};
use hair_lookdev::cli::reference::Method;
use hair_lookdev::cli::stability::{StabilityArgs, canonical_scene};

mod common;
use common::have_adapter;

fn scratch(name: &str) -> PathBuf {
    common::scratch("gpu-session", name)
}

#[test]
fn chart_times_every_real_time_configuration() {
    if !have_adapter("chart_times_every_real_time_configuration") {
        return;
    }
    let scene = scratch("chart.scene.ron");
    std::fs::write(
        &scene,
        canonical_scene().replace("resolution: (64, 64)", "resolution: (24, 24)"),
    )
    .unwrap();
    let args = ChartArgs {
        scene: vec![scene],
        out: scratch("chart.svg"),
        width: None,
        reference_spp: 64,
        spp: vec![4],
        methods: vec![Method::Dual],
        realtime_samples: vec![1, 8],
        no_realtime: false,
    };
    hair_lookdev::cli::chart::run_to(&args, &mut Vec::new()).unwrap();
    let csv = std::fs::read_to_string(scratch("chart.csv")).unwrap();
    let rows: Vec<Vec<&str>> = csv.lines().skip(1).map(|l| l.split(',').collect()).collect();
    let find = |method: &str, spp: &str| {
        let r = rows
            .iter()
            .find(|r| r[0] == method && r[1] == spp)
            .unwrap_or_else(|| panic!("no {method} at {spp}\n{csv}"));
        let value = |k: usize| r[k].parse::<f64>().unwrap();
        (value(2), value(3), value(4))
    };
    assert_eq!(rows.len(), 1 + realtime_configs().len() + 1, "{csv}");
    for config in realtime_configs() {
        let (seconds, rel_rmse, bias) = find(config.name, "8");
        assert!(
            seconds > 0.0 && rel_rmse.is_finite() && bias.is_finite(),
            "{}: {csv}",
            config.name
        );
    }
    let (one, eight) = (find("realtime", "1"), find("realtime", "8"));
    assert!(eight.0 > one.0, "eight samples take longer than one\n{csv}");
    assert!(
        find("realtime-single", "8").2 < eight.2 - 0.05,
        "single scattering is darker than dual on light hair\n{csv}"
    );
    assert!(rows.iter().any(|r| r[5] == "1"), "a Pareto front\n{csv}");
}

#[test]
fn temporal_sweep_renders_both_renderers_frame_by_frame() {
    if !have_adapter("temporal_sweep_renders_both_renderers_frame_by_frame") {
        return;
    }
    let out = scratch("stability");
    let args = StabilityArgs {
        methods: vec![],
        spp: 1,
        reference_spp: 4,
        width: 16,
        sweeps: vec!["light-orbit".into()],
        temporal_step: 45.0,
        temporal_spp: 16,
        out: out.clone(),
        cache: None,
    };
    let mut text = Vec::new();
    hair_lookdev::cli::stability::run_to(&args, &mut text).unwrap();
    let csv = std::fs::read_to_string(out.join("temporal.csv")).unwrap();
    let frames: Vec<(f64, f64)> = csv
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<&str> = l.split(',').collect();
            assert_eq!(v[0], "light-orbit", "{csv}");
            (v[2].parse().unwrap(), v[3].parse().unwrap())
        })
        .collect();
    assert_eq!(frames.len(), 3, "0°, 45°, 90°\n{csv}");
    for (path, realtime) in &frames {
        assert!(*path > 0.0 && (realtime / path - 1.0).abs() < 0.5, "{csv}");
    }
    assert!(
        (frames[2].0 / frames[0].0 - 1.0).abs() > 0.02,
        "turning the light changes the image\n{csv}"
    );
    let table = std::fs::read_to_string(out.join("temporal.md")).unwrap();
    assert!(table.contains("| light-orbit |"), "{table}");
    assert!(String::from_utf8(text).unwrap().contains("light-orbit"));
}
