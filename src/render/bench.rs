//! Frame-cost measurement on whatever adapter runs it (lavapipe here): dual scattering against single
//! scattering on the same scene, and a deep-opacity rebuild against one plain depth pass of the same hair.
//! Each figure is the mean wall time of whole frames with the GPU waited on at the end of every frame; the
//! deep-opacity passes are timed with the main view off (minus the empty frame), so that the noise of a
//! full frame does not swamp them. A converged frame (the hair no longer drawn) is timed on this groom and on
//! every k-th strand of it, to show that an idle frame does not depend on the groom.

use std::time::Instant;

use bevy::prelude::*;

use super::deep_opacity::{DeepOpacityMaps, DeepOpacityRebuilds, DomAccumulate};
use super::headless::{RenderError, RenderRequest, settle};
use super::luts::{HairLook, REALTIME_TERMS, TableBakes};
use super::progressive::Progressive;
use super::session::timed_app;
use crate::dual::Terms;
use crate::dual::neighbours::CONE_DEFLECTIONS;

/// Median frame times over the rounds, milliseconds, and what happened during the idle frames.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameCosts {
    /// Dual scattering with the default terms ([`REALTIME_TERMS`]: the forward light along the cone, one deflection
    /// a sample, [`Progressive::interleaves_cone`]), nothing moving (maps idle).
    pub dual_ms: f32,
    /// Single scattering with the same deep-opacity shadows, nothing moving.
    pub single_ms: f32,
    /// Dual with the paper's straight-ray global term ([`Terms::STRAIGHT`]), the panel's cheaper alternative.
    pub straight_ms: f32,
    /// The default with every cone deflection in every sample (a camera whose target is not a multiple of 64).
    pub every_deflection_ms: f32,
    /// Every light's depth pass (pass 1) alone, per frame, main view off, minus the empty frame.
    pub depth_pass_ms: f32,
    /// Every light's whole rebuild (pass 1 + all layer passes), per frame, main view off, minus the empty frame.
    pub rebuild_ms: f32,
    /// Median over the rounds of each round's dual / single (measured back to back).
    pub dual_over_single: f32,
    /// Median over the rounds of each round's dual / straight: what the cone's march costs.
    pub dual_over_straight: f32,
    /// Median over the rounds of each round's every-deflection / dual: what interleaving saves.
    pub every_deflection_over_dual: f32,
    /// Median over the rounds of each round's rebuild / depth pass (measured back to back).
    pub rebuild_over_depth_pass: f32,
    /// Bakes started during the idle dual frames (must be 0).
    pub idle_bakes: u64,
    /// Deep-opacity rebuilds during the idle dual frames (must be 0).
    pub idle_rebuilds: u64,
    /// A frame once the image has converged (the hair no longer drawn), this groom.
    pub converged_ms: f32,
    /// The same, with every k-th strand only (about [`SMALL_GROOM_SEGMENTS`] segments), same extent.
    pub converged_small_ms: f32,
    /// Segments of that small groom.
    pub small_segments: usize,
}

/// Segments the small groom of the converged-frame comparison keeps (about).
pub const SMALL_GROOM_SEGMENTS: usize = 10_000;

/// Mean frame time of an idle view: timed once every progressive camera has converged and adds nothing (the
/// hair hidden). The target is cut to one sample, so that a restart on the way there (a late compile, the maps'
/// last rebuild) converges at once: cut to the samples held, as before, a restart left the timed frames
/// accumulating that many samples again (27 at 5.1 s each in a 2-frame run, reported as the converged frame).
fn converged_frame_ms(app: &mut App, frames: usize) -> Result<f32, RenderError> {
    set_targets(app, 1);
    let idle = |app: &mut App| {
        let mut cameras = app.world_mut().query::<&Progressive>();
        cameras.iter(app.world()).all(|p| p.converged() && !p.adding)
    };
    let mut waited = 0;
    while !idle(app) {
        if waited == MAX_SETTLE_FRAMES {
            return Err(RenderError::NeverIdle(MAX_SETTLE_FRAMES));
        }
        app.update();
        waited += 1;
    }
    Ok(mean_frame_ms(app, frames))
}

/// Frames [`converged_frame_ms`] waits for the view to go idle.
const MAX_SETTLE_FRAMES: u32 = 1000;

/// The median of a non-empty list.
fn median(mut values: Vec<f32>) -> f32 {
    values.sort_by(f32::total_cmp);
    values[values.len() / 2]
}

/// Sets every progressive camera's target (the app is to be settled after).
fn set_targets(app: &mut App, target: u32) {
    let mut cameras = app.world_mut().query::<&mut Progressive>();
    for mut p in cameras.iter_mut(app.world_mut()) {
        p.target = target;
    }
}

fn mean_frame_ms(app: &mut App, frames: usize) -> f32 {
    let start = Instant::now();
    for _ in 0..frames {
        app.update();
    }
    start.elapsed().as_secs_f32() * 1e3 / frames as f32
}

/// What the lights' deep-opacity passes draw every frame while measuring.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Passes {
    /// Nothing (the maps stay as they are).
    None,
    /// Pass 1 alone: the plain depth pass.
    Depth,
    /// Pass 1 and pass 2: a whole rebuild.
    Rebuild,
}

/// Keeps every light's pass-1 camera on (with or without pass 2) or off, and the main view on or off.
fn force_passes(app: &mut App, passes: Passes, main_view: bool) {
    let world = app.world_mut();
    let maps: Vec<Entity> = world
        .query::<&DeepOpacityMaps>()
        .iter(world)
        .map(|m| m.camera)
        .collect();
    let mut all = world.query::<(Entity, &mut Camera, Option<&mut DomAccumulate>)>();
    for (entity, mut camera, accumulate) in all.iter_mut(world) {
        camera.is_active = if maps.contains(&entity) {
            passes != Passes::None
        } else {
            main_view
        };
        if let Some(mut a) = accumulate {
            a.accumulate = passes == Passes::Rebuild;
        }
    }
}

/// Every light's pass 1 alone and its whole rebuild, ms per frame with the main view off, minus the empty
/// frame (measured back to back); the app is settled again afterwards, main view on.
fn pass_costs(app: &mut App, frames: usize) -> Result<(f32, f32), RenderError> {
    force_passes(app, Passes::None, false);
    let empty = mean_frame_ms(app, frames);
    force_passes(app, Passes::Depth, false);
    let depth_pass = mean_frame_ms(app, frames) - empty;
    force_passes(app, Passes::Rebuild, false);
    let rebuild = mean_frame_ms(app, frames) - empty;
    force_passes(app, Passes::None, true);
    settle(app)?;
    Ok((depth_pass, rebuild))
}

/// A deep-opacity rebuild's cost at one map resolution (medians over the rounds).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RebuildCost {
    /// Texels per side.
    pub resolution: u32,
    /// Every light's pass 1 alone, ms per frame.
    pub depth_pass_ms: f32,
    /// Every light's whole rebuild (pass 1 + pass 2), ms per frame.
    pub rebuild_ms: f32,
}

/// Rebuild costs at each map resolution: a settled app per resolution, `rounds` of [`pass_costs`] in it.
pub fn measure_rebuilds(
    request: &RenderRequest,
    resolutions: &[u32],
    frames: usize,
    rounds: usize,
) -> Result<Vec<RebuildCost>, RenderError> {
    resolutions
        .iter()
        .map(|&resolution| {
            let mut deep_opacity = request.deep_opacity.clone();
            deep_opacity.resolution = resolution;
            let mut app = timed_app(RenderRequest {
                deep_opacity,
                ..request.clone()
            })?;
            let costs = (0..rounds.max(1))
                .map(|_| pass_costs(&mut app, frames))
                .collect::<Result<Vec<_>, _>>()?;
            Ok(RebuildCost {
                resolution,
                depth_pass_ms: median(costs.iter().map(|c| c.0).collect()),
                rebuild_ms: median(costs.iter().map(|c| c.1).collect()),
            })
        })
        .collect()
}

/// Measures the frame costs of a request: `rounds` rounds of the five configurations back to back, `frames`
/// frames each, so that drift in the machine's speed affects every configuration of a round alike.
pub fn measure(request: RenderRequest, frames: usize, rounds: usize) -> Result<FrameCosts, RenderError> {
    // Never converging: every frame draws the hair and adds a sample (the cost of one accumulated sample),
    // with the cone's deflections interleaved over the samples, or (one short of that) not.
    let period = (CONE_DEFLECTIONS * CONE_DEFLECTIONS) as u32;
    let never = u32::MAX / period * period;
    let request = RenderRequest {
        samples: never,
        ..request
    };
    let k = request.strands.segment_count().div_ceil(SMALL_GROOM_SEGMENTS).max(1);
    let small = RenderRequest {
        strands: request.strands.every_nth(k),
        ..request.clone()
    };
    let small_segments = small.strands.segment_count();
    let mut app = timed_app(request)?;
    let counters = |app: &App| {
        (
            app.world().resource::<TableBakes>().started,
            app.world().resource::<DeepOpacityRebuilds>().count,
        )
    };
    let (mut idle_bakes, mut idle_rebuilds) = (0, 0);
    let mut rows = Vec::new();
    for _ in 0..rounds.max(1) {
        let before = counters(&app);
        let dual = mean_frame_ms(&mut app, frames);
        let after = counters(&app);
        (idle_bakes, idle_rebuilds) = (idle_bakes + after.0 - before.0, idle_rebuilds + after.1 - before.1);
        app.world_mut().resource_mut::<HairLook>().terms = Terms::SINGLE;
        settle(&mut app)?;
        let single = mean_frame_ms(&mut app, frames);
        app.world_mut().resource_mut::<HairLook>().terms = Terms::STRAIGHT;
        settle(&mut app)?;
        let straight = mean_frame_ms(&mut app, frames);
        app.world_mut().resource_mut::<HairLook>().terms = REALTIME_TERMS;
        set_targets(&mut app, never - 1);
        settle(&mut app)?;
        let every_deflection = mean_frame_ms(&mut app, frames);
        set_targets(&mut app, never);
        // Settled first: the empty frames must not hold the pipelines' compiles and the tables' bake.
        settle(&mut app)?;
        let (depth_pass, rebuild) = pass_costs(&mut app, frames)?;
        rows.push([dual, single, depth_pass, rebuild, straight, every_deflection]);
    }
    let converged_ms = converged_frame_ms(&mut app, frames)?;
    drop(app);
    let converged_small_ms = converged_frame_ms(&mut timed_app(small)?, frames)?;
    let column = |k: usize| median(rows.iter().map(|r| r[k]).collect());
    Ok(FrameCosts {
        dual_ms: column(0),
        single_ms: column(1),
        straight_ms: column(4),
        every_deflection_ms: column(5),
        depth_pass_ms: column(2),
        rebuild_ms: column(3),
        dual_over_single: median(rows.iter().map(|r| r[0] / r[1]).collect()),
        dual_over_straight: median(rows.iter().map(|r| r[0] / r[4]).collect()),
        every_deflection_over_dual: median(rows.iter().map(|r| r[5] / r[0]).collect()),
        rebuild_over_depth_pass: median(rows.iter().map(|r| r[3] / r[2].max(1e-3)).collect()),
        idle_bakes,
        idle_rebuilds,
        converged_ms,
        converged_small_ms,
        small_segments,
    })
}
