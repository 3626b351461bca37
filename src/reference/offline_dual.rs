//! The paper's offline dual scattering, and single scattering with hard shadows, on the CPU.
//!
//! For each camera ray's first fibre hit and each light, a shadow ray is traced to the light. Dual scattering
//! counts every fibre k it crosses and accumulates Σ −ln a_f(θ_k) (RGB) and Σ β_f²(θ_k) (channel mean) at each
//! crossed fibre's own light inclination θ_k = asin(ω_i · u_k) — the paper's definition of T_f and σ_f², with
//! no deep-opacity-map discretisation — then shades term by term with
//! [`crate::dual::shading::shade_terms_with`] (`ShadowPath::Accumulated`): `L = Σ_lights F(ω_i, ω_o) cos θ_i E`. Single scattering is [`Terms::SINGLE`] of the same shading: the fibre
//! alone (far field from the tables) where the shadow ray is clear, nothing behind hair. The local backscatter
//! takes the depth of hair behind the fibre (`dual::intercept`) from one more ray, traced away from the light,
//! turned over the far half circle at a shadowed fibre (`OfflineDual::hair_behind`; the maps: the texel's
//! count past the point). Background radiance
//! is seen by camera rays only (neither method models environment light on the hair).
//!
//! With [`OfflineDual::voxel_grid`] the shadow paths come from the paper's precomputed grid instead
//! ([`super::shadow_grid`]); with [`OfflineDual::deep_opacity_maps`] from the real-time renderer's deep opacity
//! maps, through their CPU twin ([`crate::render::dom_twin::LightMaps`]): n and the fibres' texel coverage per
//! directional light, each fibre at the shaded point's θ_i (`ShadowPath::Count`), as the GPU shades. Set against traced dual, that is the
//! error the maps add.

use super::attribution::Split;
use super::bvh::{NO_SEGMENT, Ray};
use super::shadow_grid::{GridError, RAYS_PER_NODE, ShadowGrid};
use super::shadow_path::{PathSums, trace_sums};
use super::{Estimate, Integrator, ReferenceScene, Surface, light_sample};
pub use crate::dual::shading::BackscatterNorm;
use crate::dual::shading::{HairBehind, received, shade_terms_with};
use crate::dual::{DualTables, TableDims, Terms, bake_tables};
use crate::dual::{ShadowPath, deflection, neighbours};
use crate::fiber::frame::FiberAngles;
use crate::render::deep_opacity::DeepOpacitySettings;
use crate::render::dom_twin::LightMaps;
use crate::render::lights::HairLight;
use crate::scene::Light;
use crate::strands::groom::SplitMix64;
use glam::Vec3;

/// Offline dual or single scattering: the baked tables and which terms to shade with.
#[derive(Clone, Debug)]
pub struct OfflineDual {
    tables: DualTables,
    terms: Terms,
    norm: BackscatterNorm,
    grid: Option<ShadowGrid>,
    /// Per light: its deep opacity maps, when they replace the traced shadow rays.
    maps: Option<Vec<LightMaps>>,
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
            maps: None,
        }
    }

    /// Chooses the f_back form (default [`BackscatterNorm::Derived`]); [`BackscatterNorm::Printed`] also takes
    /// the paper's A_1 + A_3 and its straight-ray global term, so that it is the paper's published form.
    pub fn backscatter_norm(mut self, norm: BackscatterNorm) -> Self {
        self.norm = norm;
        if norm == BackscatterNorm::Printed {
            self.terms.all_orders = false;
            self.terms.cone_forward = false;
        }
        self
    }

    /// Replaces the traced shadow rays by the paper's voxel grid of `cell` metres
    /// ([`ShadowGrid`], built now for the scene's lights).
    pub fn voxel_grid(mut self, scene: &ReferenceScene, cell: f32) -> Result<Self, GridError> {
        self.grid = Some(ShadowGrid::build(
            &scene.bvh,
            &self.tables,
            self.terms,
            &scene.lights,
            cell,
        )?);
        Ok(self)
    }

    /// Replaces the traced shadow rays by deep opacity maps with `settings` (layers, resolution), built now on
    /// the CPU as the real-time renderer builds them (orthographic for directional lights, perspective for
    /// point lights).
    pub fn deep_opacity_maps(mut self, scene: &ReferenceScene, settings: &DeepOpacitySettings) -> Self {
        let build = |l: &Light| {
            LightMaps::build(&scene.strands, HairLight::of_scene(l).source, settings).with_head(scene.head.as_ref())
        };
        self.maps = Some(scene.lights.iter().map(build).collect());
        self
    }

    /// One sample of the forward light reaching a fibre at `p` (tangent, unit view `wo`) from light direction `wi`
    /// at distance `dist` along the specular cone ([`crate::dual::neighbours`]): the fibre's own response to it,
    /// F-like (1/sr, RGB): δ uniform on the whole circle, the first fibre k on the turned ray, weighted by
    /// w°_{n+1}(δ) for the n fibres on k's shadow ray (its light crossed n + 1; deflections that add up past
    /// ±π/2 arrive from the far side, `deflection::arrival_weight`), and k's field: none in the head's
    /// shadow, 1 if its own shadow ray is clear, else dual's T_f along it. Also the rays it traced.
    #[allow(clippy::too_many_arguments)]
    fn cone_sample(
        &self,
        scene: &ReferenceScene,
        (p, tangent, wo): (Vec3, Vec3, Vec3),
        wi: Vec3,
        dist: f32,
        skip: u32,
        rng: &mut SplitMix64,
    ) -> (Vec3, u64) {
        let delta = (rng.f32() - 0.5) * std::f32::consts::TAU;
        let dir = neighbours::turned(wi, tangent, delta).normalize();
        let Some(hit) = scene.bvh.intersect(&Ray { origin: p, dir }, dist, skip) else {
            return (Vec3::ZERO, 1);
        };
        let q = p + hit.t * dir;
        if scene.head.as_ref().is_some_and(|h| h.blocks(q, wi, dist)) {
            return (Vec3::ZERO, 2);
        }
        let theta_k = wi
            .dot(scene.bvh.segments[hit.segment as usize].tangent())
            .clamp(-1.0, 1.0)
            .asin();
        let upstream = trace_sums(
            &scene.bvh,
            &self.tables,
            self.terms,
            &Ray { origin: q, dir: wi },
            dist,
            hit.segment,
        );
        let (field, _) = received(&self.tables, upstream.into(), theta_k, self.terms);
        let crossing = neighbours::Crossing::of(&self.tables, theta_k);
        let a = FiberAngles::from_world(tangent, dir, wo);
        let own = neighbours::cone_response(&self.tables, a, crossing, upstream.sigma_f2);
        let theta_i = wi.dot(tangent).clamp(-1.0, 1.0).asin();
        let w = deflection::arrival_weight(&self.tables, theta_i, delta, upstream.n + 1.0);
        (own * w * field, 2)
    }

    /// One sample of M, the depth of hair behind a fibre at `p` (unit `tangent`, on segment `skip`) that returns
    /// its local backscatter (`dual::intercept`), in fibres crossed. Lit, the light entering the hair there is
    /// the direct beam, which goes on along −ω_i: M is the count along −ω_i. Shadowed, its light has crossed
    /// fibres and been deflected about the strands at each, so it goes on over the far half circle: M is the
    /// count along −ω_i turned about the tangent by δ uniform on (−π/2, π/2), times cos δ, the depth a slab
    /// facing the light has along that slant. Where the light runs through a layer of hair edge-on, the
    /// turned rays leave it through its faces and M is the layer's depth, not its length.
    fn hair_behind(
        &self,
        scene: &ReferenceScene,
        (p, tangent, skip): (Vec3, Vec3, u32),
        wi: Vec3,
        path: ShadowPath,
        rng: &mut SplitMix64,
    ) -> f32 {
        let delta = if path.shadowed() > 0.0 {
            (rng.f32() - 0.5) * std::f32::consts::PI
        } else {
            0.0
        };
        let away = Ray {
            origin: p,
            dir: neighbours::turned(-wi, tangent, delta).normalize(),
        };
        let mut behind = 0.0;
        scene
            .bvh
            .for_each_crossing(&away, f32::INFINITY, skip, |_| behind += 1.0);
        behind * delta.cos()
    }

    /// What lies between `p` (on segment `skip`) and light `light`: traced, or from the grid or the maps.
    fn shadow_path(&self, scene: &ReferenceScene, light: usize, ray: &Ray, dist: f32, skip: u32) -> ShadowPath {
        if let Some(maps) = self.maps.as_ref().map(|m| &m[light]) {
            let fibre = &scene.bvh.segments[skip as usize];
            return maps.shadow_path(ray.origin, fibre.r0 + fibre.r1);
        }
        if !self.terms.global_forward {
            let n = scene.bvh.occluded(ray, dist, skip) as u32 as f32;
            return PathSums {
                n,
                ..PathSums::default()
            }
            .into();
        }
        match &self.grid {
            Some(grid) => grid.path(light, ray.origin),
            None => trace_sums(&scene.bvh, &self.tables, self.terms, ray, dist, skip),
        }
        .into()
    }
}

impl Integrator for OfflineDual {
    fn estimate(&self, scene: &ReferenceScene, ray: &Ray, rng: &mut SplitMix64) -> Estimate {
        let bvh = &scene.bvh;
        let hit = match scene.intersect(ray, f32::INFINITY, NO_SEGMENT) {
            Some(Surface::Fibre(hit)) => hit,
            other => {
                return Estimate {
                    radiance: scene.seen_without_hair(other),
                    hit: false,
                    rays: 1,
                    split: Split::default(),
                };
            }
        };
        let p = ray.origin + hit.t * ray.dir;
        let tangent = bvh.segments[hit.segment as usize].tangent();
        let mut split = Split::default();
        let mut rays = 1 + if self.grid.is_some() || self.maps.is_some() {
            0
        } else {
            scene.lights.len() as u64
        };
        for (i, light) in scene.lights.iter().enumerate() {
            let (wi, dist, irradiance) = light_sample(light, p);
            if scene.head.as_ref().is_some_and(|h| h.blocks(p, wi, dist)) {
                continue;
            }
            let path = self.shadow_path(scene, i, &Ray { origin: p, dir: wi }, dist, hit.segment);
            let at = (p, tangent, -ray.dir);
            let a = FiberAngles::from_world(tangent, wi, -ray.dir);
            let terms = match self.maps.as_ref().map(|m| &m[i]) {
                Some(maps) => {
                    let fibre = &bvh.segments[hit.segment as usize];
                    let march = neighbours::ConeMarch {
                        first: fibre.r0 + fibre.r1,
                        last: maps.span(),
                    };
                    let behind = maps.hair_behind(p, fibre.r0 + fibre.r1);
                    let (terms, norm) = (self.terms, self.norm);
                    neighbours::shade_in_medium(&self.tables, at, wi, path, march, maps, terms, norm, behind)
                }
                None => {
                    let behind = if self.terms.local_backscatter && self.norm == BackscatterNorm::Derived {
                        rays += 1;
                        self.hair_behind(scene, (p, tangent, hit.segment), wi, path, rng)
                    } else {
                        f32::INFINITY
                    };
                    let behind = HairBehind::uniform(&behind);
                    let own = shade_terms_with(&self.tables, a, path, self.terms, self.norm, behind);
                    if self.terms.along_cone() {
                        let (light, traced) = self.cone_sample(scene, at, wi, dist, hit.segment, rng);
                        rays += traced;
                        own.with_cone_light(path.shadowed(), light)
                    } else {
                        own
                    }
                }
            };
            for (acc, term) in split.terms.iter_mut().zip(terms.to_array()) {
                *acc += term * a.theta_i.cos() * irradiance;
            }
        }
        Estimate {
            radiance: split.terms.iter().sum(),
            split,
            hit: true,
            rays,
        }
    }

    fn setup_stats(&self) -> String {
        self.grid.as_ref().map_or_else(String::new, |g| {
            let (n, traced) = (g.nodes(), g.traced_nodes());
            let rays = traced * g.lights() * RAYS_PER_NODE as usize;
            format!(
                "grid_nodes: {}x{}x{}\ngrid_traced_nodes: {traced}\ngrid_rays: {rays}\n",
                n.x, n.y, n.z
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Scene;
    use crate::strands::Strands;
    use std::path::Path;

    /// Spacing of the sheet's fibres, metres: their diameter, so that they touch.
    const PITCH: f32 = 4e-4;

    /// A block of straight touching fibres along x, `columns` across y by `rows` deep in z.
    fn sheet(columns: usize, rows: usize) -> ReferenceScene {
        let lines: Vec<[Vec3; 2]> = (0..columns)
            .flat_map(|i| (0..rows).map(move |j| (PITCH * i as f32, PITCH * j as f32)))
            .map(|(y, z)| [Vec3::new(-0.05, y, z), Vec3::new(0.05, y, z)])
            .collect();
        let strands = Strands::from_polylines(lines.iter().map(|l| l.as_slice()), PITCH / 2.0);
        let ron = "(groom: Procedural((seed: 1, style: Straight, strands: 1, points_per_strand: 2, length: 0.1,
              radius: 2e-4, scalp: (center: (0, 0, 0), radius: 0.02, axis: (0, 1, 0), cap_angle_deg: 80))),
            fiber: Inline((model: Chiang((beta_m: 0.3, beta_n: 0.3, alpha_deg: 2.0)), absorption: SigmaA((0.2, 0.3, 0.5)))),
            camera: (position: (0, 0, -0.3), target: (0, 0, 0), fov_y_deg: 35, resolution: (8, 8)),
            lights: [Directional(direction: (0, 0, 1), irradiance: (1, 1, 1))])";
        let path = Path::new("sheet.scene.ron");
        let scene = Scene::from_ron(ron.as_bytes(), path).unwrap();
        ReferenceScene::new(&scene, &strands, scene.fiber_params(path).unwrap())
    }

    /// The mean of `hair_behind` over many samples at the middle of the fibre in `column`, `row` of a sheet
    /// `rows` deep, lit from `wi`.
    fn mean_behind(scene: &ReferenceScene, (column, row): (usize, usize), rows: usize, wi: Vec3) -> f32 {
        let dual = OfflineDual::new(scene, Terms::DUAL);
        let p = Vec3::new(0.0, PITCH * column as f32, PITCH * row as f32);
        let bvh = &scene.bvh;
        let skip = (0..bvh.segments.len() as u32)
            .find(|&i| bvh.strand[i as usize] as usize == column * rows + row)
            .unwrap();
        let path = trace_sums(bvh, &dual.tables, dual.terms, &Ray { origin: p, dir: wi }, 1.0, skip).into();
        let mut rng = SplitMix64::new(7);
        let n = 4000;
        (0..n)
            .map(|_| dual.hair_behind(scene, (p, Vec3::X, skip), wi, path, &mut rng))
            .sum::<f32>()
            / n as f32
    }

    /// A shadowed fibre's hair behind is the depth of the hair its light goes on into: in a block the light
    /// crosses face-on, about the rows behind the fibre (a slab keeps its depth along any slant); in one the
    /// light runs along edge-on, a few fibres (the turned rays leave through its faces), not the 50 columns
    /// behind the fibre along the light. A lit fibre counts the fibres behind it along the light.
    #[test]
    fn a_shadowed_fibres_hair_behind_is_the_depth_of_the_hair_not_its_length() {
        let (columns, rows) = (101, 5);
        let scene = sheet(columns, rows);
        let face_on = mean_behind(&scene, (50, 2), rows, Vec3::Z);
        assert!((1.5..=3.5).contains(&face_on), "face-on: {face_on} (2 rows behind)");
        let edge_on = mean_behind(&scene, (50, 2), rows, -Vec3::Y);
        assert!(
            (1.0..=15.0).contains(&edge_on),
            "edge-on: {edge_on}, not the 50 columns behind along the light"
        );
        let lit = mean_behind(&scene, (50, rows - 1), rows, Vec3::Z);
        eprintln!("hair behind a shadowed fibre: face-on {face_on:.2}, edge-on {edge_on:.2}; lit {lit}");
        assert_eq!(lit, (rows - 1) as f32, "lit: the rows behind along the light");
    }
}
