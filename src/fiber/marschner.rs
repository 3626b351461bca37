//! Marschner, Jensen, Cammarano, Worley, Hanrahan 2003: the fibre model of the dual-scattering paper.
//!
//! S(ω_i, ω_o) = Σ_{p=R,TT,TRT} M_p(θ_h) N_p(θ_d, φ) / cos²θ_d, with M_p = ½ g(θ_h − α_p, β_p²): a Gaussian
//! of unit area over θ_i (θ_h = (θ_i + θ_o)/2, so dθ_i = 2 dθ_h). The printed M_p = g(θ_h − α_p) has unit area in
//! θ_h, i.e. twice the energy a fibre receives: a lossless fibre would then send a_f + a_b ≈ 2, and the paper's
//! own blond σ_a gives a_f ≈ 1.2, which no backscatter series can take. With the ½ it is still not exactly
//! energy-normalised (the cos²θ_i/cos²θ_d factor and the clipped tails at ±90°), as the paper's model is not. N_p is evaluated at θ_d (η' = Bravais index of
//! θ_d), with Fresnel and absorption from `CrossSection` (chord 2cos γ_t / cos θ_t, σ_a per unit radius).
//!
//! Caustics, simplified: N_p is the exact far-field integral ½∫ A_p(h) D(φ − Φ_p(h)) dh with D a Gaussian of
//! width `azimuthal_width_deg`. With D a delta this is Marschner's root sum Σ A/|2 dΦ/dh|, which is infinite at
//! the TRT caustic; the Gaussian smooths it to a finite glint instead of the paper's k_G/w_c/Δh_M fudge.
//! The cross-section is circular (eccentricity 1). S is symmetric in ω_i ↔ ω_o (θ_h, |θ_d| and |φ| are).

use glam::Vec3;

use super::LobeShape;
use super::cross_section::{AzimuthalKernel, N_LOBES};
use super::params::MarschnerLobes;

/// A Marschner fibre with its lobe shapes resolved (TT/TRT derived from R unless overridden).
#[derive(Clone, Debug)]
pub struct Marschner {
    /// Absorption per unit radius, RGB.
    pub sigma_a: Vec3,
    /// Index of refraction.
    pub eta: f32,
    /// Shifts α_p and variances β_p² of R, TT, TRT (radians, radians²); the residual lobe is empty.
    pub lobes: [LobeShape; N_LOBES],
    /// Azimuthal smoothing width, radians.
    pub azimuthal_width: f32,
}

/// Unit-area Gaussian g(x, σ²).
pub fn gaussian(x: f32, variance: f32) -> f32 {
    (-0.5 * x * x / variance).exp() / (std::f32::consts::TAU * variance).sqrt()
}

impl Marschner {
    /// Resolves the Marschner relations α_TT = −α_R/2, α_TRT = −3α_R/2, β_TT = β_R/2, β_TRT = 2β_R.
    pub fn new(m: &MarschnerLobes, sigma_a: Vec3, eta: f32) -> Self {
        let a_r = m.alpha_r_deg;
        let b_r = m.beta_r_deg;
        let alpha = [
            a_r,
            m.alpha_tt_deg.unwrap_or(-0.5 * a_r),
            m.alpha_trt_deg.unwrap_or(-1.5 * a_r),
        ];
        let beta = [
            b_r,
            m.beta_tt_deg.unwrap_or(0.5 * b_r),
            m.beta_trt_deg.unwrap_or(2.0 * b_r),
        ];
        let lobes = std::array::from_fn(|p| {
            if p < 3 {
                LobeShape {
                    alpha: alpha[p].to_radians(),
                    beta2: beta[p].to_radians().powi(2),
                }
            } else {
                LobeShape {
                    alpha: 0.0,
                    beta2: beta[2].to_radians().powi(2),
                }
            }
        });
        Self {
            sigma_a,
            eta,
            lobes,
            azimuthal_width: m.azimuthal_width_deg.to_radians(),
        }
    }

    /// The azimuthal kernel (wrapped Gaussian).
    pub fn kernel(&self) -> AzimuthalKernel {
        AzimuthalKernel::Gaussian {
            w: self.azimuthal_width,
        }
    }

    /// M_p(θ_h) = ½ g(θ_h − α_p, β_p²), 1/radian (zero for the residual lobe, which Marschner has not).
    pub fn longitudinal(&self, p: usize, theta_i: f32, theta_o: f32) -> f32 {
        self.longitudinal_widened(p, theta_i, theta_o, 0.0)
    }

    /// M_p with `extra` added to its variance β_p² (θ_h convention, radians²): ½g(θ_h − α_p, β_p² + extra).
    pub fn longitudinal_widened(&self, p: usize, theta_i: f32, theta_o: f32, extra: f32) -> f32 {
        if p >= 3 {
            return 0.0;
        }
        let l = self.lobes[p];
        0.5 * gaussian(0.5 * (theta_i + theta_o) - l.alpha, l.beta2 + extra)
    }
}
