//! The fibre the path tracer scatters from, for both models.
//!
//! - **Chiang**: the near-field BCSDF at the hit's own offset h, importance-sampled exactly (`Chiang::sample`).
//! - **Marschner**: the far-field S(ω_i, ω_o) through the tabulated N_p(θ_d, φ), the same table dual scattering
//!   shades its direct term with, so the reference and the model see one fibre. Marschner's lobes have no exact
//!   sampling routine, so directions come from a proposal: a Chiang fibre with the same longitudinal variances
//!   (v = 4β_R², TT v/4, TRT 4v, as Marschner's β_TT = β_R/2, β_TRT = 2β_R) and R tilt, averaged over
//!   [`PROPOSAL_OFFSETS`] stratified offsets h (so that over φ it follows the far field, e.g. Φ_R = −2 asin h),
//!   mixed with the uniform sphere (share [`UNIFORM_SHARE`]). The mixture's density is positive on the whole
//!   sphere and is evaluated exactly, so f cos θ_i / pdf is an unbiased weight; the uniform share bounds it.
//!   One offset alone (a proposal at a random h) is unbiased too, but its narrow azimuthal peaks against the
//!   broad far-field lobes gave weights of 250 and a mean that had not settled at 20,000 samples.

use glam::Vec3;
use std::f32::consts::{PI, TAU};

use crate::dual::{DualTables, TableDims, bake_tables};
use crate::fiber::chiang::{Chiang, ChiangAt, FiberSample};
use crate::fiber::frame::{FiberAngles, FiberDir};
use crate::fiber::{ChiangLobes, Fiber, FiberParams};

/// Probability of drawing a Marschner direction uniformly on the sphere (a floor under the proposal's density,
/// which bounds f/pdf where the Chiang proposal is thin).
pub const UNIFORM_SHARE: f32 = 0.05;
/// Offsets h the Marschner proposal averages over (midpoints of equal steps across the fibre).
pub const PROPOSAL_OFFSETS: usize = 8;
/// The proposal's azimuthal roughness β_n: wide enough that neighbouring offsets' lobes overlap.
const PROPOSAL_BETA_N: f32 = 0.5;

/// A fibre ready for tracing.
#[derive(Clone, Debug)]
pub enum TracedFiber {
    /// Chiang 2016, exact.
    Chiang(Chiang),
    /// Marschner 2003 through its tables, sampled by the proposal.
    Marschner {
        /// The baked fibre (its `azimuthal` N_p tables and lobes).
        tables: Box<DualTables>,
        /// The Chiang proposal.
        proposal: Chiang,
    },
}

/// The fibre at one path vertex (seen from ω_o).
#[derive(Clone, Copy, Debug)]
pub enum HitFiber<'a> {
    /// Chiang at the hit's offset.
    Chiang(ChiangAt<'a>),
    /// Marschner, with its proposal (seen at its offsets only when a direction is drawn).
    Marschner {
        /// The baked fibre.
        tables: &'a DualTables,
        /// The proposal fibre.
        proposal: &'a Chiang,
        /// Towards the previous vertex.
        wo: FiberDir,
    },
}

/// β_m whose Chiang variance v(β_m) = (0.726β_m + 0.812β_m² + 3.7β_m²⁰)² equals `v` (bisection on [0, 1]).
fn chiang_beta_m(v: f32) -> f32 {
    let target = v.max(0.0).sqrt();
    let (mut lo, mut hi) = (0.0f32, 1.0f32);
    for _ in 0..40 {
        let b = 0.5 * (lo + hi);
        if 0.726 * b + 0.812 * b * b + 3.7 * b.powi(20) < target {
            lo = b;
        } else {
            hi = b;
        }
    }
    0.5 * (lo + hi)
}

impl TracedFiber {
    /// The fibre of `params`; a Marschner fibre bakes its tables at the default resolution.
    pub fn new(params: &FiberParams) -> Self {
        match Fiber::new(params) {
            Fiber::Chiang(c) => Self::Chiang(c),
            Fiber::Marschner(m) => {
                let r = m.lobes[0];
                let lobes = ChiangLobes {
                    beta_m: chiang_beta_m(4.0 * r.beta2),
                    beta_n: PROPOSAL_BETA_N,
                    alpha_deg: r.alpha.to_degrees(),
                };
                Self::Marschner {
                    tables: Box::new(bake_tables(params, TableDims::default())),
                    proposal: Chiang::new(&lobes, m.sigma_a, m.eta),
                }
            }
        }
    }

    /// The fibre at a vertex hit at offset `h` (Chiang's near field uses it), seen from `wo`.
    pub fn at(&self, h: f32, wo: FiberDir) -> HitFiber<'_> {
        match self {
            Self::Chiang(c) => HitFiber::Chiang(c.at(h, wo)),
            Self::Marschner { tables, proposal } => HitFiber::Marschner { tables, proposal, wo },
        }
    }
}

impl HitFiber<'_> {
    /// S(ω_i, ω_o) cos θ_i, RGB, 1/sr.
    pub fn f_cos(&self, wi: FiberDir) -> Vec3 {
        match self {
            Self::Chiang(c) => c.f_cos(wi),
            Self::Marschner { tables, wo, .. } => tables.fiber_eval(FiberAngles::from_dirs(wi, *wo)) * wi.theta.cos(),
        }
    }

    /// A direction ω_i from four uniform numbers, with S cos θ_i and its solid-angle pdf.
    pub fn sample(&self, u: [f32; 4]) -> FiberSample {
        match self {
            Self::Chiang(c) => c.sample(u),
            Self::Marschner { proposal, wo, .. } => {
                let proposals: [ChiangAt; PROPOSAL_OFFSETS] =
                    std::array::from_fn(|k| proposal.at(-1.0 + (2 * k + 1) as f32 / PROPOSAL_OFFSETS as f32, *wo));
                let wi = if u[0] < UNIFORM_SHARE {
                    FiberDir::new((2.0 * u[1] - 1.0).asin(), TAU * u[2] - PI)
                } else {
                    // u[0] picks the offset, and what is left of it the lobe.
                    let u0 = (u[0] - UNIFORM_SHARE) / (1.0 - UNIFORM_SHARE) * PROPOSAL_OFFSETS as f32;
                    let k = (u0 as usize).min(PROPOSAL_OFFSETS - 1);
                    proposals[k].sample([u0 - k as f32, u[1], u[2], u[3]]).wi
                };
                let mean: f32 = proposals.iter().map(|p| p.pdf(wi)).sum::<f32>() / PROPOSAL_OFFSETS as f32;
                let pdf = (1.0 - UNIFORM_SHARE) * mean + UNIFORM_SHARE / (4.0 * PI);
                FiberSample {
                    wi,
                    f_cos: self.f_cos(wi),
                    pdf,
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn proposal_width_inverts_chiangs_polynomial() {
        for b in [0.05f32, 0.2, 0.3, 0.6] {
            let v = (0.726 * b + 0.812 * b * b + 3.7 * b.powi(20)).powi(2);
            assert!((chiang_beta_m(v) - b).abs() < 1e-5, "β_m {b}");
        }
    }
}
