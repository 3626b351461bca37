//! `bake_tables`: every precomputed quantity dual scattering needs, per RGB channel over the inclination θ.
//!
//! Conventions (docs/physics.md, item 4): a_f, a_b and the averages are indexed by the light's inclination θ_i;
//! A_b, Δ_b, σ_b² by θ_d; N_p and N^G_p by the model's azimuthal inclination (θ_d Marschner, θ_o Chiang).
//! The same θ axis serves all: θ_k = Θ sin(π u_k / 2) with u_k evenly spaced in [−1, 1] and Θ =
//! [`MAX_INCLINATION`], so nodes crowd towards grazing angles, where η', the chord 1/cos θ_t and hence A_b
//! change fastest (with even spacing the last 2° before grazing interpolated A_b 7.6 % off a 4× finer bake).
//!
//! a_f(θ) = ∫_{|φ|>π/2} S(ω', ω) cos θ' dω' and a_b(θ) the same over |φ| < π/2, ω at inclination θ. For the
//! reciprocal Marschner model this is the forward/backward share of light arriving from ω; for pbrt's Chiang it
//! is the direction that sums to exactly 1 for a lossless fibre (white furnace).

use glam::Vec3;
use std::f32::consts::{FRAC_PI_2, FRAC_PI_6, PI};

use super::series;
use crate::fiber::cross_section::N_LOBES;
use crate::fiber::frame::{FiberAngles, MAX_INCLINATION};
use crate::fiber::quadrature::{Node, gauss_legendre};
use crate::fiber::{Fiber, FiberParams, LobeShape};

/// a_f and a_b are clamped to this before A_b, Δ_b, σ_b: the closed forms diverge as a_f → 1 (docs/physics.md).
pub const MAX_ATTENUATION: f32 = 0.99;
/// |Δ_b| is clamped to 30°: beyond it (a_f ≳ 0.97) a Gaussian in angle means nothing.
pub const MAX_BACKSCATTER_SHIFT: f32 = FRAC_PI_6;
/// σ_b is clamped to 1 rad (as alShaders).
pub const MAX_BACKSCATTER_WIDTH: f32 = 1.0;
/// Gauss–Legendre nodes over a Marschner lobe (in θ_h) for the hemisphere integrals.
const LOBE_NODES: usize = 24;
/// The lobe integral covers ±5 standard deviations (the Gaussian's mass beyond is 6e-7).
const LOBE_SPAN: f32 = 5.0;

/// Table resolution.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TableDims {
    /// Samples over θ ∈ [−89.5°, 89.5°] (≥ 4).
    pub theta: usize,
    /// Samples over φ ∈ [0, π] for N_p and N^G_p (≥ 4).
    pub phi: usize,
    /// Gauss–Legendre nodes over the fibre offset h for the far-field N_p (≥ 4).
    pub h: usize,
}

impl Default for TableDims {
    /// 64 × 64 with 32 h nodes. Against a 4× finer bake (`tests/dual_tables.rs`): table entries within 0.5 %
    /// (Chiang) and 2 % (Marschner) for |θ| ≤ 80°, up to 13 % in the grazing band beyond; shading within 0.2 %.
    fn default() -> Self {
        Self {
            theta: 64,
            phi: 64,
            h: 32,
        }
    }
}

impl TableDims {
    /// θ of node k (radians).
    pub fn theta_at(&self, k: usize) -> f32 {
        let u = -1.0 + 2.0 * k as f32 / (self.theta - 1) as f32;
        MAX_INCLINATION * (FRAC_PI_2 * u).sin()
    }

    /// Fractional node index of θ (inverse of [`TableDims::theta_at`]), clamped to the table.
    pub fn theta_index(&self, theta: f32) -> f32 {
        let u = (theta / MAX_INCLINATION).clamp(-1.0, 1.0).asin() / FRAC_PI_2;
        (0.5 * (u + 1.0) * (self.theta - 1) as f32).clamp(0.0, (self.theta - 1) as f32)
    }

    /// φ of node j.
    pub fn phi_at(&self, j: usize) -> f32 {
        PI * j as f32 / (self.phi - 1) as f32
    }
}

/// Everything the dual-scattering shading looks up, RGB per entry.
#[derive(Clone, Debug)]
pub struct DualTables {
    /// Resolution.
    pub dims: TableDims,
    /// The fibre the tables were baked from (its lobes give the direct term exactly).
    pub fiber: Fiber,
    /// Density factors d_f, d_b.
    pub d_f: f32,
    /// See `d_f`.
    pub d_b: f32,
    /// Forward attenuation a_f(θ).
    pub a_f: Vec<Vec3>,
    /// Backward attenuation a_b(θ).
    pub a_b: Vec<Vec3>,
    /// Forward transmittance per fibre crossed over all orders (`series::medium_forward`): the factor the
    /// default T_f takes per crossing ([`DualTables::path_forward`]).
    pub a_f_all_orders: Vec<Vec3>,
    /// Forward shift ᾱ_f(θ), radians (lobe-energy-weighted α_p).
    pub alpha_f: Vec<Vec3>,
    /// Backward shift ᾱ_b(θ), radians.
    pub alpha_b: Vec<Vec3>,
    /// Forward variance β̄_f²(θ), radians² (lobe-energy-weighted β_p²).
    pub beta_f2: Vec<Vec3>,
    /// Backward variance β̄_b²(θ), radians².
    pub beta_b2: Vec<Vec3>,
    /// Ā_b = A_1 + A_3 (the paper), clamped to [0, 1].
    pub a_b_paper: Vec<Vec3>,
    /// Ā_b over all orders in a random hair volume (`series::medium_all_orders`), clamped to [0, 1]: the default.
    pub a_b_all_orders: Vec<Vec3>,
    /// Δ̄_b(θ), radians, clamped to ±[`MAX_BACKSCATTER_SHIFT`].
    pub delta_b: Vec<Vec3>,
    /// σ̄_b²(θ), radians², σ_b clamped to [`MAX_BACKSCATTER_WIDTH`].
    pub sigma_b2: Vec<Vec3>,
    /// N_p(θ, φ) per lobe, index `theta * dims.phi + phi`, 1/radian.
    pub azimuthal: [Vec<Vec3>; N_LOBES],
    /// N^G_p(θ, Δφ) = (1/π)∫_{Δφ−π/2}^{Δφ+π/2} N_p(θ, ψ) dψ: N_p seen through the isotropic forward spread.
    pub azimuthal_global: [Vec<Vec3>; N_LOBES],
    /// Per θ, the mean over |δ| < π/2 of the forward deflection density Σ_p N_p(θ, π + δ) (channels summed,
    /// splatted over RGB): the normaliser of the cone's w_1(δ) ([`super::deflection::deflection_weight`]).
    pub forward_density_mean: Vec<Vec3>,
    /// w°_k(θ, |δ|) for k = 2 … [`super::deflection::SPREAD_CROSSINGS`] crossings, each on the (θ, φ) grid with
    /// φ read as |δ| ∈ [0, π] (splatted over RGB): the arrival azimuth density over the whole circle, mean 1
    /// there, of forward light that crossed k fibres ([`super::deflection::arrival_weight`]).
    pub arrival_spread: Vec<Vec<Vec3>>,
    /// Q(M)/R_∞ per depth of [`super::intercept::INTERCEPT_DEPTHS`], each over θ_i: the share of the hair's
    /// backscatter a lit fibre with M fibres behind it intercepts, against the semi-infinite A_b
    /// ([`super::intercept`]).
    pub intercept: Vec<Vec<Vec3>>,
}

/// One channel's inputs to the backscatter closed forms (a_f, a_b clamped to [`MAX_ATTENUATION`]).
struct Channel {
    af: f64,
    ab: f64,
    alpha_f: f64,
    alpha_b: f64,
    beta_f2: f64,
    beta_b2: f64,
}

/// Weighted average Σ w_p x_p / Σ w_p per channel; the plain mean where the weights vanish.
fn weighted(weights: &[Vec3; N_LOBES], values: impl Fn(usize) -> f32) -> Vec3 {
    let (mut num, mut den, mut mean) = (Vec3::ZERO, Vec3::ZERO, 0.0);
    for (p, w) in weights.iter().enumerate() {
        num += *w * values(p);
        den += *w;
        mean += values(p) / N_LOBES as f32;
    }
    Vec3::select(
        den.cmpgt(Vec3::splat(1e-12)),
        num / den.max(Vec3::splat(1e-12)),
        Vec3::splat(mean),
    )
}

/// Linear interpolation in a table over the θ axis.
pub fn lerp_theta(dims: &TableDims, values: &[Vec3], theta: f32) -> Vec3 {
    let t = dims.theta_index(theta);
    let k = (t.floor() as usize).min(dims.theta - 2);
    let f = t - k as f32;
    values[k] * (1.0 - f) + values[k + 1] * f
}

impl DualTables {
    /// The fibre's own S(ω_i, ω_o), RGB, 1/sr, with N_p from the tables: dual's direct term, and the fibre the
    /// path tracer scatters from for Marschner.
    pub fn fiber_eval(&self, a: FiberAngles) -> Vec3 {
        self.fiber.eval_with(a, |p, theta, phi| {
            lerp_theta_phi(&self.dims, &self.azimuthal[p], theta, phi)
        })
    }

    /// The factor per fibre crossed that T_f multiplies along a shadow path, per θ: over all orders
    /// ([`DualTables::a_f_all_orders`], with `all_orders`, the default) or the paper's a_f (forward at every fibre).
    pub fn path_forward(&self, all_orders: bool) -> &[Vec3] {
        if all_orders { &self.a_f_all_orders } else { &self.a_f }
    }

    /// β̄_f²(θ) averaged over the channels, radians²: the variance one crossing adds to the light's σ_f²
    /// (`ROW_BETA_F_SQ` on the GPU, packed already averaged).
    pub fn beta_f2_mean(&self, theta: f32) -> f32 {
        lerp_theta(&self.dims, &self.beta_f2, theta).element_sum() / 3.0
    }
}

/// Bilinear interpolation in a (θ, φ ∈ [0, π]) table; φ is folded by symmetry.
pub fn lerp_theta_phi(dims: &TableDims, values: &[Vec3], theta: f32, phi: f32) -> Vec3 {
    let u = (crate::fiber::frame::wrap_angle(phi).abs() / PI * (dims.phi - 1) as f32).clamp(0.0, (dims.phi - 1) as f32);
    let j = (u.floor() as usize).min(dims.phi - 2);
    let g = u - j as f32;
    let row = |k: usize| values[k * dims.phi + j] * (1.0 - g) + values[k * dims.phi + j + 1] * g;
    let t = dims.theta_index(theta);
    let k = (t.floor() as usize).min(dims.theta - 2);
    let f = t - k as f32;
    row(k) * (1.0 - f) + row(k + 1) * f
}

/// Far-field N_p on the (θ, φ) grid; θ nodes are symmetric and N_p depends on cos θ only, so half is mirrored.
fn bake_azimuthal(fiber: &Fiber, dims: &TableDims) -> [Vec<Vec3>; N_LOBES] {
    let phis: Vec<f32> = (0..dims.phi).map(|j| dims.phi_at(j)).collect();
    let h = gauss_legendre(dims.h);
    let mut out: [Vec<Vec3>; N_LOBES] = std::array::from_fn(|_| vec![Vec3::ZERO; dims.theta * dims.phi]);
    for k in dims.theta / 2..dims.theta {
        let rows = fiber.azimuthal(dims.theta_at(k), &phis, &h);
        let mirror = dims.theta - 1 - k;
        for p in 0..N_LOBES {
            out[p][k * dims.phi..(k + 1) * dims.phi].copy_from_slice(&rows[p]);
            out[p][mirror * dims.phi..(mirror + 1) * dims.phi].copy_from_slice(&rows[p]);
        }
    }
    out
}

/// Cumulative ∫_0^φ N dφ on one table row (trapezoid), for the hemisphere and N^G integrals.
fn cumulative(row: &[Vec3], dphi: f32) -> Vec<Vec3> {
    let mut c = Vec::with_capacity(row.len());
    let mut acc = Vec3::ZERO;
    c.push(acc);
    for w in row.windows(2) {
        acc += 0.5 * (w[0] + w[1]) * dphi;
        c.push(acc);
    }
    c
}

/// ∫_{−∞}^{t} N over the real line from a row's cumulative integral (N even and 2π-periodic), up to a constant.
fn antiderivative(cum: &[Vec3], dphi: f32, t: f32) -> Vec3 {
    let period = 2.0 * cum[cum.len() - 1];
    let turns = ((t + PI) / (2.0 * PI)).floor();
    let r = t - turns * 2.0 * PI; // in [−π, π)
    let u = (r.abs() / dphi).min((cum.len() - 1) as f32);
    let j = (u.floor() as usize).min(cum.len() - 2);
    let c = cum[j].lerp(cum[j + 1], u - j as f32);
    period * turns + c * r.signum()
}

/// Where each lobe's longitudinal weight lies, for the hemisphere integrals at view inclination `theta_o`:
/// (azimuthal inclination, weight) pairs with Σ weight·N_p^front = lobe p's share of a_f.
fn longitudinal_nodes(fiber: &Fiber, p: usize, theta_o: f32, gauss: &[Node]) -> Vec<(f32, f32)> {
    match fiber {
        // ∫ M_p cos θ_i dθ_i = 1 exactly and N_p is taken at θ_o.
        Fiber::Chiang(_) => vec![(theta_o, 1.0)],
        // ∫ ½g(θ_h − α_p) N_p(θ_d) cos²θ_i / cos²θ_d dθ_i with θ_h = α_p + β_p t: ½g dθ_i = φ(t) dt. The t range is
        // cut where θ_i leaves [−π/2, π/2] and the Gauss rule is laid on what is left, so the integral is smooth
        // in θ_o (nodes do not drop out one by one as the lobe slides past ±90°).
        Fiber::Marschner(m) => {
            let LobeShape { alpha, beta2 } = m.lobes[p];
            let beta = beta2.sqrt();
            let t_of = |theta_i: f32| (0.5 * (theta_i + theta_o) - alpha) / beta;
            let (lo, hi) = (t_of(-FRAC_PI_2).max(-LOBE_SPAN), t_of(FRAC_PI_2).min(LOBE_SPAN));
            if hi <= lo {
                return Vec::new();
            }
            let normal = |t: f32| (-0.5 * t * t).exp() / (2.0 * PI).sqrt();
            gauss
                .iter()
                .map(|n| {
                    let t = lo + (hi - lo) * 0.5 * (n.x + 1.0);
                    let theta_i = 2.0 * (alpha + beta * t) - theta_o;
                    let theta_d = 0.5 * (theta_o - theta_i);
                    let w = 0.5 * (hi - lo) * n.w * normal(t);
                    (theta_d, w * theta_i.cos().powi(2) / theta_d.cos().powi(2))
                })
                .collect()
        }
    }
}

/// Bakes all tables for a fibre (validate the parameters first). Cost: O(θ·φ·h) for N_p, the rest O(θ·φ).
pub fn bake_tables(params: &FiberParams, dims: TableDims) -> DualTables {
    assert!(
        dims.theta >= 4 && dims.phi >= 4 && dims.h >= 4,
        "table dims must be ≥ 4: {dims:?}"
    );
    let fiber = Fiber::new(params);
    let azimuthal = bake_azimuthal(&fiber, &dims);
    let dphi = PI / (dims.phi - 1) as f32;
    let half = (dims.phi - 1) as f32 / 2.0;
    let n = dims.theta;
    // Per θ row and lobe: the cumulative integral, its back half ∫_{|φ|<π/2} and front half.
    let mut cums: [Vec<Vec<Vec3>>; N_LOBES] = Default::default();
    let mut back_share: [Vec<Vec3>; N_LOBES] = Default::default();
    let mut front_share: [Vec<Vec3>; N_LOBES] = Default::default();
    for p in 0..N_LOBES {
        for k in 0..n {
            let cum = cumulative(&azimuthal[p][k * dims.phi..(k + 1) * dims.phi], dphi);
            let j = half.floor() as usize;
            let mid = cum[j].lerp(cum[(j + 1).min(dims.phi - 1)], half - j as f32);
            back_share[p].push(2.0 * mid);
            front_share[p].push(2.0 * (cum[dims.phi - 1] - mid));
            cums[p].push(cum);
        }
    }
    let shapes = fiber.lobe_shapes();
    let gauss = gauss_legendre(LOBE_NODES);
    let mut t = DualTables {
        dims,
        fiber: fiber.clone(),
        d_f: params.d_f,
        d_b: params.d_b,
        a_f: Vec::with_capacity(n),
        a_b: Vec::with_capacity(n),
        alpha_f: Vec::with_capacity(n),
        alpha_b: Vec::with_capacity(n),
        beta_f2: Vec::with_capacity(n),
        beta_b2: Vec::with_capacity(n),
        a_b_paper: Vec::with_capacity(n),
        a_b_all_orders: Vec::with_capacity(n),
        a_f_all_orders: Vec::with_capacity(n),
        delta_b: Vec::with_capacity(n),
        sigma_b2: Vec::with_capacity(n),
        azimuthal_global: std::array::from_fn(|_| Vec::with_capacity(n * dims.phi)),
        azimuthal: [Vec::new(), Vec::new(), Vec::new(), Vec::new()],
        forward_density_mean: Vec::new(),
        arrival_spread: Vec::new(),
        intercept: super::intercept::bake_intercept(&dims, &azimuthal),
    };
    for k in 0..n {
        let theta = dims.theta_at(k);
        let mut wf = [Vec3::ZERO; N_LOBES];
        let mut wb = [Vec3::ZERO; N_LOBES];
        for p in 0..N_LOBES {
            for (theta_n, w) in longitudinal_nodes(&fiber, p, theta, &gauss) {
                wf[p] += w * lerp_theta(&dims, &front_share[p], theta_n);
                wb[p] += w * lerp_theta(&dims, &back_share[p], theta_n);
            }
        }
        let (af, ab): (Vec3, Vec3) = (wf.iter().sum(), wb.iter().sum());
        // Energy bound: Marschner's lobes are not normalised near grazing (a_b reaches 1.007 at 89.5° for the
        // paper's lightest σ_a); where a_f + a_b > 1 both are scaled down so no fibre returns more than it gets.
        let excess = (af + ab).max(Vec3::ONE);
        let (af, ab) = (af / excess, ab / excess);
        t.a_f.push(af);
        t.a_b.push(ab);
        t.alpha_f.push(weighted(&wf, |p| shapes[p].alpha));
        t.alpha_b.push(weighted(&wb, |p| shapes[p].alpha));
        t.beta_f2.push(weighted(&wf, |p| shapes[p].beta2));
        t.beta_b2.push(weighted(&wb, |p| shapes[p].beta2));
    }
    // Backscatter quantities at θ (used at θ_d), channel by channel in f64.
    let d_b = params.d_b as f64;
    let max_shift = MAX_BACKSCATTER_SHIFT as f64;
    for k in 0..n {
        let per_channel = |f: &dyn Fn(&Channel) -> f64| {
            Vec3::from_array(std::array::from_fn(|c| {
                f(&Channel {
                    af: t.a_f[k][c].min(MAX_ATTENUATION) as f64,
                    ab: t.a_b[k][c].min(MAX_ATTENUATION) as f64,
                    alpha_f: t.alpha_f[k][c] as f64,
                    alpha_b: t.alpha_b[k][c] as f64,
                    beta_f2: t.beta_f2[k][c] as f64,
                    beta_b2: t.beta_b2[k][c] as f64,
                }) as f32
            }))
        };
        t.a_b_paper.push(per_channel(&|c| {
            (series::a1(c.af, c.ab) + series::a3(c.af, c.ab)).clamp(0.0, 1.0)
        }));
        t.a_b_all_orders
            .push(per_channel(&|c| series::medium_all_orders(c.af, c.ab)));
        // Unclamped: medium_forward has no pole at a_f = 1, and the clamp would put a′_f below a_f there.
        t.a_f_all_orders.push(Vec3::from_array(std::array::from_fn(|c| {
            series::medium_forward(t.a_f[k][c] as f64, t.a_b[k][c] as f64) as f32
        })));
        t.delta_b.push(per_channel(&|c| {
            series::shift_paper(c.af, c.ab, c.alpha_f, c.alpha_b).clamp(-max_shift, max_shift)
        }));
        t.sigma_b2.push(per_channel(&|c| {
            series::spread_paper(c.af, c.ab, c.beta_f2, c.beta_b2, d_b)
                .clamp(1e-4, MAX_BACKSCATTER_WIDTH as f64)
                .powi(2)
        }));
    }
    // N^G_p(θ, Δφ): the mean of N_p over the half circle centred on the light's azimuth. Forward-scattered light
    // keeps travelling away from the light, so at the shaded point it arrives from the light's side: its ω_i
    // (which points back along it) lies within π/2 of the light's azimuth φ_d, and N_p is taken at
    // φ_i − φ_o = (φ_i − φ_d) + Δφ, with Δφ = φ_d − φ_o the light–view azimuth the table is looked up at.
    for (global, cums) in t.azimuthal_global.iter_mut().zip(&cums) {
        for cum in cums {
            for j in 0..dims.phi {
                let delta = dims.phi_at(j);
                let lo = antiderivative(cum, dphi, delta - FRAC_PI_2);
                let hi = antiderivative(cum, dphi, delta + FRAC_PI_2);
                global.push((hi - lo) / PI);
            }
        }
    }
    t.azimuthal = azimuthal;
    t.forward_density_mean = super::deflection::forward_density_means(&t);
    t.arrival_spread = super::deflection::arrival_spreads(&t);
    t
}
