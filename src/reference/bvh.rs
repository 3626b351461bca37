//! A bounding-volume hierarchy over strand segments, and the ray–fibre hit that all reference renderers share.
//!
//! Geometry: each segment is hit as **a ribbon facing the ray** of the strand's width, i.e. a capped
//! cylinder hit when the distance from the ray to the segment's axis is ≤ the (linearly interpolated)
//! radius. The hit lies on the ray at its closest approach to the axis, and the signed perpendicular
//! distance over the radius is the fibre offset h ∈ [−1, 1] that the near-field fibre (pbrt's `h = −1 + 2v`)
//! needs. This is exactly what the rasteriser draws (camera-facing ribbons of width 2r) and the silhouette
//! of a true cylinder; h is uniform across the projected width, as the far field assumes.
//!
//! Build: each segment is cut into pieces at most [`PIECE_RADII`] radii long (a slanted hair segment's box is
//! mostly empty; shorter pieces have tight boxes), then binned SAH (16 bins) on piece centroids, recursing in
//! parallel with rayon. Traversal: front-to-back with a fixed stack. A piece is hit exactly as its part of the
//! segment; hits report the piece, and `skip` ignores every piece of the segment a ray leaves **and of its two
//! neighbours on the strand**: consecutive capped segments overlap around their shared point, so a ray leaving
//! one near a joint would otherwise be shadowed by the next (a self-shadow the continuous fibre has not; it made
//! blond paths 1 % darker than Mitsuba's curves). A neighbour can also shadow for real, on the inside of a
//! sharp bend; the shipped wavy groom bends up to about 37° between segments at its wave crests, where only
//! rays grazing the inner side would meet the next segment, and those are skipped too.

use glam::Vec3;

/// No segment: the `skip` value when nothing is to be ignored.
pub const NO_SEGMENT: u32 = u32::MAX;

const BINS: usize = 16;
const MAX_LEAF: usize = 4;
const PARALLEL_BELOW: usize = 4096;
const STACK: usize = 64;
/// Longest piece, in radii of the segment (pieces per segment are capped at [`MAX_PIECES`]).
pub const PIECE_RADII: f32 = 64.0;
/// Most pieces one segment is cut into.
pub const MAX_PIECES: usize = 8;

/// One strand segment: a capped cylinder from `p0` to `p1` with radius varying linearly from `r0` to `r1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    /// Start point, scene units.
    pub p0: Vec3,
    /// Radius at `p0`, scene units.
    pub r0: f32,
    /// End point, scene units.
    pub p1: Vec3,
    /// Radius at `p1`, scene units.
    pub r1: f32,
}

impl Segment {
    /// Unit tangent, root to tip (+y when the segment is degenerate).
    pub fn tangent(&self) -> Vec3 {
        (self.p1 - self.p0).normalize_or(Vec3::Y)
    }

    /// The segment cut into equal pieces at most [`PIECE_RADII`] radii long (at most [`MAX_PIECES`]).
    pub fn pieces(&self) -> impl Iterator<Item = Segment> + '_ {
        let r = self.r0.min(self.r1).max(1e-12);
        let n = ((self.p1 - self.p0).length() / (PIECE_RADII * r))
            .ceil()
            .clamp(1.0, MAX_PIECES as f32) as usize;
        (0..n).map(move |k| {
            let (a, b) = (k as f32 / n as f32, (k + 1) as f32 / n as f32);
            Segment {
                p0: self.p0.lerp(self.p1, a),
                r0: self.r0 + a * (self.r1 - self.r0),
                p1: self.p0.lerp(self.p1, b),
                r1: self.r0 + b * (self.r1 - self.r0),
            }
        })
    }

    /// Axis-aligned bounds, radius included, `(min, max)`.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let r = Vec3::splat(self.r0.max(self.r1));
        (self.p0.min(self.p1) - r, self.p0.max(self.p1) + r)
    }
}

/// A ray; `dir` must be unit length.
#[derive(Clone, Copy, Debug)]
pub struct Ray {
    /// Origin, scene units.
    pub origin: Vec3,
    /// Unit direction.
    pub dir: Vec3,
}

/// Where a ray meets a fibre.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    /// Ray parameter (distance along the unit direction), scene units.
    pub t: f32,
    /// Index of the segment in [`SegmentBvh::segments`].
    pub segment: u32,
    /// Signed offset across the fibre, h ∈ [−1, 1], in the frame of [`Hit::frame`].
    pub h: f32,
}

/// Closest approach of a ray to a segment's axis: (ray parameter, squared distance, radius there, offset vector
/// from the axis to the ray).
fn closest_approach(ray: &Ray, seg: &Segment) -> (f32, f32, f32, Vec3) {
    let e = seg.p1 - seg.p0;
    let w = ray.origin - seg.p0;
    let (b, c, dd, ee) = (ray.dir.dot(e), e.dot(e), ray.dir.dot(w), e.dot(w));
    let den = c - b * b;
    let s = if den > 1e-12 * c.max(1e-30) {
        ((ee - dd * b) / den).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let t = s * b - dd;
    let q = ray.origin + t * ray.dir - (seg.p0 + s * e);
    (t, q.length_squared(), seg.r0 + s * (seg.r1 - seg.r0), q)
}

/// The ribbon-facing-the-ray hit of one segment in (t_min, t_max), if any.
pub fn intersect_segment(ray: &Ray, seg: &Segment, t_min: f32, t_max: f32) -> Option<(f32, Vec3, f32)> {
    let (t, d2, r, q) = closest_approach(ray, seg);
    (t > t_min && t < t_max && d2 <= r * r).then_some((t, q, r))
}

/// Axis-aligned node: an interior node's left child follows it; `index` is the right child (count 0) or the
/// first segment of a leaf (count > 0).
#[derive(Clone, Copy, Debug)]
struct Node {
    min: Vec3,
    index: u32,
    max: Vec3,
    count: u32,
}

/// The BVH and the segment pieces it indexes (reordered to leaf order).
#[derive(Clone, Debug)]
pub struct SegmentBvh {
    /// The pieces, in leaf order; a [`Hit::segment`] indexes this.
    pub segments: Vec<Segment>,
    /// Strand of each piece (same order as `segments`).
    pub strand: Vec<u32>,
    /// Index of the strand segment each piece was cut from (same order as `segments`).
    pub parent: Vec<u32>,
    /// Strand segments the pieces were cut from.
    pub segment_count: usize,
    nodes: Vec<Node>,
}

#[derive(Clone, Copy)]
struct Prim {
    min: Vec3,
    max: Vec3,
    centroid: Vec3,
    index: u32,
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

/// Best binned-SAH split: (axis, bin boundary) or `None` when a leaf is cheaper or nothing separates.
fn best_split(prims: &[Prim], cmin: Vec3, cmax: Vec3) -> Option<(usize, f32)> {
    let mut best = (f32::INFINITY, 0, 0.0);
    for axis in 0..3 {
        let (lo, hi) = (cmin[axis], cmax[axis]);
        if hi - lo <= 1e-12 {
            continue;
        }
        let scale = BINS as f32 / (hi - lo);
        let mut bins = [(0usize, Vec3::INFINITY, Vec3::NEG_INFINITY); BINS];
        for p in prims {
            let b = (((p.centroid[axis] - lo) * scale) as usize).min(BINS - 1);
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
                best = (cost, axis, lo + (b + 1) as f32 / scale);
            }
        }
    }
    best.0.is_finite().then_some((best.1, best.2))
}

/// Builds the subtree of `prims` (whose first element is segment slot `base`); node indices are local.
fn build(prims: &mut [Prim], base: u32) -> Vec<Node> {
    let (min, max, cmin, cmax) = union(prims);
    let leaf = vec![Node {
        min,
        max,
        index: base,
        count: prims.len() as u32,
    }];
    if prims.len() <= MAX_LEAF {
        return leaf;
    }
    let mid = match best_split(prims, cmin, cmax) {
        Some((axis, at)) => {
            let mut i = 0;
            for j in 0..prims.len() {
                if prims[j].centroid[axis] < at {
                    prims.swap(i, j);
                    i += 1;
                }
            }
            i
        }
        None => prims.len() / 2,
    };
    let (l, r) = prims.split_at_mut(mid);
    let mid = mid as u32;
    let (left, right) = if l.len() + r.len() > PARALLEL_BELOW {
        rayon::join(|| build(l, base), || build(r, base + mid))
    } else {
        (build(l, base), build(r, base + mid))
    };
    let right_at = 1 + left.len() as u32;
    let mut nodes = Vec::with_capacity(1 + left.len() + right.len());
    nodes.push(Node {
        min,
        max,
        index: right_at,
        count: 0,
    });
    nodes.extend(left.into_iter().map(|n| shift(n, 1)));
    nodes.extend(right.into_iter().map(|n| shift(n, right_at)));
    nodes
}

fn shift(mut n: Node, by: u32) -> Node {
    if n.count == 0 {
        n.index += by;
    }
    n
}

/// Ray against a node's box: entry distance, or `None` when missed within (0, t_max).
fn slab(n: &Node, origin: Vec3, inv: Vec3, t_max: f32) -> Option<f32> {
    let t0 = (n.min - origin) * inv;
    let t1 = (n.max - origin) * inv;
    let near = t0.min(t1).max_element().max(0.0);
    let far = t0.max(t1).min_element().min(t_max);
    (near <= far).then_some(near)
}

impl SegmentBvh {
    /// Builds the hierarchy over every segment of every strand (radius per point, linearly interpolated),
    /// each cut into [`Segment::pieces`].
    pub fn new(strands: &crate::strands::Strands) -> Self {
        let (mut segments, mut strand, mut parent) = (Vec::new(), Vec::new(), Vec::new());
        for (id, (k, i)) in strands.segments().enumerate() {
            let whole = Segment {
                p0: strands.points[i],
                r0: strands.radius[i],
                p1: strands.points[i + 1],
                r1: strands.radius[i + 1],
            };
            for piece in whole.pieces() {
                segments.push(piece);
                strand.push(k as u32);
                parent.push(id as u32);
            }
        }
        Self::from_pieces(segments, strand, parent, strands.segment_count())
    }

    /// Builds the hierarchy over the given segments as they are, uncut (`strand[i]` is segment i's strand);
    /// each strand's segments must come in order along it, since rays skip the neighbours i ± 1 on a strand.
    pub fn from_segments(segments: Vec<Segment>, strand: Vec<u32>) -> Self {
        let (parent, count) = ((0..segments.len() as u32).collect(), segments.len());
        Self::from_pieces(segments, strand, parent, count)
    }

    fn from_pieces(segments: Vec<Segment>, strand: Vec<u32>, parent: Vec<u32>, segment_count: usize) -> Self {
        use rayon::prelude::*;
        let mut prims: Vec<Prim> = segments
            .par_iter()
            .enumerate()
            .map(|(i, s)| {
                let (min, max) = s.bounds();
                Prim {
                    min,
                    max,
                    centroid: 0.5 * (s.p0 + s.p1),
                    index: i as u32,
                }
            })
            .collect();
        let nodes = if prims.is_empty() {
            Vec::new()
        } else {
            build(&mut prims, 0)
        };
        let order: Vec<usize> = prims.iter().map(|p| p.index as usize).collect();
        Self {
            segments: order.iter().map(|&i| segments[i]).collect(),
            strand: order.iter().map(|&i| strand[i]).collect(),
            parent: order.iter().map(|&i| parent[i]).collect(),
            segment_count,
            nodes,
        }
    }

    /// Whether piece `i` lies outside the segment of piece `skip` and its neighbours on the strand (or `skip` is
    /// [`NO_SEGMENT`]).
    fn not_skipped(&self, i: u32, skip: u32) -> bool {
        let (i, skip) = (i as usize, skip as usize);
        skip == NO_SEGMENT as usize
            || self.strand[i] != self.strand[skip]
            || self.parent[i].abs_diff(self.parent[skip]) > 1
    }

    /// Bounds of every piece, radii included, `(min, max)`; `(+∞, −∞)` when empty.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        self.nodes
            .first()
            .map_or((Vec3::INFINITY, Vec3::NEG_INFINITY), |n| (n.min, n.max))
    }

    /// Number of nodes (for statistics).
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Visits every leaf segment whose box the ray enters before `t_max`, nearest box first; `visit` returns
    /// the new `t_max` (shrink it to find the closest hit, keep it to see all) or `None` to stop.
    fn traverse(&self, ray: &Ray, mut t_max: f32, mut visit: impl FnMut(u32, f32) -> Option<f32>) {
        if self.nodes.is_empty() {
            return;
        }
        let inv = ray.dir.recip();
        let Some(near) = slab(&self.nodes[0], ray.origin, inv, t_max) else {
            return;
        };
        let mut stack = [(0u32, 0.0f32); STACK];
        stack[0] = (0, near);
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let (at, near) = stack[top];
            if near > t_max {
                continue;
            }
            let n = &self.nodes[at as usize];
            if n.count > 0 {
                for i in n.index..n.index + n.count {
                    match visit(i, t_max) {
                        Some(t) => t_max = t,
                        None => return,
                    }
                }
                continue;
            }
            let (l, r) = (at + 1, n.index);
            let dl = slab(&self.nodes[l as usize], ray.origin, inv, t_max).map(|d| (l, d));
            let dr = slab(&self.nodes[r as usize], ray.origin, inv, t_max).map(|d| (r, d));
            // Push the farther child first so that the nearer one is visited next.
            let (first, second) = match (dl, dr) {
                (Some(a), Some(b)) if a.1 > b.1 => (Some(a), Some(b)),
                (a, b) => (b, a),
            };
            for child in [first, second].into_iter().flatten() {
                if top < STACK {
                    stack[top] = child;
                    top += 1;
                }
            }
        }
    }

    /// The closest hit in (0, t_max), ignoring `skip`'s segment (the one the ray leaves) and its neighbours.
    pub fn intersect(&self, ray: &Ray, t_max: f32, skip: u32) -> Option<Hit> {
        let mut best = None;
        self.traverse(ray, t_max, |i, t_max| {
            match intersect_segment(ray, &self.segments[i as usize], 0.0, t_max) {
                Some((t, q, r)) if self.not_skipped(i, skip) => {
                    best = Some((t, i, q, r));
                    Some(t)
                }
                _ => Some(t_max),
            }
        });
        best.map(|(t, segment, q, r)| Hit {
            t,
            segment,
            h: (q.dot(self.frame(segment, ray.dir).v) / r).clamp(-1.0, 1.0),
        })
    }

    /// Whether anything other than `skip`'s segment and its neighbours lies on the ray in (0, t_max).
    pub fn occluded(&self, ray: &Ray, t_max: f32, skip: u32) -> bool {
        let mut hit = false;
        self.traverse(ray, t_max, |i, t_max| {
            hit = intersect_segment(ray, &self.segments[i as usize], 0.0, t_max).is_some() && self.not_skipped(i, skip);
            (!hit).then_some(t_max)
        });
        hit
    }

    /// Calls `crossed(piece)` for every piece outside `skip`'s segment and its neighbours that the ray passes
    /// through in (0, t_max).
    pub fn for_each_crossing(&self, ray: &Ray, t_max: f32, skip: u32, mut crossed: impl FnMut(u32)) {
        self.traverse(ray, t_max, |i, t_max| {
            if intersect_segment(ray, &self.segments[i as usize], 0.0, t_max).is_some() && self.not_skipped(i, skip) {
                crossed(i);
            }
            Some(t_max)
        });
    }

    /// The fibre frame of segment `i` seen along `dir`: x = tangent, z = the direction back towards the ray's
    /// origin projected onto the normal plane, y = z × x. In it h > 0 on the +y side, as pbrt's curve frame
    /// (x = ∂p/∂u, z = the normal facing the ray, h = −1 + 2v along ∂p/∂v = y), so that the R lobe leaves at
    /// φ_i − φ_o = −2 asin h.
    pub fn frame(&self, i: u32, dir: Vec3) -> crate::fiber::frame::FiberFrame {
        let u = self.segments[i as usize].tangent();
        let z = (-dir - u * (-dir).dot(u)).normalize_or(u.any_orthonormal_vector());
        crate::fiber::frame::FiberFrame::new(u, z.cross(u))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::strands::groom::SplitMix64;

    fn random_segments(n: usize, seed: u64) -> Vec<Segment> {
        let mut g = SplitMix64::new(seed);
        (0..n)
            .map(|_| {
                let p0 = Vec3::new(g.f32(), g.f32(), g.f32());
                let d = Vec3::new(g.f32() - 0.5, g.f32() - 0.5, g.f32() - 0.5) * 0.1;
                Segment {
                    p0,
                    r0: 0.004,
                    p1: p0 + d,
                    r1: 0.002,
                }
            })
            .collect()
    }

    #[test]
    fn bvh_agrees_with_brute_force() {
        let segs = random_segments(3000, 7);
        let bvh = SegmentBvh::from_segments(segs.clone(), (0..3000).collect());
        let mut g = SplitMix64::new(9);
        for _ in 0..500 {
            let origin = Vec3::new(g.f32(), g.f32(), -0.5);
            let dir = Vec3::new(g.f32() - 0.5, g.f32() - 0.5, 1.0).normalize();
            let ray = Ray { origin, dir };
            let brute = segs
                .iter()
                .filter_map(|s| intersect_segment(&ray, s, 0.0, 10.0))
                .map(|h| h.0);
            let brute_t = brute.clone().fold(f32::INFINITY, f32::min);
            let hit = bvh.intersect(&ray, 10.0, NO_SEGMENT);
            assert_eq!(hit.is_some(), brute_t.is_finite());
            if let Some(h) = hit {
                assert!((h.t - brute_t).abs() < 1e-6 && h.h.abs() <= 1.0);
                assert!(bvh.occluded(&ray, 10.0, NO_SEGMENT));
                assert!(!bvh.occluded(&ray, 10.0, NO_SEGMENT) || h.t < 10.0);
            }
            let mut n = 0;
            bvh.for_each_crossing(&ray, 10.0, NO_SEGMENT, |_| n += 1);
            assert_eq!(n, brute.count());
        }
    }

    #[test]
    fn pieces_act_as_their_segment() {
        let line = [
            Vec3::new(0.0, -1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(0.0, 1.0, 2.0),
        ];
        let bvh = SegmentBvh::new(&crate::strands::Strands::from_polylines([&line[..]], 0.01));
        assert_eq!(
            (bvh.segment_count, bvh.segments.len()),
            (2, 8),
            "2 m at 1 cm radius: 64 radii a piece"
        );
        let ray = Ray {
            origin: Vec3::new(0.005, 0.3, 5.0),
            dir: -Vec3::Z,
        };
        let hit = bvh.intersect(&ray, 10.0, NO_SEGMENT).unwrap();
        assert!((hit.t - 5.0).abs() < 1e-4 && (hit.h.abs() - 0.5).abs() < 1e-3);
        assert!(
            bvh.intersect(&ray, 10.0, hit.segment).is_none(),
            "every piece of the left segment is skipped"
        );
        let mut crossed = 0;
        bvh.for_each_crossing(&ray, 10.0, NO_SEGMENT, |_| crossed += 1);
        assert_eq!(crossed, 1, "one crossing, not one per piece");
    }

    /// A straight strand cannot shadow itself, however it is cut into segments: rays leaving a segment near
    /// either joint, in any direction but along the axis, pass its neighbours' overlapping caps.
    #[test]
    fn a_strand_does_not_shadow_itself_at_its_joints() {
        let line: Vec<Vec3> = (0..5).map(|i| Vec3::new(0.0, i as f32 * 0.1, 0.0)).collect();
        let bvh = SegmentBvh::new(&crate::strands::Strands::from_polylines([&line[..]], 0.01));
        let from = (0..bvh.segments.len() as u32)
            .find(|&i| bvh.parent[i as usize] == 1)
            .unwrap();
        let mut g = SplitMix64::new(5);
        for k in 0..2000 {
            let y = if k % 2 == 0 {
                0.1 + 0.004 * g.f32()
            } else {
                0.2 - 0.004 * g.f32()
            };
            let origin = Vec3::new(0.008 * (2.0 * g.f32() - 1.0), y, 0.0);
            let dir = Vec3::new(2.0 * g.f32() - 1.0, 2.0 * g.f32() - 1.0, 2.0 * g.f32() - 1.0).normalize();
            if dir.y.abs() > 0.95 {
                continue; // along the axis inside the tube: no surface ray leaves that way
            }
            let ray = Ray { origin, dir };
            assert!(!bvh.occluded(&ray, 10.0, from), "{origin} → {dir}");
            assert!(bvh.intersect(&ray, 10.0, from).is_none(), "{origin} → {dir}");
        }
    }

    /// Two strands laid end to end: a ray leaving the first one's tip is shadowed by the second one's root,
    /// although their segment indices are consecutive (neighbours are skipped within a strand only).
    #[test]
    fn the_next_strand_is_not_a_neighbour() {
        let (a, b) = ([Vec3::ZERO, Vec3::Y * 0.1], [Vec3::Y * 0.1, Vec3::Y * 0.2]);
        let bvh = SegmentBvh::new(&crate::strands::Strands::from_polylines([&a[..], &b[..]], 0.01));
        let from = (0..bvh.segments.len() as u32)
            .find(|&i| bvh.strand[i as usize] == 0)
            .unwrap();
        let ray = Ray {
            origin: Vec3::new(0.0, 0.098, 0.0),
            dir: Vec3::new(0.3, 1.0, 0.0).normalize(),
        };
        assert!(
            bvh.occluded(&ray, 10.0, from),
            "the other strand's root shadows the tip"
        );
    }

    #[test]
    fn offset_is_signed_distance_over_radius() {
        let seg = Segment {
            p0: Vec3::new(0.0, -1.0, 0.0),
            r0: 0.1,
            p1: Vec3::new(0.0, 1.0, 0.0),
            r1: 0.1,
        };
        let bvh = SegmentBvh::from_segments(vec![seg], vec![0]);
        let ray = Ray {
            origin: Vec3::new(0.05, 0.0, 5.0),
            dir: -Vec3::Z,
        };
        let hit = bvh.intersect(&ray, 10.0, NO_SEGMENT).unwrap();
        assert!((hit.t - 5.0).abs() < 1e-5 && (hit.h.abs() - 0.5).abs() < 1e-4);
        let frame = bvh.frame(0, ray.dir);
        assert!((frame.w - Vec3::Z).length() < 1e-6, "local z faces the viewer");
        assert!(bvh.intersect(&ray, 10.0, 0).is_none(), "skipped");
        let miss = Ray {
            origin: Vec3::new(0.11, 0.0, 5.0),
            dir: -Vec3::Z,
        };
        assert!(bvh.intersect(&miss, 10.0, NO_SEGMENT).is_none());
    }
}
