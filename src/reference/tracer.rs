//! The ground truth: a unidirectional path tracer through every fibre.
//!
//! At each hit the full near-field Chiang BCSDF at the hit's own offset h (`Chiang::eval_near`, `sample`):
//! next-event estimation towards every light with a shadow ray (fibres are opaque to it: light reaches a
//! point through other fibres only by being path-traced through them), then a new direction importance-sampled
//! from the fibre (throughput × f cos θ / pdf), so that
//! `L = Σ_bounces β (Σ_lights S cos θ_i E V + [escaped] L_background)`.
//! Russian roulette starts after `rr_depth` bounces (default 32: light hair loses little per bounce) with
//! survival q = min(max channel of β, 0.95) and β /= q, which keeps the estimator unbiased; `max_depth`
//! (default 100 000) is only a guard against a stuck path and is never reached in practice.
//! Only Chiang fibres are traced: the Marschner lobes are not energy-normalised and have no exact sampling
//! routine here; [`PathTracer::new`] says so.

use glam::Vec3;

use super::attribution::Split;
use super::bvh::{NO_SEGMENT, Ray};
use super::{Estimate, Integrator, ReferenceScene, light_sample};
use crate::fiber::chiang::Chiang;
use crate::fiber::frame::FiberDir;
use crate::fiber::{Fiber, FiberParams};
use crate::strands::groom::SplitMix64;

/// The path tracer's settings and its fibre (builder style).
#[derive(Clone, Debug)]
pub struct PathTracer {
    fiber: Chiang,
    rr_depth: u32,
    max_depth: u32,
    environment: bool,
}

/// The fibre model has no sampling routine in the tracer.
#[derive(Debug, thiserror::Error)]
#[error("the path tracer needs a Chiang fibre (`model: Chiang(..)`); {0} has no importance sampling here")]
pub struct UnsupportedFiber(&'static str);

impl PathTracer {
    /// A tracer for the given fibre: roulette after 32 bounces, background lighting the hair.
    pub fn new(params: &FiberParams) -> Result<Self, UnsupportedFiber> {
        match Fiber::new(params) {
            Fiber::Chiang(fiber) => Ok(Self {
                fiber,
                rr_depth: 32,
                max_depth: 100_000,
                environment: true,
            }),
            other => Err(UnsupportedFiber(other.model_name())),
        }
    }

    /// Bounces before Russian roulette may end a path.
    pub fn rr_depth(mut self, bounces: u32) -> Self {
        self.rr_depth = bounces;
        self
    }

    /// Hard cap on path length (a guard; biased only if reached). `1` gives single scattering: the first hit
    /// lit by the lights through hard shadows.
    pub fn max_depth(mut self, bounces: u32) -> Self {
        self.max_depth = bounces.max(1);
        self
    }

    /// Whether the background radiance lights the hair (`true`, the scene as written) or is only seen by
    /// camera rays (`false`, what the offline dual and single renderers model).
    pub fn environment(mut self, lights_hair: bool) -> Self {
        self.environment = lights_hair;
        self
    }
}

impl Integrator for PathTracer {
    fn estimate(&self, scene: &ReferenceScene, camera_ray: &Ray, rng: &mut SplitMix64) -> Estimate {
        let bvh = &scene.bvh;
        let (mut ray, mut skip) = (*camera_ray, NO_SEGMENT);
        let (mut radiance, mut beta, mut rays) = (Vec3::ZERO, Vec3::ONE, 0u64);
        let mut hit_first = false;
        let mut split = Split::default();
        // Which lights x_1 sees (bit j), and x_1 with the direction the path left it in (for the attribution).
        let (mut first_lit, mut first) = (0u64, (Vec3::ZERO, Vec3::ZERO));
        for depth in 0..self.max_depth {
            rays += 1;
            let Some(hit) = bvh.intersect(&ray, f32::INFINITY, skip) else {
                if depth == 0 || self.environment {
                    radiance += beta * scene.background;
                }
                break;
            };
            hit_first |= depth == 0;
            let p = ray.origin + hit.t * ray.dir;
            let frame = bvh.frame(hit.segment, ray.dir);
            let wo = FiberDir::from_local(frame.to_local(-ray.dir));
            let fiber = self.fiber.at(hit.h, wo);
            for (j, light) in scene.lights.iter().enumerate() {
                let (wi, dist, irradiance) = light_sample(light, p);
                rays += 1;
                if irradiance != Vec3::ZERO && !bvh.occluded(&Ray { origin: p, dir: wi }, dist, hit.segment) {
                    if depth == 0 {
                        first_lit |= 1 << j.min(63);
                    }
                    let c = beta * fiber.f_cos(FiberDir::from_local(frame.to_local(wi))) * irradiance;
                    radiance += c;
                    let lit = first_lit & (1 << j.min(63)) != 0;
                    let light_side = depth > 0 && first.1.dot(light_sample(light, first.0).0) > 0.0;
                    split.add_path(Split::path_term(depth, lit, light_side), depth + 1, light_side, c);
                }
            }
            let s = fiber.sample([rng.f32(), rng.f32(), rng.f32(), rng.f32()]);
            if s.pdf.is_nan() || s.pdf <= 0.0 {
                break;
            }
            beta *= s.f_cos / s.pdf;
            if depth + 1 >= self.rr_depth {
                let q = beta.max_element().min(0.95);
                if rng.f32() >= q {
                    break;
                }
                beta /= q;
            }
            ray = Ray {
                origin: p,
                dir: frame.to_world(s.wi.to_local()).normalize(),
            };
            if depth == 0 {
                first = (p, ray.dir);
            }
            skip = hit.segment;
        }
        Estimate {
            radiance,
            hit: hit_first,
            rays,
            split,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sampled throughput f cos/pdf averages (over h) to the directional albedo ∫ S cos θ_i dω_i, taken by
    /// quadrature, and to 1 without absorption (the white furnace of one fibre, which the scene-level furnace
    /// test builds on). 20,000 samples: the mean's own noise is about 0.004.
    #[test]
    fn sampling_throughput_is_the_albedo() {
        use crate::fiber::quadrature::gauss_legendre;
        use std::f32::consts::{FRAC_PI_2, PI, TAU};
        for sigma in [0.0, 0.5] {
            let p = FiberParams {
                model: crate::fiber::FiberModel::Chiang(Default::default()),
                absorption: crate::fiber::Absorption::SigmaA(Vec3::splat(sigma)),
                eta: 1.55,
                d_f: 0.7,
                d_b: 0.7,
            };
            let t = PathTracer::new(&p).unwrap();
            let mut g = SplitMix64::new(3);
            let n = 20_000;
            let wo = FiberDir::new(0.3, 1.0);
            let mean: f32 = (0..n)
                .map(|_| {
                    let h = 2.0 * g.f32() - 1.0;
                    let s = t.fiber.sample(h, wo, [g.f32(), g.f32(), g.f32(), g.f32()]);
                    if s.pdf > 0.0 {
                        (s.f_cos / s.pdf).element_sum() / 3.0
                    } else {
                        0.0
                    }
                })
                .sum::<f32>()
                / n as f32;
            let (gl, n_h, n_phi) = (gauss_legendre(96), 16, 120);
            let mut albedo = 0.0;
            for k in 0..n_h {
                let h = -1.0 + 2.0 * (k as f32 + 0.5) / n_h as f32;
                for node in &gl {
                    let ti = node.x * FRAC_PI_2;
                    for j in 0..n_phi {
                        let wi = FiberDir::new(ti, wo.phi - PI + TAU * (j as f32 + 0.5) / n_phi as f32);
                        let w = node.w * FRAC_PI_2 * (TAU / n_phi as f32) * ti.cos().powi(2) / n_h as f32;
                        albedo += t.fiber.eval_near(h, wi, wo).element_sum() / 3.0 * w;
                    }
                }
            }
            assert!(
                (mean - albedo).abs() < 0.015,
                "σ_a {sigma}: sampled {mean}, quadrature {albedo}"
            );
            if sigma == 0.0 {
                assert!((albedo - 1.0).abs() < 0.01, "lossless albedo {albedo}");
            }
        }
    }
}
