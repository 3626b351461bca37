//! `hair-lookdev render`: the real-time renderer, offscreen, once.

use std::path::PathBuf;
use std::time::Instant;

use crate::render::headless::{RenderError, RenderRequest, render, write_exr, write_png};

/// Arguments of `render`.
#[derive(Debug, clap::Args)]
pub struct RenderArgs {
    /// Scene file (`*.scene.ron`).
    #[arg(long)]
    pub scene: PathBuf,
    /// Tonemapped PNG output.
    #[arg(long)]
    pub out: PathBuf,
    /// Linear-radiance OpenEXR output.
    #[arg(long)]
    pub exr: Option<PathBuf>,
}

/// Renders the scene headless and writes the images.
pub fn run(args: &RenderArgs) -> Result<(), RenderError> {
    let start = Instant::now();
    let capture = render(RenderRequest::from_scene(&args.scene)?)?;
    write_png(&capture, &args.out)?;
    if let Some(exr) = &args.exr {
        write_exr(&capture, exr)?;
    }
    eprintln!("rendered {}×{} in {:.2} s", capture.width, capture.height, start.elapsed().as_secs_f32());
    Ok(())
}
