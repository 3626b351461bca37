//! `hair-lookdev reference --scene <file> --method path|dual|dual-grid|single [--spp N] --out <file.exr>`: render a
//! scene on the CPU with the path-traced ground truth or an offline twin. Writes the linear image (EXR or PFM),
//! a tonemapped `<out>.png` and the hair mask `<out>.mask.png` after every pass (intermediate images),
//! shows a progress bar on stderr and prints `key: value` statistics (wall time, rays, Mrays/s). `--aov DIR`
//! adds the radiance split by dual-model term ([`crate::reference::attribution`]).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use thiserror::Error;

use crate::dual::Terms;
use crate::linear_image::{ImageError, check_linear_path, write_mask_png};
use crate::reference::mitsuba::ExportError;
use crate::reference::offline_dual::{BackscatterNorm, OfflineDual};
use crate::reference::shadow_grid::{GridError, PAPER_CELL};
use crate::reference::tracer::PathTracer;
use crate::reference::{Integrator, ReferenceScene, Rendered, render};
use crate::render::deep_opacity::{DeepOpacitySettings, MAX_LAYERS};
use crate::scene::SceneError;

/// Which renderer.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Path-traced ground truth (full fibre BCSDF at every hit, NEE, roulette after `--rr-depth`).
    Path,
    /// Offline dual scattering, the default model: traced shadow rays (per-fibre T_f and σ_f²), the forward light
    /// along the specular cone from the first fibre met by a turned ray (one more ray per sample and light).
    Dual,
    /// `dual` with the paper's global term: T_f along the straight shadow ray, at shadowed fibres only.
    DualStraight,
    /// The paper's voxel-grid variant: shadowed fraction, T_f and σ_f² averaged on 0.5 cm cells (`--cell`),
    /// interpolated, with the paper's straight-ray global term.
    DualGrid,
    /// Offline dual with the real-time renderer's deep opacity maps (their CPU twin) instead of traced rays:
    /// the shadow paths, and the hair each turned ray meets as a density (`--layers`, `--map-resolution`).
    /// What the GPU shades; the error the maps add is this against `dual`.
    DualMaps,
    /// Single scattering with hard shadows through the hair.
    Single,
}

impl std::fmt::Display for Method {
    /// The name on the command line (`dual-grid`).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        use clap::ValueEnum;
        f.write_str(self.to_possible_value().as_ref().map_or("", |v| v.get_name()))
    }
}

/// Arguments of `reference`.
#[derive(clap::Args, Clone, Debug, PartialEq)]
pub struct ReferenceArgs {
    /// Scene to render (`*.scene.ron`).
    #[arg(long)]
    pub scene: PathBuf,
    /// Rendering method.
    #[arg(long, value_enum, default_value = "path")]
    pub method: Method,
    /// Samples per pixel; default the scene's `render.reference_samples`.
    #[arg(long)]
    pub spp: Option<u32>,
    /// Random seed (renders are deterministic for a seed).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output image, linear 32-bit float: `.exr` or `.pfm`.
    #[arg(long)]
    pub out: PathBuf,
    /// Progressive passes (an intermediate image after each).
    #[arg(long, default_value_t = 8)]
    pub passes: u32,
    /// Path tracer: the background is seen by camera rays only and does not light the hair (as dual/single).
    #[arg(long)]
    pub no_environment: bool,
    /// Path tracer: bounces before Russian roulette may end a path.
    #[arg(long, default_value_t = 32)]
    pub rr_depth: u32,
    /// Dual: the paper's printed f_back normalisation (2/π, and π in F_scatter, with d_b 0.7 × the look's) instead
    /// of the derived 1/(4π).
    #[arg(long)]
    pub printed_backscatter: bool,
    /// Dual-grid: cell size of the voxel grid, metres.
    #[arg(long, default_value_t = PAPER_CELL)]
    pub cell: f32,
    /// Dual-maps: deep-opacity layers, 1–8; default the scene's `render.deep_opacity_layers`.
    #[arg(long)]
    pub layers: Option<u32>,
    /// Dual-maps: deep-opacity map resolution, texels per side.
    #[arg(long, default_value_t = 512)]
    pub map_resolution: u32,
    /// Also write the radiance split by dual-model term (and, for `path`, by event count) as EXRs in this
    /// folder: `direct`, `lit_multiple`, `shadowed_forward`, `shadowed_back`, `events_1` … `events_4plus`,
    /// `lit_multiple_light_side`.
    #[arg(long)]
    pub aov: Option<PathBuf>,
}

impl ReferenceArgs {
    /// One seeded pass of `method` with the hair lit by the scene's lights only (no environment), the derived
    /// backscatter unless `printed`, the paper's grid cell and the default maps: what the suite and the chart
    /// compare.
    pub fn lit_by_scene(scene: &Path, out: PathBuf, method: Method, spp: u32, seed: u64, printed: bool) -> Self {
        Self {
            scene: scene.to_owned(),
            method,
            spp: Some(spp.max(1)),
            seed,
            out,
            passes: 1,
            no_environment: true,
            rr_depth: 32,
            printed_backscatter: printed,
            cell: PAPER_CELL,
            aov: None,
            layers: None,
            map_resolution: 512,
        }
    }
}

/// Why `reference`, `compare` or `export` failed; each names its file.
#[derive(Debug, Error)]
pub enum ReferenceCliError {
    /// The scene could not be loaded.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// An image could not be read or written.
    #[error(transparent)]
    Image(#[from] ImageError),
    /// The images cannot be compared.
    #[error("{path}: {source}")]
    Metrics {
        /// The reference image.
        path: PathBuf,
        /// Why.
        source: crate::reference::metrics::MetricsError,
    },
    /// The Mitsuba export failed.
    #[error(transparent)]
    Export(#[from] ExportError),
    /// An output file could not be written.
    #[error("{path}: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// Stdout could not be written.
    #[error("<stdout>: {0}")]
    Stdout(std::io::Error),
    /// A chart could not be drawn.
    #[error("{path}: {source}")]
    Chart {
        /// The chart file.
        path: PathBuf,
        /// Why.
        source: crate::reference::chart::ChartError,
    },
    /// The voxel grid cannot be built at this cell size.
    #[error(transparent)]
    Grid(#[from] GridError),
    /// The real-time renderer failed (no Vulkan adapter, a scene it cannot draw).
    #[error("{path}: real-time render: {source}")]
    Realtime {
        /// The scene.
        path: PathBuf,
        /// Why (boxed: the render error is large).
        source: Box<crate::render::headless::RenderError>,
    },
}

/// `<out>` with its extension replaced by `suffix` (e.g. `x.exr` → `x.mask.png`).
pub fn sidecar(out: &Path, suffix: &str) -> PathBuf {
    out.with_extension(suffix)
}

/// Writes the linear image, the tonemapped PNG and the mask of a render.
pub fn write_outputs(r: &Rendered, out: &Path) -> Result<(), ImageError> {
    r.image.write(out)?;
    r.image.write_png(&sidecar(out, "png"))?;
    write_mask_png(&sidecar(out, "mask.png"), r.image.width, r.image.height, &r.coverage)
}

/// The deep opacity maps `args` ask for: `--layers` (default the scene's) and `--map-resolution`.
fn map_settings(args: &ReferenceArgs, scene: &ReferenceScene) -> DeepOpacitySettings {
    DeepOpacitySettings {
        layers: args
            .layers
            .unwrap_or(scene.settings.deep_opacity_layers)
            .clamp(1, MAX_LAYERS as u32),
        resolution: args.map_resolution.clamp(1, 8192),
        ..DeepOpacitySettings::default()
    }
}

/// The integrator `args` ask for.
pub fn integrator(args: &ReferenceArgs, scene: &ReferenceScene) -> Result<Box<dyn Integrator>, ReferenceCliError> {
    let norm = if args.printed_backscatter {
        BackscatterNorm::Printed
    } else {
        BackscatterNorm::Derived
    };
    Ok(match args.method {
        Method::Path => Box::new(
            PathTracer::new(&scene.fiber)
                .rr_depth(args.rr_depth)
                .environment(!args.no_environment),
        ),
        Method::Dual => Box::new(OfflineDual::new(scene, Terms::DUAL).backscatter_norm(norm)),
        Method::DualStraight => Box::new(OfflineDual::new(scene, Terms::STRAIGHT).backscatter_norm(norm)),
        Method::DualGrid => Box::new(
            OfflineDual::new(scene, Terms::STRAIGHT)
                .backscatter_norm(norm)
                .voxel_grid(scene, args.cell)?,
        ),
        Method::DualMaps => Box::new(
            OfflineDual::new(scene, Terms::DUAL)
                .backscatter_norm(norm)
                .deep_opacity_maps(scene, &map_settings(args, scene)),
        ),
        Method::Single => Box::new(OfflineDual::new(scene, Terms::SINGLE)),
    })
}

/// The integrator `args` ask for and the seconds its setup took (baking tables, building the grid).
pub fn timed_integrator(
    args: &ReferenceArgs,
    scene: &ReferenceScene,
) -> Result<(Box<dyn Integrator>, f64), ReferenceCliError> {
    let start = Instant::now();
    let method = integrator(args, scene)?;
    Ok((method, start.elapsed().as_secs_f64()))
}

/// Runs `reference`, printing statistics to stdout.
pub fn run(args: &ReferenceArgs) -> Result<(), ReferenceCliError> {
    run_to(args, &mut std::io::stdout().lock())
}

/// Runs `reference`, printing `key: value` statistics to `out` (progress goes to stderr).
pub fn run_to(args: &ReferenceArgs, out: &mut dyn Write) -> Result<(), ReferenceCliError> {
    check_linear_path(&args.out)?;
    let start = Instant::now();
    let scene = ReferenceScene::load(&args.scene)?;
    let build = start.elapsed().as_secs_f64();
    let (method, setup) = timed_integrator(args, &scene)?;
    let spp = args.spp.unwrap_or(scene.settings.reference_samples).max(1);
    let mut failed = None;
    let r = render(&scene, method.as_ref(), spp, args.seed, args.passes, |r| {
        let done = r.spp as f64 / spp as f64;
        let bar: String = (0..30)
            .map(|i| if (i as f64) < 30.0 * done { '#' } else { '.' })
            .collect();
        eprint!("\r[{bar}] {}/{spp} spp {:.1} s", r.spp, r.seconds);
        if let Err(e) = write_outputs(r, &args.out) {
            failed.get_or_insert(e);
        }
    });
    eprintln!();
    if let Some(e) = failed {
        return Err(e.into());
    }
    if let Some(dir) = &args.aov {
        r.aovs.write(dir, args.method == Method::Path)?;
    }
    let text = format!(
        "method: {}\nsegments: {}\nbvh_pieces: {}\nload_and_build_s: {build:.3}\nsetup_s: {setup:.3}\n{}wall_s: {:.3}\nspp: {}\nrays: {}\nmrays_per_s: {:.3}\n",
        args.method,
        scene.bvh.segment_count,
        scene.bvh.segments.len(),
        method.setup_stats(),
        r.seconds,
        r.spp,
        r.rays,
        r.rays as f64 / r.seconds.max(1e-9) / 1e6
    );
    out.write_all(text.as_bytes()).map_err(ReferenceCliError::Stdout)
}
