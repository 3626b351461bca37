//! The ground truth checked on small scenes: white furnace, 1/√spp convergence, determinism, single
//! scattering as the path tracer's first bounce, and the CLI round trip (render → compare → export).

use std::path::{Path, PathBuf};

use glam::Vec3;
use hair_lookdev::cli::chart::ChartArgs;
use hair_lookdev::cli::compare::{CompareArgs, metrics};
use hair_lookdev::cli::reference::{Method, ReferenceArgs, run_to};
use hair_lookdev::dual::Terms;
use hair_lookdev::reference::metrics::compare;
use hair_lookdev::reference::offline_dual::OfflineDual;
use hair_lookdev::reference::tracer::PathTracer;
use hair_lookdev::reference::{Integrator, ReferenceScene, Rendered, render};
use hair_lookdev::scene::Scene;

/// A small dense groom (1 mm thick fibres so that a 32–64 px image has hair mass) seen from behind.
fn scene_ron(sigma_a: &str, lights: &str, background: &str, res: u32) -> String {
    format!(
        "(groom: Procedural((seed: 2, style: Wavy(amplitude: 0.004, wavelength: 0.05), strands: 500, points_per_strand: 12,
                  length: 0.12, radius: 5e-4, tip_radius_scale: 1.0,
                  scalp: (center: (0, 0, 0), radius: 0.03, axis: (0, 1, -0.35), cap_angle_deg: 95))),
          fiber: Inline((model: Chiang((beta_m: 0.3, beta_n: 0.3, alpha_deg: 2.0)), absorption: SigmaA({sigma_a}))),
          camera: (position: (0, -0.03, -0.3), target: (0, -0.03, 0), fov_y_deg: 35, resolution: ({res}, {res})),
          lights: [{lights}], background: {background})"
    )
}

/// The scene in `ron`, its relative paths resolved against `path`.
fn load_at(ron: &str, path: &Path) -> ReferenceScene {
    let scene = Scene::from_ron(ron.as_bytes(), path).unwrap();
    let strands = scene.strands(path).unwrap();
    ReferenceScene::new(&scene, &strands, scene.fiber_params(path).unwrap())
}

fn load(ron: &str) -> ReferenceScene {
    load_at(ron, Path::new("test.scene.ron"))
}

fn blond(res: u32) -> ReferenceScene {
    load(&scene_ron(
        "(0.13, 0.21, 0.41)",
        "Directional(direction: (-0.25, -0.35, 1.0), irradiance: (3, 3, 3))",
        "(0.02, 0.02, 0.025)",
        res,
    ))
}

fn go(scene: &ReferenceScene, m: &dyn Integrator, spp: u32, seed: u64) -> Rendered {
    render(scene, m, spp, seed, 1, |_| {})
}

#[test]
fn white_furnace_renders_the_background() {
    let scene = load(&scene_ron("(0, 0, 0)", "", "(1, 1, 1)", 32));
    let r = go(&scene, &PathTracer::new(&scene.fiber), 32, 1);
    let hair: Vec<_> = (0..r.coverage.len()).filter(|&i| r.coverage[i] >= 0.5).collect();
    assert!(hair.len() > 100, "hair pixels: {}", hair.len());
    let mean: Vec3 = hair.iter().map(|&i| r.image.pixels[i]).sum::<Vec3>() / hair.len() as f32;
    assert!((mean - Vec3::ONE).abs().max_element() < 0.02, "furnace mean {mean}");
}

/// Below ~16 spp the error of this scene is dominated by rare bright paths (heavy tails, under-sampled by a
/// single image), so the slope is measured between 16 and 256 spp, the squared error averaged over two seeds.
#[test]
fn error_falls_as_one_over_sqrt_spp() {
    let scene = blond(16);
    let tracer = PathTracer::new(&scene.fiber);
    let truth = go(&scene, &tracer, 4096, 99);
    let err: Vec<f32> = [16, 256]
        .iter()
        .map(|&spp| {
            let sq: f32 = (1..=2)
                .map(|seed| {
                    compare(&go(&scene, &tracer, spp, seed).image, &truth.image, &truth.coverage)
                        .unwrap()
                        .rel_rmse_overall
                        .powi(2)
                })
                .sum();
            (sq / 2.0).sqrt()
        })
        .collect();
    let slope = (err[1] / err[0]).ln() / 16f32.ln();
    assert!((slope + 0.5).abs() < 0.1, "errors {err:?}, slope {slope}");
}

#[test]
fn renders_are_deterministic_and_independent_of_passes() {
    let scene = blond(16);
    let tracer = PathTracer::new(&scene.fiber);
    let a = go(&scene, &tracer, 6, 5);
    let b = render(&scene, &tracer, 6, 5, 4, |_| {});
    assert_eq!(a.image, b.image);
    assert_ne!(a.image, go(&scene, &tracer, 6, 6).image);
}

/// Single scattering (far field from the tables, hard shadows) is the expectation of the path tracer's first
/// bounce without environment light (near field at a uniformly distributed h): same image, up to noise.
#[test]
fn single_scattering_is_the_first_bounce() {
    let scene = blond(24);
    let first = PathTracer::new(&scene.fiber).max_depth(1).environment(false);
    let path = go(&scene, &first, 64, 3);
    let single = go(&scene, &OfflineDual::new(&scene, Terms::SINGLE), 64, 3);
    let m = compare(&single.image, &path.image, &path.coverage).unwrap();
    assert!(m.bias_overall.abs() < 0.03, "bias {}", m.bias_overall);
    let dual = go(&scene, &OfflineDual::new(&scene, Terms::DUAL), 16, 3);
    assert!(
        compare(&dual.image, &path.image, &path.coverage).unwrap().bias_overall > 0.0,
        "dual adds light"
    );
}

mod common;

fn scratch(name: &str) -> PathBuf {
    common::scratch("reference", name)
}

#[test]
fn chart_measures_every_method_against_the_reference() {
    let scene = scratch("chart.scene.ron");
    std::fs::write(
        &scene,
        scene_ron(
            "(0.13, 0.21, 0.41)",
            "Directional(direction: (-0.25, -0.35, 1.0), irradiance: (3, 3, 3))",
            "(0.02, 0.02, 0.025)",
            24,
        ),
    )
    .unwrap();
    let args = ChartArgs {
        scene: vec![scene],
        out: scratch("chart.svg"),
        width: None,
        reference_spp: 64,
        spp: vec![1, 8],
        methods: vec![Method::Single, Method::Dual, Method::DualGrid, Method::Path],
        realtime_samples: vec![],
        no_realtime: true,
    };
    let mut text = Vec::new();
    hair_lookdev::cli::chart::run_to(&args, &mut text).unwrap();
    let text = String::from_utf8(text).unwrap();
    let rows: Vec<Vec<&str>> = text
        .lines()
        .skip(1)
        .filter(|l| !l.starts_with("pareto front"))
        .map(|l| l.split(' ').skip(1).collect())
        .collect();
    assert_eq!(rows.len(), 8, "{text}");
    assert!(text.lines().last().unwrap().starts_with("pareto front of"), "{text}");
    let png = image::open(scratch("chart.png")).expect("the chart's PNG beside its SVG");
    assert_eq!((png.width(), png.height()), hair_lookdev::reference::chart::SIZE);
    let error = |method: &str, spp: &str| {
        rows.iter().find(|r| r[0] == method && r[1] == spp).unwrap()[3]
            .parse::<f32>()
            .unwrap()
    };
    assert!(
        error("path", "8") < error("path", "1"),
        "the path tracer converges towards its reference\n{text}"
    );
    assert!(error("single", "8") > 0.0 && error("dual", "8") > 0.0 && error("dual-grid", "8") > 0.0);
    let svg = std::fs::read_to_string(scratch("chart.svg")).unwrap();
    assert_eq!(svg.matches("<circle").count(), 8);
    assert_eq!(
        std::fs::read_to_string(scratch("chart.csv")).unwrap().lines().count(),
        9
    );
    assert!(scratch("chart.reference.exr").exists());
}

#[test]
fn cli_renders_compares_and_exports() {
    let scene = scratch("s.scene.ron");
    std::fs::write(
        &scene,
        scene_ron(
            "(0.5, 0.8, 1.4)",
            "Directional(direction: (0, 0, 1), irradiance: (2, 2, 2))",
            "(0, 0, 0)",
            16,
        ),
    )
    .unwrap();
    let args = |method, out: &str| ReferenceArgs {
        scene: scene.clone(),
        method,
        spp: Some(2),
        seed: 1,
        out: scratch(out),
        passes: 2,
        no_environment: false,
        rr_depth: 32,
        printed_backscatter: false,
        aov: None,
        layers: None,
        map_resolution: 512,
        cell: hair_lookdev::reference::shadow_grid::PAPER_CELL,
    };
    let mut text = Vec::new();
    for (m, out) in [
        (Method::Path, "p.pfm"),
        (Method::Dual, "d.pfm"),
        (Method::DualGrid, "g.pfm"),
        (Method::Single, "s.exr"),
    ] {
        run_to(&args(m, out), &mut text).unwrap();
        assert!(scratch(out).with_extension("png").exists() && scratch(out).with_extension("mask.png").exists());
    }
    let text = String::from_utf8(text).unwrap();
    assert!(
        text.contains("mrays_per_s: ") && text.contains("method: dual\n") && text.contains("grid_traced_nodes: "),
        "{text}"
    );
    let refused = run_to(&args(Method::Path, "p.tiff"), &mut Vec::new())
        .unwrap_err()
        .to_string();
    assert!(refused.contains("p.tiff") && refused.contains(".exr"), "{refused}");
    let no_cell = ReferenceArgs {
        cell: -0.01,
        ..args(Method::DualGrid, "g2.pfm")
    };
    let refused = run_to(&no_cell, &mut Vec::new()).unwrap_err().to_string();
    assert!(refused.contains("--cell -0.01"), "{refused}");
    let cmp = CompareArgs {
        a: scratch("d.pfm"),
        b: scratch("p.pfm"),
        mask: None,
        diff: Some(scratch("diff.png")),
        range: 0.5,
    };
    let m = metrics(&cmp).unwrap();
    assert!(m.pixels > 0 && m.rel_rmse_overall.is_finite() && scratch("diff.png").exists());
    // EXR and PFM compare alike: single scattering (EXR) against the path tracer (PFM).
    let single = metrics(&CompareArgs {
        a: scratch("s.exr"),
        ..cmp.clone()
    })
    .unwrap();
    assert!(single.pixels == m.pixels && single.rel_rmse_overall.is_finite() && single.bias_overall < 0.0);
    let export = hair_lookdev::cli::export::ExportArgs {
        mitsuba: true,
        scene,
        out: scratch("m.xml"),
        spp: Some(4),
    };
    hair_lookdev::cli::export::run(&export).unwrap();
    assert!(
        std::fs::read_to_string(scratch("m.curves.txt"))
            .unwrap()
            .lines()
            .count()
            > 500 * 12
    );
}

/// On real hair (40 µm fibres, far thinner than the 0.5 cm cells) the voxel grid keeps traced dual's mean (both
/// with the paper's straight-ray global term, the grid's form)
/// within 5 % (+3.5 % here since the global term reduces to the fibre's own lobe; −1.4 % before); averaging
/// crossing counts instead of E[s], E[s T_f] was +25 %.
/// Thick test fibres would not do: the grid cannot skip the shaded fibre, whose own shadow then fills its cells.
#[test]
fn voxel_grid_keeps_traced_duals_mean_on_real_hair() {
    let path = hair_lookdev::package_dir().join("assets/scenes/blond_front.scene.ron");
    let text = std::fs::read_to_string(&path).unwrap();
    let scene = load_at(&text.replace("resolution: (512, 512)", "resolution: (24, 24)"), &path);
    assert_eq!(scene.camera.width, 24);
    let dual = OfflineDual::new(&scene, Terms::STRAIGHT);
    let grid = OfflineDual::new(&scene, Terms::STRAIGHT)
        .voxel_grid(&scene, hair_lookdev::reference::shadow_grid::PAPER_CELL)
        .unwrap();
    let (dual, grid) = (go(&scene, &dual, 4, 1), go(&scene, &grid, 4, 1));
    let m = compare(&grid.image, &dual.image, &dual.coverage).unwrap();
    assert!(
        m.pixels > 50 && m.bias_overall.abs() < 0.05,
        "{} px, bias {}",
        m.pixels,
        m.bias_overall
    );
}

/// The real-time renderer's shadow model on the CPU (`dual-maps`: deep opacity maps through their twin, Poisson
/// crossings) against traced shadow rays on back-lit hair: eight layers spanning the hair stay close (+9.5 % at
/// 24², +7 points at 64² in the suite), fixed 2–20 mm layers read the fibres behind each deep point (−25 % here;
/// −62 % at 64² with a_f^n as well).
#[test]
fn deep_opacity_maps_keep_traced_duals_mean() {
    let path = hair_lookdev::package_dir().join("assets/scenes/suite/brown_wavy_back.scene.ron");
    let text = std::fs::read_to_string(&path).unwrap();
    let scene = load_at(&text.replace("resolution: (64, 64)", "resolution: (24, 24)"), &path);
    let dual = go(&scene, &OfflineDual::new(&scene, Terms::DUAL), 4, 1);
    let mean_of = |layers, span_hair| {
        let settings = hair_lookdev::render::deep_opacity::DeepOpacitySettings {
            layers,
            span_hair,
            ..Default::default()
        };
        let maps = OfflineDual::new(&scene, Terms::DUAL).deep_opacity_maps(&scene, &settings);
        compare(&go(&scene, &maps, 4, 1).image, &dual.image, &dual.coverage)
            .unwrap()
            .bias_overall
    };
    let (spanning, fixed) = (mean_of(8, true), mean_of(4, false));
    eprintln!("brown_wavy_back 24²: maps vs traced dual {spanning:+.3} (8 spanning layers), {fixed:+.3} (4 fixed)");
    assert!(spanning.abs() < 0.12, "8 spanning layers: {spanning}");
    assert!(
        fixed < spanning - 0.2,
        "fixed layers read fibres behind the point: {fixed}"
    );
}

/// The attribution AOVs account for every path: the four dual-model terms and the event-count bins each sum
/// to the radiance of the hair (no environment light), and single scattering fills only `direct`.
#[test]
fn attribution_splits_add_up_to_the_radiance() {
    let scene = blond(24);
    let path = PathTracer::new(&scene.fiber).environment(false);
    let r = go(&scene, &path, 8, 2);
    let mut multiple = Vec3::ZERO;
    for (i, s) in r.aovs.pixels.iter().enumerate() {
        let (terms, events) = (s.terms.iter().sum::<Vec3>(), s.events.iter().sum::<Vec3>());
        let radiance = r.image.pixels[i] - (1.0 - r.coverage[i]) * scene.background;
        assert!(
            (terms - radiance).abs().max_element() < 1e-4 * (1.0 + radiance.max_element()),
            "pixel {i}: {terms} vs {radiance}"
        );
        assert!(
            (events - terms).abs().max_element() < 1e-4 * (1.0 + terms.max_element()),
            "pixel {i}: events {events} vs terms {terms}"
        );
        assert!(
            (s.events[0] - s.terms[0]).abs().max_element() < 1e-5,
            "one event is the direct term"
        );
        multiple += s.terms[1] + s.terms[2] + s.terms[3];
    }
    assert!(
        multiple.min_element() > 0.0,
        "light hair has multiple scattering: {multiple}"
    );
    let single = go(&scene, &OfflineDual::new(&scene, Terms::SINGLE), 4, 2);
    assert!(
        single
            .aovs
            .pixels
            .iter()
            .all(|s| s.terms[1..].iter().all(|t| *t == Vec3::ZERO))
    );
}

/// A suite scene at 24²: offline dual within its measured error of the path tracer (−8 % here, −6 % at 64²; −19 %
/// with N^G over the wrong half circle, which made other suite scenes +77 % / −56 %), single scattering darker.
#[test]
fn dual_tracks_the_path_tracer_on_a_suite_scene() {
    let path = hair_lookdev::package_dir().join("assets/scenes/suite/brown_wavy_back.scene.ron");
    let text = std::fs::read_to_string(&path).unwrap();
    let scene = load_at(&text.replace("resolution: (64, 64)", "resolution: (24, 24)"), &path);
    let reference = go(&scene, &PathTracer::new(&scene.fiber).environment(false), 256, 5);
    let bias = |m: &dyn Integrator| {
        compare(&go(&scene, m, 16, 1).image, &reference.image, &reference.coverage)
            .unwrap()
            .bias_overall
    };
    let (dual, single) = (
        bias(&OfflineDual::new(&scene, Terms::DUAL)),
        bias(&OfflineDual::new(&scene, Terms::SINGLE)),
    );
    eprintln!("brown_wavy_back 24²: dual {dual:+.3}, single {single:+.3}");
    assert!(dual.abs() < 0.10, "dual bias {dual}");
    assert!(single < dual - 0.08, "single {single} vs dual {dual}");
}

/// `suite` on one small scene: tables and heat map written, one row per method, and the path-traced reference
/// taken from the cache on a second run (not rendered again).
#[test]
fn suite_writes_its_tables_and_reuses_cached_references() {
    use hair_lookdev::cli::suite::{SuiteArgs, SuiteMethod, run_to as suite};
    let dir = scratch("suite");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("small.scene.ron");
    std::fs::write(
        &scene,
        scene_ron(
            "(0.13, 0.21, 0.41)",
            "Directional(direction: (-0.25, -0.35, 1.0), irradiance: (3, 3, 3))",
            "(0, 0, 0)",
            16,
        ),
    )
    .unwrap();
    let args = SuiteArgs {
        scenes: vec![scene],
        methods: vec![SuiteMethod::Single, SuiteMethod::Dual],
        spp: 2,
        reference_spp: 8,
        width: None,
        out: dir.join("out"),
        cache: Some(dir.join("cache")),
        layers: None,
        map_resolution: 512,
        realtime_samples: 4,
    };
    let rows = suite(&args, &mut Vec::new()).unwrap();
    assert_eq!(
        rows.iter().map(|r| r.method.as_str()).collect::<Vec<_>>(),
        ["single", "dual"]
    );
    let csv = std::fs::read_to_string(dir.join("out/suite.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3, "{csv}");
    assert!(
        std::fs::read_to_string(dir.join("out/suite.md"))
            .unwrap()
            .contains("| small |")
    );
    assert!(
        std::fs::read_to_string(dir.join("out/suite.svg"))
            .unwrap()
            .starts_with("<svg")
    );
    let cached: Vec<_> = std::fs::read_dir(dir.join("cache"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(cached.len(), 1);
    let stamp = std::fs::metadata(cached[0].join("reference.exr"))
        .unwrap()
        .modified()
        .unwrap();
    let again = suite(&args, &mut Vec::new()).unwrap();
    assert_eq!(
        std::fs::metadata(cached[0].join("reference.exr"))
            .unwrap()
            .modified()
            .unwrap(),
        stamp
    );
    assert_eq!(
        (again[0].bias, again[1].bias),
        (rows[0].bias, rows[1].bias),
        "same reference, same errors"
    );
}

/// `stability`: every sweep point is a valid scene whose swept value really differs, and a tiny run of one
/// sweep writes a finite row per point and method into `stability.csv`.
#[test]
fn stability_sweeps_are_valid_scenes_and_write_finite_rows() {
    use hair_lookdev::cli::stability::{StabilityArgs, run_to, sweep_points};
    use hair_lookdev::cli::suite::SuiteMethod;
    let points = sweep_points();
    for sweep in ["absorption", "width", "inclination", "density"] {
        let texts: Vec<&String> = points.iter().filter(|p| p.0 == sweep).map(|p| &p.2).collect();
        assert!(texts.len() >= 5, "{sweep}: {} points", texts.len());
        for (i, t) in texts.iter().enumerate() {
            hair_lookdev::scene::Scene::from_ron(t.as_bytes(), Path::new("sweep.scene.ron"))
                .unwrap_or_else(|e| panic!("{sweep} point {i}: {e}"));
            assert!(
                texts[..i].iter().all(|u| u != t),
                "{sweep} point {i} repeats an earlier one"
            );
        }
    }
    let dir = scratch("stability");
    let _ = std::fs::remove_dir_all(&dir);
    let args = StabilityArgs {
        methods: vec![SuiteMethod::Single, SuiteMethod::Dual],
        spp: 1,
        reference_spp: 4,
        width: 8,
        sweeps: vec!["inclination".into()],
        temporal_step: 1.0,
        temporal_spp: 1,
        out: dir.clone(),
        cache: None,
    };
    run_to(&args, &mut Vec::new()).unwrap();
    let csv = std::fs::read_to_string(dir.join("stability.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert_eq!(rows.len(), 2 * 5, "{csv}");
    assert!(
        rows.iter()
            .all(|r| r.starts_with("inclination,") && r.ends_with(",true")),
        "{csv}"
    );
}

/// Marschner fibres have a ground truth too (`reference::traced_fiber`). In a white furnace lossless hair
/// returns what the model keeps: its directional albedo is 0.98 at θ_o = 17° (the lobes are not exactly
/// normalised), and many bounces compound that, so the furnace is darker than Chiang's 1.
#[test]
fn marschner_hair_is_path_traced_in_a_furnace() {
    let ron = scene_ron("(0, 0, 0)", "", "(1, 1, 1)", 32).replace(
        "Chiang((beta_m: 0.3, beta_n: 0.3, alpha_deg: 2.0))",
        "Marschner((alpha_r_deg: -5.0, beta_r_deg: 7.5))",
    );
    let scene = load(&ron);
    let r = go(&scene, &PathTracer::new(&scene.fiber), 32, 1);
    let hair: Vec<_> = (0..r.coverage.len()).filter(|&i| r.coverage[i] >= 0.5).collect();
    assert!(hair.len() > 100, "hair pixels: {}", hair.len());
    let mean: Vec3 = hair.iter().map(|&i| r.image.pixels[i]).sum::<Vec3>() / hair.len() as f32;
    eprintln!("Marschner furnace mean {mean}");
    // Measured 0.92.
    assert!(
        mean.is_finite() && mean.min_element() > 0.88 && mean.max_element() < 0.96,
        "furnace mean {mean}"
    );
}

#[test]
fn plan_drops_what_a_scene_does_not_need_and_keeps_what_it_does() {
    let plan_of = |name: &str, sigma_a: &str, light: &str| {
        let path = scratch(name);
        std::fs::write(&path, scene_ron(sigma_a, light, "(0, 0, 0)", 24)).unwrap();
        hair_lookdev::cli::plan::plan(&path, 0.05, 24, 8).unwrap()
    };
    let front = "Directional(direction: (-0.25, -0.35, 1.0), irradiance: (3, 3, 3))";
    let black = plan_of("plan-black.scene.ron", "(3, 4, 5)", front);
    assert!(
        !black.quality.terms.global_forward,
        "black hair passes almost nothing forward: {black:#?}"
    );
    let back = "Directional(direction: (0.0, -0.3, -1.0), irradiance: (3, 3, 3))";
    let blond = plan_of("plan-blond.scene.ron", "(0.13, 0.21, 0.41)", back);
    assert!(
        blond.quality.terms.global_forward,
        "back-lit blond hair is mostly forward-scattered light: {blond:#?}"
    );
    for p in [&black, &blond] {
        assert!(p.error <= 0.05, "{p:#?}");
        assert_eq!(p.choices.len(), 7, "{p:#?}");
    }
}

/// The head in the CPU renderers: the back of the groom, lit from in front, lies in the head's shadow (path
/// tracer and offline dual both far darker than without the head), and a camera ray that meets the head first
/// sees the skin's Lambert radiance in both.
#[test]
fn the_head_shadows_the_hair_and_is_seen_as_skin() {
    let lit_from_front = scene_ron(
        "(0.13, 0.21, 0.41)",
        "Directional(direction: (0.0, 0.0, -1.0), irradiance: (3, 3, 3))",
        "(0, 0, 0)",
        32,
    );
    let open = lit_from_front
        .trim_end()
        .strip_suffix(')')
        .expect("a scene is a parenthesised struct");
    let with_head = format!("{open}, head: Some(Scalp))");
    let path = scratch("head.scene.ron");
    std::fs::write(&path, &with_head).unwrap();
    let (bare, headed) = (load(&lit_from_front), ReferenceScene::load(&path).unwrap());
    let Some(hair_lookdev::head::HeadShape::Sphere(head)) = headed.head.clone() else {
        panic!("the scene has a sphere head");
    };
    // Mitsuba would render another head (lit by the hair, shadowed by it): the export refuses, naming the field,
    // and writes nothing.
    let xml = scratch("head.xml");
    let refused = hair_lookdev::cli::export::run(&hair_lookdev::cli::export::ExportArgs {
        mitsuba: true,
        scene: path.clone(),
        out: xml.clone(),
        spp: None,
    });
    assert!(refused.is_err_and(|e| e.to_string().contains("`head`")) && !xml.exists());
    assert!(
        (head.radius - 0.97 * 0.03).abs() < 1e-6,
        "the scalp's sphere, drawn inside it"
    );
    // The pixels whose centre sees a fibre that the head hides from the light (which travels along −z).
    let width = bare.camera.width;
    let shadowed: Vec<usize> = (0..(width * bare.camera.height) as usize)
        .filter(|&i| {
            let ray = bare
                .camera
                .ray((i % width as usize) as f32 + 0.5, (i / width as usize) as f32 + 0.5);
            bare.bvh
                .intersect(&ray, f32::INFINITY, u32::MAX)
                .is_some_and(|hit| head.blocks(ray.origin + hit.t * ray.dir, Vec3::Z, f32::INFINITY))
        })
        .collect();
    assert!(shadowed.len() > 20, "{} pixels in the head's shadow", shadowed.len());
    let hair_mean = |scene: &ReferenceScene, m: &dyn Integrator| {
        let r = go(scene, m, 16, 3);
        shadowed.iter().map(|&i| r.image.pixels[i].element_sum()).sum::<f32>() / shadowed.len() as f32
    };
    for (name, m) in [
        ("path", Box::new(PathTracer::new(&bare.fiber)) as Box<dyn Integrator>),
        ("dual", Box::new(OfflineDual::new(&bare, Terms::DUAL))),
    ] {
        let (without, with) = (hair_mean(&bare, m.as_ref()), hair_mean(&headed, m.as_ref()));
        eprintln!("{name}: hair behind the head {with:.4} with it, {without:.4} without");
        assert!(with < 0.5 * without, "{name}: {with} vs {without} without the head");
        // Rays from in front at the face: where the head is met first, both see the lit skin.
        let mut seen = 0;
        for k in 0..64 {
            let ray = hair_lookdev::reference::bvh::Ray {
                origin: Vec3::new(
                    -0.02 + 0.04 * (k % 8) as f32 / 7.0,
                    -0.02 + 0.04 * (k / 8) as f32 / 7.0,
                    0.3,
                ),
                dir: Vec3::NEG_Z,
            };
            if let Some(hair_lookdev::reference::Surface::Head { at, normal }) =
                headed.intersect(&ray, f32::INFINITY, u32::MAX)
            {
                assert!(
                    normal.dot((at - head.centre) / head.radius) > 0.9999,
                    "the sphere's normal"
                );
                let got = m.estimate(&headed, &ray, &mut hair_lookdev::strands::groom::SplitMix64::new(1));
                let want = hair_lookdev::head::skin_radiance(at, normal, &headed.lights);
                assert!(
                    (got.radiance - want).abs().max_element() < 1e-6,
                    "{name}: {} vs {want}",
                    got.radiance
                );
                seen += usize::from(want.max_element() > 0.0);
            }
        }
        assert!(seen > 10, "{name}: {seen} rays saw lit skin");
    }
}

/// A head mesh (the scalp's sphere head tessellated finely, written as glTF) renders as the sphere does under
/// both the path tracer and offline dual, hair and skin alike; a missing or strand-only head file fails naming it.
#[test]
fn a_head_mesh_renders_as_the_sphere_it_tessellates() {
    let ron = scene_ron(
        "(0.13, 0.21, 0.41)",
        "Directional(direction: (0.3, -0.2, -1.0), irradiance: (3, 3, 3))",
        "(0, 0, 0)",
        32,
    );
    let open = ron
        .trim_end()
        .strip_suffix(')')
        .expect("a scene is a parenthesised struct");
    let with_head = |head: &str, name: &str| {
        let path = scratch(name);
        std::fs::write(&path, format!("{open}, head: Some({head}))")).unwrap();
        path
    };
    let sphere = ReferenceScene::load(&with_head("Scalp", "sphere_head.scene.ron")).unwrap();
    let Some(hair_lookdev::head::HeadShape::Sphere(s)) = &sphere.head else {
        panic!("the scalp head is a sphere");
    };
    let gltf = hair_lookdev::strands::gltf::write_meshes(&[s.tessellated(96, 192)]).unwrap();
    std::fs::write(scratch("head.gltf"), gltf).unwrap();
    let mesh = ReferenceScene::load(&with_head("Mesh(file: \"head.gltf\")", "mesh_head.scene.ron")).unwrap();
    assert!(matches!(mesh.head, Some(hair_lookdev::head::HeadShape::Mesh(_))));
    for (name, m) in [
        ("path", Box::new(PathTracer::new(&sphere.fiber)) as Box<dyn Integrator>),
        ("dual", Box::new(OfflineDual::new(&sphere, Terms::DUAL))),
    ] {
        let image = |scene: &ReferenceScene| go(scene, m.as_ref(), 8, 5).image.pixels;
        let a = image(&sphere);
        let total: f32 = a.iter().map(|p| p.element_sum()).sum();
        let from_a = |b: Vec<Vec3>| -> f32 { a.iter().zip(&b).map(|(p, q)| (*p - *q).abs().element_sum()).sum() };
        let (differ, headless) = (from_a(image(&mesh)), from_a(image(&load(&ron))));
        eprintln!(
            "{name}: mesh vs sphere, summed |difference| {:.3} % of the image (the head itself: {:.1} %)",
            100.0 * differ / total,
            100.0 * headless / total
        );
        assert!(headless > 0.3 * total, "{name}: the head matters in this view");
        assert!(differ < 0.03 * total, "{name}: {differ} of {total}");
    }
    let missing = ReferenceScene::load(&with_head("Mesh(file: \"nope.glb\")", "missing_head.scene.ron"));
    assert!(missing.is_err_and(|e| e.to_string().contains("nope.glb")));
    let strands = hair_lookdev::strands::gltf::write(
        &sphere.strands,
        hair_lookdev::strands::gltf::StripLayout::PrimitivePerStrand,
    );
    std::fs::write(scratch("strands.gltf"), strands.unwrap()).unwrap();
    let no_mesh = ReferenceScene::load(&with_head("Mesh(file: \"strands.gltf\")", "strand_head.scene.ron"));
    assert!(no_mesh.is_err_and(|e| e.to_string().contains("strands.gltf") && e.to_string().contains("TRIANGLES")));
}

/// The default model's forward light along the specular cone (from the first fibre a turned ray meets) against
/// the paper's T_f along the straight shadow ray: the fibre's direct light is the same, pixel by pixel, and on
/// the two scenes where the straight ray fails in opposite directions the cone is much closer to the path
/// tracer: lone fibres (blond_sparse_side at 64²: straight +34 %, cone +8 %; here at 24² +40 % and +10 %) and
/// back-lit dense hair, whose lit fibres the straight ray leaves without forward light (blond_back at 64²: −16 %
/// and −2 %; at 24² −15 % and +1 %).
#[test]
fn forward_light_along_the_cone_fixes_lone_fibres_and_lit_fibres() {
    for (name, size, tolerance) in [("suite/blond_sparse_side", 64, 0.12), ("blond_back", 512, 0.06)] {
        let path = hair_lookdev::package_dir().join(format!("assets/scenes/{name}.scene.ron"));
        let text = std::fs::read_to_string(&path).unwrap();
        let size = format!("resolution: ({size}, {size})");
        let scene = load_at(&text.replace(&size, "resolution: (24, 24)"), &path);
        assert_eq!(scene.camera.width, 24);
        let straight = go(&scene, &OfflineDual::new(&scene, Terms::STRAIGHT), 16, 1);
        let cone = go(&scene, &OfflineDual::new(&scene, Terms::DUAL), 16, 1);
        for (d, c) in straight.aovs.pixels.iter().zip(&cone.aovs.pixels) {
            assert_eq!(d.terms[0], c.terms[0], "{name}: the direct light is the same");
        }
        let reference = go(&scene, &PathTracer::new(&scene.fiber).environment(false), 256, 5);
        let bias = |r: &Rendered| {
            compare(&r.image, &reference.image, &reference.coverage)
                .unwrap()
                .bias_overall
        };
        let (straight, cone) = (bias(&straight), bias(&cone));
        eprintln!("{name} 24²: straight {straight:+.3}, cone {cone:+.3}");
        assert!(
            cone.abs() < tolerance && cone.abs() < straight.abs() - 0.05,
            "{name}: cone {cone} vs straight {straight}"
        );
    }
}
