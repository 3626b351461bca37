//! Forward light along the specular cone: the default model's global term ([`Terms::cone_forward`]), in place
//! of the paper's straight-ray T_f ([`Terms::STRAIGHT`]). The paper gives a lit fibre no forward light at all
//! (only direct light and d_b f_back from the hair behind it), and gives a shadowed one T_f = d_f Π a_f along
//! its straight shadow ray, the full forward light of every fibre it crosses, as if nothing of it spread
//! sideways (d_f standing in for the balance).
//!
//! Light scattered by a fibre leaves on its specular cone: it keeps its component along the fibre and turns
//! about it by an azimuthal deflection δ from straight on. Where strands run locally parallel, the forward
//! light that reaches a point x therefore last left a fibre k lying along the light direction ω_i turned about
//! x's tangent u by δ (|δ| < π/2 after one crossing; after several, anywhere on the circle: below),
//!
//! ```text
//! ω(δ) = (ω_i·u) u + cos δ ω_⊥ + sin δ (u × ω_⊥),    ω_⊥ = ω_i − (ω_i·u) u,
//! ```
//!
//! and k is the first fibre on that ray. Weighted by how much forward light arrives at that deflection,
//! w°_{n+1}(δ) for the n fibres on k's shadow ray ([`arrival_weight`](super::deflection::arrival_weight): one crossing's forward density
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
//! x from the far side: k then lies on the far side, on ω(δ) with |δ| > π/2, so δ runs over the whole circle
//! (w° has unit mean there). Folded onto the forward half instead, that light came from the light's side,
//! where x's lobes answer it differently: the far side of side-lit hair was 16 % too dark (README, "Accuracy").
//! The same far-side rays cross the hair a shadowed fibre's light goes on into, which returns its local
//! backscatter: their counts give its depth ([`ConeLight::behind`]).

use glam::Vec3;
use std::f32::consts::FRAC_PI_2;

use super::deflection::{arrival_weight, midpoint_deflection};
use super::shading::{
    BackscatterNorm, HairBehind, ShadeTerms, ShadowPath, Terms, received, shade_terms_with, widened_lobes,
};
use super::tables::{DualTables, lerp_theta};
use crate::fiber::frame::FiberAngles;

/// ω_i turned about unit `tangent` by `delta` radians (the module's ω(δ)); unit when ω_i is.
pub fn turned(wi: Vec3, tangent: Vec3, delta: f32) -> Vec3 {
    let along = tangent * wi.dot(tangent);
    let perp = wi - along;
    along + perp * delta.cos() + tangent.cross(perp) * delta.sin()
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
/// answers the flux, not its direction; `dual::shading`.) Multiply by w°_{n+1}(δ), cos θ_i and E.
pub fn cone_response(t: &DualTables, a: FiberAngles, crossing: Crossing, upstream_sigma_f2: f32) -> Vec3 {
    let sigma_f2 = crossing.beta_f2 + upstream_sigma_f2.max(0.0);
    crossing.a_f * widened_lobes(t, &t.azimuthal, a, sigma_f2)
}

/// Deflections of the quadrature over δ in [`cone_through_medium`]: the midpoint rule over the whole circle,
/// each point weighted by w°_{n+1}(δ); half of them on the far side (|δ| > π/2).
pub const CONE_DEFLECTIONS: usize = 8;
/// The `k`-th deflection of the quadrature in [`cone_through_medium`], on (−π, π) (`deflection` in
/// `shaders/hair/cone.wgsl`).
pub fn deflection(k: usize) -> f32 {
    2.0 * midpoint_deflection(k, CONE_DEFLECTIONS)
}

/// Steps of the march along each turned ray in [`cone_through_medium`], geometric in distance.
pub const CONE_STEPS: usize = 6;

/// Optical depth along a turned ray on the light's side past which [`cone_through_medium`] stops marching: the
/// ray has met its fibre (e^{−9} ≈ 1.2·10⁻⁴ of its light is left for the steps beyond). A far-side ray marches
/// on, since its whole count is the depth of hair behind the fibre.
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

/// What the march along the cone's turned rays gives at a fibre ([`cone_through_medium`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConeLight {
    /// The fibre's own response to the forward light along the cone (1/sr, RGB; T_f per the terms; multiply
    /// by cos θ_i and E).
    pub own: Vec3,
    /// Along each far-side deflection δ of the quadrature, in order, the fibres the turned ray crosses times
    /// cos(π − |δ|): the depth, in fibres, of the hair behind the fibre that the light it got through hair goes
    /// on into and that returns its local backscatter (a slab facing the light has the same depth along every
    /// slant; a layer the light runs through edge-on gives its depth, not its length).
    pub behind: [f32; CONE_DEFLECTIONS / 2],
}

/// The forward light along the specular cone at a fibre at `p` (unit `tangent`, unit view `wo`) lit from unit
/// `wi`, with the hair as a density (`medium`): the module's estimator with δ by quadrature over the whole
/// circle and the first fibre met by a march instead of a ray. Along each turned ray the fibre is met between
/// t_j and t_{j+1} with probability e^{−τ_j}(1 − e^{−Δτ_j}) (τ_j the crossings before t_j; on the light's side
/// the march ends once τ_j reaches [`CONE_OPAQUE_DEPTH`]), weighted by w°_{n+1}(δ) for the count n there
/// ([`arrival_weight`]), and the light it received is dual's own answer for that count of the fibres between it
/// and the light ([`received`], every fibre at θ_i as the maps' count model takes them; none in the head's
/// shadow), at the texel `coverage` of the shaded fibre's own shadow path (the hair around a point covers its
/// texels alike, and the march then reads no more of the maps than the counts it needs). The fibre's response
/// is taken once per δ, at the met light's mean variance.
pub fn cone_through_medium(
    t: &DualTables,
    (p, tangent, wo): (Vec3, Vec3, Vec3),
    wi: Vec3,
    coverage: f32,
    march: ConeMarch,
    medium: &impl HairMedium,
    terms: Terms,
) -> ConeLight {
    let tangent = tangent.normalize();
    let theta_i = wi.dot(tangent).clamp(-1.0, 1.0).asin();
    let crossing = Crossing::of(t, theta_i);
    let ratio = (march.last / march.first).max(1.0).powf(1.0 / CONE_STEPS as f32);
    let mut out = ConeLight {
        own: Vec3::ZERO,
        behind: [0.0; CONE_DEFLECTIONS / 2],
    };
    let mut far_side = out.behind.iter_mut();
    for k in 0..CONE_DEFLECTIONS {
        let delta = deflection(k);
        let far = delta.abs() > FRAC_PI_2;
        let dir = turned(wi, tangent, delta).normalize();
        let (mut tau, mut light, mut spread, mut near) = (0.0f32, Vec3::ZERO, 0.0, march.first);
        for _ in 0..CONE_STEPS {
            if tau >= CONE_OPAQUE_DEPTH && !far {
                break;
            }
            let end = near * ratio;
            let MediumAt { n, crossings, lit } = medium.at(p + dir * (0.5 * (near + end)), end - near);
            if crossings > 0.0 {
                if lit {
                    let w = arrival_weight(t, theta_i, delta, n + 1.0);
                    let meet = (-tau).exp() * -(-crossings).exp_m1() * w;
                    let (e, e_spread) = received(t, ShadowPath::Count { n, coverage }, theta_i, terms);
                    (light, spread) = (light + meet * e, spread + meet * e_spread);
                }
                tau += crossings;
            }
            near = end;
        }
        if far && let Some(behind) = far_side.next() {
            *behind = -tau * delta.cos();
        }
        let mean = light.element_sum() / 3.0;
        if mean <= 0.0 {
            continue;
        }
        let a = FiberAngles::from_world(tangent, dir, wo);
        out.own += cone_response(t, a, crossing, spread / mean) * light / CONE_DEFLECTIONS as f32;
    }
    out
}

/// Dual's F term by term at a fibre at `p` (unit `tangent`, unit view `wo`) lit from unit `wi` through
/// `path`, with `behind` fibres of hair behind it along the light, in the hair `medium`: [`shade_terms_with`],
/// and with [`Terms::along_cone`] the forward light along the cone through the medium
/// ([`cone_through_medium`]), whose far-side rays give the depth of hair behind for the shadowed share's local
/// backscatter, s T_f d_b f_back^sc averaged over them ([`ConeLight::behind`]; `behind` stays the lit share's).
/// What the real-time renderer shades per light, with the deep opacity maps as the medium (the CPU twin of
/// `shade` plus `cone_light` in `shaders/hair/`).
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
    let a = FiberAngles::from_world(tangent, wi, wo);
    if !terms.along_cone() {
        return shade_terms_with(t, a, path, terms, norm, HairBehind::uniform(&behind));
    }
    let cone = cone_through_medium(t, (p, tangent, wo), wi, path.coverage(), march, medium, terms);
    let behind = HairBehind {
        lit: behind,
        shadowed: &cone.behind,
    };
    shade_terms_with(t, a, path, terms, norm, behind).with_cone_light(path.shadowed(), cone.own)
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
    /// quadrature of a_f w°_1(δ) × the fibre's own response (every turned ray meeting a lit fibre); fibres in the
    /// head's shadow send none, however dense.
    #[test]
    fn the_march_meets_fibres_as_the_density_says() {
        let t = bake_tables(&FiberParams::default(), TableDims::default());
        let (p, u, wo, wi) = (Vec3::ZERO, Vec3::Y, Vec3::Z, Vec3::new(0.6, 0.3, -0.74).normalize());
        let march = ConeMarch { first: 1e-4, last: 0.1 };
        let light_with = |density, lit| {
            cone_through_medium(&t, (p, u, wo), wi, 0.0, march, &Uniform { density, lit }, Terms::DUAL).own
        };
        let light = |density| light_with(density, true);
        assert_eq!(light(0.0), Vec3::ZERO, "no hair, no cone light");
        assert_eq!(light_with(30.0, false), Vec3::ZERO, "no light behind the head");
        let theta = wi.dot(u).asin();
        let crossing = Crossing::of(&t, theta);
        let full: Vec3 = (0..CONE_DEFLECTIONS)
            .map(|k| {
                let delta = deflection(k);
                let a = FiberAngles::from_world(u, turned(wi, u, delta), wo);
                cone_response(&t, a, crossing, 0.0) * arrival_weight(&t, theta, delta, 1.0) / CONE_DEFLECTIONS as f32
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

    /// Hair filling z < 0 beside the shaded fibre (at the origin, tangent x), up to `depth` along the light
    /// (which shines along −y from the light at +y), `density` fibres per unit length.
    struct Layer {
        density: f32,
        face_on: bool,
        depth: f32,
    }

    impl HairMedium for Layer {
        fn at(&self, q: Vec3, len: f32) -> MediumAt {
            // Face on: the slab −depth < y < 0 behind the fibre. Edge on: a thin layer |z| < depth along y.
            let inside = if self.face_on {
                (-self.depth..0.0).contains(&q.y)
            } else {
                q.z.abs() < self.depth && q.y < 0.0
            };
            MediumAt {
                n: 3.0,
                crossings: if inside { self.density * len } else { 0.0 },
                lit: true,
            }
        }
    }

    /// The far-side rays give the depth of the hair behind a fibre: about a face-on slab's depth along every
    /// slant (the march's steps resolve its back face to within a step), and, where the light runs through a
    /// thin layer edge-on, about the layer's depth, not the many fibres along its length.
    #[test]
    fn the_far_side_rays_measure_the_depth_of_the_hair_behind() {
        let t = bake_tables(&FiberParams::default(), TableDims::default());
        let (p, u, wo, wi) = (Vec3::ZERO, Vec3::X, Vec3::Z, Vec3::Y);
        let march = ConeMarch { first: 1e-3, last: 1.0 };
        let behind = |layer: Layer| cone_through_medium(&t, (p, u, wo), wi, 1.0, march, &layer, Terms::DUAL).behind;
        let slab = behind(Layer {
            density: 100.0,
            face_on: true,
            depth: 0.3,
        });
        assert!(
            slab.iter().all(|&m| (20.0..45.0).contains(&m)),
            "slab 30 fibres deep: {slab:?}"
        );
        let edge_on = behind(Layer {
            density: 100.0,
            face_on: false,
            depth: 0.05,
        });
        let mean = edge_on.iter().sum::<f32>() / edge_on.len() as f32;
        eprintln!("hair behind through the medium: slab {slab:?}, edge-on layer {edge_on:?}");
        assert!(
            (2.0..20.0).contains(&mean),
            "edge-on layer 5 fibres deep, 100 long: {edge_on:?}"
        );
    }
}
