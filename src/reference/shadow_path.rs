//! What a shadow ray crosses on its way to the light, summed over the fibres as dual scattering's global
//! multiple scattering needs it (the paper's T_f and σ_f² along the exact path): shared by the traced offline
//! dual and the voxel grid that precomputes it.

use glam::Vec3;

use super::bvh::{Ray, SegmentBvh};
use crate::dual::tables::lerp_theta;
use crate::dual::{DualTables, ShadowPath, Terms};

/// What a shadow ray crosses, summed over the fibres as [`ShadowPath::Accumulated`] holds it: the count n,
/// Σ −ln a_f (RGB) and Σ β_f² (radians²).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PathSums {
    /// Fibres crossed (a fraction of rays shadowed, from the grid).
    pub n: f32,
    /// Σ −ln a_f(θ_k), RGB, a_f being T_f's factor per crossing ([`DualTables::path_forward`]).
    pub neg_ln_af: Vec3,
    /// Σ β_f²(θ_k), radians².
    pub sigma_f2: f32,
}

impl From<PathSums> for ShadowPath {
    fn from(s: PathSums) -> Self {
        ShadowPath::Accumulated {
            n: s.n,
            neg_ln_af: s.neg_ln_af,
            sigma_f2: s.sigma_f2,
        }
    }
}

/// Traces the shadow ray and accumulates, for every fibre k it crosses outside `skip`'s segment and its
/// neighbours (once per fibre, as [`SegmentBvh::for_each_crossing`] counts them), −ln a_f(θ_k) (T_f's factor
/// per crossing for `terms`) and β_f²(θ_k) (channel mean) at the fibre's own inclination θ_k = asin(ω · u_k).
pub fn trace_sums(bvh: &SegmentBvh, tables: &DualTables, terms: Terms, ray: &Ray, dist: f32, skip: u32) -> PathSums {
    let mut s = PathSums::default();
    let forward = tables.path_forward(terms.all_orders);
    bvh.for_each_crossing(ray, dist, skip, |k| {
        let theta = ray.dir.dot(bvh.segments[k as usize].tangent()).clamp(-1.0, 1.0).asin();
        s.n += 1.0;
        s.neg_ln_af -= lerp_theta(&tables.dims, forward, theta).max(Vec3::splat(1e-6)).ln();
        s.sigma_f2 += tables.beta_f2_mean(theta);
    });
    s
}
