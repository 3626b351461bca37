//! The "Auto" quality mode: `hair-lookdev plan` on the window's view, in the background, applied when it lands.
//! Its estimating renders cover a patch of the window around the hair's centre at the window's own pixel
//! scale, so the tolerance holds at the size the artist sees.
//! A change of the look, a light or the camera's distance cancels the plan and starts another; the view's
//! direction alone does not (the plan measures the hair as a whole, not one side of it). The panel shows each
//! choice with its reason; a manual change of a planned setting turns Auto off.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use bevy::prelude::*;
use bevy_egui::egui;

use super::reference_view::{ReferenceSource, ViewKey, spare_threads};
use crate::cli::plan::{Plan, Quality, most_renders, plan_view};
use crate::reference::Camera as RefCamera;
use crate::reference::background::spawn_pooled;
use crate::render::deep_opacity::{DeepOpacitySettings, HairBounds};
use crate::render::hair::StrandDetail;
use crate::render::lights::HairLight;
use crate::render::luts::HairLook;
use crate::render::progressive::{Progressive, SampleSums};
use crate::rig::ViewRig;

/// A plan running on its own thread.
struct PlanJob {
    cancel: Arc<AtomicBool>,
    renders: Arc<AtomicUsize>,
    result: Arc<Mutex<Option<Plan>>>,
}

impl Drop for PlanJob {
    fn drop(&mut self) {
        self.cancel.store(true, Ordering::Relaxed);
    }
}

/// The Auto mode's state.
#[derive(Resource)]
pub struct AutoQuality {
    /// Whether Auto chooses the configuration (the panel's toggle).
    pub enabled: bool,
    /// Largest accepted error against the full model (8×8-block relative RMSE).
    pub tolerance: f32,
    /// Size of the patch of the window, around the hair's centre and at the window's own pixel scale, that the
    /// estimating renders cover (the tolerance holds at the scale the artist sees: a strand level of detail that
    /// passes on a small whole-view render can show at full size).
    pub patch: (u32, u32),
    /// Samples per pixel the estimating renders start from.
    pub spp: u32,
    /// Table samples over θ of the full model (the scene's).
    pub full_theta_samples: usize,
    /// The plan of the current view, once it has landed (and been applied).
    pub plan: Option<Plan>,
    /// Why Auto turned itself off, if it did.
    pub message: Option<String>,
    /// Seconds the view must stay unchanged before a plan starts (no plans started and dropped mid-drag).
    pub settle_s: f32,
    key: Option<ViewKey>,
    unchanged_s: f32,
    job: Option<PlanJob>,
}

impl Default for AutoQuality {
    fn default() -> Self {
        Self {
            enabled: false,
            tolerance: 0.05,
            patch: (64, 48),
            spp: 64,
            full_theta_samples: crate::dual::TableDims::default().theta,
            plan: None,
            message: None,
            settle_s: 0.3,
            key: None,
            unchanged_s: 0.0,
            job: None,
        }
    }
}

impl AutoQuality {
    /// Off, measuring against a full model whose table has `theta_samples` over θ (the scene's).
    pub fn with_full_theta(theta_samples: usize) -> Self {
        Self {
            full_theta_samples: theta_samples,
            ..default()
        }
    }

    /// Estimating renders done so far by the running plan and the most it takes, if one is running (or about
    /// to start).
    pub fn progress(&self) -> Option<(usize, usize)> {
        if self.plan.is_some() {
            return None;
        }
        let Some(job) = self.job.as_ref() else {
            return self.key.as_ref().map(|_| (0, most_renders(self.spp)));
        };
        Some((job.renders.load(Ordering::Relaxed), most_renders(self.spp)))
    }

    /// Turns Auto off with a reason for the panel (a manual change of a setting it chose).
    pub fn turn_off(&mut self, why: &str) {
        if self.enabled {
            (self.enabled, self.message) = (false, Some(why.to_string()));
        }
    }
}

/// What the plan depends on: the view with the camera reduced to `distance`, its distance from what it orbits
/// (the groom's size on screen).
fn plan_key(mut key: ViewKey, distance: f32) -> ViewKey {
    let c = &mut key.camera;
    // Distance to a millimetre; the direction is not part of it.
    c.position = Vec3::new(0.0, 0.0, (distance * 1e3).round() * 1e-3);
    (c.target, c.up) = (Vec3::ZERO, Vec3::Y);
    key
}

/// Starts the plan of the view `key` (its patch around `hair_centre`) on all cores but one, against the full
/// model's table ([`AutoQuality::full_theta_samples`]).
fn start(auto: &AutoQuality, key: &ViewKey, source: &ReferenceSource, hair_centre: Vec3) -> PlanJob {
    let full = RefCamera::new(&key.camera);
    let (w, h) = (auto.patch.0.min(full.width), auto.patch.1.min(full.height));
    let centre = full
        .pixel(hair_centre)
        .unwrap_or(0.5 * Vec2::new(full.width as f32, full.height as f32));
    let corner = |c: f32, size: u32, of: u32| (c - 0.5 * size as f32).clamp(0.0, (of - size) as f32) as u32;
    let origin = (corner(centre.x, w, full.width), corner(centre.y, h, full.height));
    let camera = full.window(origin, (w, h), 1);
    let job = PlanJob {
        cancel: Arc::default(),
        renders: Arc::default(),
        result: Arc::default(),
    };
    let (cancel, renders, result) = (job.cancel.clone(), job.renders.clone(), job.result.clone());
    let (source, lights, fiber) = (source.clone(), key.lights.clone(), key.fiber.clone());
    let (tolerance, spp, theta_samples) = (auto.tolerance, auto.spp, auto.full_theta_samples);
    spawn_pooled(spare_threads(), move || {
        let mut base = source.scene(camera, &lights, fiber);
        base.settings.theta_samples = theta_samples;
        let plan = plan_view(&base, tolerance, spp, &mut |done| {
            renders.store(done, Ordering::Relaxed);
            !cancel.load(Ordering::Relaxed)
        });
        if let (Some(plan), Ok(mut slot)) = (plan, result.lock()) {
            *slot = Some(plan);
        }
    });
    job
}

/// Follows the view while Auto is on: plans it again when the look, a light or the camera distance changes, and
/// applies a plan that landed (terms, table θ, deep-opacity layers and resolution, strand level of detail).
#[allow(clippy::too_many_arguments)]
pub fn track_auto_quality(
    mut auto: ResMut<AutoQuality>,
    source: Option<Res<ReferenceSource>>,
    mut look: ResMut<HairLook>,
    mut settings: ResMut<DeepOpacitySettings>,
    mut detail: ResMut<StrandDetail>,
    lights: Query<&HairLight>,
    cameras: Query<(&GlobalTransform, &Projection, Option<&Camera>, &SampleSums), With<Progressive>>,
    bounds: Option<Res<HairBounds>>,
    rig: Option<Res<ViewRig>>,
    time: Res<Time>,
) {
    let (Some(source), true) = (source, auto.enabled) else {
        if auto.key.take().is_some() {
            // Off: the full model's table again (the panel has no θ control of its own).
            auto.job = None;
            if look.dims.theta != auto.full_theta_samples {
                look.dims.theta = auto.full_theta_samples;
            }
        }
        return;
    };
    let Some((transform, projection, camera, sums)) = cameras.iter().next() else {
        return;
    };
    let view = ViewKey::of(&look, lights.iter(), (transform, projection, camera), sums.size);
    let centre = bounds.map_or(Vec3::ZERO, |b| 0.5 * (b.min + b.max));
    // The orbit's distance where the app orbits the camera, else the distance to the hair's centre.
    let distance = rig.map_or_else(|| (transform.translation() - centre).length(), |r| r.distance);
    let key = view.clone().map(|v| plan_key(v, distance));
    if key != auto.key {
        (auto.key, auto.job, auto.plan, auto.message, auto.unchanged_s) = (key, None, None, None, 0.0);
        return;
    }
    auto.unchanged_s += time.delta_secs();
    if auto.job.is_none() && auto.plan.is_none() && auto.unchanged_s >= auto.settle_s {
        auto.job = view.as_ref().map(|v| start(&auto, v, &source, centre));
    }
    let landed = auto.job.as_ref().and_then(|j| j.result.lock().ok()?.take());
    let Some(plan) = landed else {
        return;
    };
    auto.job = None;
    let q: Quality = plan.quality;
    if look.terms != q.terms || look.dims.theta != q.theta_samples {
        look.terms = q.terms;
        look.dims.theta = q.theta_samples;
    }
    if settings.layers != q.layers || settings.resolution != q.resolution {
        settings.layers = q.layers;
        settings.resolution = q.resolution;
    }
    detail.set_if_neq(StrandDetail { step: q.strand_step });
    auto.plan = Some(plan);
}

/// The Auto toggle, the running plan's progress and the landed plan's choices with their reasons.
pub fn controls(ui: &mut egui::Ui, auto: &mut AutoQuality) {
    let mut enabled = auto.enabled;
    if ui
        .checkbox(
            &mut enabled,
            "Auto: the cheapest configuration within 5 % of the full model",
        )
        .changed()
    {
        (auto.enabled, auto.message) = (enabled, None);
    }
    if let Some(m) = &auto.message {
        ui.label(m);
    }
    if !auto.enabled {
        return;
    }
    match (auto.progress(), &auto.plan) {
        (Some((done, most)), _) => {
            ui.label(format!("planning this view: estimate {done} of at most {most}"));
        }
        (None, Some(plan)) => {
            ui.label(format!(
                "plan: {:.1} % from the full model (estimates' noise {:.1} %, {} spp)",
                100.0 * plan.error,
                100.0 * plan.noise,
                plan.spp
            ));
            for c in &plan.choices {
                ui.label(format!("• {} ({})", c.decision, c.reason));
            }
        }
        (None, None) => {
            ui.label("waiting for the view");
        }
    }
}

/// Auto mode: [`track_auto_quality`] (it needs no renderer).
pub struct AutoQualityPlugin;

impl Plugin for AutoQualityPlugin {
    fn build(&self, app: &mut App) {
        app.init_resource::<AutoQuality>()
            .add_systems(Update, track_auto_quality.before(crate::render::HairSystems::Bake));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fiber::FiberParams;
    use crate::scene::{CameraDesc, Light};

    fn key(position: Vec3) -> ViewKey {
        let key = ViewKey {
            fiber: FiberParams::default(),
            lights: vec![Light::Directional {
                direction: Vec3::NEG_Y,
                irradiance: Vec3::ONE,
            }],
            camera: CameraDesc {
                position,
                target: position + Vec3::X,
                up: Vec3::Y,
                fov_y_deg: 30.0,
                resolution: (64, 48),
            },
            origin: UVec2::ZERO,
            target: UVec2::new(64, 48),
        };
        plan_key(key, (position - Vec3::new(0.0, 0.1, 0.0)).length())
    }

    #[test]
    fn orbiting_keeps_the_plan_and_zooming_does_not() {
        let a = key(Vec3::new(0.0, 0.1, -0.5));
        assert_eq!(
            a,
            key(Vec3::new(0.5, 0.1, 0.0)),
            "same distance from the hair, other side"
        );
        assert_ne!(a, key(Vec3::new(0.0, 0.1, -0.6)), "farther");
    }
}
