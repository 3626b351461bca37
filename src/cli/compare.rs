//! `hair-lookdev compare a.exr b.exr [--mask m.png] [--diff d.png]`: error of `a` against the reference `b`
//! over hair pixels (see `reference::metrics` for the definitions), printed as `key: value` lines.

use std::io::Write;
use std::path::PathBuf;

use super::reference::{ReferenceCliError, sidecar};
use crate::linear_image::{Image, read_mask_png};
use crate::reference::metrics::{Metrics, compare, write_difference_png};

/// Arguments of `compare`.
#[derive(clap::Args, Clone, Debug, PartialEq)]
pub struct CompareArgs {
    /// The image under test (`.exr` or `.pfm`, linear).
    pub a: PathBuf,
    /// The reference image (`.exr` or `.pfm`, linear).
    pub b: PathBuf,
    /// Hair mask (8-bit grey PNG of coverage); default `<b>.mask.png`, else `<a>.mask.png`.
    #[arg(long)]
    pub mask: Option<PathBuf>,
    /// Write a false-colour luminance difference image (blue: a darker, red: a brighter).
    #[arg(long)]
    pub diff: Option<PathBuf>,
    /// Relative difference shown at full colour in `--diff`.
    #[arg(long, default_value_t = 0.5)]
    pub range: f32,
}

/// Loads both images and the mask and computes the metrics.
pub fn metrics(args: &CompareArgs) -> Result<Metrics, ReferenceCliError> {
    let (a, b) = (Image::read(&args.a)?, Image::read(&args.b)?);
    let mask = match &args.mask {
        Some(m) => m.clone(),
        None => [sidecar(&args.b, "mask.png"), sidecar(&args.a, "mask.png")]
            .into_iter()
            .find(|p| p.exists())
            .unwrap_or_else(|| sidecar(&args.b, "mask.png")),
    };
    let (_, _, coverage) = read_mask_png(&mask)?;
    if let Some(d) = &args.diff
        && coverage.len() == b.pixels.len()
        && a.pixels.len() == b.pixels.len()
    {
        write_difference_png(d, &a, &b, &coverage, args.range)?;
    }
    compare(&a, &b, &coverage).map_err(|source| ReferenceCliError::Metrics {
        path: args.b.clone(),
        source,
    })
}

/// Runs `compare`, printing to stdout.
pub fn run(args: &CompareArgs) -> Result<(), ReferenceCliError> {
    run_to(args, &mut std::io::stdout().lock())
}

/// Runs `compare`, printing `key: value` lines (per channel as `r g b`) to `out`.
pub fn run_to(args: &CompareArgs, out: &mut dyn Write) -> Result<(), ReferenceCliError> {
    let m = metrics(args)?;
    let rgb = |v: glam::Vec3| format!("{:.5} {:.5} {:.5}", v.x, v.y, v.z);
    let text = format!(
        "hair_pixels: {}\nrel_rmse: {:.5}\nrel_rmse_rgb: {}\nmean_rel_error: {:.5}\nmean_rel_error_rgb: {}\nbias: {:+.5}\nbias_rgb: {}\n",
        m.pixels,
        m.rel_rmse_overall,
        rgb(m.rel_rmse),
        m.mean_rel_overall,
        rgb(m.mean_rel),
        m.bias_overall,
        rgb(m.bias)
    );
    out.write_all(text.as_bytes()).map_err(ReferenceCliError::Stdout)
}
