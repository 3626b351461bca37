//! The Reference view: the CPU path tracer renders the window's current view in the background (never holding up
//! the frame), the panel shows the real-time image's error against it as it converges, and a key flips the window
//! between the two images. Any change of the view (look, lights, camera, window size) cancels the render; a new
//! one starts once the view has stayed unchanged for [`ReferenceView::settle_s`].
//!
//! What it compares is what the window draws: the real-time lights, the background seen but not
//! lighting the hair (as the real-time model), and the head (`crate::head`), hiding and shadowing the hair and
//! seen as lit skin. The reference is rendered at the window's size divided by a whole factor k (at most
//! [`ReferenceView::max_pixels`] pixels); the real-time image is read back once it has converged and averaged over
//! k×k blocks, so each coarse pixel of both integrates the same footprint.

use std::sync::{Arc, Mutex};

use bevy::prelude::*;
use bevy::render::gpu_readback::{Readback, ReadbackComplete};
use bevy_egui::egui;

use crate::fiber::FiberParams;
use crate::head::HeadShape;
use crate::linear_image::Image as LinearImage;
use crate::reference::background::BackgroundRender;
use crate::reference::bvh::SegmentBvh;
use crate::reference::metrics::{self, BLOCK};
use crate::reference::tracer::PathTracer;
use crate::reference::{Camera as RefCamera, ReferenceScene, Rendered};
use crate::render::headless::rgba_f32;
use crate::render::lights::HairLight;
use crate::render::luts::HairLook;
use crate::render::progressive::{Progressive, SampleSums};
use crate::scene::{CameraDesc, Light, RenderSettings};
use crate::strands::Strands;

/// The groom the Reference view traces, its head and background (set once by the app).
#[derive(Resource, Clone)]
pub struct ReferenceSource {
    /// The strands; their BVH is built on the first render's thread and kept.
    pub strands: Arc<Strands>,
    /// The head the window draws, if any.
    pub head: Option<HeadShape>,
    /// Background radiance, linear RGB.
    pub background: Vec3,
    bvh: Arc<std::sync::OnceLock<Arc<SegmentBvh>>>,
}

impl ReferenceSource {
    /// The view of this groom from `camera` under `lights` with `fiber`; builds the BVH the first time (call it
    /// off the frame).
    pub fn scene(&self, camera: RefCamera, lights: &[Light], fiber: FiberParams) -> ReferenceScene {
        ReferenceScene {
            camera,
            bvh: self
                .bvh
                .get_or_init(|| Arc::new(SegmentBvh::new(&self.strands)))
                .clone(),
            lights: lights.to_vec(),
            background: self.background,
            fiber,
            settings: RenderSettings::default(),
            strands: self.strands.clone(),
            head: self.head.clone(),
        }
    }

    /// The source for a groom (shared with whoever else holds it).
    pub fn new(strands: Arc<Strands>, head: Option<HeadShape>, background: Vec3) -> Self {
        Self {
            strands,
            head,
            background,
            bvh: Arc::default(),
        }
    }
}

/// What the reference depends on: a change of any part cancels it.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewKey {
    /// The look's fibre.
    pub fiber: FiberParams,
    /// The lights, as the scene describes them.
    pub lights: Vec<Light>,
    /// The window's camera over its view (the part of the window right of the panel).
    pub camera: CameraDesc,
    /// Where that view starts in the camera's target, pixels from the top left.
    pub origin: UVec2,
    /// The camera's whole target (the window), pixels.
    pub target: UVec2,
}

impl ViewKey {
    /// The view of the first progressive camera (of target size `target`, drawing into its viewport if it has one),
    /// the look and the real-time lights.
    pub fn of<'a>(
        look: &HairLook,
        lights: impl Iterator<Item = &'a HairLight>,
        (transform, projection, camera): (&GlobalTransform, &Projection, Option<&Camera>),
        target: UVec2,
    ) -> Option<Self> {
        let viewport = camera.and_then(|c| c.viewport.as_ref());
        let (origin, size) = viewport.map_or((UVec2::ZERO, target), |v| (v.physical_position, v.physical_size));
        Some(Self {
            fiber: look.fiber.clone(),
            lights: lights.map(HairLight::to_scene).collect(),
            camera: camera_desc(transform, projection, size)?,
            origin,
            target,
        })
    }
}

/// The real-time image against the reference, over the reference's hair pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViewError {
    /// Mean bias, signed fraction (< 0: the real-time image is darker).
    pub bias: f32,
    /// 8×8-block relative RMSE, fraction.
    pub block_rmse: f32,
}

/// The Reference view's state (the panel's toggle and status, the flip key).
#[derive(Resource)]
pub struct ReferenceView {
    /// Whether the reference renders (the panel's toggle).
    pub enabled: bool,
    /// Whether the window shows the reference in place of the real-time image (the flip key).
    pub showing: bool,
    /// Largest reference image, pixels (default 40,000: about a second a sample with the default groom on one
    /// core of this project's 2-core test machine).
    pub max_pixels: u32,
    /// Samples per pixel at which the reference stops.
    pub target_spp: u32,
    /// Seconds the view must stay unchanged before a reference starts (no renders started and dropped mid-drag).
    pub settle_s: f32,
    /// The latest reference pass of the current view.
    pub reference: Option<Rendered>,
    /// The real-time image of the current view at the reference's size, once converged and read back.
    pub realtime: Option<LinearImage>,
    /// The real-time image's error against the reference, when both are in.
    pub error: Option<ViewError>,
    /// Why no error can be shown (no hair pixel, an image of another size), if that is the case.
    pub problem: Option<String>,
    /// Bumped by each new view: results of an older one are dropped.
    pub generation: u64,
    key: Option<ViewKey>,
    unchanged_s: f32,
    job: Option<BackgroundRender>,
    /// Real-time images read back, tagged with the epoch they were asked in.
    readback: Arc<Mutex<Option<(u64, LinearImage)>>>,
    readback_asked: bool,
    /// Bumped whenever the real-time image restarts, so a readback asked before is dropped.
    epoch: u64,
}

impl Default for ReferenceView {
    fn default() -> Self {
        Self {
            enabled: false,
            showing: false,
            max_pixels: 40_000,
            target_spp: 1024,
            settle_s: 0.3,
            reference: None,
            realtime: None,
            error: None,
            problem: None,
            generation: 0,
            key: None,
            unchanged_s: 0.0,
            job: None,
            readback: Arc::default(),
            readback_asked: false,
            epoch: 0,
        }
    }
}

impl ReferenceView {
    /// The flip key: shows the reference (once there is one) or the real-time image again.
    pub fn flip(&mut self) {
        self.showing = !self.showing && self.reference.is_some();
    }

    /// The part of the window the reference covers, as fractions of its size (top left, bottom right): the
    /// centred k·w × k·h pixels of the reduction of the view.
    pub fn covered(&self) -> Option<(Vec2, Vec2)> {
        let key = self.key.as_ref()?;
        let (k, (rw, rh), (x0, y0)) = reduction(key.camera.resolution, self.max_pixels);
        let window = key.target.as_vec2();
        let lo = key.origin.as_vec2() + Vec2::new(x0 as f32, y0 as f32);
        Some((lo / window, (lo + k as f32 * Vec2::new(rw as f32, rh as f32)) / window))
    }

    /// The current view as the reference renders it (at the reference's size), made where it is called (the BVH
    /// is built the first time): for the path tracer and for the chart's CPU methods.
    pub fn scene_of_view(&self, source: &ReferenceSource) -> Option<impl FnOnce() -> ReferenceScene + Send + 'static> {
        let key = self.key.clone()?;
        let (k, size, origin) = reduction(key.camera.resolution, self.max_pixels);
        let camera = RefCamera::new(&key.camera).window(origin, size, k);
        let source = source.clone();
        Some(move || source.scene(camera, &key.lights, key.fiber))
    }

    /// Whether a reference render is running now.
    pub fn rendering(&self) -> bool {
        self.job.as_ref().is_some_and(|j| !j.finished())
    }

    /// Hands in the real-time image of the whole window (the mean of its samples) for the current view; its view
    /// is averaged down to the reference's size. The app's readback calls this; tests may too.
    pub fn set_realtime(&mut self, full: &LinearImage) {
        let Some(key) = &self.key else {
            return;
        };
        let (k, (w, h), (x0, y0)) = reduction(key.camera.resolution, self.max_pixels);
        let origin = (key.origin.x + x0, key.origin.y + y0);
        self.realtime = Some(box_average(full, origin, (w, h), k));
        self.update_error();
    }

    /// Drops the real-time image (it restarted accumulating); the next converged one is read back.
    pub fn realtime_restarted(&mut self) {
        self.realtime = None;
        self.readback_asked = false;
        self.error = None;
        self.epoch += 1;
    }

    fn stop(&mut self) {
        if let Some(job) = self.job.take() {
            job.cancel();
        }
    }

    fn new_view(&mut self, key: Option<ViewKey>) {
        self.stop();
        self.key = key;
        self.generation += 1;
        self.unchanged_s = 0.0;
        (self.reference, self.error, self.problem, self.showing) = (None, None, None, false);
        self.realtime_restarted();
    }

    fn update_error(&mut self) {
        let (Some(r), Some(rt)) = (&self.reference, &self.realtime) else {
            return;
        };
        let error = metrics::compare(rt, &r.image, &r.coverage).and_then(|m| {
            Ok(ViewError {
                bias: m.bias_overall,
                block_rmse: metrics::block_rel_rmse(rt, &r.image, &r.coverage, BLOCK)?,
            })
        });
        (self.error, self.problem) = match error {
            Ok(e) => (Some(e), None),
            Err(e) => (None, Some(e.to_string())),
        };
    }
}

/// The whole reduction factor k that brings a `w`×`h` image to at most `max_pixels`, the reduced size, and the
/// full image's pixel where the reduced image's (centred) window starts.
fn reduction((w, h): (u32, u32), max_pixels: u32) -> (u32, (u32, u32), (u32, u32)) {
    let k = ((w as f64 * h as f64 / max_pixels.max(1) as f64).sqrt().ceil() as u32).max(1);
    let (rw, rh) = ((w / k).max(1), (h / k).max(1));
    (k, (rw, rh), ((w - (rw * k).min(w)) / 2, (h - (rh * k).min(h)) / 2))
}

/// The mean of `full` over the k×k blocks of the `w`×`h` window starting at `origin`.
fn box_average(full: &LinearImage, (x0, y0): (u32, u32), (w, h): (u32, u32), k: u32) -> LinearImage {
    let mut out = LinearImage::new(w, h);
    for (i, p) in out.pixels.iter_mut().enumerate() {
        let (x, y) = (x0 + (i as u32 % w) * k, y0 + (i as u32 / w) * k);
        let mut sum = Vec3::ZERO;
        for yy in y..(y + k).min(full.height) {
            for xx in x..(x + k).min(full.width) {
                sum += full.pixels[(yy * full.width + xx) as usize];
            }
        }
        *p = sum / (k * k) as f32;
    }
    out
}

/// The window camera as a scene camera of its full size.
pub fn camera_desc(transform: &GlobalTransform, projection: &Projection, size: UVec2) -> Option<CameraDesc> {
    let Projection::Perspective(p) = projection else {
        return None;
    };
    let t = transform.compute_transform();
    Some(CameraDesc {
        position: t.translation,
        target: t.translation + *t.forward(),
        up: *t.up(),
        fov_y_deg: p.fov.to_degrees(),
        resolution: (size.x, size.y),
    })
}

/// Follows the view: a change cancels the reference and starts a new one once the view settles; takes each new
/// pass and any real-time image read back, and keeps the error up to date.
pub fn track_reference(
    mut view: ResMut<ReferenceView>,
    source: Option<Res<ReferenceSource>>,
    look: Res<HairLook>,
    lights: Query<&HairLight>,
    cameras: Query<(
        &GlobalTransform,
        &Projection,
        Option<&Camera>,
        &SampleSums,
        &Progressive,
    )>,
    time: Res<Time>,
) {
    let (Some(source), true) = (source, view.enabled) else {
        if view.key.is_some() || view.job.is_some() {
            view.new_view(None);
        }
        return;
    };
    let Some((transform, projection, camera, sums, progressive)) = cameras.iter().next() else {
        return;
    };
    let key = ViewKey::of(&look, lights.iter(), (transform, projection, camera), sums.size);
    if key != view.key || source.is_changed() {
        view.new_view(key);
        return;
    }
    if !progressive.converged() && (view.realtime.is_some() || view.readback_asked) {
        view.realtime_restarted();
    }
    view.unchanged_s += time.delta_secs();
    if view.job.is_none() && view.unchanged_s >= view.settle_s {
        let job = start(&view, &source);
        if job.as_ref().is_some_and(|j| !j.started()) {
            error!("the Reference view's render thread could not start");
        }
        view.job = job;
    }
    if let Some(pass) = view.job.as_ref().and_then(BackgroundRender::take_pass) {
        view.reference = Some(pass);
        view.update_error();
    }
    let arrived = view.readback.lock().ok().and_then(|mut r| r.take());
    if let Some((epoch, full)) = arrived
        && epoch == view.epoch
    {
        view.set_realtime(&full);
    }
}

/// All cores but one (at least one): background work leaves a core to the frame.
pub fn spare_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get().saturating_sub(1).max(1))
}

/// Starts the path trace of the current view on all cores but one.
fn start(view: &ReferenceView, source: &ReferenceSource) -> Option<BackgroundRender> {
    let tracer = PathTracer::new(&view.key.as_ref()?.fiber).environment(false);
    Some(BackgroundRender::start(
        view.scene_of_view(source)?,
        tracer,
        view.target_spp,
        1,
        spare_threads(),
    ))
}

/// Reads the window's converged real-time image back (its sample sums over the sample count) for the Reference
/// view, once per convergence.
pub fn read_back_realtime(
    mut commands: Commands,
    mut view: ResMut<ReferenceView>,
    cameras: Query<(&Progressive, &SampleSums)>,
) {
    let Some((progressive, sums)) = cameras.iter().next() else {
        return;
    };
    if !view.enabled || view.readback_asked || view.realtime.is_some() || !progressive.converged() {
        return;
    }
    view.readback_asked = true;
    let (slot, epoch, size, samples) = (view.readback.clone(), view.epoch, sums.size, progressive.samples);
    commands.spawn(Readback::buffer(sums.buffer.clone())).observe(
        move |done: On<ReadbackComplete>, mut commands: Commands| {
            let mut image = LinearImage::new(size.x, size.y);
            for (p, [r, g, b, _]) in image.pixels.iter_mut().zip(rgba_f32(&done.data)) {
                *p = Vec3::new(r, g, b) / samples.max(1) as f32;
            }
            if let Ok(mut s) = slot.lock() {
                *s = Some((epoch, image));
            }
            commands.entity(done.entity).despawn();
        },
    );
}

/// The Reference section: the toggle and how far the reference and the real-time image's error against it are.
pub fn controls(ui: &mut egui::Ui, view: &mut ReferenceView) {
    let mut enabled = view.enabled;
    if ui
        .checkbox(&mut enabled, "path trace this view on the CPU (R flips the image)")
        .changed()
    {
        view.enabled = enabled;
    }
    if !view.enabled {
        return;
    }
    let progress = match &view.reference {
        None if view.rendering() => "reference: first sample…".to_string(),
        None if view.job.as_ref().is_some_and(|j| !j.started()) => {
            "reference: its thread could not start (see the log)".to_string()
        }
        None => "reference: starts once the view stays still".to_string(),
        Some(r) => format!(
            "reference: {} spp in {:.0} s{}",
            r.spp,
            r.seconds,
            if view.rendering() { "" } else { " (done)" }
        ),
    };
    ui.label(progress);
    ui.label(match (view.error, &view.problem) {
        (Some(e), _) => format!(
            "real-time vs reference: mean bias {:+.1} %, 8×8-block RMSE {:.1} % (includes the reference's noise)",
            100.0 * e.bias,
            100.0 * e.block_rmse
        ),
        (None, Some(p)) => format!("no error to show: {p}"),
        (None, None) => "real-time vs reference: waiting for both images".to_string(),
    });
    if view.showing {
        ui.colored_label(
            egui::Color32::from_rgb(120, 200, 255),
            "showing the reference (R: real-time)",
        );
    }
}

/// Paints the reference over the whole window when the flip key shows it; `texture` keeps its upload.
pub fn overlay(ui: &egui::Ui, view: &ReferenceView, texture: &mut Option<(u64, u32, egui::TextureHandle)>) {
    let Some(r) = view.reference.as_ref().filter(|_| view.showing) else {
        return;
    };
    let stamp = (view.generation, r.spp);
    if texture.as_ref().is_none_or(|(g, s, _)| (*g, *s) != stamp) {
        let rgb = r.image.tonemapped();
        let image = egui::ColorImage::from_rgb([r.image.width as usize, r.image.height as usize], &rgb);
        match texture {
            Some((g, s, handle)) => {
                handle.set(image, egui::TextureOptions::LINEAR);
                (*g, *s) = stamp;
            }
            None => {
                let handle = ui.ctx().load_texture("reference", image, egui::TextureOptions::LINEAR);
                *texture = Some((stamp.0, stamp.1, handle));
            }
        }
    }
    if let (Some((_, _, handle)), Some((lo, hi))) = (texture, view.covered()) {
        let full = ui.ctx().viewport_rect();
        let at = |f: Vec2| full.min + egui::vec2(f.x * full.width(), f.y * full.height());
        let uv = egui::Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0));
        ui.painter().image(
            handle.id(),
            egui::Rect::from_min_max(at(lo), at(hi)),
            uv,
            egui::Color32::WHITE,
        );
    }
}

/// The Reference view: [`track_reference`] always (it needs no renderer); the readback where there is one.
pub struct ReferenceViewPlugin;

impl Plugin for ReferenceViewPlugin {
    fn build(&self, app: &mut App) {
        app.init_resource::<ReferenceView>()
            .init_resource::<super::view_chart::ViewChart>()
            .add_systems(
                Update,
                (track_reference, super::view_chart::record_configurations)
                    .chain()
                    .after(crate::render::HairSystems::Material),
            );
        if app.get_sub_app(bevy::render::RenderApp).is_some() {
            app.add_systems(
                Update,
                read_back_realtime
                    .after(track_reference)
                    .after(crate::render::progressive::advance_samples),
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reduction_fits_the_budget_and_centres_the_window() {
        assert_eq!(reduction((100, 50), 40_000), (1, (100, 50), (0, 0)));
        let (k, (w, h), (x0, y0)) = reduction((1641, 720), 40_000);
        assert!(w * h <= 40_000 && k == 6, "{k}: {w}×{h}");
        assert_eq!((w, h, x0, y0), (273, 120, 1, 0));
    }

    #[test]
    fn box_average_of_a_ramp_is_the_block_mean() {
        let mut full = LinearImage::new(7, 4);
        for (i, p) in full.pixels.iter_mut().enumerate() {
            *p = Vec3::splat(i as f32);
        }
        let small = box_average(&full, (1, 0), (3, 2), 2);
        // Block (0, 0) holds pixels 1, 2, 8, 9.
        assert_eq!(small.pixels[0], Vec3::splat(5.0));
        assert_eq!(small.pixels[5], Vec3::splat((19 + 20 + 26 + 27) as f32 / 4.0));
    }
}
