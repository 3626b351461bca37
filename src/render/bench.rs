//! Frame-cost measurement on whatever adapter runs it (lavapipe here): dual scattering against single
//! scattering on the same scene, and a deep-opacity rebuild against one plain depth pass of the same hair.
//! Each figure is the mean wall time of whole frames with the GPU waited on at the end of every frame.

use std::sync::{Arc, Mutex};
use std::time::Instant;

use bevy::prelude::*;
use bevy::render::render_resource::PollType;
use bevy::render::renderer::RenderDevice;
use bevy::render::{Render, RenderApp, RenderSystems};

use super::deep_opacity::{DeepOpacityMaps, DeepOpacityRebuilds};
use super::headless::{RenderError, RenderRequest, everything_drawn, headless_app};
use super::luts::{HairLook, TableBakes};
use crate::dual::Terms;

/// Mean frame times, milliseconds, and what happened during the idle frames.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameCosts {
    /// Dual scattering, nothing moving (maps idle).
    pub dual_ms: f32,
    /// Single scattering with the same deep-opacity shadows, nothing moving.
    pub single_ms: f32,
    /// Dual scattering with only each light's depth pass redrawn every frame.
    pub depth_pass_ms: f32,
    /// Dual scattering with every deep-opacity pass redrawn every frame.
    pub rebuild_ms: f32,
    /// Bakes started during the idle dual frames (must be 0).
    pub idle_bakes: u64,
    /// Deep-opacity rebuilds during the idle dual frames (must be 0).
    pub idle_rebuilds: u64,
}

impl FrameCosts {
    /// Dual over single scattering, full frames.
    pub fn dual_over_single(&self) -> f32 {
        self.dual_ms / self.single_ms
    }

    /// Cost of a full rebuild over the cost of one depth pass (each minus the idle frame).
    pub fn rebuild_over_depth_pass(&self) -> f32 {
        (self.rebuild_ms - self.dual_ms) / (self.depth_pass_ms - self.dual_ms).max(1e-3)
    }
}

fn wait_for_gpu(device: Res<RenderDevice>) {
    let _ = device.poll(PollType::wait_indefinitely());
}

fn settle(app: &mut App) -> Result<(), RenderError> {
    let mut drawn = 0;
    for _ in 0..5000 {
        app.update();
        drawn = if everything_drawn(app.world_mut()) { drawn + 1 } else { 0 };
        if drawn > 10 {
            return Ok(());
        }
    }
    Err(RenderError::NoImage)
}

fn mean_frame_ms(app: &mut App, frames: usize) -> f32 {
    let start = Instant::now();
    for _ in 0..frames {
        app.update();
    }
    start.elapsed().as_secs_f32() * 1e3 / frames as f32
}

/// Turns on the first `count` deep-opacity cameras of every light (they stay on until switched off).
fn force_passes(app: &mut App, count: usize) {
    let world = app.world_mut();
    let cameras: Vec<Entity> = world.query::<&DeepOpacityMaps>().iter(world).flat_map(|m| m.cameras).collect();
    let per_light = 3;
    for (k, entity) in cameras.into_iter().enumerate() {
        if let Some(mut camera) = world.get_mut::<Camera>(entity) {
            camera.is_active = k % per_light < count;
        }
    }
}

/// Measures the frame costs of a request over `frames` frames each.
pub fn measure(request: RenderRequest, frames: usize) -> Result<FrameCosts, RenderError> {
    let layers_in_use = if request.deep_opacity.layers > 4 { 3 } else { 2 };
    let mut app = headless_app(request, Arc::new(Mutex::new(None)));
    if let Some(render_app) = app.get_sub_app_mut(RenderApp) {
        render_app.add_systems(Render, wait_for_gpu.after(RenderSystems::Render).before(RenderSystems::Cleanup));
    }
    app.finish();
    app.cleanup();
    settle(&mut app)?;
    let counters = |app: &App| (app.world().resource::<TableBakes>().started, app.world().resource::<DeepOpacityRebuilds>().count);
    let before = counters(&app);
    let dual_ms = mean_frame_ms(&mut app, frames);
    let after = counters(&app);
    app.world_mut().resource_mut::<HairLook>().terms = Terms::SINGLE;
    settle(&mut app)?;
    let single_ms = mean_frame_ms(&mut app, frames);
    app.world_mut().resource_mut::<HairLook>().terms = Terms::DUAL;
    settle(&mut app)?;
    force_passes(&mut app, 1);
    let depth_pass_ms = mean_frame_ms(&mut app, frames);
    force_passes(&mut app, layers_in_use);
    let rebuild_ms = mean_frame_ms(&mut app, frames);
    Ok(FrameCosts { dual_ms, single_ms, depth_pass_ms, rebuild_ms, idle_bakes: after.0 - before.0, idle_rebuilds: after.1 - before.1 })
}
