//! Forward light along the specular cone: the default model's global term ([`Terms::cone_forward`]), in place
//! of the paper's straight-ray T_f ([`Terms::STRAIGHT`]). The paper gives a lit fibre no forward light at all
//! (only direct light and d_b f_back from the hair behind it), and gives a shadowed one T_f = d_f Π a_f along
//! its straight shadow ray, the full forward light of every fibre it crosses, as if nothing of it spread
//! sideways (d_f standing in for the balance).
//!
//! Light scattered by a fibre leaves on its specular cone: it keeps its component along the fibre and turns
//! about it by an azimuthal deflection δ from straight on. Where strands run locally parallel, the forward
//! light (|δ| < π/2) that reaches a point x therefore last left a fibre k lying along the light direction ω_i
//! turned about x's tangent u by δ,
//!
//! ```text
//! ω(δ) = (ω_i·u) u + cos δ ω_⊥ + sin δ (u × ω_⊥),    ω_⊥ = ω_i − (ω_i·u) u,
//! ```
//!
//! and k is the first fibre on that ray. Weighted by how much forward light arrives at that deflection,
//! w_{n+1}(δ) for the n fibres on k's shadow ray ([`spread_weight`]: one crossing's forward density
//! w_1(δ) = Σ_p N_p(θ_i, π + δ) / mean_{|δ|<π/2} Σ_p N_p(θ_i, π + δ) convolved with itself once per crossing the
//! light made, since the deflections add), the light arriving along ω(δ) is nothing if
//! the ray meets no fibre; otherwise k's forward albedo a_f(θ_k) times the light k receives, dual's own answer
//! for k (1 if k's shadow ray is clear, else T_f along it), times x's response to light from ω(δ): its
//! own N_p at that azimuth (the deflection is integrated here, so no N^G), M_p widened by β_f²(θ_k) plus k's
//! path's Σ β_f². (x's local backscatter stays the shading's s T_f d_b f_back^sc: f_back answers the light
//! flux at x's depth, not the direction it comes from; `dual::shading`.) Offline (`reference --method dual`) one δ and one
//! traced ray per sample and light estimate it without bias; with the hair as a density (the deep opacity
//! maps: [`cone_through_medium`], the real-time renderer's model and `--method dual-maps`) δ is a quadrature
//! and the first fibre a march.
//!
//! A lone fibre at distance ℓ and width w is met over an angle w/ℓ, so it lights x by a_f w/(π ℓ) (uniform N):
//! the fan of its forward light, thinning as 1/ℓ, where the straight ray gives d_f a_f whatever ℓ is.
//!
//! The deflections add, so light that crossed several fibres has partly turned by more than π/2 and reaches
//! x from the far side: k then lies on the far side, on ω(δ) with |δ| > π/2. The traced estimator keeps it
//! there (δ over the whole circle, weighted by w°_{n+1}: [`arrival_weight`]); the maps' quadrature folds it
//! onto the forward half (w_{n+1}, [`spread_weight`]), which lit the far side of side-lit hair 16 % too dark
//! (README, "Accuracy"). The maps' twin of the whole circle is still to come.

use glam::Vec3;
use std::f32::consts::{FRAC_PI_2, PI};

use super::shading::{BackscatterNorm, ShadeTerms, ShadowPath, Terms, received, shade_terms_with, widened_lobes};
use super::tables::{DualTables, lerp_theta, lerp_theta_phi};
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

/// The forward deflection density's mean on |δ| < π/2 at each θ node of the tables (midpoint rule,
/// [`DEFLECTION_NODES`] points; [`DualTables::forward_density_mean`]). The density is linear in θ between
/// nodes, so its mean at any θ is the same interpolation of these.
pub(super) fn forward_density_means(t: &DualTables) -> Vec<Vec3> {
    (0..t.dims.theta)
        .map(|k| {
            let theta = t.dims.theta_at(k);
            let nodes = (0..DEFLECTION_NODES).map(|j| midpoint_deflection(j, DEFLECTION_NODES));
            Vec3::splat(nodes.map(|d| forward_density(t, theta, d)).sum::<f32>() / DEFLECTION_NODES as f32)
        })
        .collect()
}

/// w_1(δ): one crossing's forward deflection density at light inclination `theta`, over its mean on |δ| < π/2
/// (so a uniform δ weighted by it samples the density). 0 where the fibre sends nothing forward.
pub fn deflection_weight(t: &DualTables, theta: f32, delta: f32) -> f32 {
    let mean = lerp_theta(&t.dims, &t.forward_density_mean, theta).x;
    if mean > 0.0 {
        forward_density(t, theta, delta) / mean
    } else {
        0.0
    }
}

/// Crossings up to which [`DualTables::deflection_spread`] holds w_k; more count as this many (by then a blond
/// Chiang fibre's w_k(0) is within 5 % of w_k(80°): `deflection_spread_is_the_convolution_power_of_one_crossing`).
pub const SPREAD_CROSSINGS: usize = 32;
/// Harmonics of the forward deflection density kept for its convolution powers.
const SPREAD_HARMONICS: usize = 64;
/// Midpoints on |δ| < π/2 for the harmonics' quadrature.
const SPREAD_NODES: usize = 256;

/// w_k(δ) and w°_k(δ) for k = 2 … [`SPREAD_CROSSINGS`] on the tables' (θ, φ) grid with φ read as |δ|:
/// [`DualTables::deflection_spread`] and [`DualTables::arrival_spread`]. Forward light that crossed k fibres
/// was deflected at each, and the deflections about locally parallel tangents add, so its arrival azimuth is
/// the sum of k draws of one crossing's forward density p(δ) (normalised on |δ| < π/2): the k-fold circular
/// convolution, whose cosine coefficients are c_m^k with c_m = ∫ p(δ) cos mδ dδ. So
/// p_k(δ) = (1/2π)(1 + 2 Σ_m c_m^k cos mδ). w°_k = 2π p_k over the whole circle (mean 1 there): deflections
/// that add up past ±π/2 bring the light from the far side. w_k = π p_k / ∫_{|δ|<π/2} p_k, with
/// ∫_{|δ|<π/2} cos mδ dδ = 2 sin(mπ/2)/m, folds it onto the forward half circle (held at π/2 beyond), as the
/// deep opacity maps' quadrature takes it.
pub(super) fn deflection_spreads(t: &DualTables) -> (Vec<Vec<Vec3>>, Vec<Vec<Vec3>>) {
    let nodes: Vec<f32> = (0..SPREAD_NODES)
        .map(|j| midpoint_deflection(j, SPREAD_NODES))
        .collect();
    let harmonic_mass: Vec<f32> = (1..=SPREAD_HARMONICS)
        .map(|m| 2.0 * (m as f32 * FRAC_PI_2).sin() / m as f32)
        .collect();
    let harmonics_at = |delta: f32| -> Vec<f32> { (1..=SPREAD_HARMONICS).map(|m| (m as f32 * delta).cos()).collect() };
    let node_cosines: Vec<Vec<f32>> = nodes.iter().map(|&d| harmonics_at(d)).collect();
    let cosines: Vec<Vec<f32>> = (0..t.dims.phi)
        .map(|j| harmonics_at(t.dims.phi_at(j).min(FRAC_PI_2)))
        .collect();
    let whole_circle: Vec<Vec<f32>> = (0..t.dims.phi).map(|j| harmonics_at(t.dims.phi_at(j))).collect();
    let grids = || -> Vec<Vec<Vec3>> {
        (2..=SPREAD_CROSSINGS)
            .map(|_| Vec::with_capacity(t.dims.theta * t.dims.phi))
            .collect()
    };
    let (mut spreads, mut arrivals) = (grids(), grids());
    for node in 0..t.dims.theta {
        let theta = t.dims.theta_at(node);
        let density: Vec<f32> = nodes.iter().map(|&d| forward_density(t, theta, d)).collect();
        let total: f32 = density.iter().sum();
        let first: Vec<f32> = (0..SPREAD_HARMONICS)
            .map(|m| {
                let moment = node_cosines
                    .iter()
                    .zip(&density)
                    .map(|(cos, p)| p * cos[m])
                    .sum::<f32>();
                if total > 0.0 { moment / total } else { 0.0 }
            })
            .collect();
        let mut power = first.clone();
        for (spread, arrival) in spreads.iter_mut().zip(arrivals.iter_mut()) {
            power.iter_mut().zip(&first).for_each(|(c, c1)| *c *= c1);
            let mass = PI + 2.0 * power.iter().zip(&harmonic_mass).map(|(c, h)| c * h).sum::<f32>();
            let density = |cos: &Vec<f32>| 1.0 + 2.0 * power.iter().zip(cos).map(|(c, x)| c * x).sum::<f32>();
            spread.extend(
                cosines
                    .iter()
                    .map(|cos| Vec3::splat((density(cos) * PI / mass).max(0.0))),
            );
            arrival.extend(whole_circle.iter().map(|cos| Vec3::splat(density(cos).max(0.0))));
        }
    }
    (spreads, arrivals)
}

/// w_k(δ) at `crossings` = k (≥ 1, fractional counts interpolated between whole ones, more than
/// [`SPREAD_CROSSINGS`] held there): the forward deflection density of light that crossed k fibres, over its
/// mean on |δ| < π/2 ([`deflection_spreads`]); `single` is w_1 = [`deflection_weight`] at the same θ and δ.
pub fn spread_weight(t: &DualTables, theta: f32, delta: f32, crossings: f32, single: f32) -> f32 {
    between_crossings(crossings, |k| match k {
        1 => single,
        _ => lerp_theta_phi(&t.dims, &t.deflection_spread[k - 2], theta, delta).x,
    })
}

/// w°_k(δ) at `crossings` = k, δ anywhere on the circle: the arrival azimuth density over the whole circle
/// (mean 1 there) of forward light that crossed k fibres ([`deflection_spreads`]), for the traced cone. One
/// crossing's light arrives from the light's side only (2 w_1 there, 0 beyond ±π/2); after many it arrives
/// from every azimuth, about half of it from the far side.
pub fn arrival_weight(t: &DualTables, theta: f32, delta: f32, crossings: f32) -> f32 {
    let delta = crate::fiber::frame::wrap_angle(delta).abs();
    between_crossings(crossings, |k| match k {
        1 if delta < FRAC_PI_2 => 2.0 * deflection_weight(t, theta, delta),
        1 => 0.0,
        _ => lerp_theta_phi(&t.dims, &t.arrival_spread[k - 2], theta, delta).x,
    })
}

/// A table of whole crossing counts `at(k)` (k = 1 … [`SPREAD_CROSSINGS`]) read at a fractional count:
/// linear between whole ones, at least one, held at the last.
fn between_crossings(crossings: f32, at: impl Fn(usize) -> f32) -> f32 {
    let c = crossings.clamp(1.0, SPREAD_CROSSINGS as f32);
    let k = (c.floor() as usize).min(SPREAD_CROSSINGS - 1);
    let f = c - k as f32;
    at(k) * (1.0 - f) + at(k + 1) * f
}

/// A fibre the light crosses (for the cone, the one its forward light last left), at the light's inclination θ_k
/// on it: its forward albedo and longitudinal spread.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Crossing {
    /// a_f(θ_k), RGB.
    pub a_f: Vec3,
    /// β_f²(θ_k), channel mean, radians².
    pub beta_f2: f32,
}

impl Crossing {
    /// The table's values at θ_k.
    pub fn of(t: &DualTables, theta_k: f32) -> Self {
        Self {
            a_f: lerp_theta(&t.dims, &t.a_f, theta_k),
            beta_f2: t.beta_f2_mean(theta_k),
        }
    }
}

/// The fibre's own response (1/sr, RGB) to the forward light of `crossing` arriving from the turned direction
/// (`a`: the angles of that direction and the view), per unit of the light `crossing` received, whose own path
/// spread it by `upstream_sigma_f2` (Σ β_f², radians²): a_f Σ_p M_p(β_p² + σ²) N_p(φ) × cos factor with
/// σ² = β_f²(θ_k) + `upstream_sigma_f2`. (Its local backscatter is the shading's s T_f d_b f_back^sc: f_back
/// answers the flux, not its direction; `dual::shading`.) Multiply by w_{n+1}(δ), cos θ_i and E.
pub fn cone_response(t: &DualTables, a: FiberAngles, crossing: Crossing, upstream_sigma_f2: f32) -> Vec3 {
    let sigma_f2 = crossing.beta_f2 + upstream_sigma_f2.max(0.0);
    crossing.a_f * widened_lobes(t, &t.azimuthal, a, sigma_f2)
}

/// Deflections of the quadrature over δ in [`cone_through_medium`]: the midpoint rule on |δ| < π/2, each
/// point weighted by w_{n+1}(δ).
pub const CONE_DEFLECTIONS: usize = 4;
/// The `k`-th of `n` midpoints on |δ| < π/2, radians (symmetric about 0): the quadrature over deflections.
pub fn midpoint_deflection(k: usize, n: usize) -> f32 {
    ((k as f32 + 0.5) / n as f32 - 0.5) * PI
}

/// The `k`-th deflection of the quadrature in [`cone_through_medium`] (`deflection` in `shaders/hair/cone.wgsl`).
pub fn deflection(k: usize) -> f32 {
    midpoint_deflection(k, CONE_DEFLECTIONS)
}

/// Steps of the march along each turned ray in [`cone_through_medium`], geometric in distance.
pub const CONE_STEPS: usize = 6;

/// Optical depth along a turned ray past which [`cone_through_medium`] stops marching: the ray has met its
/// fibre (e^{−9} ≈ 1.2·10⁻⁴ of its light is left for the steps beyond).
pub const CONE_OPAQUE_DEPTH: f32 = 9.0;

/// The hair around a point as a density, not as fibres (the deep opacity maps): what a turned ray meets there.
pub trait HairMedium {
    /// At `q`, what a turned ray meets over a length `len` of it there ([`MediumAt`]).
    fn at(&self, q: Vec3, len: f32) -> MediumAt;
}

/// The medium at a point of a turned ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MediumAt {
    /// The fibres between the point and the light.
    pub n: f32,
    /// The fibres a ray crosses over the step's length there. With locally parallel strands a turned ray crosses
    /// as many per length as the light's own ray (turning keeps its angle to the strands), so this is the
    /// count's growth over that length along the light.
    pub crossings: f32,
    /// Whether the light reaches the point past the head (which is not hair: it blocks outright).
    pub lit: bool,
}

/// The distances a march along a turned ray covers, scene units: from `first` (past the shaded fibre) to
/// `last` (the hair's extent), in [`CONE_STEPS`] steps of equal ratio.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConeMarch {
    /// Start, > 0.
    pub first: f32,
    /// End, > `first`.
    pub last: f32,
}

/// The forward light along the specular cone at a fibre at `p` (unit `tangent`, unit view `wo`) lit from unit
/// `wi`, with the hair as a density (`medium`): the module's estimator with δ by quadrature and the first fibre
/// met by a march instead of a ray. Along each turned ray the fibre is met between t_j and t_{j+1} with
/// probability e^{−τ_j}(1 − e^{−Δτ_j}) (τ_j the crossings before t_j; the march ends once τ_j reaches
/// [`CONE_OPAQUE_DEPTH`]), weighted by w_{n+1}(δ) for the count n there ([`spread_weight`]), and the light it
/// received is dual's own answer for that count of the fibres between it and the light ([`received`], every
/// fibre at θ_i as the maps' count model takes them; none in the head's shadow), at the texel `coverage` of
/// the shaded fibre's own shadow path (the hair around a point covers its texels alike, and the
/// march then reads no more of the maps than the counts it needs). The fibre's response is taken once per δ, at
/// the met light's mean variance. The fibre's own response (1/sr, RGB; T_f per `terms`); multiply by cos θ_i and E.
pub fn cone_through_medium(
    t: &DualTables,
    (p, tangent, wo): (Vec3, Vec3, Vec3),
    wi: Vec3,
    coverage: f32,
    march: ConeMarch,
    medium: &impl HairMedium,
    terms: Terms,
) -> Vec3 {
    let tangent = tangent.normalize();
    let theta_i = wi.dot(tangent).clamp(-1.0, 1.0).asin();
    let crossing = Crossing::of(t, theta_i);
    let ratio = (march.last / march.first).max(1.0).powf(1.0 / CONE_STEPS as f32);
    let mut own_sum = Vec3::ZERO;
    for k in 0..CONE_DEFLECTIONS {
        let delta = deflection(k);
        let single = deflection_weight(t, theta_i, delta);
        let dir = turned(wi, tangent, delta).normalize();
        let (mut tau, mut light, mut spread, mut near) = (0.0f32, Vec3::ZERO, 0.0, march.first);
        for _ in 0..CONE_STEPS {
            if tau >= CONE_OPAQUE_DEPTH {
                break;
            }
            let far = near * ratio;
            let MediumAt { n, crossings, lit } = medium.at(p + dir * (0.5 * (near + far)), far - near);
            if crossings > 0.0 {
                if lit {
                    let w = spread_weight(t, theta_i, delta, n + 1.0, single);
                    let meet = (-tau).exp() * -(-crossings).exp_m1() * w;
                    let (e, e_spread) = received(t, ShadowPath::Count { n, coverage }, theta_i, terms);
                    (light, spread) = (light + meet * e, spread + meet * e_spread);
                }
                tau += crossings;
            }
            near = far;
        }
        let mean = light.element_sum() / 3.0;
        if mean <= 0.0 {
            continue;
        }
        let a = FiberAngles::from_world(tangent, dir, wo);
        own_sum += cone_response(t, a, crossing, spread / mean) * light / CONE_DEFLECTIONS as f32;
    }
    own_sum
}

/// Dual's F term by term at a fibre at `p` (unit `tangent`, unit view `wo`) lit from unit `wi` through
/// `path`, with `behind` fibres of hair behind it along the light, in the hair `medium`: [`shade_terms_with`],
/// and with [`Terms::along_cone`] the forward light along
/// the cone through the medium ([`cone_through_medium`]). What the real-time renderer shades per light, with
/// the deep opacity maps as the medium (the CPU twin of `shade` plus `cone_light` in `shaders/hair/`).
#[allow(clippy::too_many_arguments)]
pub fn shade_in_medium(
    t: &DualTables,
    (p, tangent, wo): (Vec3, Vec3, Vec3),
    wi: Vec3,
    path: ShadowPath,
    march: ConeMarch,
    medium: &impl HairMedium,
    terms: Terms,
    norm: BackscatterNorm,
    behind: f32,
) -> ShadeTerms {
    let own = shade_terms_with(t, FiberAngles::from_world(tangent, wi, wo), path, terms, norm, behind);
    if !terms.along_cone() {
        return own;
    }
    let light = cone_through_medium(t, (p, tangent, wo), wi, path.coverage(), march, medium, terms);
    own.with_cone_light(path.shadowed(), light)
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

    /// Unspread light of unit field from a lossless crossing is answered by the fibre's own lobe, as direct light.
    #[test]
    fn unspread_cone_light_meets_the_fibres_own_lobe() {
        let t = bake_tables(&FiberParams::default(), TableDims::default());
        let a = FiberAngles {
            theta_i: 0.3,
            theta_o: -0.2,
            phi: 2.5,
        };
        let lossless = Crossing {
            a_f: Vec3::ONE,
            beta_f2: 0.0,
        };
        let own = cone_response(&t, a, lossless, 0.0);
        let direct = t.fiber_eval(a);
        assert!(
            (own - direct).abs().max_element() < 1e-5 * direct.max_element(),
            "{own} vs {direct}"
        );
        let half = Crossing {
            a_f: Vec3::splat(0.5),
            beta_f2: 0.0,
        };
        let own_half = cone_response(&t, a, half, 0.0);
        assert!(
            (own_half - 0.5 * own).abs().max_element() < 1e-6,
            "scales with the crossing's a_f"
        );
    }

    /// A medium of `density` fibres per unit length whose fibres all see the light clear, or all lie in the
    /// head's shadow.
    struct Uniform {
        density: f32,
        lit: bool,
    }

    impl HairMedium for Uniform {
        fn at(&self, _: Vec3, len: f32) -> MediumAt {
            MediumAt {
                n: 0.0,
                crossings: self.density * len,
                lit: self.lit,
            }
        }
    }

    /// The march meets a fibre on a turned ray with the probability the density gives, 1 − e^{−ρ(last − first)}:
    /// an empty medium sends no cone light, and a lit medium's light grows with its density towards the
    /// quadrature of a_f w(δ) × the fibre's own response (every turned ray meeting a lit fibre); fibres in the
    /// head's shadow send none, however dense.
    #[test]
    fn the_march_meets_fibres_as_the_density_says() {
        let t = bake_tables(&FiberParams::default(), TableDims::default());
        let (p, u, wo, wi) = (Vec3::ZERO, Vec3::Y, Vec3::Z, Vec3::new(0.6, 0.3, -0.74).normalize());
        let march = ConeMarch { first: 1e-4, last: 0.1 };
        let light_with =
            |density, lit| cone_through_medium(&t, (p, u, wo), wi, 0.0, march, &Uniform { density, lit }, Terms::DUAL);
        let light = |density| light_with(density, true);
        assert_eq!(light(0.0), Vec3::ZERO, "no hair, no cone light");
        assert_eq!(light_with(30.0, false), Vec3::ZERO, "no light behind the head");
        let theta = wi.dot(u).asin();
        let crossing = Crossing::of(&t, theta);
        let full: Vec3 = (0..CONE_DEFLECTIONS)
            .map(|k| {
                let delta = deflection(k);
                let a = FiberAngles::from_world(u, turned(wi, u, delta), wo);
                cone_response(&t, a, crossing, 0.0) * deflection_weight(&t, theta, delta) / CONE_DEFLECTIONS as f32
            })
            .sum();
        let met = |density: f32| 1.0 - (-density * (march.last - march.first)).exp();
        for density in [5.0, 30.0, 1e4] {
            let got = light(density);
            let want = full * met(density);
            assert!(
                (got - want).abs().max_element() < 1e-4 * want.max_element(),
                "density {density}: {got} vs {want}"
            );
        }
    }

    /// The tables of a light, low-absorbing fibre (eumelanin 0.05), whose forward light is a narrow TT lobe.
    fn light_fibre_tables() -> DualTables {
        let params = FiberParams {
            absorption: crate::fiber::Absorption::Melanin {
                eumelanin: 0.05,
                pheomelanin: 0.0,
            },
            ..FiberParams::default()
        };
        bake_tables(&params, TableDims::default())
    }

    /// w(δ) has unit mean over the forward half circle (it reweights a uniform δ into the fibre's density)
    /// and peaks straight on for a light, low-absorbing fibre, whose forward light is TT.
    #[test]
    fn deflection_weight_is_a_normalised_forward_density() {
        let t = light_fibre_tables();
        let n = 2000;
        for theta in [0.0, 0.5, 1.2] {
            let mean = (0..n)
                .map(|j| deflection_weight(&t, theta, midpoint_deflection(j, n)))
                .sum::<f32>()
                / n as f32;
            assert!((mean - 1.0).abs() < 0.01, "mean of w at θ = {theta}: {mean}");
        }
        assert!(deflection_weight(&t, 0.2, 0.0) > 1.5 * deflection_weight(&t, 0.2, 1.4));
        for k in 0..CONE_DEFLECTIONS / 2 {
            let (a, b) = (deflection(k), deflection(CONE_DEFLECTIONS - 1 - k));
            assert_eq!(a, -b, "the quadrature is symmetric");
            assert!(
                (deflection_weight(&t, 0.2, a) - deflection_weight(&t, 0.2, b)).abs() < 1e-5,
                "w(δ) = w(−δ) at δ = {a}"
            );
        }
    }

    /// w_k is one crossing's forward density convolved with itself k times: w_2 against the convolution done by
    /// quadrature on the circle (each draw restricted to |δ| < π/2), unit mean over the forward half circle for
    /// every k, whole k at whole crossings and in between at fractional ones, flattening as k grows (the light
    /// of dense hair arrives from every forward azimuth: N^G's uniform spread).
    #[test]
    fn deflection_spread_is_the_convolution_power_of_one_crossing() {
        let t = light_fibre_tables();
        let theta = 0.3;
        let w = |delta: f32, crossings: f32| {
            spread_weight(&t, theta, delta, crossings, deflection_weight(&t, theta, delta))
        };
        let n = 720;
        // δ_j = 2πj/n wrapped to (−π, π], so that δ_i − δ_j is δ_{(i − j) mod n}.
        let grid: Vec<f32> = (0..n)
            .map(|j| crate::fiber::frame::wrap_angle(2.0 * PI * j as f32 / n as f32))
            .collect();
        let one: Vec<f32> = grid
            .iter()
            .map(|&d| {
                if d.abs() < FRAC_PI_2 {
                    deflection_weight(&t, theta, d)
                } else {
                    0.0
                }
            })
            .collect();
        let two: Vec<f32> = (0..n)
            .map(|i| (0..n).map(|j| one[j] * one[(i + n - j) % n]).sum::<f32>())
            .collect();
        let forward: Vec<usize> = (0..n).filter(|&i| grid[i].abs() < FRAC_PI_2).collect();
        let mean = forward.iter().map(|&i| two[i]).sum::<f32>() / forward.len() as f32;
        for &i in forward.iter().step_by(40) {
            let (want, got) = (two[i] / mean, w(grid[i], 2.0));
            assert!((got - want).abs() < 0.02, "w_2({}) = {got}, convolved {want}", grid[i]);
        }
        let m = 2000;
        for k in [1.0, 2.0, 3.5, 6.0, SPREAD_CROSSINGS as f32] {
            let mean = (0..m).map(|j| w(midpoint_deflection(j, m), k)).sum::<f32>() / m as f32;
            assert!((mean - 1.0).abs() < 0.01, "mean of w_{k}: {mean}");
        }
        let peak: Vec<f32> = (1..=SPREAD_CROSSINGS)
            .map(|k| w(0.0, k as f32) / w(1.4, k as f32))
            .collect();
        assert!(peak.windows(2).all(|p| p[1] < p[0]), "flattens with k: {peak:?}");
        assert!(
            peak[0] > 1.5 && (peak[SPREAD_CROSSINGS - 1] - 1.0).abs() < 0.05,
            "{peak:?}"
        );
        let (a, b) = (w(0.4, 3.0), w(0.4, 4.0));
        assert!(
            (w(0.4, 3.25) - (0.75 * a + 0.25 * b)).abs() < 1e-6,
            "linear in the crossings between whole ones"
        );
        assert_eq!(w(0.4, 0.3), w(0.4, 1.0), "at least the one crossing");
        assert_eq!(w(0.4, 40.0), w(0.4, SPREAD_CROSSINGS as f32), "held beyond the table");
    }

    /// w°_k is the same convolution power over the whole circle: mean 1 there for every k, the forward half's
    /// w_k times twice that half's share of the light on |δ| < π/2, nothing past ±π/2 after one crossing and
    /// about half the light from the far side after many (where w_k folds it onto the forward half).
    #[test]
    fn arrival_spread_keeps_the_light_deflected_past_the_forward_half() {
        let t = light_fibre_tables();
        let theta = 0.3;
        let m = 2000;
        let whole = |j: usize| 2.0 * midpoint_deflection(j, m);
        let far_share = |k: f32| {
            let far = (0..m)
                .filter(|&j| whole(j).abs() > FRAC_PI_2)
                .map(|j| arrival_weight(&t, theta, whole(j), k))
                .sum::<f32>();
            far / m as f32
        };
        for k in [1.0, 2.0, 3.5, 6.0, SPREAD_CROSSINGS as f32] {
            let mean = (0..m).map(|j| arrival_weight(&t, theta, whole(j), k)).sum::<f32>() / m as f32;
            assert!((mean - 1.0).abs() < 0.01, "mean of w°_{k} over the circle: {mean}");
            let forward = 1.0 - far_share(k);
            for delta in [0.0, 0.5, 1.2] {
                let folded = spread_weight(&t, theta, delta, k, deflection_weight(&t, theta, delta));
                let (got, want) = (arrival_weight(&t, theta, delta, k), 2.0 * forward * folded);
                assert!(
                    (got - want).abs() < 0.02 * want.max(0.1),
                    "w°_{k}({delta}) = {got}, 2 F w = {want}"
                );
            }
        }
        assert_eq!(
            far_share(1.0),
            0.0,
            "one crossing's forward light comes from the light's side"
        );
        let shares: Vec<f32> = (1..=SPREAD_CROSSINGS).map(|k| far_share(k as f32)).collect();
        assert!(
            shares.windows(2).all(|s| s[1] >= s[0] - 1e-4),
            "grows with the crossings: {shares:?}"
        );
        assert!((shares[SPREAD_CROSSINGS - 1] - 0.5).abs() < 0.05, "{shares:?}");
        assert_eq!(
            arrival_weight(&t, theta, 2.5, 8.0),
            arrival_weight(&t, theta, -2.5, 8.0),
            "symmetric"
        );
    }
}
