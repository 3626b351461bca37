//! The paper's voxel-grid variant of offline dual scattering: what lies between a point and each light,
//! precomputed on a regular grid over the hair (the paper used 0.5 cm cells) and trilinearly interpolated at
//! shaded points, instead of one traced shadow ray per shaded sample.
//!
//! Each grid node stores averages over [`RAYS_PER_NODE`] shadow rays from points jittered uniformly in the
//! cell centred on it (the average over the rays through that cell, as the paper's voxels hold): the
//! fraction of rays that cross a fibre, s̄ = E[s], and the means E[s T_f] and E[s σ_f²] of the paper's
//! T_f = Π a_f and σ_f² = Σ β_f² over those rays. Shading is linear in s and in T_f, so averaging those is
//! exact (σ_f² enters through a Gaussian, so its mean is an approximation); the mean crossing count would not
//! be: a point where 30 % of rays cross one fibre is not one where every ray crosses 0.3 of one (that version
//! came out 25 % brighter than traced dual). The grid trades a fixed cost (traced nodes × lights × rays,
//! independent of image size and samples) for a blur of about 1.5 cells (the jitter box, then the tent of
//! the interpolation). Storage is dense, capped at [`MAX_NODES`] per light.

use glam::{UVec3, Vec3};
use rayon::prelude::*;

use super::bvh::{NO_SEGMENT, Ray, SegmentBvh};
use super::light_sample;
use super::shadow_path::{PathSums, trace_sums};
use crate::dual::{DualTables, Terms};
use crate::scene::Light;
use crate::strands::groom::SplitMix64;

/// The paper's cell size, metres.
pub const PAPER_CELL: f32 = 0.005;
/// Shadow rays averaged per node.
pub const RAYS_PER_NODE: u32 = 4;

/// Most grid nodes per light (20 bytes each).
pub const MAX_NODES: u64 = 16 << 20;

/// Why a grid cannot be built.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum GridError {
    /// The cell is not a positive length.
    #[error("--cell {0}: the voxel grid's cell must be a positive number of metres")]
    Cell(f32),
    /// The grid would be too large.
    #[error(
        "--cell {cell}: a grid over the hair would have {nodes} nodes per light, more than {MAX_NODES}; use larger cells"
    )]
    TooLarge {
        /// The cell, metres.
        cell: f32,
        /// Nodes it would take.
        nodes: u64,
    },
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
        Self {
            shadowed: s,
            transmittance: s * (-p.neg_ln_af).exp(),
            variance: s * p.sigma_f2,
        }
    }

    fn scaled(self, k: f32) -> Self {
        Self {
            shadowed: k * self.shadowed,
            transmittance: k * self.transmittance,
            variance: k * self.variance,
        }
    }

    fn plus(self, o: Self) -> Self {
        Self {
            shadowed: self.shadowed + o.shadowed,
            transmittance: self.transmittance + o.transmittance,
            variance: self.variance + o.variance,
        }
    }

    /// As path sums: n = s̄ (the shading's lit/behind weight), Σ −ln a_f and σ_f² given that the ray is shadowed.
    fn path(self) -> PathSums {
        if self.shadowed <= 0.0 {
            return PathSums::default();
        }
        PathSums {
            n: self.shadowed,
            neg_ln_af: -(self.transmittance / self.shadowed).max(Vec3::splat(1e-30)).ln(),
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
    /// Whether each node was traced (a corner of a cell holding fibre); the others hold zeros.
    traced: Vec<bool>,
}

impl ShadowGrid {
    /// Builds the grid over the fibres' bounds with cells of `cell` metres, tracing
    /// [`RAYS_PER_NODE`] jittered shadow rays per node and light at the corners of cells that hold fibre,
    /// in parallel; deterministic. T_f's factor per crossing is `terms`'s ([`DualTables::path_forward`]).
    pub fn build(
        bvh: &SegmentBvh,
        tables: &DualTables,
        terms: Terms,
        lights: &[Light],
        cell: f32,
    ) -> Result<Self, GridError> {
        if !(cell > 0.0 && cell.is_finite()) {
            return Err(GridError::Cell(cell));
        }
        let (lo, hi) = bvh.bounds();
        let origin = lo;
        let per_axis = if lo.cmple(hi).all() {
            ((hi - lo) / cell).floor() + 2.0
        } else {
            Vec3::ZERO
        };
        let count = per_axis.to_array().iter().map(|&n| n as f64).product::<f64>();
        if count > MAX_NODES as f64 {
            return Err(GridError::TooLarge {
                cell,
                nodes: count as u64,
            });
        }
        let nodes = per_axis.as_uvec3();
        let needed = corners_of_occupied_cells(bvh, origin, cell, nodes);
        let values = lights
            .iter()
            .map(|light| {
                needed
                    .par_iter()
                    .enumerate()
                    .map(|(i, &traced)| {
                        if !traced {
                            return Moments::default();
                        }
                        let node = origin + cell * index_to_node(i, nodes).as_vec3();
                        let sum = (0..RAYS_PER_NODE).fold(Moments::default(), |acc, k| {
                            let mut g = SplitMix64::stream(0x9e1d, i as u64, k as u64);
                            let p = node + cell * (Vec3::new(g.f32(), g.f32(), g.f32()) - 0.5);
                            let (dir, dist, _) = light_sample(light, p);
                            acc.plus(Moments::of_ray(trace_sums(
                                bvh,
                                tables,
                                terms,
                                &Ray { origin: p, dir },
                                dist,
                                NO_SEGMENT,
                            )))
                        });
                        sum.scaled(1.0 / RAYS_PER_NODE as f32)
                    })
                    .collect()
            })
            .collect();
        Ok(Self {
            origin,
            cell,
            nodes,
            values,
            traced: needed,
        })
    }

    /// Nodes per axis.
    pub fn nodes(&self) -> UVec3 {
        self.nodes
    }

    /// Lights the grid holds.
    pub fn lights(&self) -> usize {
        self.values.len()
    }

    /// Nodes traced (per light).
    pub fn traced_nodes(&self) -> usize {
        self.traced.iter().filter(|&&t| t).count()
    }

    /// The shadow path to light `light` at `p`: the trilinear interpolation of the eight surrounding nodes'
    /// averages (nothing crossed outside the grid; shaded points, on fibres, are always inside).
    pub fn path(&self, light: usize, p: Vec3) -> PathSums {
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

    /// `layers` layers (y = 0, 0.01, …) of 41 fibres along z, 1 mm apart in x from `x0`, radius 0.4 mm, each
    /// layer shifted by ⅓ mm: a vertical ray crosses each layer with probability 0.8, and the layers' gaps do
    /// not overlap.
    fn slab(x0: f32, layers: u32) -> Vec<[Vec3; 2]> {
        (0..layers)
            .flat_map(|l| (0..41).map(move |i| (l, i)))
            .map(|(l, i)| {
                let (x, y) = (x0 + 0.001 * (i as f32 + l as f32 / 3.0), 0.01 * l as f32);
                [Vec3::new(x, y, -0.05), Vec3::new(x, y, 0.05)]
            })
            .collect()
    }

    fn grid_over(lines: &[[Vec3; 2]]) -> (SegmentBvh, ShadowGrid) {
        let bvh = SegmentBvh::new(&Strands::from_polylines(lines.iter().map(|l| &l[..]), 4e-4));
        let tables = bake_tables(
            &FiberParams::default(),
            TableDims {
                theta: 16,
                ..TableDims::default()
            },
        );
        let light = [Light::Directional {
            direction: -Vec3::Y,
            irradiance: Vec3::ONE,
        }];
        let grid = ShadowGrid::build(&bvh, &tables, Terms::DUAL, &light, PAPER_CELL).unwrap();
        (bvh, grid)
    }

    /// Lit from above: at the bottom layer nearly every ray is shadowed, at the top few, and deeper points
    /// see more attenuation and more spread.
    #[test]
    fn grid_averages_what_lies_between_a_node_and_the_light() {
        let (_, grid) = grid_over(&slab(-0.02, 3));
        let mean_at = |y: f32| {
            let mut g = SplitMix64::new(2);
            let k = 200;
            let sum = (0..k).fold(PathSums::default(), |acc, _| {
                let p = grid.path(0, Vec3::new(0.03 * g.f32() - 0.015, y, 0.08 * g.f32() - 0.04));
                PathSums {
                    n: acc.n + p.n,
                    neg_ln_af: acc.neg_ln_af + p.neg_ln_af,
                    sigma_f2: acc.sigma_f2 + p.sigma_f2,
                }
            });
            (sum.n / k as f32, sum.neg_ln_af.x / k as f32, sum.sigma_f2 / k as f32)
        };
        let (bottom, top) = (mean_at(0.0), mean_at(0.02));
        // From the bottom layer every ray crosses one of the two layers above; the top layer is shadowed only
        // by its own fibres, blurred over a cell.
        assert!(
            bottom.0 > 0.9 && bottom.0 <= 1.0,
            "shadowed fraction at the bottom: {bottom:?}"
        );
        assert!(top.0 < 0.7, "shadowed fraction at the top: {top:?}");
        assert!(
            bottom.1 > top.1 && bottom.2 > top.2,
            "deeper is darker and wider: {bottom:?} {top:?}"
        );
        assert_eq!(
            grid.path(0, Vec3::new(0.0, -0.05, 0.0)),
            PathSums::default(),
            "outside the grid"
        );
        let tables = bake_tables(
            &FiberParams::default(),
            TableDims {
                theta: 16,
                ..TableDims::default()
            },
        );
        let bvh = SegmentBvh::new(&Strands::from_polylines(slab(0.0, 1).iter().map(|l| &l[..]), 4e-4));
        assert_eq!(
            ShadowGrid::build(&bvh, &tables, Terms::DUAL, &[], 0.0).unwrap_err(),
            GridError::Cell(0.0)
        );
        let too_fine = ShadowGrid::build(&bvh, &tables, Terms::DUAL, &[], 1e-5).unwrap_err();
        assert!(
            matches!(too_fine, GridError::TooLarge { nodes, .. } if nodes > MAX_NODES),
            "{too_fine}"
        );
    }

    /// Every point on a fibre looks up traced nodes only, and the empty space between two slabs is not traced.
    #[test]
    fn only_cells_holding_fibre_are_traced_and_they_cover_every_fibre_point() {
        let mut lines = slab(-0.2, 2);
        lines.extend(slab(0.2, 2));
        let (bvh, grid) = grid_over(&lines);
        let total = grid.nodes().element_product() as usize;
        assert!(
            grid.traced_nodes() * 3 < total,
            "{} of {total} traced",
            grid.traced_nodes()
        );
        let mut g = SplitMix64::new(9);
        for _ in 0..5000 {
            let piece = &bvh.segments[g.below(bvh.segments.len() as u64) as usize];
            let p = piece.p0.lerp(piece.p1, g.f32()) + piece.r0 * 0.99 * (Vec3::new(g.f32(), g.f32(), 0.0) - 0.5);
            let base = ((p - grid.origin) / grid.cell).floor().as_uvec3();
            for corner in 0..8u32 {
                let c = base + UVec3::new(corner & 1, (corner >> 1) & 1, corner >> 2);
                assert!(grid.traced[node_to_index(c, grid.nodes)], "{p}: corner {c} untraced");
            }
        }
    }

    /// Node values linear in position come back exactly at any point (trilinear interpolation is exact for
    /// linear data), including the ratio E[s T_f]/E[s].
    #[test]
    fn lookups_interpolate_trilinearly() {
        let nodes = UVec3::new(4, 5, 6);
        let count = nodes.element_product() as usize;
        let linear = |q: Vec3| 0.1 + 0.02 * q.x + 0.03 * q.y + 0.05 * q.z;
        let values = (0..count)
            .map(|i| {
                let q = index_to_node(i, nodes).as_vec3();
                Moments {
                    shadowed: 0.5,
                    transmittance: Vec3::splat(0.5 * linear(q)),
                    variance: 0.5 * 2.0 * linear(q),
                }
            })
            .collect();
        let grid = ShadowGrid {
            origin: Vec3::splat(-1.0),
            cell: 0.5,
            nodes,
            values: vec![values],
            traced: vec![true; count],
        };
        let mut g = SplitMix64::new(4);
        for _ in 0..200 {
            let q = Vec3::new(3.0 * g.f32(), 4.0 * g.f32(), 5.0 * g.f32());
            let p = grid.path(0, grid.origin + grid.cell * q);
            assert!((p.n - 0.5).abs() < 1e-5, "{p:?}");
            assert!(
                ((-p.neg_ln_af.y).exp() - linear(q)).abs() < 1e-4 && (p.sigma_f2 - 2.0 * linear(q)).abs() < 1e-4,
                "{q}: {p:?}"
            );
        }
    }
}
