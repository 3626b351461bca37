//! Building the hierarchy: binned SAH over piece centroids into a binary tree (recursing in parallel with
//! rayon), then collapsed into 4-wide nodes whose four child boxes sit side by side, so that traversal tests
//! all four against a ray in one pass of 4-lane vector arithmetic (as Embree's and pbrt-v4's wide BVHs do).

use glam::{Vec3, Vec4};

const BINS: usize = 16;
/// Most pieces in a leaf.
const MAX_LEAF: usize = 4;
const PARALLEL_BELOW: usize = 4096;

/// Binary node of the build: an interior node's left child follows it; `index` is the right child (count 0)
/// or the first piece of a leaf (count > 0).
#[derive(Clone, Copy, Debug)]
struct BinaryNode {
    min: Vec3,
    index: u32,
    max: Vec3,
    count: u32,
}

/// Up to four children's boxes, one axis per vector and one child per lane.
#[derive(Clone, Copy, Debug)]
pub(super) struct WideNode {
    /// Box minima: x, y, z of each lane.
    pub min: [Vec4; 3],
    /// Box maxima: x, y, z of each lane.
    pub max: [Vec4; 3],
    /// Per lane: a wide node's index (count 0) or a leaf's first piece.
    pub child: [u32; 4],
    /// Per lane: pieces in the leaf, 0 for an inner node.
    pub count: [u32; 4],
    /// Lanes in use (1 to 4).
    pub lanes: u32,
}

/// A piece as the build sees it: its box, centroid and index before reordering.
#[derive(Clone, Copy)]
pub(super) struct Prim {
    pub min: Vec3,
    pub max: Vec3,
    pub centroid: Vec3,
    pub index: u32,
}

fn union(prims: &[Prim]) -> (Vec3, Vec3, Vec3, Vec3) {
    prims.iter().fold(
        (Vec3::INFINITY, Vec3::NEG_INFINITY, Vec3::INFINITY, Vec3::NEG_INFINITY),
        |(a, b, c, d), p| (a.min(p.min), b.max(p.max), c.min(p.centroid), d.max(p.centroid)),
    )
}

fn area(min: Vec3, max: Vec3) -> f32 {
    let d = (max - min).max(Vec3::ZERO);
    d.x * d.y + d.y * d.z + d.z * d.x
}

/// A split: pieces whose centroid falls in bins `..=last` along `axis` go left.
#[derive(Clone, Copy)]
struct Split {
    axis: usize,
    lo: f32,
    scale: f32,
    last: usize,
}

impl Split {
    /// The bin of a centroid: the one function both the cost and the partition use, so they agree.
    fn bin(&self, centroid: Vec3) -> usize {
        (((centroid[self.axis] - self.lo) * self.scale) as usize).min(BINS - 1)
    }
}

/// Best binned-SAH split, or `None` when a leaf is cheaper or nothing separates.
fn best_split(prims: &[Prim], cmin: Vec3, cmax: Vec3) -> Option<Split> {
    let mut best: (f32, Option<Split>) = (f32::INFINITY, None);
    for axis in 0..3 {
        let (lo, hi) = (cmin[axis], cmax[axis]);
        if hi - lo <= 1e-12 {
            continue;
        }
        let mut split = Split {
            axis,
            lo,
            scale: BINS as f32 / (hi - lo),
            last: 0,
        };
        let mut bins = [(0usize, Vec3::INFINITY, Vec3::NEG_INFINITY); BINS];
        for p in prims {
            let b = split.bin(p.centroid);
            bins[b] = (bins[b].0 + 1, bins[b].1.min(p.min), bins[b].2.max(p.max));
        }
        let mut right = [0.0f32; BINS];
        let (mut n, mut bmin, mut bmax) = (0, Vec3::INFINITY, Vec3::NEG_INFINITY);
        for b in (1..BINS).rev() {
            (n, bmin, bmax) = (n + bins[b].0, bmin.min(bins[b].1), bmax.max(bins[b].2));
            right[b] = n as f32 * area(bmin, bmax);
        }
        let (mut n, mut bmin, mut bmax) = (0, Vec3::INFINITY, Vec3::NEG_INFINITY);
        for b in 0..BINS - 1 {
            (n, bmin, bmax) = (n + bins[b].0, bmin.min(bins[b].1), bmax.max(bins[b].2));
            let cost = n as f32 * area(bmin, bmax) + right[b + 1];
            if n > 0 && n < prims.len() && cost < best.0 {
                split.last = b;
                best = (cost, Some(split));
            }
        }
    }
    best.1
}

/// Builds the subtree of `prims` (whose first element is segment slot `base`); node indices are local.
fn build_binary(prims: &mut [Prim], base: u32) -> Vec<BinaryNode> {
    let (min, max, cmin, cmax) = union(prims);
    let leaf = vec![BinaryNode {
        min,
        max,
        index: base,
        count: prims.len() as u32,
    }];
    if prims.len() <= MAX_LEAF {
        return leaf;
    }
    // Both sides non-empty, or the recursion would never end.
    let mid = match best_split(prims, cmin, cmax) {
        Some(split) => {
            let mut i = 0;
            for j in 0..prims.len() {
                if split.bin(prims[j].centroid) <= split.last {
                    prims.swap(i, j);
                    i += 1;
                }
            }
            i
        }
        None => 0,
    };
    let mid = if mid == 0 || mid == prims.len() {
        prims.len() / 2
    } else {
        mid
    };
    let (l, r) = prims.split_at_mut(mid);
    let mid = mid as u32;
    let (left, right) = if l.len() + r.len() > PARALLEL_BELOW {
        rayon::join(|| build_binary(l, base), || build_binary(r, base + mid))
    } else {
        (build_binary(l, base), build_binary(r, base + mid))
    };
    let right_at = 1 + left.len() as u32;
    let mut nodes = Vec::with_capacity(1 + left.len() + right.len());
    nodes.push(BinaryNode {
        min,
        max,
        index: right_at,
        count: 0,
    });
    nodes.extend(left.into_iter().map(|n| shift(n, 1)));
    nodes.extend(right.into_iter().map(|n| shift(n, right_at)));
    nodes
}

fn shift(mut n: BinaryNode, by: u32) -> BinaryNode {
    if n.count == 0 {
        n.index += by;
    }
    n
}

/// Builds the wide tree over `prims` (reordering them into leaf order) and returns it with the bounds of all.
pub(super) fn build(prims: &mut [Prim]) -> (Vec<WideNode>, (Vec3, Vec3)) {
    if prims.is_empty() {
        return (Vec::new(), (Vec3::INFINITY, Vec3::NEG_INFINITY));
    }
    let binary = build_binary(prims, 0);
    let mut wide = Vec::with_capacity(binary.len() / 2 + 1);
    collapse(&binary, 0, &mut wide);
    (wide, (binary[0].min, binary[0].max))
}

/// Appends the wide node standing for binary node `at` (and, depth first, those below it); returns its index.
/// Its lanes are `at`'s descendants, opened largest surface area first until four or all leaves; a binary leaf
/// at the root becomes a single lane.
fn collapse(binary: &[BinaryNode], at: usize, wide: &mut Vec<WideNode>) -> u32 {
    let mut lanes = vec![at];
    while lanes.len() < 4 {
        let open = (lanes.iter().enumerate())
            .filter(|(_, n)| binary[**n].count == 0)
            .max_by(|a, b| {
                let area_of = |n: usize| area(binary[n].min, binary[n].max);
                area_of(*a.1).total_cmp(&area_of(*b.1))
            })
            .map(|(k, _)| k);
        let Some(k) = open else { break };
        let n = lanes.swap_remove(k);
        lanes.extend([n + 1, binary[n].index as usize]);
    }
    let me = wide.len();
    let empty = Vec4::splat(f32::NAN);
    wide.push(WideNode {
        min: [empty; 3],
        max: [empty; 3],
        child: [0; 4],
        count: [0; 4],
        lanes: lanes.len() as u32,
    });
    for (lane, &n) in lanes.iter().enumerate() {
        let b = binary[n];
        let child = if b.count > 0 {
            b.index
        } else {
            collapse(binary, n, wide)
        };
        let w = &mut wide[me];
        for axis in 0..3 {
            w.min[axis][lane] = b.min[axis];
            w.max[axis][lane] = b.max[axis];
        }
        (w.child[lane], w.count[lane]) = (child, b.count);
    }
    me as u32
}
