//! What happens in the fibre's cross-section, shared by both models: Fresnel, absorption along the
//! refracted chord, the exit azimuth Φ_p(h) and the azimuthal kernels (pbrt-v4 `HairBxDF` conventions).

use glam::Vec3;
use std::f32::consts::{PI, TAU};

use super::frame::wrap_angle;
use super::quadrature::Node;

/// Number of lobes every model exposes: R (p = 0), TT (1), TRT (2) and the residual p ≥ 3 (zero for Marschner).
pub const N_LOBES: usize = 4;

/// Unpolarised Fresnel reflectance of a dielectric interface (pbrt `FrDielectric`), `cos_i` the cosine of
/// incidence, `eta` the relative index; total internal reflection gives 1.
pub fn fresnel(cos_i: f32, eta: f32) -> f32 {
    let (mut c, mut eta) = (cos_i.clamp(-1.0, 1.0), eta);
    if c < 0.0 {
        eta = 1.0 / eta;
        c = -c;
    }
    let sin2_t = (1.0 - c * c) / (eta * eta);
    if sin2_t >= 1.0 {
        return 1.0;
    }
    let cos_t = (1.0 - sin2_t).max(0.0).sqrt();
    let r_parl = (eta * c - cos_t) / (eta * c + cos_t);
    let r_perp = (c - eta * cos_t) / (c + eta * cos_t);
    0.5 * (r_parl * r_parl + r_perp * r_perp)
}

/// A ray entering the fibre at offset h ∈ [−1, 1] with inclination θ: per-lobe attenuation and angles.
#[derive(Clone, Copy, Debug)]
pub struct CrossSection {
    /// A_p for p = 0..3 (the last is the p ≥ 3 geometric series), RGB.
    pub attenuation: [Vec3; N_LOBES],
    /// Incidence angle in the cross-section, γ_o = asin h.
    pub gamma_o: f32,
    /// Refracted angle in the cross-section, γ_t = asin(h/η'), η' = √(η² − sin²θ)/cos θ (Bravais).
    pub gamma_t: f32,
}

impl CrossSection {
    /// A_0 = F, A_1 = (1−F)²T, A_2 = A_1 F T, A_3 = A_2 F T/(1 − F T), with F = Fresnel(cos θ cos γ_o, η) and
    /// T = exp(−σ_a · 2cos γ_t / cos θ_t), sin θ_t = sin θ/η (σ_a per unit radius; pbrt `Ap`).
    pub fn new(theta: f32, h: f32, eta: f32, sigma_a: Vec3) -> Self {
        let (sin_t, cos_t) = theta.sin_cos();
        let h = h.clamp(-1.0, 1.0);
        let gamma_o = h.asin();
        let f = fresnel(cos_t * gamma_o.cos(), eta);
        let sin_theta_t = sin_t / eta;
        let cos_theta_t = (1.0 - sin_theta_t * sin_theta_t).max(1e-8).sqrt();
        let etap = (eta * eta - sin_t * sin_t).max(0.0).sqrt() / cos_t.max(1e-6);
        let sin_gamma_t = (h / etap).clamp(-1.0, 1.0);
        let gamma_t = sin_gamma_t.asin();
        let cos_gamma_t = (1.0 - sin_gamma_t * sin_gamma_t).max(0.0).sqrt();
        let tr = (-sigma_a * (2.0 * cos_gamma_t / cos_theta_t)).exp();
        let a0 = Vec3::splat(f);
        let a1 = (1.0 - f) * (1.0 - f) * tr;
        let a2 = a1 * f * tr;
        let a3 = a2 * f * tr / (Vec3::ONE - f * tr).max(Vec3::splat(1e-6));
        Self {
            attenuation: [a0, a1, a2, a3],
            gamma_o,
            gamma_t,
        }
    }

    /// Exit azimuth of lobe p < 3: Φ_p = 2pγ_t − 2γ_o + pπ.
    pub fn phi(&self, p: usize) -> f32 {
        let p = p as f32;
        2.0 * p * self.gamma_t - 2.0 * self.gamma_o + p * PI
    }
}

/// The azimuthal spread around Φ_p, a density over φ ∈ (−π, π].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AzimuthalKernel {
    /// Logistic of scale s trimmed to (−π, π] (Chiang 2016).
    Logistic {
        /// Scale s, radians.
        s: f32,
    },
    /// Gaussian of standard deviation w wrapped on the circle (the nearest image only; exact to 1e-6 for w < 1).
    Gaussian {
        /// Standard deviation, radians.
        w: f32,
    },
}

fn logistic_cdf(x: f32, s: f32) -> f32 {
    1.0 / (1.0 + (-x / s).exp())
}

impl AzimuthalKernel {
    /// Density at the wrapped offset `x` from the lobe centre, 1/radian.
    pub fn pdf(self, x: f32) -> f32 {
        self.unnormalised(x) * self.normalisation()
    }

    /// 1/∫ over (−π, π] of [`AzimuthalKernel::unnormalised`] (the logistic's trimming; 1/(w√2π) for the Gaussian).
    pub fn normalisation(self) -> f32 {
        match self {
            Self::Logistic { s } => 1.0 / (s * (logistic_cdf(PI, s) - logistic_cdf(-PI, s))),
            Self::Gaussian { w } => 1.0 / (w * TAU.sqrt()),
        }
    }

    /// The kernel's shape at the wrapped offset `x`, without its normalisation (one exp; the Gaussian's
    /// images at ±2π only where they are not negligible, within 6 widths of ±π).
    pub fn unnormalised(self, x: f32) -> f32 {
        let x = wrap_angle(x);
        match self {
            Self::Logistic { s } => {
                let e = (-x.abs() / s).exp();
                e / ((1.0 + e) * (1.0 + e))
            }
            Self::Gaussian { w } => {
                let g = |y: f32| (-0.5 * (y / w) * (y / w)).exp();
                let image = if PI - x.abs() < 6.0 * w { g(TAU - x.abs()) } else { 0.0 };
                g(x) + image
            }
        }
    }

    /// Samples an offset in (−π, π] from u ∈ [0, 1) (logistic only: pbrt `SampleTrimmedLogistic`).
    pub fn sample_logistic(s: f32, u: f32) -> f32 {
        let (a, b) = (logistic_cdf(-PI, s), logistic_cdf(PI, s));
        let y = u * (b - a) + a;
        (-s * (1.0 / y - 1.0).ln()).clamp(-PI, PI)
    }

    /// The same kernel widened to at least `min_width` radians of standard deviation.
    pub fn widened(self, min_width: f32) -> Self {
        // Logistic std = s π/√3.
        match self {
            Self::Logistic { s } => Self::Logistic {
                s: s.max(min_width * 3f32.sqrt() / PI),
            },
            Self::Gaussian { w } => Self::Gaussian { w: w.max(min_width) },
        }
    }
}

/// Far-field azimuthal functions N_p(φ) = ½ ∫_{−1}^{1} A_p(h) D(φ − Φ_p(h)) dh for p = 0..2 and
/// N_3 = ½ ∫ A_3(h) dh / 2π, at inclination `theta`, for every φ in `phis` (Gauss–Legendre over h).
/// Returns `[lobe][phi]`, RGB, 1/radian.
pub fn far_field(
    theta: f32,
    phis: &[f32],
    eta: f32,
    sigma_a: Vec3,
    kernel: AzimuthalKernel,
    h_nodes: &[Node],
) -> [Vec<Vec3>; N_LOBES] {
    let mut out: [Vec<Vec3>; N_LOBES] = std::array::from_fn(|_| vec![Vec3::ZERO; phis.len()]);
    let norm = kernel.normalisation();
    for node in h_nodes {
        let cs = CrossSection::new(theta, node.x, eta, sigma_a);
        let wh = 0.5 * node.w;
        for (p, out) in out.iter_mut().enumerate().take(3) {
            let (a, centre) = (cs.attenuation[p] * (wh * norm), cs.phi(p));
            for (o, &phi) in out.iter_mut().zip(phis) {
                *o += a * kernel.unnormalised(phi - centre);
            }
        }
        let residual = cs.attenuation[3] * wh / TAU;
        out[3].iter_mut().for_each(|o| *o += residual);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fiber::quadrature::gauss_legendre;

    #[test]
    fn fresnel_limits() {
        assert!((fresnel(1.0, 1.55) - 0.0465).abs() < 1e-3);
        assert!((fresnel(0.0, 1.55) - 1.0).abs() < 1e-6);
        // Inside, beyond the critical angle: total internal reflection.
        assert_eq!(fresnel(-0.1, 1.55), 1.0);
    }

    #[test]
    fn lossless_attenuations_sum_to_one() {
        for &(theta, h) in &[(0.0, 0.0), (0.7, 0.5), (-1.2, -0.95), (1.5, 0.99)] {
            let cs = CrossSection::new(theta, h, 1.55, Vec3::ZERO);
            let sum: Vec3 = cs.attenuation.iter().sum();
            assert!((sum - Vec3::ONE).abs().max_element() < 1e-5, "θ {theta} h {h}: {sum}");
        }
    }

    #[test]
    fn kernels_are_normalised() {
        let n = 2000;
        for k in [
            AzimuthalKernel::Logistic { s: 0.1 },
            AzimuthalKernel::Logistic { s: 2.0 },
            AzimuthalKernel::Gaussian { w: 0.05 },
            AzimuthalKernel::Gaussian { w: 1.0 },
        ] {
            let sum: f32 = (0..n)
                .map(|i| k.pdf(-PI + TAU * (i as f32 + 0.5) / n as f32))
                .sum::<f32>()
                * TAU
                / n as f32;
            assert!((sum - 1.0).abs() < 2e-3, "{k:?}: {sum}");
        }
    }

    #[test]
    fn far_field_integrates_to_attenuation() {
        let h = gauss_legendre(64);
        let n = 720;
        let phis: Vec<f32> = (0..n).map(|i| -PI + TAU * (i as f32 + 0.5) / n as f32).collect();
        let nf = far_field(
            0.3,
            &phis,
            1.55,
            Vec3::new(0.2, 0.3, 0.5),
            AzimuthalKernel::Logistic { s: 0.2 },
            &h,
        );
        for (p, nf) in nf.iter().enumerate() {
            let int: Vec3 = nf.iter().sum::<Vec3>() * (TAU / n as f32);
            let expect: Vec3 = h
                .iter()
                .map(|nd| 0.5 * nd.w * CrossSection::new(0.3, nd.x, 1.55, Vec3::new(0.2, 0.3, 0.5)).attenuation[p])
                .sum();
            assert!(
                (int - expect).abs().max_element() < 1e-3 * expect.max_element().max(1e-3),
                "p {p}"
            );
        }
    }
}
