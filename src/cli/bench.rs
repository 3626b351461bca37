//! `hair-lookdev bench`: frame costs of the real-time renderer, as ratios measured side by side in one run.

use std::path::PathBuf;

use crate::render::bench::{measure, measure_rebuilds};
use crate::render::headless::{RenderError, RenderRequest};

/// Arguments of `bench`.
#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// Scene file (`*.scene.ron`); the embedded default when absent.
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Frames timed per configuration.
    #[arg(long, default_value_t = 30)]
    pub frames: usize,
    /// Rounds of all configurations back to back; the figures are medians over the rounds.
    #[arg(long, default_value_t = 3)]
    pub rounds: usize,
    /// Also time a deep-opacity rebuild at each of these map resolutions (texels per side).
    #[arg(long, num_args = 1..)]
    pub map_resolutions: Vec<u32>,
}

/// Runs the measurement and prints the figures and ratios.
pub fn run(args: &BenchArgs) -> Result<(), RenderError> {
    let request = match &args.scene {
        Some(path) => RenderRequest::from_scene(path)?,
        None => RenderRequest::embedded_default(),
    };
    let (w, h) = request.camera.resolution;
    let segments = request.strands.segment_count();
    let c = measure(request.clone(), args.frames, args.rounds)?;
    println!(
        "scene: {w}x{h}, {segments} segments, {} rounds of {} frames each (medians)",
        args.rounds, args.frames
    );
    println!("frame_dual_ms: {:.2}", c.dual_ms);
    println!("frame_single_ms: {:.2}", c.single_ms);
    println!("frame_straight_ms: {:.2}", c.straight_ms);
    println!("frame_every_deflection_ms: {:.2}", c.every_deflection_ms);
    println!("depth_pass_ms: {:.2}", c.depth_pass_ms);
    println!("rebuild_ms: {:.2}", c.rebuild_ms);
    println!("dual_over_single: {:.3}", c.dual_over_single);
    println!("dual_over_straight: {:.3}", c.dual_over_straight);
    println!("every_deflection_over_dual: {:.3}", c.every_deflection_over_dual);
    println!("rebuild_over_depth_pass: {:.3}", c.rebuild_over_depth_pass);
    println!("idle_frames_bakes: {}", c.idle_bakes);
    println!("idle_frames_rebuilds: {}", c.idle_rebuilds);
    println!("converged_frame_ms: {:.2}", c.converged_ms);
    println!(
        "converged_frame_small_groom_ms: {:.2} ({} segments)",
        c.converged_small_ms, c.small_segments
    );
    println!(
        "converged_frame_over_small_groom: {:.3}",
        c.converged_ms / c.converged_small_ms.max(1e-3)
    );
    println!(
        "one_sample_over_converged_frame: {:.3}",
        c.dual_ms / c.converged_ms.max(1e-3)
    );
    for r in measure_rebuilds(&request, &args.map_resolutions, args.frames, args.rounds)? {
        println!(
            "rebuild_at_{0}: depth pass {1:.2} ms, rebuild {2:.2} ms ({3:.3}x)",
            r.resolution,
            r.depth_pass_ms,
            r.rebuild_ms,
            r.rebuild_ms / r.depth_pass_ms.max(1e-3)
        );
    }
    Ok(())
}
