//! CPU reference renderers (pure Rust + rayon): the path-traced ground truth and the offline twins
//! (the paper's offline dual scattering, single scattering with hard shadows), the error metrics,
//! and the Mitsuba 3 exporter used to validate the ground truth itself.
//!
//! Every method renders the same [`ReferenceScene`] through [`render`]: a progressive, deterministic driver
//! in which sample k of pixel p draws from its own random stream `SplitMix64::stream(seed, p, k)`, so that
//! the image is bit-identical whatever the thread count and however the samples are split into passes.

pub mod attribution;
pub mod background;
pub mod bvh;
pub mod chart;
pub mod metrics;
pub mod mitsuba;
pub mod offline_dual;
pub mod shadow_grid;
pub mod shadow_path;
pub mod traced_fiber;
pub mod tracer;

use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use glam::Vec3;
use rayon::prelude::*;

use crate::fiber::FiberParams;
use crate::head::{HeadShape, skin_radiance};
use crate::linear_image::Image;
use crate::scene::{CameraDesc, Light, Scene, SceneError};
use crate::strands::Strands;
use crate::strands::groom::SplitMix64;
use attribution::{Aovs, Split};
use bvh::{Ray, SegmentBvh};

/// A pinhole camera ready to generate rays.
#[derive(Clone, Copy, Debug)]
pub struct Camera {
    /// Eye position, scene units.
    pub origin: Vec3,
    forward: Vec3,
    right: Vec3,
    up: Vec3,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
}

impl Camera {
    /// From a scene camera: `right = forward × up`, image y downwards, vertical field of view.
    pub fn new(c: &CameraDesc) -> Self {
        let forward = (c.target - c.position).normalize();
        let right = forward.cross(c.up).normalize();
        let up = right.cross(forward);
        let tan = (0.5 * c.fov_y_deg.to_radians()).tan();
        let (width, height) = c.resolution;
        let aspect = width as f32 / height as f32;
        Self {
            origin: c.position,
            forward,
            right: right * tan * aspect,
            up: up * tan,
            width,
            height,
        }
    }

    /// The camera whose `w`×`h` image covers the region of this one's pixels from (`x0`, `y0`) that is `k`·`w` ×
    /// `k`·`h` wide, each of its pixels `k`×`k` of these: its pixel (x, y) is this one's (x0 + k x, y0 + k y), so a
    /// box average of this camera's image over those blocks is what the window's pixel integrates.
    pub fn window(&self, (x0, y0): (u32, u32), (w, h): (u32, u32), k: u32) -> Self {
        let (sx, sy) = ((k * w) as f32 / self.width as f32, (k * h) as f32 / self.height as f32);
        let (cx, cy) = (
            2.0 * x0 as f32 / self.width as f32 - 1.0 + sx,
            1.0 - 2.0 * y0 as f32 / self.height as f32 - sy,
        );
        Self {
            origin: self.origin,
            forward: self.forward + cx * self.right + cy * self.up,
            right: self.right * sx,
            up: self.up * sy,
            width: w,
            height: h,
        }
    }

    /// The image point (pixels from the top-left corner) where `p` is seen, or `None` behind the eye.
    /// Solves p − origin = a (forward + sx right + sy up) for (sx, sy), so it holds for windows too.
    pub fn pixel(&self, p: Vec3) -> Option<glam::Vec2> {
        let [a, b, c] = glam::Mat3::from_cols(self.forward, self.right, self.up)
            .inverse()
            .mul_vec3(p - self.origin)
            .to_array();
        (a > 0.0).then(|| {
            let (sx, sy) = (b / a, c / a);
            glam::Vec2::new(
                0.5 * (sx + 1.0) * self.width as f32,
                0.5 * (1.0 - sy) * self.height as f32,
            )
        })
    }

    /// The ray through image point (x, y) in pixels from the top-left corner (pixel centres at +0.5).
    pub fn ray(&self, x: f32, y: f32) -> Ray {
        let sx = 2.0 * x / self.width as f32 - 1.0;
        let sy = 1.0 - 2.0 * y / self.height as f32;
        Ray {
            origin: self.origin,
            dir: (self.forward + sx * self.right + sy * self.up).normalize(),
        }
    }
}

/// Everything a reference renderer needs from a scene file: camera, fibre BVH, lights, look.
#[derive(Clone, Debug)]
pub struct ReferenceScene {
    /// The camera.
    pub camera: Camera,
    /// The fibres (shared: views of one groom, such as the app's background reference, build it once).
    pub bvh: Arc<SegmentBvh>,
    /// The lights.
    pub lights: Vec<Light>,
    /// Background radiance, W/(m²·sr), RGB: seen by camera rays that miss, and lighting the hair from every
    /// direction in the path tracer.
    pub background: Vec3,
    /// The fibre look.
    pub fiber: FiberParams,
    /// The scene's quality settings (default sample count, table size).
    pub settings: crate::scene::RenderSettings,
    /// The strands the BVH was built from (the deep-opacity twin rasterises them).
    pub strands: Arc<Strands>,
    /// The head, if any (`crate::head`): it hides and shadows the hair and is seen as skin.
    pub head: Option<HeadShape>,
}

impl ReferenceScene {
    /// Loads a `*.scene.ron` with its groom and fibre preset and builds the BVH.
    pub fn load(path: &Path) -> Result<Self, SceneError> {
        let scene = Scene::load(path)?;
        let strands = scene.strands(path)?;
        let fiber = scene.fiber_params(path)?;
        Ok(Self::new(&scene, &strands, fiber).with_head(scene.head_shape(path)?))
    }

    /// From an already loaded scene, its strands and fibre parameters.
    pub fn new(scene: &Scene, strands: &Strands, fiber: FiberParams) -> Self {
        Self {
            camera: Camera::new(&scene.camera),
            bvh: Arc::new(SegmentBvh::new(strands)),
            lights: scene.lights.clone(),
            background: scene.background,
            fiber,
            settings: scene.render.clone(),
            strands: Arc::new(strands.clone()),
            head: None,
        }
    }

    /// The scene with `head` under the hair.
    pub fn with_head(self, head: Option<HeadShape>) -> Self {
        Self { head, ..self }
    }

    /// What a ray meets first, up to `max` along it (skipping segment `skip`): a fibre, the head, or nothing.
    pub fn intersect(&self, ray: &Ray, max: f32, skip: u32) -> Option<Surface> {
        let head = (self.head.as_ref())
            .and_then(|h| h.hit(ray.origin, ray.dir))
            .filter(|h| h.t < max);
        match (self.bvh.intersect(ray, head.map_or(max, |h| h.t), skip), head) {
            (Some(hit), _) => Some(Surface::Fibre(hit)),
            (None, Some(h)) => Some(Surface::Head {
                at: ray.origin + h.t * ray.dir,
                normal: h.normal,
            }),
            (None, None) => None,
        }
    }

    /// Whether a fibre (other than `skip`) or the head lies on the ray within `max`.
    pub fn occluded(&self, ray: &Ray, max: f32, skip: u32) -> bool {
        self.head.as_ref().is_some_and(|h| h.blocks(ray.origin, ray.dir, max)) || self.bvh.occluded(ray, max, skip)
    }
}

/// What a ray met.
#[derive(Clone, Copy, Debug)]
pub enum Surface {
    /// A fibre.
    Fibre(bvh::Hit),
    /// The head: the point met and the skin's unit normal there.
    Head {
        /// Where.
        at: Vec3,
        /// The shading normal.
        normal: Vec3,
    },
}

impl ReferenceScene {
    /// Radiance a camera ray sees where it meets no fibre: the head's skin at the point it met, or the
    /// background.
    pub fn seen_without_hair(&self, met: Option<Surface>) -> Vec3 {
        match met {
            Some(Surface::Head { at, normal }) => skin_radiance(at, normal, &self.lights),
            _ => self.background,
        }
    }
}

/// Light arriving at `p` from one light, ignoring occlusion: (unit direction towards the light, distance to
/// it (∞ for directional), irradiance on a surface facing it, W/m²).
pub fn light_sample(light: &Light, p: Vec3) -> (Vec3, f32, Vec3) {
    match light {
        Light::Directional { direction, irradiance } => (-direction.normalize(), f32::INFINITY, *irradiance),
        Light::Point { position, intensity } => {
            let d = *position - p;
            let r2 = d.length_squared().max(1e-12);
            (d / r2.sqrt(), r2.sqrt(), *intensity / r2)
        }
    }
}

/// One camera-ray estimate.
#[derive(Clone, Copy, Debug, Default)]
pub struct Estimate {
    /// Radiance along the ray, W/(m²·sr), RGB.
    pub radiance: Vec3,
    /// Whether the camera ray hit a fibre (for the coverage mask).
    pub hit: bool,
    /// Rays traced for it (camera, bounce and shadow rays), for Mrays/s.
    pub rays: u64,
    /// The radiance split by dual-model term and event count ([`attribution`]).
    pub split: Split,
}

/// A rendering method: the radiance estimate along one camera ray.
pub trait Integrator: Sync {
    /// Estimates the radiance arriving along `ray`, drawing random numbers from `rng` only.
    fn estimate(&self, scene: &ReferenceScene, ray: &Ray, rng: &mut SplitMix64) -> Estimate;

    /// What the method precomputed, as `key: value` lines for the statistics (none by default).
    fn setup_stats(&self) -> String {
        String::new()
    }
}

/// A finished (or intermediate) render.
#[derive(Clone, Debug)]
pub struct Rendered {
    /// Mean radiance per pixel.
    pub image: Image,
    /// Fraction of camera rays that hit a fibre, per pixel (the hair mask).
    pub coverage: Vec<f32>,
    /// Mean radiance per pixel split by dual-model term and event count.
    pub aovs: Aovs,
    /// Samples per pixel so far.
    pub spp: u32,
    /// Rays traced so far.
    pub rays: u64,
    /// Wall time so far, seconds (BVH build excluded).
    pub seconds: f64,
}

/// Renders `spp` samples per pixel progressively in `passes` passes (≥ 1); `after_pass` sees each
/// intermediate result (progress bars, intermediate images). Deterministic for a seed.
pub fn render(
    scene: &ReferenceScene,
    method: &dyn Integrator,
    spp: u32,
    seed: u64,
    passes: u32,
    mut after_pass: impl FnMut(&Rendered),
) -> Rendered {
    render_while(scene, method, spp, seed, passes, |r| {
        after_pass(r);
        true
    })
}

/// [`render`], stopping after the first pass for which `go_on` returns false (a cancelled background render);
/// the result holds the samples rendered so far.
pub fn render_while(
    scene: &ReferenceScene,
    method: &dyn Integrator,
    spp: u32,
    seed: u64,
    passes: u32,
    mut go_on: impl FnMut(&Rendered) -> bool,
) -> Rendered {
    let cam = scene.camera;
    let n = (cam.width * cam.height) as usize;
    let mut sum = vec![(Vec3::ZERO, 0u32, Split::default()); n];
    let (mut rays, start) = (0u64, Instant::now());
    let passes = passes.clamp(1, spp.max(1));
    let mut out = Rendered {
        image: Image::new(cam.width, cam.height),
        coverage: vec![0.0; n],
        aovs: Aovs::new(cam.width, cam.height),
        spp: 0,
        rays: 0,
        seconds: 0.0,
    };
    for pass in 0..passes {
        let (k0, k1) = (spp * pass / passes, spp * (pass + 1) / passes);
        rays += sum
            .par_chunks_mut(cam.width as usize)
            .enumerate()
            .map(|(y, row)| {
                let mut rays = 0;
                for (x, (acc, hits, split)) in row.iter_mut().enumerate() {
                    let pixel = (y * cam.width as usize + x) as u64;
                    for k in k0..k1 {
                        let mut rng = SplitMix64::stream(seed, pixel, k as u64);
                        let ray = cam.ray(x as f32 + rng.f32(), y as f32 + rng.f32());
                        let e = method.estimate(scene, &ray, &mut rng);
                        *acc += e.radiance;
                        *hits += e.hit as u32;
                        split.add_scaled(&e.split, 1.0);
                        rays += e.rays;
                    }
                }
                rays
            })
            .sum::<u64>();
        out.spp = k1;
        for (i, (acc, hits, split)) in sum.iter().enumerate() {
            out.image.pixels[i] = *acc / k1 as f32;
            out.coverage[i] = *hits as f32 / k1 as f32;
            out.aovs.set_mean(i, split, k1);
        }
        (out.rays, out.seconds) = (rays, start.elapsed().as_secs_f64());
        if !go_on(&out) {
            break;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn camera_centre_ray_looks_at_the_target() {
        let desc = CameraDesc {
            position: Vec3::new(0.0, 0.0, -1.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y_deg: 90.0,
            resolution: (200, 100),
        };
        let cam = Camera::new(&desc);
        assert!((cam.ray(100.0, 50.0).dir - Vec3::Z).length() < 1e-6);
        // Top edge is 45° up; the right edge is to the camera's right (forward × up = -x here).
        assert!((cam.ray(100.0, 0.0).dir - Vec3::new(0.0, 1.0, 1.0).normalize()).length() < 1e-6);
        assert!(cam.ray(200.0, 50.0).dir.x < 0.0);
        // Where a point along a ray is seen is where the ray went through.
        let seen = cam.pixel(cam.origin + 2.0 * cam.ray(37.5, 81.25).dir).unwrap();
        assert!((seen - glam::Vec2::new(37.5, 81.25)).length() < 1e-3, "{seen}");
        assert!(cam.pixel(cam.origin - Vec3::Z).is_none(), "behind the eye");
        // A window of 3×2-pixel blocks, off centre: its rays are the full camera's at the matching points.
        let window = cam.window((10, 4), (60, 40), 3);
        for (x, y) in [(0.0, 0.0), (0.5, 0.5), (60.0, 40.0), (17.25, 33.5)] {
            let (a, b) = (window.ray(x, y).dir, cam.ray(10.0 + 3.0 * x, 4.0 + 3.0 * y).dir);
            assert!((a - b).length() < 1e-5, "({x}, {y}): {a} vs {b}");
            let seen = window.pixel(window.origin + window.ray(x, y).dir).unwrap();
            assert!(
                (seen - glam::Vec2::new(x, y)).length() < 1e-3,
                "window pixel ({x}, {y}): {seen}"
            );
        }
        assert!(
            (light_sample(
                &Light::Point {
                    position: Vec3::X * 2.0,
                    intensity: Vec3::ONE
                },
                Vec3::ZERO
            )
            .2
            .x - 0.25)
                .abs()
                < 1e-6
        );
    }
}
