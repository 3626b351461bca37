//! `hair-lookdev stability [--methods ...] [--spp N] [--reference-spp N] [--width W] --out DIR`: where each CPU
//! method breaks. One canonical groom (straight blond hair, Chiang fibres, one light from the camera's side) is
//! swept along one parameter at a time:
//!
//! - `absorption`: grey σ_a from 0 (lossless) to 3 (dark);
//! - `width`: the longitudinal roughness β_m, for lobe widths of about 1° to 20° (Chiang: std ≈ 0.726 β_m rad);
//! - `inclination`: the light's angle to the strands' normal plane, 0° (across the strands) to 89.5° (along them);
//! - `density`: 300 strands to 24000 (fewer leave no pixel half covered at 64², which the metrics need; the densest
//!   show the model's dense limit).
//!
//! Each point is a scene written under `<out>/scenes/` (`<sweep>_<value>.scene.ron`) and the suite renders and
//! compares them with the path tracer, so the outputs are the suite's (`suite.csv`, `suite.md`, `suite.svg`, a
//! heat map of bias by point and method) plus `stability.csv`: sweep, value, method, bias, block RMSE and whether
//! every number was finite. The temporal sweeps (`light-orbit`, `camera-orbit`: [`super::temporal`]) add
//! `temporal.csv` and `temporal.md`.

use std::fmt::Write as _;
use std::path::PathBuf;

use super::reference::ReferenceCliError;
use super::suite::{self, SuiteArgs, SuiteMethod, SuiteRow, write_err};
use super::temporal::{Orbit, frames_csv, orbit_frames, steps};

/// Arguments of `stability`.
#[derive(clap::Args, Clone, Debug, PartialEq)]
pub struct StabilityArgs {
    /// Methods to compare.
    #[arg(long, value_enum, num_args = 1.., default_values_t = [SuiteMethod::Single, SuiteMethod::Dual, SuiteMethod::DualStraight, SuiteMethod::DualPrinted])]
    pub methods: Vec<SuiteMethod>,
    /// Samples per pixel of each method.
    #[arg(long, default_value_t = 16)]
    pub spp: u32,
    /// Samples per pixel of the path-traced reference.
    #[arg(long, default_value_t = 512)]
    pub reference_spp: u32,
    /// Image width (the canonical scene is square).
    #[arg(long, default_value_t = 64)]
    pub width: u32,
    /// Only these sweeps (default all): absorption, width, inclination, density, light-orbit, camera-orbit.
    #[arg(long, num_args = 1..)]
    pub sweeps: Vec<String>,
    /// Degrees between the frames of the temporal sweeps (`light-orbit`, `camera-orbit`, 90° each).
    #[arg(long, default_value_t = 1.0)]
    pub temporal_step: f32,
    /// Path-traced samples per pixel of each temporal frame (one seed for all frames).
    #[arg(long, default_value_t = 256)]
    pub temporal_spp: u32,
    /// Output folder (created).
    #[arg(long)]
    pub out: PathBuf,
    /// Where references are cached (default `<out>/reference-cache`).
    #[arg(long)]
    pub cache: Option<PathBuf>,
}

/// The canonical scene; `{SIGMA}`, `{BETA_M}`, `{LIGHT}` and `{STRANDS}` are the swept values.
const CANONICAL: &str = "(
    groom: Procedural((
        seed: 7,
        style: Straight,
        strands: {STRANDS},
        points_per_strand: 24,
        length: 0.22,
        length_jitter: 0.3,
        radius: 4e-04,
        tip_radius_scale: 0.5,
        gravity: 40.0,
        scalp: (center: (0.0, 0.0, 0.0), radius: 0.1, axis: (0.0, 1.0, -0.35), cap_angle_deg: 95.0),
        clumping: (clumps: 100, strength: 0.3),
    )),
    fiber: Inline((
        model: Chiang((beta_m: {BETA_M}, beta_n: 0.3, alpha_deg: 2.0)),
        absorption: SigmaA(({SIGMA}, {SIGMA}, {SIGMA})),
        eta: 1.55,
        d_f: 0.7,
        d_b: 1.0,
    )),
    camera: (position: (0.0, -0.07, -0.8), target: (0.0, -0.07, 0.0), up: (0.0, 1.0, 0.0), fov_y_deg: 34.0, resolution: (64, 64)),
    lights: [Directional(direction: {LIGHT}, irradiance: (3.0, 3.0, 3.0))],
    background: (0.0, 0.0, 0.0),
    render: (deep_opacity_layers: 8, theta_samples: 64, reference_samples: 256),
)
";

/// Light from the camera's side at `deg` above the horizontal, i.e. at `deg` to the hanging strands' normal
/// plane; the scene's `direction` is the way the light travels.
fn light_at(deg: f32) -> String {
    let (s, c) = deg.to_radians().sin_cos();
    format!("({:.5}, {:.5}, {:.5})", 0.0, -s, c)
}

/// The canonical scene at σ_a `sigma` (grey), β_m `beta_m`, the light `light_deg` above the horizontal and
/// `strands` strands.
fn canonical(sigma: f32, beta_m: f32, light_deg: f32, strands: u32) -> String {
    CANONICAL
        .replace("{SIGMA}", &format!("{sigma}"))
        .replace("{BETA_M}", &format!("{beta_m}"))
        .replace("{LIGHT}", &light_at(light_deg))
        .replace("{STRANDS}", &strands.to_string())
}

/// The sweeps' fixed values: σ_a 0.15 (blond-ish grey), β_m 0.3, light at 20°, 2000 strands.
const DEFAULTS: (f32, f32, f32, u32) = (0.15, 0.3, 20.0, 2000);

/// The canonical scene at the sweeps' fixed values (the temporal sweeps' scene).
pub fn canonical_scene() -> String {
    let (sigma, beta, light, strands) = DEFAULTS;
    canonical(sigma, beta, light, strands)
}

/// Every sweep point: (sweep, value, scene text), the other parameters at [`DEFAULTS`].
pub fn sweep_points() -> Vec<(&'static str, f32, String)> {
    let scene = canonical;
    let (sigma, beta, light, strands) = DEFAULTS;
    let mut points = Vec::new();
    for v in [0.0, 0.01, 0.03, 0.1, 0.3, 1.0, 3.0] {
        points.push(("absorption", v, scene(v, beta, light, strands)));
    }
    for deg in [1.0f32, 2.5, 5.0, 10.0, 20.0] {
        let beta_m = deg.to_radians() / 0.726;
        points.push(("width", deg, scene(sigma, beta_m, light, strands)));
    }
    for deg in [0.0, 30.0, 60.0, 80.0, 89.5] {
        points.push(("inclination", deg, scene(sigma, beta, deg, strands)));
    }
    for n in [300u32, 700, 1500, 3000, 6000, 12000, 24000] {
        points.push(("density", n as f32, scene(sigma, beta, light, n)));
    }
    points
}

/// The scene file name of a point.
fn file_stem(sweep: &str, value: f32) -> String {
    format!("{sweep}_{value}")
}

/// Whether `--sweeps` selects `sweep` (all when empty).
fn selected(args: &StabilityArgs, sweep: &str) -> bool {
    args.sweeps.is_empty() || args.sweeps.iter().any(|s| s == sweep)
}

/// Runs the sweeps; returns the suite's rows.
pub fn run_to(args: &StabilityArgs, out: &mut dyn std::io::Write) -> Result<Vec<SuiteRow>, ReferenceCliError> {
    let dir = args.out.join("scenes");
    std::fs::create_dir_all(&dir).map_err(write_err(&dir))?;
    let points: Vec<_> = sweep_points()
        .into_iter()
        .filter(|(sweep, _, _)| selected(args, sweep))
        .collect();
    let rows = match points.is_empty() {
        true => Vec::new(),
        false => static_sweeps(args, &dir, &points, out)?,
    };
    let orbits: Vec<Orbit> = Orbit::ALL
        .into_iter()
        .filter(|o| args.temporal_step > 0.0 && selected(args, o.name()))
        .collect();
    if !orbits.is_empty() {
        temporal_sweeps(args, &dir, &orbits, out)?;
    }
    Ok(rows)
}

/// The parameter sweeps through the suite; writes `stability.csv`.
fn static_sweeps(
    args: &StabilityArgs,
    dir: &std::path::Path,
    points: &[(&'static str, f32, String)],
    out: &mut dyn std::io::Write,
) -> Result<Vec<SuiteRow>, ReferenceCliError> {
    let mut files = Vec::new();
    for (sweep, value, text) in points {
        let path = dir.join(format!("{}.scene.ron", file_stem(sweep, *value)));
        crate::presets::write_atomically(&path, text.as_bytes()).map_err(write_err(&path))?;
        files.push(path);
    }
    let suite = SuiteArgs {
        scenes: files,
        methods: args.methods.clone(),
        spp: args.spp,
        reference_spp: args.reference_spp,
        width: Some(args.width),
        out: args.out.clone(),
        cache: args.cache.clone(),
        layers: None,
        map_resolution: 512,
        realtime_samples: crate::render::progressive::DEFAULT_SAMPLES,
    };
    let rows = suite::run_to(&suite, out)?;
    let mut csv = String::from("sweep,value,method,bias,block_rmse,finite\n");
    for (sweep, value, _) in points {
        let stem = file_stem(sweep, *value);
        for r in rows.iter().filter(|r| r.scene == stem) {
            let finite = r.bias.is_finite() && r.block_rmse.is_finite() && r.bias_rgb.is_finite();
            let _ = writeln!(csv, "{sweep},{value},{},{},{},{finite}", r.method, r.bias, r.block_rmse);
        }
    }
    let path = args.out.join("stability.csv");
    crate::presets::write_atomically(&path, csv.as_bytes()).map_err(write_err(&path))?;
    Ok(rows)
}

/// The orbits of the canonical scene; writes `temporal.csv` and `temporal.md` and prints each orbit's steps.
fn temporal_sweeps(
    args: &StabilityArgs,
    dir: &std::path::Path,
    orbits: &[Orbit],
    out: &mut dyn std::io::Write,
) -> Result<(), ReferenceCliError> {
    let scene = dir.join("temporal.scene.ron");
    crate::presets::write_atomically(&scene, canonical_scene().as_bytes()).map_err(write_err(&scene))?;
    let mut all = Vec::new();
    let mut md = String::from(
        "| orbit | path tracer's largest step | real-time's largest step | worst step ratio (at) |\n|---|---|---|---|\n",
    );
    for &orbit in orbits {
        let frames = orbit_frames(orbit, &scene, args.width, args.temporal_step, args.temporal_spp)?;
        if let Some(s) = steps(&frames) {
            let line = format!(
                "| {} | {:.2} % | {:.2} % | {:.2} ({}°) |",
                orbit.name(),
                100.0 * s.path_worst,
                100.0 * s.realtime_worst,
                s.worst_ratio,
                s.at_deg
            );
            writeln!(out, "{line}").map_err(ReferenceCliError::Stdout)?;
            let _ = writeln!(md, "{line}");
        }
        all.push((orbit, frames));
    }
    for (file, text) in [("temporal.csv", frames_csv(&all)), ("temporal.md", md)] {
        let path = args.out.join(file);
        crate::presets::write_atomically(&path, text.as_bytes()).map_err(write_err(&path))?;
    }
    Ok(())
}

/// Runs `stability`, printing to stdout.
pub fn run(args: &StabilityArgs) -> Result<(), ReferenceCliError> {
    run_to(args, &mut std::io::stdout().lock()).map(|_| ())
}
