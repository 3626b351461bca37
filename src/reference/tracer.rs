//! The ground truth: a unidirectional path tracer through every fibre.
//!
//! At each hit the fibre's BCSDF ([`TracedFiber`]: Chiang's near field at the hit's own offset h, or Marschner's
//! far field): next-event estimation towards every light with a shadow ray (fibres are opaque to it: light
//! reaches a point through other fibres only by being path-traced through them), then a new direction
//! importance-sampled from the fibre (throughput × f cos θ / pdf), so that
//! `L = Σ_bounces β (Σ_lights S cos θ_i E V + [escaped] L_background)`.
//! Russian roulette starts after `rr_depth` bounces (default 32: light hair loses little per bounce) with
//! survival q = min(max channel of β, 0.95) and β /= q, which keeps the estimator unbiased; `max_depth`
//! (default 100 000) is only a guard against a stuck path and is never reached in practice.
//! Marschner's lobes are not energy-normalised (a lossless fibre seen from θ_o = 17° keeps 0.98 of the light),
//! so its furnace is a little dark (0.92, `tests/reference.rs`); its sampling is a proposal (`traced_fiber`).

use glam::Vec3;

use super::attribution::Split;
use super::bvh::{NO_SEGMENT, Ray};
use super::traced_fiber::TracedFiber;
use super::{Estimate, Integrator, ReferenceScene, Surface, light_sample};
use crate::fiber::FiberParams;
use crate::fiber::frame::FiberDir;
use crate::strands::groom::SplitMix64;

/// The path tracer's settings and its fibre (builder style).
#[derive(Clone, Debug)]
pub struct PathTracer {
    fiber: TracedFiber,
    rr_depth: u32,
    max_depth: u32,
    environment: bool,
}

impl PathTracer {
    /// A tracer for the given fibre: roulette after 32 bounces, background lighting the hair.
    pub fn new(params: &FiberParams) -> Self {
        Self {
            fiber: TracedFiber::new(params),
            rr_depth: 32,
            max_depth: 100_000,
            environment: true,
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
            let hit = match scene.intersect(&ray, f32::INFINITY, skip) {
                Some(Surface::Fibre(hit)) => hit,
                // The head absorbs what reaches it; seen from the camera it is lit skin.
                met @ Some(Surface::Head { .. }) => {
                    if depth == 0 {
                        radiance += scene.seen_without_hair(met);
                    }
                    break;
                }
                None => {
                    if depth == 0 || self.environment {
                        radiance += beta * scene.background;
                    }
                    break;
                }
            };
            hit_first |= depth == 0;
            let p = ray.origin + hit.t * ray.dir;
            let frame = bvh.frame(hit.segment, ray.dir);
            let wo = FiberDir::from_local(frame.to_local(-ray.dir));
            let fiber = self.fiber.at(hit.h, wo);
            for (j, light) in scene.lights.iter().enumerate() {
                let (wi, dist, irradiance) = light_sample(light, p);
                rays += 1;
                if irradiance != Vec3::ZERO && !scene.occluded(&Ray { origin: p, dir: wi }, dist, hit.segment) {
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
    use crate::fiber::quadrature::gauss_legendre;
    use crate::fiber::{Absorption, FiberModel};
    use std::f32::consts::{FRAC_PI_2, PI, TAU};

    /// The directional albedo ∫ S cos θ_i dω_i seen from `wo`, averaged over h: sampled (mean f cos/pdf over
    /// `n` samples) and by quadrature (16 offsets × 96 Gauss–Legendre inclinations × 120 azimuths).
    fn albedo(fiber: &TracedFiber, wo: FiberDir, n: usize) -> (f32, f32) {
        let mut g = SplitMix64::new(3);
        let sampled = (0..n)
            .map(|_| {
                let h = 2.0 * g.f32() - 1.0;
                let s = fiber.at(h, wo).sample([g.f32(), g.f32(), g.f32(), g.f32()]);
                if s.pdf > 0.0 {
                    (s.f_cos / s.pdf).element_sum() / 3.0
                } else {
                    0.0
                }
            })
            .sum::<f32>()
            / n as f32;
        let (gl, n_h, n_phi) = (gauss_legendre(96), 16, 120);
        let mut quadrature = 0.0;
        for k in 0..n_h {
            let at = fiber.at(-1.0 + 2.0 * (k as f32 + 0.5) / n_h as f32, wo);
            for node in &gl {
                let ti = node.x * FRAC_PI_2;
                for j in 0..n_phi {
                    let wi = FiberDir::new(ti, wo.phi - PI + TAU * (j as f32 + 0.5) / n_phi as f32);
                    let w = node.w * FRAC_PI_2 * (TAU / n_phi as f32) * ti.cos() / n_h as f32;
                    quadrature += at.f_cos(wi).element_sum() / 3.0 * w;
                }
            }
        }
        (sampled, quadrature)
    }

    fn params(model: FiberModel, sigma: f32) -> FiberParams {
        FiberParams {
            model,
            absorption: Absorption::SigmaA(Vec3::splat(sigma)),
            ..FiberParams::default()
        }
    }

    /// The sampled throughput f cos/pdf averages (over h) to the directional albedo taken by quadrature, for
    /// both models: Chiang's exact sampling and Marschner's proposal. Without absorption Chiang's albedo is 1
    /// (the white furnace of one fibre, which the scene-level furnace test builds on). 20,000 samples: the
    /// mean's own noise is about 0.004 (Chiang) and 0.002 (Marschner).
    #[test]
    fn sampling_throughput_is_the_albedo() {
        let wo = FiberDir::new(0.3, 1.0);
        for sigma in [0.0, 0.5] {
            let chiang = TracedFiber::new(&params(FiberModel::Chiang(Default::default()), sigma));
            let (sampled, quadrature) = albedo(&chiang, wo, 20_000);
            assert!(
                (sampled - quadrature).abs() < 0.015,
                "Chiang σ_a {sigma}: sampled {sampled}, quadrature {quadrature}"
            );
            if sigma == 0.0 {
                assert!((quadrature - 1.0).abs() < 0.01, "lossless albedo {quadrature}");
            }
            let marschner = TracedFiber::new(&params(FiberParams::default().model, sigma));
            let (sampled, quadrature) = albedo(&marschner, wo, 20_000);
            // Measured within 0.003 (weights stay under 2 with the eight-offset proposal).
            assert!(
                (sampled - quadrature).abs() < 0.01,
                "Marschner σ_a {sigma}: sampled {sampled}, quadrature {quadrature}"
            );
        }
    }
}
