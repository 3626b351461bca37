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
    /// Jittered samples the image averages, at the fibres' true width (what the window shows once it has
    /// settled); 1 is one sample at the pixel centres with ribbons at least a pixel wide.
    #[arg(long, default_value_t = crate::render::progressive::DEFAULT_SAMPLES, value_parser = clap::value_parser!(u32).range(1..=65536))]
    pub samples: u32,
}

/// Renders the scene headless and writes the images.
pub fn run(args: &RenderArgs) -> Result<(), RenderError> {
    let start = Instant::now();
    if let Some(exr) = &args.exr {
        crate::linear_image::check_linear_path(exr)?;
    }
    let request = RenderRequest {
        samples: args.samples,
        ..RenderRequest::from_scene(&args.scene)?
    };
    let image = render(request)?.to_image();
    image.write_png(&args.out)?;
    if let Some(exr) = &args.exr {
        image.write(exr)?;
    }
    eprintln!(
        "rendered {}×{}, {} samples, in {:.2} s",
        image.width,
        image.height,
        args.samples,
        start.elapsed().as_secs_f32()
    );
    Ok(())
}
