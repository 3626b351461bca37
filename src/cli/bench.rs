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

/// A warning to print after a figure that is the difference of two frame times (a pass's frame minus the empty
/// frame) when it is not positive: the frames' noise is larger than the pass, so it and its ratio mean nothing.
fn unresolved(difference_ms: f32) -> &'static str {
    if difference_ms > 0.0 {
        ""
    } else {
        " (unresolved: the empty frame's noise exceeds the pass; raise --frames or --rounds)"
    }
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
    println!("depth_pass_ms: {:.2}{}", c.depth_pass_ms, unresolved(c.depth_pass_ms));
    println!("rebuild_ms: {:.2}{}", c.rebuild_ms, unresolved(c.rebuild_ms));
    println!("dual_over_single: {:.3}", c.dual_over_single);
    println!("dual_over_straight: {:.3}", c.dual_over_straight);
    println!("every_deflection_over_dual: {:.3}", c.every_deflection_over_dual);
    println!(
        "rebuild_over_depth_pass: {:.3}{}",
        c.rebuild_over_depth_pass,
        unresolved(c.depth_pass_ms.min(c.rebuild_ms))
    );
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
            "rebuild_at_{0}: depth pass {1:.2} ms, rebuild {2:.2} ms ({3:.3}x){4}",
            r.resolution,
            r.depth_pass_ms,
            r.rebuild_ms,
            r.rebuild_ms / r.depth_pass_ms.max(1e-3),
            unresolved(r.depth_pass_ms.min(r.rebuild_ms))
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::unresolved;

    /// A pass measured as a positive difference prints bare; zero or negative (noise) is flagged, not shown as a cost.
    #[test]
    fn a_difference_below_the_noise_is_flagged() {
        assert_eq!(unresolved(12.5), "");
        assert!(unresolved(0.0).contains("unresolved"));
        assert!(unresolved(-728.8).contains("--frames"));
    }
}
