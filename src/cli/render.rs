//! `hair-lookdev render`: the real-time renderer, offscreen, once.

use std::path::PathBuf;
use std::time::Instant;

use crate::render::headless::{RenderError, RenderRequest, render};

/// Arguments of `render`.
#[derive(Debug, clap::Args)]
pub struct RenderArgs {
    /// Scene file (`*.scene.ron`).
    #[arg(long)]
    pub scene: PathBuf,
    /// Tonemapped PNG output.
    #[arg(long)]
    pub out: PathBuf,
    /// Linear-radiance output, `.exr` (or `.pfm`).
    #[arg(long)]
    pub exr: Option<PathBuf>,
}

/// Renders the scene headless and writes the images.
pub fn run(args: &RenderArgs) -> Result<(), RenderError> {
    let start = Instant::now();
    if let Some(exr) = &args.exr {
        crate::linear_image::check_linear_path(exr)?;
    }
    let image = render(RenderRequest::from_scene(&args.scene)?)?.to_image();
    image.write_png(&args.out)?;
    if let Some(exr) = &args.exr {
        image.write(exr)?;
    }
    eprintln!(
        "rendered {}×{} in {:.2} s",
        image.width,
        image.height,
        start.elapsed().as_secs_f32()
    );
    Ok(())
}
