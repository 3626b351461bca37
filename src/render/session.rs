//! A headless app kept between renders, its GPU waited on at the end of every frame so that frame times are
//! wall times. Move a light or the camera, then [`Session::converge`] draws until the image has converged and
//! times the way there from the change (the deep-opacity rebuild and every accumulated sample): the real-time
//! cost `chart` plots and the frames the temporal sweeps compare.

use std::sync::{Arc, Mutex};
use std::time::Instant;

use bevy::prelude::*;
use bevy::render::render_resource::PollType;
use bevy::render::renderer::RenderDevice;
use bevy::render::{Render, RenderApp, RenderSystems};

use super::deep_opacity::DeepOpacitySettings;
use super::headless::{
    Capture, RenderError, RenderRequest, converged, everything_drawn, headless_app, read_back, settle, target_of,
};
use super::lights::{HairLight, LightSource};
use super::progressive::Progressive;

/// Frames [`Session::converge`] waits at most (a lost device, pipelines that never compile).
const MAX_FRAMES: u32 = 5000;

/// A settled headless app for the request, its GPU waited on at the end of every frame.
pub fn timed_app(request: RenderRequest) -> Result<App, RenderError> {
    let mut app = headless_app(request.checked()?, Arc::new(Mutex::new(None)));
    if let Some(render_app) = app.get_sub_app_mut(RenderApp) {
        render_app.add_systems(
            Render,
            wait_for_gpu.after(RenderSystems::Render).before(RenderSystems::Cleanup),
        );
    }
    app.finish();
    app.cleanup();
    settle(&mut app)?;
    Ok(app)
}

fn wait_for_gpu(device: Res<RenderDevice>) {
    let _ = device.poll(PollType::wait_indefinitely());
}

/// A converged image and what it took from the last change.
#[derive(Clone, Debug, PartialEq)]
pub struct Converged {
    /// The image.
    pub capture: Capture,
    /// Wall time from the change to the converged image, seconds (readback excluded).
    pub seconds: f64,
}

/// A headless app that renders one view again and again as its lights and camera move.
pub struct Session {
    app: App,
}

impl Session {
    /// A settled session for the request (start-up and pipeline compilation are not timed).
    pub fn new(request: RenderRequest) -> Result<Self, RenderError> {
        Ok(Self {
            app: timed_app(request)?,
        })
    }

    /// Places light `index` (in spawn order) at `source`; its maps are rebuilt.
    pub fn place_light(&mut self, index: usize, source: LightSource) {
        let world = self.app.world_mut();
        let mut lights: Vec<_> = world.query::<(Entity, &mut HairLight)>().iter_mut(world).collect();
        lights.sort_by_key(|(e, _)| *e);
        if let Some((_, light)) = lights.get_mut(index) {
            light.source = source;
        }
    }

    /// Moves every progressive camera to `position`, looking at `target`.
    pub fn place_camera(&mut self, position: Vec3, target: Vec3, up: Vec3) {
        let world = self.app.world_mut();
        let mut cameras = world.query_filtered::<&mut Transform, With<Progressive>>();
        for mut t in cameras.iter_mut(world) {
            *t = Transform::from_translation(position).looking_at(target, up);
        }
    }

    /// Sets how many samples a converged image averages, then settles (untimed: one sample draws ribbons at
    /// least a pixel wide, another pipeline).
    pub fn set_samples(&mut self, samples: u32) -> Result<(), RenderError> {
        let world = self.app.world_mut();
        for mut p in world.query::<&mut Progressive>().iter_mut(world) {
            *p = Progressive::new(samples);
        }
        settle(&mut self.app)
    }

    /// Redraws every light's maps and restarts accumulation, as moving a light does.
    pub fn rebuild_maps(&mut self) {
        self.app.world_mut().resource_mut::<DeepOpacitySettings>().set_changed();
    }

    /// Draws until the maps are drawn and the image has converged, timing it from now, then reads it back.
    pub fn converge(&mut self) -> Result<Converged, RenderError> {
        let start = Instant::now();
        let mut frames = 0;
        loop {
            self.app.update();
            frames += 1;
            if everything_drawn(self.app.world_mut()) && converged(self.app.world_mut()) {
                break;
            }
            if frames > MAX_FRAMES {
                return Err(RenderError::NoImage);
            }
        }
        let seconds = start.elapsed().as_secs_f64();
        let slot = Arc::new(Mutex::new(None));
        let (target, resolution) = target_of(self.app.world());
        read_back(self.app.world_mut(), target, resolution, slot.clone());
        for _ in 0..64 {
            self.app.update();
            if let Some(capture) = slot.lock().map_err(|_| RenderError::NoImage)?.take() {
                return Ok(Converged { capture, seconds });
            }
        }
        Err(RenderError::NoImage)
    }
}
