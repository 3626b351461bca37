//! Chiang, Bitterli, Tappan, Burley 2016 (with d'Eon et al. 2011's longitudinal lobe): the energy-conserving
//! fibre of pbrt-v3/v4, Cycles and Mitsuba 3, kept identical to pbrt-v4's `HairBxDF` so that renders can be
//! compared with those renderers. Near field (at offset h), importance sampling, and the lobe shapes.
//!
//! Scattering function (L_o = ∫ S L_i cos θ_i dω_i): S = Σ_p M_p(θ_i, θ_o^p) A_p(θ_o, h) N_p(φ) / cos θ_i,
//! with θ_o^p the view inclination rotated by the scale tilt (−2α, +α, +4α for R, TT, TRT).
//! It conserves energy over ω_i exactly; like pbrt's, it is reciprocal only on the specular cone when α = 0
//! (A_p and the tilt use θ_o).

use glam::Vec3;
use std::f32::consts::{PI, TAU};

use super::LobeShape;
use super::cross_section::{AzimuthalKernel, CrossSection, N_LOBES};
use super::frame::{FiberDir, wrap_angle};
use super::params::ChiangLobes;

/// A Chiang fibre with its derived lobe constants.
#[derive(Clone, Debug)]
pub struct Chiang {
    /// Absorption per unit radius, RGB.
    pub sigma_a: Vec3,
    /// Index of refraction.
    pub eta: f32,
    /// Longitudinal variances v_p (R, TT, TRT, residual): v, v/4, 4v, 4v.
    pub v: [f32; N_LOBES],
    /// Logistic scale s of the azimuthal lobes, radians.
    pub s: f32,
    /// Scale tilt α, radians.
    pub alpha: f32,
}

/// One importance-sampled direction.
#[derive(Clone, Copy, Debug)]
pub struct FiberSample {
    /// Sampled light direction ω_i.
    pub wi: FiberDir,
    /// S(ω_i, ω_o) cos θ_i, RGB: the throughput factor before dividing by the pdf.
    pub f_cos: Vec3,
    /// Solid-angle density of ω_i.
    pub pdf: f32,
}

/// Where [`bessel_i0`] changes from its small-argument polynomial to its large-argument one.
const BESSEL_SPLIT: f32 = 3.75;

/// I0 for |x| ≤ 3.75: Abramowitz & Stegun 9.8.1, a polynomial in t² = (x/3.75)² (relative error under 2·10⁻⁷).
fn bessel_i0_small(x: f32) -> f32 {
    let t = (x / BESSEL_SPLIT) * (x / BESSEL_SPLIT);
    1.0 + t
        * (3.515_623 + t * (3.089_942_4 + t * (1.206_749_2 + t * (0.265_973_2 + t * (0.036_076_8 + t * 0.004_581_3)))))
}

/// √x e^{−x} I0(x) for x ≥ 3.75: Abramowitz & Stegun 9.8.2, a polynomial in u = 3.75/x (absolute error under
/// 2·10⁻⁷ on a value near 0.4, so I0 to 5·10⁻⁷ relative).
fn bessel_i0_scaled_large(x: f32) -> f32 {
    let u = BESSEL_SPLIT / x;
    0.398_942_3
        + u * (0.013_285_92
            + u * (0.002_253_19
                + u * (-0.001_575_65
                    + u * (0.009_162_81
                        + u * (-0.020_577_06 + u * (0.026_355_37 + u * (-0.016_476_33 + u * 0.003_923_77)))))))
}

/// I0, the modified Bessel function of the first kind (x ≥ 0), to 5·10⁻⁷ relative everywhere from two
/// polynomials: a few multiply-adds, where the GPU twin once ran a 20-term series for every lobe it evaluated.
/// (pbrt's 10-term series is 2 % low at x = 12, which made lobes of variance v ≈ 0.08–0.2, the default R lobe, as
/// much too dark at their peak.)
fn bessel_i0(x: f32) -> f32 {
    if x <= BESSEL_SPLIT {
        bessel_i0_small(x)
    } else {
        x.exp() / x.sqrt() * bessel_i0_scaled_large(x)
    }
}

/// ln I0(x) (x ≥ 0), finite for any x: above 3.75 as x − ½ ln x + ln(√x e^{−x} I0(x)).
fn log_bessel_i0(x: f32) -> f32 {
    if x <= BESSEL_SPLIT {
        bessel_i0_small(x).ln()
    } else {
        x - 0.5 * x.ln() + bessel_i0_scaled_large(x).ln()
    }
}

/// d'Eon's lobe M = csch(1/v)/(2v) · exp(−sinθ_i sinθ_o / v) · I0(cosθ_i cosθ_o / v), normalised so that
/// ∫ M cos θ_i dθ_i = 1; the log-I0 form for v ≤ 0.1 keeps it finite for tiny roughness.
pub fn deon_lobe(sin_i: f32, cos_i: f32, sin_o: f32, cos_o: f32, v: f32) -> f32 {
    debug_assert!(v > 0.0, "d'Eon lobe needs v > 0, got {v}");
    let a = cos_i * cos_o / v;
    let b = sin_i * sin_o / v;
    let m = if v <= 0.1 {
        (log_bessel_i0(a) - b - 1.0 / v + std::f32::consts::LN_2 + (1.0 / (2.0 * v)).ln()).exp()
    } else {
        (-b).exp() * bessel_i0(a) / ((1.0 / v).sinh() * 2.0 * v)
    };
    debug_assert!(m.is_finite() && m >= 0.0, "d'Eon lobe {m} at v {v}");
    m
}

impl Chiang {
    /// Derived constants: v = (0.726β_m + 0.812β_m² + 3.7β_m²⁰)², s = √(π/8)(0.265β_n + 1.194β_n² + 5.372β_n²²).
    pub fn new(lobes: &ChiangLobes, sigma_a: Vec3, eta: f32) -> Self {
        let bm = lobes.beta_m;
        let v = (0.726 * bm + 0.812 * bm * bm + 3.7 * bm.powi(20)).powi(2);
        let bn = lobes.beta_n;
        let s = (PI / 8.0).sqrt() * (0.265 * bn + 1.194 * bn * bn + 5.372 * bn.powi(22));
        Self {
            sigma_a,
            eta,
            v: [v, 0.25 * v, 4.0 * v, 4.0 * v],
            s,
            alpha: lobes.alpha_deg.to_radians(),
        }
    }

    /// The azimuthal kernel of lobes 0..2.
    pub fn kernel(&self) -> AzimuthalKernel {
        AzimuthalKernel::Logistic { s: self.s }
    }

    /// Shift and variance of each lobe in the θ_h convention of `LobeShape` (R: +α, TT: −α/2, TRT: −2α,
    /// residual 0; variance v_p/4, since a lobe of variance v in θ_i has v/4 in θ_h).
    pub fn lobe_shapes(&self) -> [LobeShape; N_LOBES] {
        let a = self.alpha;
        let shift = [a, -0.5 * a, -2.0 * a, 0.0];
        std::array::from_fn(|p| LobeShape {
            alpha: shift[p],
            beta2: 0.25 * self.v[p],
        })
    }

    /// sin and cos of θ_o rotated by lobe p's tilt (−2α, +α, +4α; none for the residual).
    fn tilted(&self, p: usize, theta_o: f32) -> (f32, f32) {
        let rot = [-2.0, 1.0, 4.0, 0.0][p] * self.alpha;
        let (s, c) = (theta_o + rot).sin_cos();
        (s, c.abs())
    }

    /// Longitudinal lobe M_p(θ_i, θ_o), 1/radian.
    pub fn longitudinal(&self, p: usize, theta_i: f32, theta_o: f32) -> f32 {
        self.longitudinal_widened(p, theta_i, theta_o, 0.0)
    }

    /// M_p with `extra` (θ_h convention, radians²) added to its variance: d'Eon's lobe at v_p + 4·extra, since
    /// v is a variance in θ_i, four times the θ_h one. It stays normalised (∫ M cos θ_i dθ_i = 1) however wide.
    pub fn longitudinal_widened(&self, p: usize, theta_i: f32, theta_o: f32, extra: f32) -> f32 {
        let (si, ci) = theta_i.sin_cos();
        let (so, co) = self.tilted(p, theta_o);
        deon_lobe(si, ci, so, co, self.v[p] + 4.0 * extra)
    }

    /// The fibre seen from ω_o at offset h: what every ω_i shares at one path vertex (computed once there).
    pub fn at(&self, h: f32, wo: FiberDir) -> ChiangAt<'_> {
        debug_assert!((-1.0..=1.0).contains(&h), "fibre offset h = {h} outside [−1, 1]");
        let cs = CrossSection::new(wo.theta, h, self.eta, self.sigma_a);
        let a: [f32; N_LOBES] = std::array::from_fn(|p| cs.attenuation[p].element_sum() / 3.0);
        let sum: f32 = a.iter().sum();
        ChiangAt {
            fiber: self,
            wo,
            phi: std::array::from_fn(|p| if p < 3 { cs.phi(p) } else { 0.0 }),
            cs,
            tilted: std::array::from_fn(|p| self.tilted(p, wo.theta)),
            lobe_pdf: a.map(|x| if sum > 0.0 { x / sum } else { 0.25 }),
        }
    }

    /// S(ω_i, ω_o) at offset h ∈ [−1, 1] across the fibre, RGB, 1/sr.
    pub fn eval_near(&self, h: f32, wi: FiberDir, wo: FiberDir) -> Vec3 {
        self.at(h, wo).eval(wi)
    }

    /// Solid-angle density of sampling ω_i given ω_o at offset h.
    pub fn pdf(&self, h: f32, wi: FiberDir, wo: FiberDir) -> f32 {
        self.at(h, wo).f_cos_and_pdf(wi).1
    }

    /// Importance-samples ω_i given ω_o at offset h from four uniform numbers (lobe, θ, cone azimuth, φ).
    pub fn sample(&self, h: f32, wo: FiberDir, u: [f32; 4]) -> FiberSample {
        self.at(h, wo).sample(u)
    }
}

/// A Chiang fibre seen from ω_o at offset h: cross-section, exit azimuths Φ_p, tilted view inclinations and
/// lobe-selection probabilities (pbrt `ApPdf`: A_p normalised by the channel mean).
#[derive(Clone, Copy, Debug)]
pub struct ChiangAt<'a> {
    fiber: &'a Chiang,
    wo: FiberDir,
    cs: CrossSection,
    phi: [f32; N_LOBES],
    tilted: [(f32, f32); N_LOBES],
    lobe_pdf: [f32; N_LOBES],
}

impl ChiangAt<'_> {
    /// M_p(θ_i, θ_o^p) N_p(φ) of each lobe, the factors that the BCSDF and the pdf share.
    fn lobes(&self, wi: FiberDir) -> [f32; N_LOBES] {
        let (si, ci) = wi.theta.sin_cos();
        let dphi = wi.phi - self.wo.phi;
        let kernel = self.fiber.kernel();
        std::array::from_fn(|p| {
            let (so, co) = self.tilted[p];
            let n = if p < 3 {
                kernel.pdf(dphi - self.phi[p])
            } else {
                1.0 / TAU
            };
            deon_lobe(si, ci, so, co, self.fiber.v[p]) * n
        })
    }

    /// Σ_p M_p A_p N_p = S(ω_i, ω_o) cos θ_i, RGB, and the solid-angle pdf of sampling ω_i.
    fn f_cos_and_pdf(&self, wi: FiberDir) -> (Vec3, f32) {
        let m = self.lobes(wi);
        (self.attenuated(m), (0..N_LOBES).map(|p| m[p] * self.lobe_pdf[p]).sum())
    }

    /// Σ_p m_p A_p for the per-lobe factors m = [`Self::lobes`].
    fn attenuated(&self, m: [f32; N_LOBES]) -> Vec3 {
        (0..N_LOBES).map(|p| m[p] * self.cs.attenuation[p]).sum()
    }

    /// S(ω_i, ω_o) cos θ_i, RGB, 1/sr: what multiplies the irradiance on a surface facing the light.
    pub fn f_cos(&self, wi: FiberDir) -> Vec3 {
        self.attenuated(self.lobes(wi))
    }

    /// Solid-angle density of [`Self::sample`] drawing ω_i.
    pub fn pdf(&self, wi: FiberDir) -> f32 {
        self.f_cos_and_pdf(wi).1
    }

    /// S(ω_i, ω_o), RGB, 1/sr.
    pub fn eval(&self, wi: FiberDir) -> Vec3 {
        self.f_cos(wi) / wi.theta.cos()
    }

    /// Importance-samples ω_i from four uniform numbers (lobe, θ, cone azimuth, φ).
    pub fn sample(&self, u: [f32; 4]) -> FiberSample {
        let mut p = 0;
        let mut acc = self.lobe_pdf[0];
        while p + 1 < N_LOBES && u[0] >= acc {
            p += 1;
            acc += self.lobe_pdf[p];
        }
        let (sin_o, cos_o) = self.tilted[p];
        let v = self.fiber.v[p];
        let u1 = u[1].max(1e-5);
        let cos_t = 1.0 + v * (u1 + (1.0 - u1) * (-2.0 / v).exp()).ln();
        let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
        let sin_i = (-cos_t * sin_o + sin_t * (TAU * u[2]).cos() * cos_o).clamp(-1.0, 1.0);
        let dphi = if p < 3 {
            self.phi[p] + AzimuthalKernel::sample_logistic(self.fiber.s, u[3])
        } else {
            TAU * u[3]
        };
        let wi = FiberDir::new(sin_i.asin(), wrap_angle(self.wo.phi + dphi));
        let (f_cos, pdf) = self.f_cos_and_pdf(wi);
        FiberSample { wi, f_cos, pdf }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fibre(sigma: f32) -> Chiang {
        Chiang::new(&ChiangLobes::default(), Vec3::splat(sigma), 1.55)
    }

    #[test]
    fn deon_lobe_is_normalised_and_finite_when_narrow() {
        // v from 0.08 to 0.2 puts the lobe's peak in the series' range near x = 12, where a short series is low.
        for &v in &[0.005, 0.05, 0.085, 0.1, 0.12, 0.3, 2.0] {
            for &to in &[0.0f32, 0.6, -1.3] {
                let n = 4000;
                let sum: f32 = (0..n)
                    .map(|k| {
                        let ti = -PI / 2.0 + PI * (k as f32 + 0.5) / n as f32;
                        deon_lobe(ti.sin(), ti.cos(), to.sin(), to.cos(), v) * ti.cos()
                    })
                    .sum::<f32>()
                    * PI
                    / n as f32;
                assert!((sum - 1.0).abs() < 1e-3, "v {v} θo {to}: {sum}");
            }
        }
        assert!(deon_lobe(0.0, 1.0, 0.0, 1.0, 1e-4).is_finite());
    }

    /// I0 and ln I0 against reference values (to 1e-6 relative) on both sides of the hand-over at 3.75, and
    /// against the power series Σ ((x/2)^k / k!)² in f64 over the range the lobes use.
    #[test]
    fn bessel_i0_matches_reference_values() {
        for (x, i0) in [
            (0.5f32, 1.063_483_4f64),
            (3.75, 9.118_945),
            (3.751, 9.126_729),
            (5.0, 27.239_872),
            (10.0, 2_815.716_6),
            (12.0, 18948.925),
            (20.0, 43_558_282.6),
            (40.0, 1.489_477_5e16),
        ] {
            let got = log_bessel_i0(x) as f64;
            assert!(
                (got - i0.ln()).abs() < 1e-6 * i0.ln().max(1.0),
                "ln I0({x}) = {got}, expected {}",
                i0.ln()
            );
            if x <= 20.0 {
                assert!(
                    (bessel_i0(x) as f64 / i0 - 1.0).abs() < 1e-6,
                    "I0({x}) = {}",
                    bessel_i0(x)
                );
            }
        }
        let series = |x: f64| {
            let (q, mut term, mut sum) = (0.25 * x * x, 1.0f64, 1.0f64);
            for k in 1..80 {
                term *= q / (k * k) as f64;
                sum += term;
            }
            sum
        };
        for k in 0..=300 {
            let x = k as f32 * 0.1;
            let rel = bessel_i0(x) as f64 / series(x as f64) - 1.0;
            assert!(rel.abs() < 1e-6, "I0({x}): relative error {rel}");
        }
    }

    #[test]
    fn sampled_directions_carry_their_pdf() {
        let f = fibre(0.3);
        let wo = FiberDir::new(0.4, 0.3);
        let s = f.sample(0.2, wo, [0.5, 0.3, 0.7, 0.2]);
        assert!(s.pdf > 0.0 && (s.pdf - f.pdf(0.2, s.wi, wo)).abs() < 1e-5 * s.pdf);
    }
}
