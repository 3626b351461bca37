//! `hair-lookdev suite [--scenes PATH ...] [--methods ...] [--spp N] [--reference-spp N] --out DIR`: every
//! scene of the accuracy suite rendered with every CPU method and compared with a converged path trace.
//!
//! Writes `suite.csv` (one row per scene and method), `suite.md` (the README tables: errors worst first, and
//! each dual term against the path-traced light it models, [`crate::reference::attribution`]), `suite.svg`
//! (a heat map of |bias| by scene and method) and each render under `<out>/<scene>/`. The path-traced
//! reference is two half renders of different seeds: their mean is the reference, and half their 8×8-block
//! difference its own noise. References are cached under `--cache` by a hash of everything they depend on,
//! so a rerun renders only the methods.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use glam::Vec3;

use super::reference::{Method, ReferenceArgs, ReferenceCliError, integrator};
use super::suite_report::{csv, heat_map, markdown};
use crate::dual::Terms;
use crate::linear_image::Image;
use crate::reference::attribution::{Aovs, Split};
use crate::reference::metrics::{BLOCK, MASK_THRESHOLD, block_rel_rmse, compare};
use crate::reference::{ReferenceScene, Rendered, render};
use crate::render::headless::RenderRequest;
use crate::scene::Scene;

/// Methods the suite compares with the path tracer.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum SuiteMethod {
    /// Single scattering with hard shadows.
    Single,
    /// Offline dual scattering, the project's derived form (the default model).
    Dual,
    /// Offline dual with the paper's straight-ray global term (`reference --method dual-straight`).
    DualStraight,
    /// Offline dual scattering in the paper's published form: its printed f_back normalisation (with the paper's
    /// d_b 0.7 × the look's), A_1 + A_3 and the straight-ray global term.
    DualPrinted,
    /// Offline dual scattering with the paper's voxel grid of shadow paths (0.5 cm cells).
    DualGrid,
    /// Offline dual scattering with the real-time renderer's deep opacity maps (`--layers`, `--map-resolution`).
    DualMaps,
    /// The real-time renderer (GPU, headless), converged over `--realtime-samples` jittered samples, with its
    /// default terms (the forward light along the cone, [`crate::render::luts::REALTIME_TERMS`]) and the
    /// scene's head.
    Realtime,
    /// The real-time renderer with the paper's straight-ray global term (`dual-straight`'s model).
    RealtimeStraight,
}

/// What renders a suite method.
enum Renderer {
    /// `reference` with this method, and whether with the printed f_back.
    Cpu(Method, bool),
    /// The real-time renderer with these terms.
    Realtime(Terms),
}

impl SuiteMethod {
    /// What renders it.
    fn renderer(self) -> Renderer {
        match self {
            Self::Single => Renderer::Cpu(Method::Single, false),
            Self::Dual => Renderer::Cpu(Method::Dual, false),
            Self::DualPrinted => Renderer::Cpu(Method::Dual, true),
            Self::DualGrid => Renderer::Cpu(Method::DualGrid, false),
            Self::DualMaps => Renderer::Cpu(Method::DualMaps, false),
            Self::DualStraight => Renderer::Cpu(Method::DualStraight, false),
            Self::Realtime => Renderer::Realtime(crate::render::luts::REALTIME_TERMS),
            Self::RealtimeStraight => Renderer::Realtime(Terms::STRAIGHT),
        }
    }

    /// The method's name in the tables.
    pub fn name(self) -> &'static str {
        match self {
            Self::Single => "single",
            Self::Dual => "dual",
            Self::DualPrinted => "dual-printed",
            Self::DualGrid => "dual-grid",
            Self::DualMaps => "dual-maps",
            Self::DualStraight => "dual-straight",
            Self::Realtime => "realtime",
            Self::RealtimeStraight => "realtime-straight",
        }
    }
}

/// Arguments of `suite`.
#[derive(clap::Args, Clone, Debug, PartialEq)]
pub struct SuiteArgs {
    /// Scene files or folders of `*.scene.ron` (default `assets/scenes/suite`).
    #[arg(long, num_args = 1..)]
    pub scenes: Vec<PathBuf>,
    /// Methods to compare.
    #[arg(long, value_enum, num_args = 1.., default_values_t = [SuiteMethod::Single, SuiteMethod::Dual, SuiteMethod::DualStraight, SuiteMethod::DualPrinted])]
    pub methods: Vec<SuiteMethod>,
    /// Samples per pixel of each method.
    #[arg(long, default_value_t = 16)]
    pub spp: u32,
    /// Samples per pixel of the path-traced reference (two halves of different seeds).
    #[arg(long, default_value_t = 1024)]
    pub reference_spp: u32,
    /// Render every scene at this width (height keeps the aspect), e.g. 64 for the 512² shipped scenes.
    #[arg(long)]
    pub width: Option<u32>,
    /// Output folder (created).
    #[arg(long)]
    pub out: PathBuf,
    /// Where references are cached (default `<out>/reference-cache`).
    #[arg(long)]
    pub cache: Option<PathBuf>,
    /// `dual-maps` and `realtime`: deep-opacity layers (default each scene's own).
    #[arg(long)]
    pub layers: Option<u32>,
    /// `dual-maps` and `realtime`: deep-opacity map resolution, texels per side.
    #[arg(long, default_value_t = 512)]
    pub map_resolution: u32,
    /// `realtime`: jittered samples of the converged image.
    #[arg(long, default_value_t = crate::render::progressive::DEFAULT_SAMPLES)]
    pub realtime_samples: u32,
}

/// One scene's result for one method.
#[derive(Clone, Debug, PartialEq)]
pub struct SuiteRow {
    /// Scene file stem.
    pub scene: String,
    /// Method name.
    pub method: String,
    /// Signed bias over hair pixels, pooled and per channel.
    pub bias: f32,
    /// Per-channel bias.
    pub bias_rgb: Vec3,
    /// 8×8-block relative RMSE.
    pub block_rmse: f32,
    /// Per-pixel relative RMSE.
    pub rel_rmse: f32,
    /// The reference's own 8×8-block noise.
    pub reference_noise: f32,
    /// Wall time of the method, seconds (tables included).
    pub seconds: f64,
    /// Each term's share of the path-traced hair radiance, and the method's term over the path's.
    pub terms: [(f32, f32); 4],
    /// Share of the path-traced hair radiance by fibre events: 1, 2, 3, ≥ 4.
    pub events: [f32; 4],
    /// Share of the path-traced hair radiance in `lit_multiple` arriving from the light's side.
    pub lit_light_side: f32,
    /// `realtime` rows: mean bias and 8×8-block relative RMSE against the same scene's offline dual (when
    /// `dual` ran before it), over the same hair pixels: the error the real-time image adds to the model's.
    pub against_dual: Option<(f32, f32)>,
}

/// A scene's path-traced reference: image, coverage, AOVs and own block noise.
struct Reference {
    rendered: Rendered,
    noise: f32,
}

/// FNV-1a, 64 bits: the cache key of a reference.
fn fnv1a(bytes: &[u8], mut h: u64) -> u64 {
    for b in bytes {
        h = (h ^ *b as u64).wrapping_mul(0x100_0000_01b3);
    }
    h
}

/// Bump when the path tracer's output changes, so cached references are not reused.
const REFERENCE_VERSION: u32 = 3;

/// Maps a write failure to the error naming `path`.
pub(super) fn write_err(path: &Path) -> impl FnOnce(std::io::Error) -> ReferenceCliError + '_ {
    move |source| ReferenceCliError::Write {
        path: path.into(),
        source,
    }
}

fn scene_files(args: &SuiteArgs) -> Result<Vec<PathBuf>, ReferenceCliError> {
    let roots = if args.scenes.is_empty() {
        vec![PathBuf::from("assets/scenes/suite")]
    } else {
        args.scenes.clone()
    };
    let mut files = Vec::new();
    for root in roots {
        if root.is_dir() {
            let mut found: Vec<PathBuf> = std::fs::read_dir(&root)
                .map_err(write_err(&root))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.to_string_lossy().ends_with(".scene.ron"))
                .collect();
            found.sort();
            files.extend(found);
        } else {
            files.push(root);
        }
    }
    Ok(files)
}

/// A scene file's name without `.scene.ron`.
pub fn stem(path: &Path) -> String {
    let name = path
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    name.trim_end_matches(".scene.ron").to_string()
}

/// The scene file at `width` pixels across (height keeping the aspect; None: its own).
pub fn scene_at_width(path: &Path, width: Option<u32>) -> Result<Scene, crate::scene::SceneError> {
    let mut scene = Scene::load(path)?;
    if let Some(w) = width {
        let (w0, h0) = scene.camera.resolution;
        scene.camera.resolution = (w.max(1), ((h0 as u64 * w as u64) / w0.max(1) as u64).max(1) as u32);
    }
    Ok(scene)
}

/// Loads a scene at `width` pixels across (height keeping the aspect; None: its own): (scene, reference scene,
/// cache key of its path-traced reference at `reference_spp`).
pub fn load(
    path: &Path,
    width: Option<u32>,
    reference_spp: u32,
) -> Result<(Scene, ReferenceScene, u64), ReferenceCliError> {
    let scene = scene_at_width(path, width)?;
    let strands = scene.strands(path)?;
    let fiber = scene.fiber_params(path)?;
    // The path tracer does not read the deep-opacity layer count: a change of it keeps the reference.
    let mut hashed = scene.clone();
    hashed.render.deep_opacity_layers = 0;
    let mut key = fnv1a(
        format!("{REFERENCE_VERSION} {reference_spp} {hashed:?} {fiber:?}").as_bytes(),
        0xcbf2_9ce4_8422_2325,
    );
    for c in strands.points.iter().flat_map(|p| p.to_array()) {
        key = fnv1a(&c.to_le_bytes(), key);
    }
    let traced = ReferenceScene::new(&scene, &strands, fiber).with_head(scene.head_shape(path)?);
    Ok((scene, traced, key))
}

/// Averages two renders of equal sample counts (image, coverage and AOVs).
fn mean_of(a: Rendered, b: &Rendered) -> Rendered {
    let mut m = a;
    for i in 0..m.image.pixels.len() {
        m.image.pixels[i] = 0.5 * (m.image.pixels[i] + b.image.pixels[i]);
        m.coverage[i] = 0.5 * (m.coverage[i] + b.coverage[i]);
        let mut mean = Split::default();
        mean.add_scaled(&m.aovs.pixels[i], 0.5);
        mean.add_scaled(&b.aovs.pixels[i], 0.5);
        m.aovs.pixels[i] = mean;
    }
    (m.spp, m.rays, m.seconds) = (m.spp + b.spp, m.rays + b.rays, m.seconds + b.seconds);
    m
}

/// The cached reference of a scene, or renders and caches it.
fn reference(
    path: &Path,
    scene: &ReferenceScene,
    key: u64,
    spp: u32,
    cache: &Path,
) -> Result<Reference, ReferenceCliError> {
    let dir = cache.join(format!("{key:016x}"));
    let (w, h) = (scene.camera.width, scene.camera.height);
    let noise_file = dir.join("noise.txt");
    if let Ok(text) = std::fs::read_to_string(&noise_file) {
        let noise = text.trim().parse().unwrap_or(f32::NAN);
        let image = Image::read(&dir.join("reference.exr"))?;
        let coverage = Image::read(&dir.join("coverage.exr"))?
            .pixels
            .iter()
            .map(|p| p.x)
            .collect();
        let mut aovs = Aovs::new(w, h);
        for k in 0..crate::reference::attribution::CHANNELS {
            let name = crate::reference::attribution::channel_name(k);
            for (s, p) in aovs
                .pixels
                .iter_mut()
                .zip(Image::read(&dir.join(format!("{name}.exr")))?.pixels)
            {
                s.set_channel(k, p);
            }
        }
        let rendered = Rendered {
            image,
            coverage,
            aovs,
            spp,
            rays: 0,
            seconds: 0.0,
        };
        return Ok(Reference { rendered, noise });
    }
    let half = (spp / 2).max(1);
    let mut halves = Vec::new();
    for seed in [0x5eed, 0x5eee] {
        eprintln!("  reference: path, {half} spp, seed {seed:#x}");
        let args = ReferenceArgs::lit_by_scene(path, dir.join("reference.exr"), Method::Path, half, seed, false);
        halves.push(render(scene, integrator(&args, scene)?.as_ref(), half, seed, 1, |_| {}));
    }
    let b = halves.pop().expect("two halves");
    let a = halves.pop().expect("two halves");
    let noise = block_rel_rmse(&a.image, &b.image, &a.coverage, BLOCK).unwrap_or(f32::NAN) / 2.0;
    let r = mean_of(a, &b);
    std::fs::create_dir_all(&dir).map_err(write_err(&dir))?;
    r.image.write(&dir.join("reference.exr"))?;
    let coverage = Image {
        width: w,
        height: h,
        pixels: r.coverage.iter().map(|c| Vec3::splat(*c)).collect(),
    };
    coverage.write(&dir.join("coverage.exr"))?;
    r.aovs.write(&dir, true)?;
    crate::presets::write_atomically(&noise_file, format!("{noise}\n").as_bytes()).map_err(write_err(&noise_file))?;
    Ok(Reference { rendered: r, noise })
}

/// Renders one scene's reference (or reads it from the cache) and every method, appending a row per method.
fn run_scene(
    args: &SuiteArgs,
    path: &Path,
    cache: &Path,
    out: &mut dyn Write,
    rows: &mut Vec<SuiteRow>,
) -> Result<(), ReferenceCliError> {
    let name = stem(path);
    eprintln!("{name}");
    let (desc, scene, key) = load(path, args.width, args.reference_spp)?;
    let start = Instant::now();
    let reference = reference(path, &scene, key, args.reference_spp, cache)?;
    let r = &reference.rendered;
    let ref_s = start.elapsed().as_secs_f64();
    let dir = args.out.join(&name);
    std::fs::create_dir_all(&dir).map_err(write_err(&dir))?;
    crate::cli::reference::write_outputs(r, &dir.join("path.exr"))?;
    let hair = |i: usize| r.coverage[i] >= MASK_THRESHOLD;
    let path_terms = r.aovs.sums(hair);
    let path_total: f32 = path_terms[..4].iter().map(|t| t.element_sum()).sum();
    writeln!(
        out,
        "{name}: reference {} spp ({ref_s:.1} s), own block noise {:.3}",
        r.spp, reference.noise
    )
    .map_err(ReferenceCliError::Stdout)?;
    // Offline dual of each model, for the real-time rows: the straight ray's and the cone's.
    let (mut dual_image, mut straight_image): (Option<Image>, Option<Image>) = (None, None);
    for &method in &args.methods {
        let file = dir.join(format!("{}.exr", method.name()));
        let start = Instant::now();
        let (image, test_terms) = match method.renderer() {
            Renderer::Cpu(m, printed) => {
                let a = ReferenceArgs {
                    layers: args.layers,
                    map_resolution: args.map_resolution,
                    ..ReferenceArgs::lit_by_scene(path, file.clone(), m, args.spp, 1, printed)
                };
                let test = render(&scene, integrator(&a, &scene)?.as_ref(), args.spp, 1, 1, |_| {});
                (test.image, test.aovs.sums(hair))
            }
            Renderer::Realtime(terms) => (realtime(path, &desc, &scene, args, terms)?, Default::default()),
        };
        let seconds = start.elapsed().as_secs_f64();
        image.write(&file)?;
        image.write_png(&file.with_extension("png"))?;
        let metric_err = |source| ReferenceCliError::Metrics {
            path: path.to_owned(),
            source,
        };
        let against = |reference: &Image| -> Result<_, ReferenceCliError> {
            Ok((
                compare(&image, reference, &r.coverage).map_err(metric_err)?,
                block_rel_rmse(&image, reference, &r.coverage, BLOCK).map_err(metric_err)?,
            ))
        };
        let (m, block) = against(&r.image)?;
        let model = match method {
            SuiteMethod::RealtimeStraight => straight_image.as_ref().or(dual_image.as_ref()),
            SuiteMethod::Realtime | SuiteMethod::DualMaps => dual_image.as_ref(),
            _ => None,
        };
        let against_dual = match model {
            Some(dual) => {
                if matches!(method.renderer(), Renderer::Realtime(_)) {
                    let file = match method {
                        SuiteMethod::RealtimeStraight => "side_by_side_straight.png",
                        _ => "side_by_side.png",
                    };
                    write_side_by_side(&dir.join(file), [&image, dual, &r.image], &r.coverage)?;
                }
                let (m, block) = against(dual)?;
                Some((m.bias_overall, block))
            }
            _ => None,
        };
        let row = SuiteRow {
            scene: name.clone(),
            method: method.name().to_string(),
            bias: m.bias_overall,
            bias_rgb: m.bias,
            block_rmse: block,
            rel_rmse: m.rel_rmse_overall,
            reference_noise: reference.noise,
            seconds,
            terms: std::array::from_fn(|k| {
                let p = path_terms[k].element_sum();
                (p / path_total.max(1e-20), test_terms[k].element_sum() / p.max(1e-20))
            }),
            events: std::array::from_fn(|k| path_terms[4 + k].element_sum() / path_total.max(1e-20)),
            lit_light_side: path_terms[8].element_sum() / path_total.max(1e-20),
            against_dual,
        };
        match method {
            SuiteMethod::Dual => dual_image = Some(image),
            SuiteMethod::DualStraight => straight_image = Some(image),
            _ => {}
        }
        writeln!(
            out,
            "  {:<14} bias {:+6.1} %  block {:5.1} %  {:.2} s",
            row.method,
            100.0 * row.bias,
            100.0 * row.block_rmse,
            seconds
        )
        .map_err(ReferenceCliError::Stdout)?;
        rows.push(row);
    }
    Ok(())
}

/// real-time | offline dual | path traced | real-time against path (blue darker, red brighter, ±50 %), ×3.
fn write_side_by_side(
    path: &Path,
    [realtime, dual, traced]: [&Image; 3],
    coverage: &[f32],
) -> Result<(), ReferenceCliError> {
    let diff = crate::reference::metrics::difference_image(realtime, traced, coverage, 0.5);
    let panels = [realtime.tonemapped(), dual.tonemapped(), traced.tonemapped(), diff];
    let w = traced.width;
    let refs: Vec<(u32, &[u8])> = panels.iter().map(|p| (w, p.as_slice())).collect();
    let (width, height, data) = crate::linear_image::side_by_side(&refs, traced.height, 3);
    Ok(crate::linear_image::write_rgb8_png(path, width, height, &data)?)
}

/// The scene through the real-time renderer at the suite's resolution (`desc`, its strands and fibre already
/// loaded in `scene`), converged over `--realtime-samples`, with the suite's deep-opacity layers and map
/// resolution, and the scene's head.
fn realtime(
    path: &Path,
    desc: &Scene,
    scene: &ReferenceScene,
    args: &SuiteArgs,
    terms: Terms,
) -> Result<Image, ReferenceCliError> {
    let mut request = RenderRequest::new(desc, (*scene.strands).clone(), scene.fiber.clone());
    request.look.terms = terms;
    request.head = scene.head.clone();
    request.samples = args.realtime_samples;
    request.deep_opacity.resolution = args.map_resolution;
    if let Some(layers) = args.layers {
        request.deep_opacity.layers = layers;
    }
    let image = crate::render::headless::render(request).map_err(|source| ReferenceCliError::Realtime {
        path: path.to_owned(),
        source: Box::new(source),
    })?;
    Ok(image.to_image())
}

/// Runs the suite, printing one line per render to `out`; returns the rows. A scene that fails is reported
/// and skipped, and the first failure is returned after the tables of the others are written.
pub fn run_to(args: &SuiteArgs, out: &mut dyn Write) -> Result<Vec<SuiteRow>, ReferenceCliError> {
    std::fs::create_dir_all(&args.out).map_err(write_err(&args.out))?;
    let cache = args.cache.clone().unwrap_or_else(|| args.out.join("reference-cache"));
    let mut rows = Vec::new();
    let mut failed = Vec::new();
    for path in scene_files(args)? {
        if let Err(e) = run_scene(args, &path, &cache, out, &mut rows) {
            eprintln!("error: {e} (scene skipped)");
            failed.push(e);
        }
    }
    let files = [
        ("suite.csv", csv(&rows)),
        ("suite.md", markdown(&rows, args)),
        ("suite.svg", heat_map(&rows)),
    ];
    for (file, text) in files {
        let p = args.out.join(file);
        crate::presets::write_atomically(&p, text.as_bytes()).map_err(write_err(&p))?;
    }
    match failed.into_iter().next() {
        Some(first) => Err(first),
        None => Ok(rows),
    }
}

/// Runs `suite`, printing to stdout.
pub fn run(args: &SuiteArgs) -> Result<(), ReferenceCliError> {
    run_to(args, &mut std::io::stdout().lock()).map(|_| ())
}
