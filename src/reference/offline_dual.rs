//! The paper's offline dual scattering, and single scattering with hard shadows, on the CPU.
//!
//! For each camera ray's first fibre hit and each light, a shadow ray is traced to the light. Dual scattering
//! counts every fibre k it crosses and accumulates Σ −ln a_f(θ_k) (RGB) and Σ β_f²(θ_k) (channel mean) at each
//! crossed fibre's own light inclination θ_k = asin(ω_i · u_k) — the paper's definition of T_f and σ_f², with
//! no deep-opacity-map discretisation — then shades with [`crate::dual::shade`] (`ShadowPath::Accumulated`):
//! `L = Σ_lights F(ω_i, ω_o) cos θ_i E`. Single scattering is [`Terms::SINGLE`] of the same shading: the fibre
//! alone (far field from the tables) where the shadow ray is clear, nothing behind hair. Background radiance
//! is seen by camera rays only (neither method models environment light on the hair).
//!
//! With [`OfflineDual::voxel_grid`] the shadow paths come from the paper's precomputed grid instead
//! ([`super::shadow_grid`]).
//!
//! Crossings are counted per segment: a shadow ray passing within r of a joint counts that fibre twice
//! (a fraction ≈ 2r/segment length ≈ 1 % of crossings in the shipped grooms).

use glam::Vec3;

use super::bvh::{NO_SEGMENT, Ray};
use super::{Estimate, Integrator, ReferenceScene, light_sample};
use super::shadow_grid::{ShadowGrid, traced_shadow_path};
use crate::dual::{DualTables, ShadowPath, TableDims, Terms, bake_tables, shade};
use crate::fiber::frame::FiberAngles;
use crate::strands::groom::SplitMix64;

/// How the local backscatter f_back is normalised.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BackscatterNorm {
    /// As `crate::dual::shading`: A_b g/(4π cos²θ_d), whose integral over ω_i is A_b.
    Derived,
    /// As printed in the paper: 2A_b g/(π cos²θ_d), with the extra π in F_scatter — 8× (lit points) and 8π×
    /// (points behind hair) the derived f_back. For measuring which one the path tracer agrees with.
    Printed,
}

/// Offline dual or single scattering: the baked tables and which terms to shade with.
#[derive(Clone, Debug)]
pub struct OfflineDual {
    tables: DualTables,
    terms: Terms,
    norm: BackscatterNorm,
    grid: Option<ShadowGrid>,
}

impl OfflineDual {
    /// Bakes the tables of the scene's fibre (θ resolution from the scene's settings) for the given terms.
    pub fn new(scene: &ReferenceScene, terms: Terms) -> Self {
        let dims = TableDims {
            theta: scene.settings.theta_samples,
            ..TableDims::default()
        };
        Self {
            tables: bake_tables(&scene.fiber, dims),
            terms,
            norm: BackscatterNorm::Derived,
            grid: None,
        }
    }

    /// Chooses the f_back normalisation (default [`BackscatterNorm::Derived`]).
    pub fn backscatter_norm(mut self, norm: BackscatterNorm) -> Self {
        self.norm = norm;
        self
    }

    /// Replaces the traced shadow rays by the paper's voxel grid of `cell` metres
    /// ([`ShadowGrid`], built now for the scene's lights).
    pub fn voxel_grid(mut self, scene: &ReferenceScene, cell: f32) -> Self {
        self.grid = Some(ShadowGrid::build(&scene.bvh, &self.tables, &scene.lights, cell));
        self
    }

    /// What lies between `p` (on segment `skip`) and light `light`: traced, or looked up in the grid.
    fn shadow_path(&self, scene: &ReferenceScene, light: usize, ray: &Ray, dist: f32, skip: u32) -> ShadowPath {
        if !self.terms.global_forward {
            let n = scene.bvh.occluded(ray, dist, skip) as u32 as f32;
            return ShadowPath::Accumulated {
                n,
                neg_ln_af: Vec3::ZERO,
                sigma_f2: 0.0,
            };
        }
        match &self.grid {
            Some(grid) => grid.path(light, ray.origin),
            None => traced_shadow_path(&scene.bvh, &self.tables, ray, dist, skip),
        }
    }

    /// F for one light: the chosen terms, with f_back rescaled for [`BackscatterNorm::Printed`]. The shading is
    /// linear in f_back and s = clamp(n, 0, 1) is 0 or 1 for a traced count, so the rescale is exact (with the
    /// grid's fractional n it takes the behind-hair factor wherever n > 0).
    fn shade(&self, a: FiberAngles, path: ShadowPath) -> Vec3 {
        let f = shade(&self.tables, a, path, self.terms);
        if self.norm == BackscatterNorm::Derived || !self.terms.local_backscatter {
            return f;
        }
        let without = shade(
            &self.tables,
            a,
            path,
            Terms {
                local_backscatter: false,
                ..self.terms
            },
        );
        let behind = matches!(path, ShadowPath::Accumulated { n, .. } if n > 0.0);
        let k = if behind { 8.0 * std::f32::consts::PI } else { 8.0 };
        without + k * (f - without)
    }
}

impl Integrator for OfflineDual {
    fn estimate(&self, scene: &ReferenceScene, ray: &Ray, _rng: &mut SplitMix64) -> Estimate {
        let bvh = &scene.bvh;
        let Some(hit) = bvh.intersect(ray, f32::INFINITY, NO_SEGMENT) else {
            return Estimate {
                radiance: scene.background,
                hit: false,
                rays: 1,
            };
        };
        let p = ray.origin + hit.t * ray.dir;
        let tangent = bvh.segments[hit.segment as usize].tangent();
        let mut radiance = Vec3::ZERO;
        for (i, light) in scene.lights.iter().enumerate() {
            let (wi, dist, irradiance) = light_sample(light, p);
            let path = self.shadow_path(scene, i, &Ray { origin: p, dir: wi }, dist, hit.segment);
            let a = FiberAngles::from_world(tangent, wi, -ray.dir);
            radiance += self.shade(a, path) * a.theta_i.cos() * irradiance;
        }
        Estimate {
            radiance,
            hit: true,
            rays: 1 + if self.grid.is_some() { 0 } else { scene.lights.len() as u64 },
        }
    }
}
