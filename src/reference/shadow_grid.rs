//! The paper's voxel-grid variant of offline dual scattering: what lies between a point and each light,
//! precomputed on a regular grid over the hair (the paper used 0.5 cm cells) and trilinearly interpolated at
//! shaded points, instead of one traced shadow ray per shaded sample.
//!
//! Each grid node stores averages over [`RAYS_PER_NODE`] shadow rays from points jittered uniformly in the
//! cell centred on it (the average over the rays through that cell, as the paper's voxels hold): the
//! fraction of rays that cross a fibre, s̄ = E[s], and the means E[s T_f] and E[s σ_f²] of the paper's
//! T_f = Π a_f and σ_f² = Σ β_f² over those rays. Shading is linear in s and in T_f, so these are the values
//! to average and interpolate (the mean crossing count would not be: a point where 30 % of rays cross one
//! fibre is not the same as every ray crossing 0.3 of one). The grid trades a fixed cost (nodes × lights × rays,
//! independent of image size and samples) for a blur of about one cell.

use glam::{UVec3, Vec3};
use rayon::prelude::*;

use super::bvh::{NO_SEGMENT, Ray, SegmentBvh};
use super::light_sample;
use crate::dual::{DualTables, ShadowPath};
use crate::dual::tables::lerp_theta;
use crate::scene::Light;
use crate::strands::groom::SplitMix64;

/// The paper's cell size, metres.
pub const PAPER_CELL: f32 = 0.005;
/// Shadow rays averaged per node.
pub const RAYS_PER_NODE: u32 = 4;

/// Σ over the fibres a shadow ray crosses, as [`ShadowPath::Accumulated`] holds it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct PathSums {
    n: f32,
    neg_ln_af: Vec3,
    sigma_f2: f32,
}

impl From<PathSums> for ShadowPath {
    fn from(s: PathSums) -> Self {
        ShadowPath::Accumulated { n: s.n, neg_ln_af: s.neg_ln_af, sigma_f2: s.sigma_f2 }
    }
}

/// Traces the shadow ray and accumulates, for every fibre piece k it crosses outside `skip`'s segment and its
/// neighbours, −ln a_f(θ_k) and β_f²(θ_k) (channel mean) at the fibre's own inclination θ_k = asin(ω · u_k).
pub fn traced_shadow_path(bvh: &SegmentBvh, tables: &DualTables, ray: &Ray, dist: f32, skip: u32) -> ShadowPath {
    trace_sums(bvh, tables, ray, dist, skip).into()
}

fn trace_sums(bvh: &SegmentBvh, tables: &DualTables, ray: &Ray, dist: f32, skip: u32) -> PathSums {
    let mut s = PathSums::default();
    bvh.for_each_crossing(ray, dist, skip, |k| {
        let theta = ray.dir.dot(bvh.segments[k as usize].tangent()).clamp(-1.0, 1.0).asin();
        s.n += 1.0;
        s.neg_ln_af -= lerp_theta(&tables.dims, &tables.a_f, theta).max(Vec3::splat(1e-6)).ln();
        s.sigma_f2 += lerp_theta(&tables.dims, &tables.beta_f2, theta).element_sum() / 3.0;
    });
    s
}

/// A node's averages over its shadow rays: E[s], E[s T_f] (RGB, without d_f) and E[s σ_f²], radians².
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Moments {
    shadowed: f32,
    transmittance: Vec3,
    variance: f32,
}

impl Moments {
    /// One traced ray's values: s = 1 if it crossed a fibre.
    fn of_ray(p: PathSums) -> Self {
        let s = p.n.min(1.0);
        Self { shadowed: s, transmittance: s * (-p.neg_ln_af).exp(), variance: s * p.sigma_f2 }
    }

    fn scaled(self, k: f32) -> Self {
        Self { shadowed: k * self.shadowed, transmittance: k * self.transmittance, variance: k * self.variance }
    }

    fn plus(self, o: Self) -> Self {
        Self {
            shadowed: self.shadowed + o.shadowed,
            transmittance: self.transmittance + o.transmittance,
            variance: self.variance + o.variance,
        }
    }

    /// As a shadow path: n = s̄ (the shading's lit/behind weight), T_f and σ_f² given that the ray is shadowed.
    fn path(self) -> ShadowPath {
        if self.shadowed <= 0.0 {
            return PathSums::default().into();
        }
        let t = self.transmittance / self.shadowed;
        ShadowPath::Accumulated {
            n: self.shadowed,
            neg_ln_af: -t.max(Vec3::splat(1e-30)).ln(),
            sigma_f2: self.variance / self.shadowed,
        }
    }
}

/// Shadow-ray averages to every light on a regular grid of nodes `origin + cell · (i, j, k)`.
#[derive(Clone, Debug)]
pub struct ShadowGrid {
    origin: Vec3,
    cell: f32,
    nodes: UVec3,
    /// Per light, node values in x-fastest order.
    values: Vec<Vec<Moments>>,
    traced: usize,
}

impl ShadowGrid {
    /// Builds the grid over the fibres' bounds (plus one cell) with cells of `cell` metres, tracing
    /// [`RAYS_PER_NODE`] jittered shadow rays per node and light at the corners of cells that hold fibre,
    /// in parallel; deterministic.
    pub fn build(bvh: &SegmentBvh, tables: &DualTables, lights: &[Light], cell: f32) -> Self {
        let (lo, hi) = bvh.bounds();
        let cell = cell.max(1e-6);
        let origin = lo - Vec3::splat(cell);
        let nodes = if lo.cmple(hi).all() {
            (((hi - origin) / cell).ceil() + Vec3::splat(2.0)).as_uvec3()
        } else {
            UVec3::ZERO
        };
        let needed = corners_of_occupied_cells(bvh, origin, cell, nodes);
        let values = lights
            .iter()
            .map(|light| {
                needed
                    .par_iter()
                    .enumerate()
                    .map(|(i, &needed)| {
                        if !needed {
                            return Moments::default();
                        }
                        let node = origin + cell * index_to_node(i, nodes).as_vec3();
                        let sum = (0..RAYS_PER_NODE).fold(Moments::default(), |acc, k| {
                            let mut g = SplitMix64::stream(0x9e1d, i as u64, k as u64);
                            let p = node + cell * (Vec3::new(g.f32(), g.f32(), g.f32()) - 0.5);
                            let (dir, dist, _) = light_sample(light, p);
                            acc.plus(Moments::of_ray(trace_sums(bvh, tables, &Ray { origin: p, dir }, dist, NO_SEGMENT)))
                        });
                        sum.scaled(1.0 / RAYS_PER_NODE as f32)
                    })
                    .collect()
            })
            .collect();
        let traced = needed.iter().filter(|&&n| n).count();
        Self { origin, cell, nodes, values, traced }
    }

    /// Nodes per axis.
    pub fn nodes(&self) -> UVec3 {
        self.nodes
    }

    /// Nodes traced (per light).
    pub fn traced_nodes(&self) -> usize {
        self.traced
    }

    /// The shadow path to light `light` at `p`: the trilinear interpolation of the eight surrounding nodes'
    /// averages (nothing crossed outside the grid; shaded points, on fibres, are always inside).
    pub fn path(&self, light: usize, p: Vec3) -> ShadowPath {
        let g = (p - self.origin) / self.cell;
        let base = g.floor();
        let mut m = Moments::default();
        if base.cmpge(Vec3::ZERO).all() && (base + 1.0).cmplt(self.nodes.as_vec3()).all() {
            let (b, f) = (base.as_uvec3(), g - base);
            for corner in 0..8u32 {
                let c = UVec3::new(corner & 1, (corner >> 1) & 1, corner >> 2);
                let w = Vec3::select(c.cmpeq(UVec3::ONE), f, 1.0 - f).element_product();
                m = m.plus(self.values[light][node_to_index(b + c, self.nodes)].scaled(w));
            }
        }
        m.path()
    }
}

/// Which nodes a lookup can reach: the corners of every cell that a fibre piece's box overlaps. Shaded
/// points lie on fibres, so the other nodes (most of the box around a head of hair) are never read and not traced.
fn corners_of_occupied_cells(bvh: &SegmentBvh, origin: Vec3, cell: f32, nodes: UVec3) -> Vec<bool> {
    let mut needed = vec![false; (nodes.x * nodes.y * nodes.z) as usize];
    let last = nodes.saturating_sub(UVec3::ONE);
    for piece in &bvh.segments {
        let (lo, hi) = piece.bounds();
        let a = ((lo - origin) / cell).floor().max(Vec3::ZERO).as_uvec3().min(last);
        let b = (((hi - origin) / cell).floor().as_uvec3() + UVec3::ONE).min(last);
        for z in a.z..=b.z {
            for y in a.y..=b.y {
                for x in a.x..=b.x {
                    needed[node_to_index(UVec3::new(x, y, z), nodes)] = true;
                }
            }
        }
    }
    needed
}

fn index_to_node(i: usize, nodes: UVec3) -> UVec3 {
    let i = i as u32;
    UVec3::new(i % nodes.x, (i / nodes.x) % nodes.y, i / (nodes.x * nodes.y))
}

fn node_to_index(n: UVec3, nodes: UVec3) -> usize {
    (n.x + nodes.x * (n.y + nodes.y * n.z)) as usize
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dual::{TableDims, bake_tables};
    use crate::fiber::FiberParams;
    use crate::strands::Strands;

    /// A slab of parallel fibres lit from above: at the bottom layer nearly every ray is shadowed, at the top
    /// few, and deeper points see more attenuation and more spread.
    #[test]
    fn grid_averages_what_lies_between_a_node_and_the_light() {
        // 3 layers (y = 0, 0.01, 0.02) of 41 fibres along z, 1 mm apart in x, radius 0.4 mm, each layer shifted
        // by ⅓ mm: a vertical ray crosses each layer with probability 0.8, and the layers' gaps do not overlap.
        let lines: Vec<[Vec3; 2]> = (0..3)
            .flat_map(|l| (0..41).map(move |i| (l, i)))
            .map(|(l, i)| {
                let (x, y) = (-0.02 + 0.001 * (i as f32 + l as f32 / 3.0), 0.01 * l as f32);
                [Vec3::new(x, y, -0.05), Vec3::new(x, y, 0.05)]
            })
            .collect();
        let strands = Strands::from_polylines(lines.iter().map(|l| &l[..]), 4e-4);
        let bvh = SegmentBvh::new(&strands);
        let tables = bake_tables(&FiberParams::default(), TableDims { theta: 16, ..TableDims::default() });
        let light = Light::Directional { direction: -Vec3::Y, irradiance: Vec3::ONE };
        let grid = ShadowGrid::build(&bvh, &tables, &[light], PAPER_CELL);
        let mean_at = |y: f32| {
            let mut g = SplitMix64::new(2);
            let k = 200;
            let (mut n, mut neg_ln, mut var) = (0.0, 0.0, 0.0);
            for _ in 0..k {
                let p = Vec3::new(0.03 * g.f32() - 0.015, y, 0.08 * g.f32() - 0.04);
                let ShadowPath::Accumulated { n: s, neg_ln_af, sigma_f2 } = grid.path(0, p) else { unreachable!() };
                (n, neg_ln, var) = (n + s, neg_ln + neg_ln_af.x, var + sigma_f2);
            }
            (n / k as f32, neg_ln / k as f32, var / k as f32)
        };
        let (bottom, top) = (mean_at(0.0), mean_at(0.02));
        // From the bottom layer every ray crosses one of the two layers above; the top layer is shadowed only
        // by its own fibres, blurred over a cell.
        assert!(bottom.0 > 0.9 && bottom.0 <= 1.0, "shadowed fraction at the bottom: {bottom:?}");
        assert!(top.0 < 0.7, "shadowed fraction at the top: {top:?}");
        assert!(bottom.1 > top.1 && bottom.2 > top.2, "deeper is darker and wider: {bottom:?} {top:?}");
        assert_eq!(grid.path(0, Vec3::new(0.0, -0.05, 0.0)), PathSums::default().into(), "outside the grid");
        assert!(grid.traced_nodes() < (grid.nodes().element_product() as usize), "empty cells are not traced");
    }
}
