//! A bounding-volume hierarchy over strand segments, and the ray–fibre hit that all reference renderers share.
//!
//! Geometry: each segment is hit as **a ribbon facing the ray** of the strand's width, i.e. a capped
//! cylinder hit when the distance from the ray to the segment's axis is ≤ the (linearly interpolated)
//! radius. The hit lies on the ray at its closest approach to the axis, and the signed perpendicular
//! distance over the radius is the fibre offset h ∈ [−1, 1] that the near-field fibre (pbrt's `h = −1 + 2v`)
//! needs. This is exactly what the rasteriser draws (camera-facing ribbons of width 2r) and the silhouette
//! of a true cylinder; h is uniform across the projected width, as the far field assumes.
//!
//! Build ([`build`]): each segment is cut into pieces at most [`PIECE_RADII`] radii long (a slanted hair
//! segment's box is mostly empty; shorter pieces have tight boxes), then binned SAH on piece centroids, collapsed
//! into 4-wide nodes. Traversal: front-to-back with a fixed stack, four child boxes per step. A piece is hit
//! exactly as its part of the segment; hits report the piece, and `skip` ignores every piece of the segment a ray leaves **and of its two
//! neighbours on the strand**: consecutive capped segments overlap around their shared point, so a ray leaving
//! one near a joint would otherwise be shadowed by the next (a self-shadow the continuous fibre has not; it made
//! blond paths 1 % darker than Mitsuba's curves). A neighbour can also shadow for real, on the inside of a
//! sharp bend; the shipped wavy groom bends up to about 37° between segments at its wave crests, where only
//! rays grazing the inner side would meet the next segment, and those are skipped too.

use glam::{Vec3, Vec4};

mod build;
use build::{Prim, WideNode};

/// No segment: the `skip` value when nothing is to be ignored.
pub const NO_SEGMENT: u32 = u32::MAX;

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
    nodes: Vec<WideNode>,
    bounds: (Vec3, Vec3),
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
        let (nodes, bounds) = build::build(&mut prims);
        let order: Vec<usize> = prims.iter().map(|p| p.index as usize).collect();
        Self {
            segments: order.iter().map(|&i| segments[i]).collect(),
            strand: order.iter().map(|&i| strand[i]).collect(),
            parent: order.iter().map(|&i| parent[i]).collect(),
            segment_count,
            nodes,
            bounds,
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
        self.bounds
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
        // Finite inverses: a zero direction component gives ±1e30 rather than ±∞, so a box face through the
        // origin gives 0, not ∞ · 0 = NaN.
        let inv = ray.dir.recip().clamp(Vec3::splat(-1e30), Vec3::splat(1e30));
        let (origin, inv) = (ray.origin.to_array().map(Vec4::splat), inv.to_array().map(Vec4::splat));
        // (child, count, entry distance): a wide node (count 0) or a leaf's pieces.
        let mut stack = [(0u32, 0u32, 0.0f32); STACK];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let (child, count, near) = stack[top];
            if near > t_max {
                continue;
            }
            if count > 0 {
                for i in child..child + count {
                    match visit(i, t_max) {
                        Some(t) => t_max = t,
                        None => return,
                    }
                }
                continue;
            }
            let n = &self.nodes[child as usize];
            let (mut enter, mut leave) = (Vec4::ZERO, Vec4::splat(t_max));
            for axis in 0..3 {
                let t0 = (n.min[axis] - origin[axis]) * inv[axis];
                let t1 = (n.max[axis] - origin[axis]) * inv[axis];
                enter = enter.max(t0.min(t1));
                leave = leave.min(t0.max(t1));
            }
            let hit = enter.cmple(leave).bitmask();
            // Missed and unused lanes enter at −∞ and sort last; the rest are pushed farthest first, so that the
            // nearest is visited next (a 4-input sorting network, descending).
            let mut kids = [(0u32, 0u32, f32::NEG_INFINITY); 4];
            let mut k = 0;
            for lane in (0..n.lanes as usize).filter(|l| hit & (1 << l) != 0) {
                kids[k] = (n.child[lane], n.count[lane], enter[lane]);
                k += 1;
            }
            for (i, j) in [(0, 1), (2, 3), (0, 2), (1, 3), (1, 2)] {
                if kids[i].2 < kids[j].2 {
                    kids.swap(i, j);
                }
            }
            for &kid in &kids[..k] {
                if top < STACK {
                    stack[top] = kid;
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

    /// Calls `crossed(piece)` once per fibre the ray passes through in (0, t_max), outside `skip`'s segment and
    /// its neighbours. Hits on consecutive segments of one strand within two fibre diameters of each other along
    /// the ray are one fibre (a ray through a joint passes both segments' caps); a strand the ray meets at two
    /// places counts twice. The piece reported is the first along the strand.
    pub fn for_each_crossing(&self, ray: &Ray, t_max: f32, skip: u32, mut crossed: impl FnMut(u32)) {
        let mut hits: Vec<(u32, u32, f32, f32, u32)> = Vec::new();
        self.traverse(ray, t_max, |i, t_max| {
            if let Some((t, _, r)) = intersect_segment(ray, &self.segments[i as usize], 0.0, t_max)
                && self.not_skipped(i, skip)
            {
                hits.push((self.strand[i as usize], self.parent[i as usize], t, r, i));
            }
            Some(t_max)
        });
        hits.sort_unstable_by_key(|&(strand, parent, _, _, i)| (strand, parent, i));
        let mut last: Option<(u32, u32, f32, f32)> = None;
        for (strand, parent, t, r, i) in hits {
            let same_fibre =
                last.is_some_and(|(s, p, tp, rp)| s == strand && parent - p <= 1 && (t - tp).abs() <= 4.0 * r.max(rp));
            if !same_fibre {
                crossed(i);
            }
            last = Some((strand, parent, t, r));
        }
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
mod tests;
