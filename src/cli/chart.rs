//! `hair-lookdev chart --scene <file> --out chart.svg`: the speed-versus-error chart. Renders the path-traced
//! reference once, then every method at each sample count, times each render (setup included: baking the
//! tables, building the voxel grid; the BVH, shared by all, excluded) and measures its error against the
//! reference over hair pixels; writes the SVG, `<out>.csv` and prints the table.
//!
//! All renders light the hair by the scene's lights only (the background is seen by camera rays but lights
//! nothing), which is what dual and single scattering model, so each error is the method's own.

use std::io::Write;
use std::path::PathBuf;

use super::reference::{
    Method, ReferenceArgs, ReferenceCliError, integrator, sidecar, timed_integrator, write_outputs,
};
use crate::reference::chart::{ChartPoint, points_csv, speed_error_svg};
use crate::reference::metrics::compare;
use crate::reference::shadow_grid::PAPER_CELL;
use crate::reference::{ReferenceScene, render};

/// Arguments of `chart`.
#[derive(clap::Args, Clone, Debug, PartialEq)]
pub struct ChartArgs {
    /// Scene to render (`*.scene.ron`).
    #[arg(long)]
    pub scene: PathBuf,
    /// Output chart (SVG); the points go to `<out>.csv` and the reference to `<out>.reference.exr`.
    #[arg(long)]
    pub out: PathBuf,
    /// Samples per pixel of the path-traced reference.
    #[arg(long, default_value_t = 256)]
    pub reference_spp: u32,
    /// Sample counts of every method.
    #[arg(long, num_args = 1.., default_values_t = [1, 4, 16])]
    pub spp: Vec<u32>,
    /// Methods to chart.
    #[arg(long, value_enum, num_args = 1.., default_values_t = [Method::Single, Method::Dual, Method::DualGrid, Method::Path])]
    pub methods: Vec<Method>,
}

/// Runs `chart`, printing the table to stdout.
pub fn run(args: &ChartArgs) -> Result<(), ReferenceCliError> {
    run_to(args, &mut std::io::stdout().lock())
}

/// Runs `chart`, printing `method spp seconds rel_rmse bias` rows to `out` (progress goes to stderr).
pub fn run_to(args: &ChartArgs, out: &mut dyn Write) -> Result<(), ReferenceCliError> {
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty() && !d.is_dir()) {
        let source = std::io::Error::new(std::io::ErrorKind::NotFound, "the output folder does not exist");
        return Err(ReferenceCliError::Write {
            path: dir.to_owned(),
            source,
        });
    }
    let scene = ReferenceScene::load(&args.scene)?;
    let settings = |method, spp: u32, seed| ReferenceArgs {
        scene: args.scene.clone(),
        method,
        spp: Some(spp.max(1)),
        seed,
        out: sidecar(&args.out, "reference.exr"),
        passes: 1,
        no_environment: true,
        rr_depth: 32,
        printed_backscatter: false,
        aov: None,
        layers: None,
        map_resolution: 512,
        cell: PAPER_CELL,
    };
    eprintln!("reference: path, {} spp", args.reference_spp);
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
    let mut points = Vec::new();
    writeln!(out, "reference: path {} spp {:.2} s", reference.spp, reference.seconds)
        .map_err(ReferenceCliError::Stdout)?;
    writeln!(out, "method spp seconds rel_rmse bias").map_err(ReferenceCliError::Stdout)?;
    for &method in &args.methods {
        for &spp in &args.spp {
            eprintln!("{method:?}, {spp} spp");
            let a = settings(method, spp, 1);
            let (integrator, setup) = timed_integrator(&a, &scene)?;
            let r = render(&scene, integrator.as_ref(), spp.max(1), 1, 1, |_| {});
            let m = compare(&r.image, &reference.image, &reference.coverage).map_err(|source| {
                ReferenceCliError::Metrics {
                    path: reference_args.out.clone(),
                    source,
                }
            })?;
            let point = ChartPoint {
                method: method.to_string(),
                spp: r.spp,
                seconds: setup + r.seconds,
                rel_rmse: m.rel_rmse_overall as f64,
                bias: m.bias_overall as f64,
            };
            writeln!(
                out,
                "{} {} {:.3} {:.4} {:+.4}",
                point.method, point.spp, point.seconds, point.rel_rmse, point.bias
            )
            .map_err(ReferenceCliError::Stdout)?;
            points.push(point);
        }
    }
    let title = format!(
        "{}: error vs a {}-spp path-traced reference",
        args.scene.display(),
        reference.spp
    );
    let write = |path: &PathBuf, text: String| {
        crate::presets::write_atomically(path, text.as_bytes()).map_err(|source| ReferenceCliError::Write {
            path: path.clone(),
            source,
        })
    };
    write(&args.out, speed_error_svg(&title, &points))?;
    write(&sidecar(&args.out, "csv"), points_csv(&points))
}
