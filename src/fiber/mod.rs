//! The single-fibre scattering function (pure; no Bevy). Two models behind one interface:
//! [`Fiber::eval`] gives S(ω_i, ω_o) with L_o = ∫ S L_i cos θ_i dω_i, and the per-lobe pieces
//! (M_p, N_p, α_p, β_p², the cos factor) from which the dual-scattering tables are formed.

pub mod chiang;
pub mod cross_section;
pub mod frame;
pub mod marschner;
pub mod params;
pub mod quadrature;

use glam::Vec3;
use std::sync::OnceLock;

use chiang::Chiang;
use cross_section::{AzimuthalKernel, N_LOBES, far_field};
use frame::FiberAngles;
use marschner::Marschner;
pub use params::{Absorption, ChiangLobes, FiberFileError, FiberModel, FiberParams, MarschnerLobes, ParamError};

/// Gauss–Legendre nodes over h used by [`Fiber::eval`]'s far field.
pub const EVAL_H_NODES: usize = 64;

/// Narrowest azimuthal kernel (standard deviation, radians) that an n-node h quadrature resolves: 2.5/n.
/// Narrower kernels are widened to it in the far field (only β_n below ~0.06 or widths below ~2° are affected).
pub fn min_far_field_width(h_nodes: usize) -> f32 {
    2.5 / h_nodes as f32
}

/// Shift and width of one longitudinal lobe, in Marschner's θ_h convention: the lobe peaks at θ_h = α.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LobeShape {
    /// Shift α_p, radians.
    pub alpha: f32,
    /// Variance β_p², radians².
    pub beta2: f32,
}

/// A fibre ready to evaluate: one of the two models with its derived constants.
#[derive(Clone, Debug)]
pub enum Fiber {
    /// Marschner 2003.
    Marschner(Marschner),
    /// Chiang 2016.
    Chiang(Chiang),
}

impl Fiber {
    /// Builds the fibre from (validated) parameters.
    pub fn new(params: &FiberParams) -> Self {
        let sigma_a = params.sigma_a();
        match &params.model {
            FiberModel::Marschner(m) => Self::Marschner(Marschner::new(m, sigma_a, params.eta)),
            FiberModel::Chiang(c) => Self::Chiang(Chiang::new(c, sigma_a, params.eta)),
        }
    }

    /// Model name as written in RON and CSV.
    pub fn model_name(&self) -> &'static str {
        match self {
            Self::Marschner(_) => "Marschner",
            Self::Chiang(_) => "Chiang",
        }
    }

    /// Absorption per unit radius, RGB.
    pub fn sigma_a(&self) -> Vec3 {
        match self {
            Self::Marschner(m) => m.sigma_a,
            Self::Chiang(c) => c.sigma_a,
        }
    }

    /// Index of refraction.
    pub fn eta(&self) -> f32 {
        match self {
            Self::Marschner(m) => m.eta,
            Self::Chiang(c) => c.eta,
        }
    }

    /// α_p, β_p² of R, TT, TRT and the residual lobe (θ_h convention).
    pub fn lobe_shapes(&self) -> [LobeShape; N_LOBES] {
        match self {
            Self::Marschner(m) => m.lobes,
            Self::Chiang(c) => c.lobe_shapes(),
        }
    }

    /// Longitudinal lobe M_p(θ_i, θ_o), 1/radian.
    pub fn longitudinal(&self, p: usize, theta_i: f32, theta_o: f32) -> f32 {
        match self {
            Self::Marschner(m) => m.longitudinal(p, theta_i, theta_o),
            Self::Chiang(c) => c.longitudinal(p, theta_i, theta_o),
        }
    }

    /// M_p with `extra` (radians², θ_h convention) added to the lobe's variance: the lobe seen through a
    /// longitudinal spread of the incident light (dual scattering's M^G_p); `extra = 0` is [`Fiber::longitudinal`].
    pub fn longitudinal_widened(&self, p: usize, theta_i: f32, theta_o: f32, extra: f32) -> f32 {
        match self {
            Self::Marschner(m) => m.longitudinal_widened(p, theta_i, theta_o, extra),
            Self::Chiang(c) => c.longitudinal_widened(p, theta_i, theta_o, extra),
        }
    }

    /// The azimuthal kernel, widened to what an `h_nodes`-point far-field quadrature resolves.
    pub fn far_field_kernel(&self, h_nodes: usize) -> AzimuthalKernel {
        let k = match self {
            Self::Marschner(m) => m.kernel(),
            Self::Chiang(c) => c.kernel(),
        };
        k.widened(min_far_field_width(h_nodes))
    }

    /// The inclination N_p is evaluated at: θ_d for Marschner, θ_o for Chiang (as pbrt).
    pub fn azimuthal_inclination(&self, a: FiberAngles) -> f32 {
        match self {
            Self::Marschner(_) => a.theta_d(),
            Self::Chiang(_) => a.theta_o,
        }
    }

    /// The model's geometric factor: 1/cos²θ_d (Marschner) or 1/cos θ_i (Chiang).
    pub fn cos_factor(&self, a: FiberAngles) -> f32 {
        match self {
            Self::Marschner(_) => 1.0 / a.theta_d().cos().powi(2),
            Self::Chiang(_) => 1.0 / a.theta_i.cos(),
        }
    }

    /// S = Σ_p M_p N_p × cos factor, with N_p(θ, φ) supplied (exact, or looked up in a table).
    pub fn eval_with(&self, a: FiberAngles, azimuthal: impl Fn(usize, f32, f32) -> Vec3) -> Vec3 {
        let theta_n = self.azimuthal_inclination(a);
        let sum: Vec3 = (0..N_LOBES)
            .map(|p| self.longitudinal(p, a.theta_i, a.theta_o) * azimuthal(p, theta_n, a.phi))
            .sum();
        sum * self.cos_factor(a)
    }

    /// Far-field N_p(θ, φ) for every lobe, RGB, over the given Gauss–Legendre nodes in h.
    pub fn azimuthal(&self, theta: f32, phis: &[f32], h_nodes: &[quadrature::Node]) -> [Vec<Vec3>; N_LOBES] {
        far_field(
            theta,
            phis,
            self.eta(),
            self.sigma_a(),
            self.far_field_kernel(h_nodes.len()),
            h_nodes,
        )
    }

    /// Far-field S(ω_i, ω_o), RGB, 1/sr (h integrated with [`EVAL_H_NODES`] nodes).
    pub fn eval(&self, a: FiberAngles) -> Vec3 {
        static NODES: OnceLock<Vec<quadrature::Node>> = OnceLock::new();
        let h = NODES.get_or_init(|| quadrature::gauss_legendre(EVAL_H_NODES));
        let n = self.azimuthal(self.azimuthal_inclination(a), &[a.phi], h);
        self.eval_with(a, |p, _, _| n[p][0])
    }
}
