//! Forward light a *lit* fibre gets from the fibres beside it: the term behind `--method dual-lit`, which the
//! dual model leaves out (a lit point receives only direct light and d_b f_back from the hair behind it).
//!
//! Light scattered by a fibre leaves on its specular cone: it keeps its component along the fibre and turns
//! about it by an azimuthal deflection δ from straight on. Where strands run locally parallel, the forward
//! light (|δ| < π/2) that reaches a point x therefore arrives along the light direction ω_i turned about x's
//! tangent u by δ,
//!
//! ```text
//! ω(δ) = (ω_i·u) u + cos δ ω_⊥ + sin δ (u × ω_⊥),    ω_⊥ = ω_i − (ω_i·u) u,
//! ```
//!
//! from whatever fibre lies on that ray. One sample of δ, weighted by how much forward light a fibre sends at
//! that deflection, w(δ) = Σ_p N_p(θ_i, π + δ) / mean_{|δ|<π/2} Σ_p N_p(θ_i, π + δ), and one ray traced along
//! ω(δ) give an unbiased estimate of it: Π_k a_f(θ_k) over the fibres that ray crosses (0 if it crosses none)
//! times the fibre's response to light arriving from ω(δ), f_s with M_p widened by Σ β_f² (the crossings'
//! longitudinal spread) plus its local backscatter d_b f_back^sc. No d_f: d_f stands in for the forward light
//! lost sideways off a straight shadow ray, and here the sideways paths are the ones sampled.
//!
//! A lone fibre at distance ℓ and width w is met by the turned rays over an angle w/ℓ, so it lights x by
//! a_f w/(π ℓ) (uniform N): the fan of its forward light, thinning as 1/ℓ, as it should.

use glam::Vec3;
use std::f32::consts::PI;

use super::shading::{BackscatterNorm, Terms, backscatter};
use super::tables::{DualTables, lerp_theta_phi};
use crate::fiber::cross_section::N_LOBES;
use crate::fiber::frame::FiberAngles;

/// Points of the midpoint rule for the mean of the forward deflection density.
const DEFLECTION_NODES: usize = 32;

/// ω_i turned about unit `tangent` by `delta` radians (the module's ω(δ)); unit when ω_i is.
pub fn turned(wi: Vec3, tangent: Vec3, delta: f32) -> Vec3 {
    let along = tangent * wi.dot(tangent);
    let perp = wi - along;
    along + perp * delta.cos() + tangent.cross(perp) * delta.sin()
}

/// Σ_p N_p(θ, π + δ), summed over channels: how much forward light a fibre sends at deflection δ.
fn forward_density(t: &DualTables, theta: f32, delta: f32) -> f32 {
    (0..N_LOBES)
        .map(|p| lerp_theta_phi(&t.dims, &t.azimuthal[p], theta, PI + delta).element_sum())
        .sum()
}

/// w(δ): the forward deflection density at light inclination `theta`, over its mean on |δ| < π/2 (so a
/// uniform δ weighted by it samples the density). 0 where the fibre sends nothing forward.
pub fn deflection_weight(t: &DualTables, theta: f32, delta: f32) -> f32 {
    let mean = (0..DEFLECTION_NODES)
        .map(|j| forward_density(t, theta, ((j as f32 + 0.5) / DEFLECTION_NODES as f32 - 0.5) * PI))
        .sum::<f32>()
        / DEFLECTION_NODES as f32;
    if mean > 0.0 {
        forward_density(t, theta, delta) / mean
    } else {
        0.0
    }
}

/// The fibre's response (1/sr, RGB) to forward light arriving from the turned direction, `a` the angles of
/// that direction and the view, after crossings with Σ −ln a_f = `neg_ln_af` and Σ β_f² = `sigma_f2`:
/// Π a_f (Σ_p M_p(β_p² + σ_f²) N_p(φ) × cos factor + d_b f_back^sc). Multiply by w(δ), cos θ_i and E.
pub fn neighbour_forward(
    t: &DualTables,
    a: FiberAngles,
    neg_ln_af: Vec3,
    sigma_f2: f32,
    terms: Terms,
    norm: BackscatterNorm,
) -> Vec3 {
    let fiber = &t.fiber;
    let theta_n = fiber.azimuthal_inclination(a);
    let spread: Vec3 = (0..N_LOBES)
        .map(|p| {
            fiber.longitudinal_widened(p, a.theta_i, a.theta_o, sigma_f2)
                * lerp_theta_phi(&t.dims, &t.azimuthal[p], theta_n, a.phi)
        })
        .sum::<Vec3>()
        * fiber.cos_factor(a);
    let back = if terms.local_backscatter {
        t.d_b * backscatter(t, terms, a, sigma_f2, norm)
    } else {
        Vec3::ZERO
    };
    (-neg_ln_af.max(Vec3::ZERO)).exp() * (spread + back)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dual::{TableDims, bake_tables};
    use crate::fiber::FiberParams;

    #[test]
    fn turning_keeps_the_component_along_the_fibre() {
        let (wi, u) = (Vec3::new(0.6, 0.0, 0.8), Vec3::new(0.0, 0.6, 0.8).normalize());
        for delta in [-1.5, -0.4, 0.0, 0.9, 1.5] {
            let w = turned(wi, u, delta);
            assert!((w.length() - 1.0).abs() < 1e-5, "unit at δ = {delta}");
            assert!((w.dot(u) - wi.dot(u)).abs() < 1e-5, "same inclination at δ = {delta}");
            let perp = |v: Vec3| (v - u * v.dot(u)).normalize();
            assert!(
                (perp(w).dot(perp(wi)) - delta.cos()).abs() < 1e-4,
                "turned by δ = {delta}"
            );
        }
    }

    /// w(δ) has unit mean over the forward half circle (it reweights a uniform δ into the fibre's density)
    /// and peaks straight on for a light, low-absorbing fibre, whose forward light is TT.
    #[test]
    fn deflection_weight_is_a_normalised_forward_density() {
        let params = FiberParams {
            absorption: crate::fiber::Absorption::Melanin {
                eumelanin: 0.05,
                pheomelanin: 0.0,
            },
            ..FiberParams::default()
        };
        let t = bake_tables(&params, TableDims::default());
        let n = 2000;
        for theta in [0.0, 0.5, 1.2] {
            let mean = (0..n)
                .map(|j| deflection_weight(&t, theta, ((j as f32 + 0.5) / n as f32 - 0.5) * PI))
                .sum::<f32>()
                / n as f32;
            assert!((mean - 1.0).abs() < 0.01, "mean of w at θ = {theta}: {mean}");
        }
        assert!(deflection_weight(&t, 0.2, 0.0) > 1.5 * deflection_weight(&t, 0.2, 1.4));
    }
}
