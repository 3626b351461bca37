//! `hair-lookdev chart --scene <file> [--scene ...] --out chart.svg`: the speed-versus-error chart. Renders
//! the path-traced reference once per scene, then every CPU method at each sample count, timed with its setup
//! (baking the tables, building the voxel grid; the BVH, shared by all, excluded), and every real-time
//! configuration ([`realtime_configs`]), timed from a light move to its converged image on the GPU path
//! (lavapipe here). Each error is measured against the reference over hair pixels; the Pareto front of each
//! chart is drawn and listed. With several scenes each gets its own chart (`<out>.<scene>.svg`) and `out` is
//! the suite's: time summed over the scenes, error the worst scene's.
//!
//! All renders light the hair by the scene's lights only (the background is seen by camera rays but lights
//! nothing), which is what dual and single scattering model, so each error is the method's own.

use std::io::Write;
use std::path::{Path, PathBuf};

use super::reference::{
    Method, ReferenceArgs, ReferenceCliError, integrator, sidecar, timed_integrator, write_outputs,
};
use super::suite::stem;
use crate::dual::Terms;
use crate::linear_image::write_rgb8_png;
use crate::reference::chart::{
    ChartPoint, SIZE, pareto_front, points_csv, speed_error_rgb, speed_error_svg, suite_points,
};
use crate::reference::metrics::{Metrics, compare};
use crate::reference::render;
use crate::render::headless::RenderRequest;
use crate::render::luts::REALTIME_TERMS;
use crate::render::session::Session;

/// Arguments of `chart`.
#[derive(clap::Args, Clone, Debug, PartialEq)]
pub struct ChartArgs {
    /// Scenes to render (`*.scene.ron`); with more than one, `out` is the suite's chart.
    #[arg(long, num_args = 1.., required = true)]
    pub scene: Vec<PathBuf>,
    /// Output chart (SVG); the points go to `<out>.csv` and the reference to `<out>.reference.exr`.
    #[arg(long)]
    pub out: PathBuf,
    /// Render at this width (height keeps the aspect; default each scene's own).
    #[arg(long)]
    pub width: Option<u32>,
    /// Samples per pixel of the path-traced reference.
    #[arg(long, default_value_t = 256)]
    pub reference_spp: u32,
    /// Sample counts of every CPU method.
    #[arg(long, num_args = 1.., default_values_t = [1, 4, 16])]
    pub spp: Vec<u32>,
    /// CPU methods to chart.
    #[arg(long, value_enum, num_args = 1.., default_values_t = [Method::Single, Method::Dual, Method::DualGrid, Method::Path])]
    pub methods: Vec<Method>,
    /// Accumulated samples of the default real-time configuration (the others use the largest).
    #[arg(long, num_args = 1.., default_values_t = [1, 4, 16, 64])]
    pub realtime_samples: Vec<u32>,
    /// Leave the real-time renderer out (no GPU adapter needed).
    #[arg(long)]
    pub no_realtime: bool,
}

/// One real-time configuration: a change from the scene's defaults (dual terms, its layers, 512² maps).
#[derive(Clone, Debug, PartialEq)]
pub struct RealtimeConfig {
    /// Name in the chart, `realtime…`.
    pub name: &'static str,
    /// Shading terms.
    pub terms: Terms,
    /// Deep-opacity layers (None: the scene's).
    pub layers: Option<u32>,
    /// Deep-opacity map resolution, texels a side.
    pub resolution: u32,
    /// Strand level of detail: every k-th strand, k× wide (`Strands::level_of_detail`).
    pub strand_step: usize,
    /// Whether it is measured at every `--realtime-samples` count (else at the largest only).
    pub every_count: bool,
}

/// The real-time configurations the chart measures: the default at every sample count, then one change at a
/// time at the largest count: the terms built up from single scattering (local backscatter with the paper's
/// A_1 + A_3, then global forward scattering: the paper's dual), the default with the forward light along the cone,
/// fewer deep-opacity layers, smaller and larger
/// maps, half and a quarter of the strands (widened). (The per-fibre map variant exists on the CPU twin only: `--method dual-maps` measured it.)
pub fn realtime_configs() -> Vec<RealtimeConfig> {
    let paper = |local_backscatter, global_forward| Terms {
        local_backscatter,
        global_forward,
        all_orders: false,
        cone_forward: false,
    };
    let config = |name, terms, layers, resolution| RealtimeConfig {
        name,
        terms,
        layers,
        resolution,
        strand_step: 1,
        every_count: false,
    };
    let lod = |name, strand_step| RealtimeConfig {
        strand_step,
        ..config(name, REALTIME_TERMS, None, 512)
    };
    vec![
        RealtimeConfig {
            every_count: true,
            ..config("realtime", REALTIME_TERMS, None, 512)
        },
        config("realtime-single", Terms::SINGLE, None, 512),
        config("realtime-local", paper(true, false), None, 512),
        config("realtime-paper-terms", paper(true, true), None, 512),
        config("realtime-straight", Terms::STRAIGHT, None, 512),
        config("realtime-layers-1", REALTIME_TERMS, Some(1), 512),
        config("realtime-layers-2", REALTIME_TERMS, Some(2), 512),
        config("realtime-layers-4", REALTIME_TERMS, Some(4), 512),
        config("realtime-maps-256", REALTIME_TERMS, None, 256),
        config("realtime-maps-1024", REALTIME_TERMS, None, 1024),
        lod("realtime-lod-2", 2),
        lod("realtime-lod-4", 4),
    ]
}

/// Runs `chart`, printing the table to stdout.
pub fn run(args: &ChartArgs) -> Result<(), ReferenceCliError> {
    run_to(args, &mut std::io::stdout().lock())
}

/// Runs `chart`, printing `scene method spp seconds rel_rmse bias` rows to `out`, then each chart's Pareto
/// front (progress goes to stderr).
pub fn run_to(args: &ChartArgs, out: &mut dyn Write) -> Result<(), ReferenceCliError> {
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty() && !d.is_dir()) {
        let source = std::io::Error::new(std::io::ErrorKind::NotFound, "the output folder does not exist");
        return Err(ReferenceCliError::Write {
            path: dir.to_owned(),
            source,
        });
    }
    let print = |out: &mut dyn Write, line: String| writeln!(out, "{line}").map_err(ReferenceCliError::Stdout);
    print(out, "scene method spp seconds rel_rmse bias".into())?;
    let mut scenes = Vec::new();
    for path in &args.scene {
        let chart_out = match args.scene.len() {
            1 => args.out.clone(),
            _ => sidecar(&args.out, &format!("{}.svg", stem(path))),
        };
        let (reference_spp, points) = scene_points(args, path, &chart_out, &mut |p: &ChartPoint| {
            print(
                out,
                format!(
                    "{} {} {} {:.3} {:.4} {:+.4}",
                    stem(path),
                    p.method,
                    p.spp,
                    p.seconds,
                    p.rel_rmse,
                    p.bias
                ),
            )
        })?;
        let title = format!(
            "{}: error vs a {reference_spp}-spp path-traced reference",
            path.display()
        );
        write_chart(&chart_out, &title, &points, out)?;
        scenes.push(points);
    }
    if scenes.len() > 1 {
        let title = format!("{} scenes: worst scene's error vs time summed over them", scenes.len());
        write_chart(&args.out, &title, &suite_points(&scenes), out)?;
    }
    Ok(())
}

/// Writes a chart's SVG, PNG (beside it) and CSV and prints its Pareto front.
fn write_chart(
    path: &PathBuf,
    title: &str,
    points: &[ChartPoint],
    out: &mut dyn Write,
) -> Result<(), ReferenceCliError> {
    let write = |path: &PathBuf, bytes: Vec<u8>| {
        crate::presets::write_atomically(path, &bytes).map_err(|source| ReferenceCliError::Write {
            path: path.clone(),
            source,
        })
    };
    let drawn = |source| ReferenceCliError::Chart {
        path: path.clone(),
        source,
    };
    write(path, speed_error_svg(title, points).map_err(drawn)?.into_bytes())?;
    let (rgb, _) = speed_error_rgb(title, points).map_err(drawn)?;
    let png = sidecar(path, "png");
    write_rgb8_png(&png, SIZE.0, SIZE.1, &rgb)?;
    write(&sidecar(path, "csv"), points_csv(points).into_bytes())?;
    let front: Vec<String> = pareto_front(points)
        .into_iter()
        .map(|k| {
            let p = &points[k];
            format!("{} {} ({:.3} s, {:.3})", p.method, p.spp, p.seconds, p.rel_rmse)
        })
        .collect();
    writeln!(out, "pareto front of {}: {}", path.display(), front.join(", ")).map_err(ReferenceCliError::Stdout)
}

/// Renders one scene's reference (written beside `chart_out`) and every method; returns the reference's
/// sample count and the points, each passed to `row` as it is measured.
fn scene_points(
    args: &ChartArgs,
    path: &Path,
    chart_out: &Path,
    row: &mut dyn FnMut(&ChartPoint) -> Result<(), ReferenceCliError>,
) -> Result<(u32, Vec<ChartPoint>), ReferenceCliError> {
    let (desc, scene, _) = super::suite::load(path, args.width, args.reference_spp)?;
    let reference_out = sidecar(chart_out, "reference.exr");
    let settings =
        |method, spp, seed| ReferenceArgs::lit_by_scene(path, reference_out.clone(), method, spp, seed, false);
    eprintln!("{}: reference, path, {} spp", path.display(), args.reference_spp);
    let reference_args = settings(Method::Path, args.reference_spp, 0x5eed);
    let reference = render(
        &scene,
        integrator(&reference_args, &scene)?.as_ref(),
        args.reference_spp.max(1),
        0x5eed,
        1,
        |_| {},
    );
    write_outputs(&reference, &reference_args.out)?;
    let measure = |image: &crate::linear_image::Image| -> Result<Metrics, ReferenceCliError> {
        compare(image, &reference.image, &reference.coverage).map_err(|source| ReferenceCliError::Metrics {
            path: reference_args.out.clone(),
            source,
        })
    };
    let point = |method: String, spp, seconds, m: Metrics| ChartPoint {
        method,
        spp,
        seconds,
        rel_rmse: m.rel_rmse_overall as f64,
        bias: m.bias_overall as f64,
    };
    let mut points = Vec::new();
    for &method in &args.methods {
        for &spp in &args.spp {
            eprintln!("{method:?}, {spp} spp");
            let a = settings(method, spp, 1);
            let (integrator, setup) = timed_integrator(&a, &scene)?;
            let r = render(&scene, integrator.as_ref(), spp.max(1), 1, 1, |_| {});
            let p = point(method.to_string(), r.spp, setup + r.seconds, measure(&r.image)?);
            row(&p)?;
            points.push(p);
        }
    }
    if args.no_realtime {
        return Ok((reference.spp, points));
    }
    let most = args.realtime_samples.iter().copied().max().unwrap_or(1);
    for config in realtime_configs() {
        let strands = scene.strands.level_of_detail(config.strand_step);
        let mut request = RenderRequest::new(&desc, strands, scene.fiber.clone());
        (request.look.terms, request.head) = (config.terms, scene.head.clone());
        request.deep_opacity.resolution = config.resolution;
        if let Some(layers) = config.layers {
            request.deep_opacity.layers = layers;
        }
        let failed = |source| ReferenceCliError::Realtime {
            path: path.to_owned(),
            source: Box::new(source),
        };
        let mut session = Session::new(request).map_err(failed)?;
        let counts = match config.every_count {
            true => args.realtime_samples.clone(),
            false => vec![most],
        };
        for samples in counts {
            eprintln!("{}, {samples} samples", config.name);
            session.set_samples(samples).map_err(failed)?;
            session.rebuild_maps();
            let converged = session.converge().map_err(failed)?;
            let m = measure(&converged.capture.to_image())?;
            let p = point(config.name.to_owned(), samples, converged.seconds, m);
            row(&p)?;
            points.push(p);
        }
    }
    Ok((reference.spp, points))
}
