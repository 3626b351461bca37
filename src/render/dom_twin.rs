//! CPU twin of the deep opacity maps, stage by stage: pass 1's nearest hair depth (the light-facing ribbons
//! rasterised at texel centres and stored at half precision, as the Rgba16Float target stores them), pass 2's
//! fixed-point counts (the segment walk of `shaders/deep_opacity_accumulate.wgsl`) and the material's lookup
//! (`hair_count` in `shaders/hair/deep_opacity.wgsl`). `tests/gpu_twin.rs` compares its n with the GPU's per pixel.

use glam::{UVec2, Vec2, Vec3};

use super::deep_opacity::{COUNT_SCALE, DeepOpacitySettings, HEAD_BIAS_TEXELS, HairBounds, MAX_LAYERS, NO_HAIR_DEPTH};
use super::lights::{LightSource, MapView, light_view};
use crate::head::{HeadShape, HeadSphere};

/// Fixed point of a sum of crossings (or of crossings × layer position), as pass 2 adds it atomically.
fn fixed(x: f32) -> u32 {
    (x * COUNT_SCALE + 0.5) as u32
}
use crate::dual::ShadowPath;
use crate::dual::neighbours::{HairMedium, MediumAt};
use crate::strands::Strands;
use crate::strands::ribbons::ribbons;

/// Cumulative hair count at `dz` past the first hair (the CPU twin of `layered_count` in
/// `shaders/hair/deep_opacity.wgsl`). Each layer's `count` is spread uniformly over the widest interval inside
/// the layer centred on its hair's mean position there (`moment` / `count`, 0 at the layer's start, 1 at its
/// end), so a layer whose hair fills only its front part is wholly in front of a point just behind that hair.
/// Spread over the whole layer, the points on the far side of a back-lit groom (the deep layers are the widest,
/// and the last ends at the view box's far side) read a fraction of the hair in front of them.
pub fn layered_count(dz: f32, counts: &[f32], moments: &[f32], ends: &[f32]) -> f32 {
    let (mut n, mut start) = (0.0, 0.0);
    for ((&c, &m), &end) in counts.iter().zip(moments).zip(ends) {
        if dz < start {
            break;
        }
        if c > 0.0 {
            n += c * layer_share((dz - start) / (end - start).max(1e-9), c, m);
        }
        start = end;
    }
    n
}

/// The share of a layer's `count` in front of position `t` in it (0 at its start, 1 at its end): the count
/// spread uniformly over the widest interval inside the layer centred on its mean position `moment / count`.
fn layer_share(t: f32, count: f32, moment: f32) -> f32 {
    let mean = (moment / count).clamp(0.0, 1.0);
    let half = mean.min(1.0 - mean);
    ((t - mean + half) / (2.0 * half).max(1e-6)).clamp(0.0, 1.0)
}

/// The layer of a hair sample `dz` past the first hair, and its position in it (0 at the layer's start, 1 at
/// its end; past the last layer in use: the last, at 1), for the cumulative `ends` in use.
pub fn layer_position(dz: f32, ends: &[f32]) -> (usize, f32) {
    let layer = ends.iter().filter(|&&e| dz >= e).count().min(ends.len() - 1);
    let start = if layer == 0 { 0.0 } else { ends[layer - 1] };
    (layer, ((dz - start) / (ends[layer] - start).max(1e-9)).clamp(0.0, 1.0))
}

/// Pass 2's walk of one segment, the CPU twin of `accumulate` in `shaders/deep_opacity_accumulate.wgsl`: the
/// (texel, map depth, width in texels, expected crossings) samples of a segment with ends `a`, `b` at map texel
/// coordinates (x, y), map depths `da`, `db` and radii `ra`, `rb` (scene units), a texel being `texel.x +
/// texel.y · depth` wide ([`MapView::texel`]). The crossings sum to the mean width × the projected length, as a
/// rasterised ribbon's coverage does.
pub fn segment_samples(
    a: Vec2,
    b: Vec2,
    (da, db): (f32, f32),
    (ra, rb): (f32, f32),
    texel: Vec2,
    resolution: u32,
) -> Vec<(UVec2, f32, f32, f32)> {
    let span = (b - a).abs();
    let steps = (span.max_element().ceil() as u32).max(1);
    let share = (b - a).length() / steps as f32;
    (0..steps)
        .filter_map(|s| {
            let t = (s as f32 + 0.5) / steps as f32;
            let p = a.lerp(b, t);
            (p.cmpge(Vec2::ZERO).all() && p.cmplt(Vec2::splat(resolution as f32)).all()).then(|| {
                let depth = da + t * (db - da);
                let width = 2.0 * (ra + t * (rb - ra)) / (texel.x + texel.y * depth);
                (p.as_uvec2(), depth, width, width * share)
            })
        })
        .collect()
}

/// One light's maps as the GPU builds them.
#[derive(Clone, Debug)]
pub struct LightMaps {
    /// Texels per side.
    pub resolution: u32,
    /// Where the light is.
    pub source: LightSource,
    /// How the maps see the hair (as `light_view` gives it).
    pub view: MapView,
    /// Pass 1: nearest hair map depth per texel, scene units ([`NO_HAIR_DEPTH`] where none).
    pub first_depth: Vec<f32>,
    /// Pass 1: nearest head-mesh map depth per texel ([`NO_HAIR_DEPTH`] where none, and without a mesh head).
    pub head_depth: Vec<f32>,
    /// A sphere head, which the material tests exactly rather than through the maps.
    head_sphere: Option<HeadSphere>,
    /// Pass 2: fixed-point crossings per texel and layer (× [`COUNT_SCALE`]).
    pub counts: Vec<[u32; MAX_LAYERS]>,
    /// Pass 2: fixed-point Σ crossings × position in the layer per texel and layer (× [`COUNT_SCALE`]).
    pub moments: Vec<[u32; MAX_LAYERS]>,
    /// Pass 2: fixed-point Σ crossings × the share of the texel each fibre covers, per texel (all layers).
    pub overlaps: Vec<u32>,
    /// Layers in use.
    layers: usize,
    /// Cumulative layer ends in use, scene units past the first hair.
    ends: [f32; MAX_LAYERS],
}

/// A world point as the maps see it: texel coordinates (x right, y down), map depth, and 1/w of its clip
/// position (1 for a directional light; ≤ 0 behind a point light).
#[derive(Clone, Copy, Debug)]
struct Projected {
    texel: Vec2,
    depth: f32,
    inv_w: f32,
}

impl LightMaps {
    /// Builds both passes for `strands` lit by `source`, over the strands' bounds as `spawn_hair` sets them.
    pub fn build(strands: &Strands, source: LightSource, settings: &DeepOpacitySettings) -> Self {
        let (min, max) = strands.bounds();
        let r = settings.resolution;
        let view = light_view(source, HairBounds { min, max }, r);
        let mut maps = Self {
            resolution: r,
            source,
            view,
            first_depth: vec![NO_HAIR_DEPTH; (r * r) as usize],
            head_depth: vec![NO_HAIR_DEPTH; (r * r) as usize],
            head_sphere: None,
            counts: vec![[0; MAX_LAYERS]; (r * r) as usize],
            moments: vec![[0; MAX_LAYERS]; (r * r) as usize],
            overlaps: vec![0; (r * r) as usize],
            layers: settings.layers.clamp(1, MAX_LAYERS as u32) as usize,
            ends: settings.resolved_ends(view.span),
        };
        maps.draw_nearest_depth(strands);
        maps.accumulate(strands);
        maps
    }

    /// Texel coordinates, map depth and 1/w of a world point.
    fn project(&self, p: Vec3) -> Projected {
        let c = self.view.clip_from_world * p.extend(1.0);
        let r = self.resolution as f32;
        let inv_w = if c.w > 0.0 { 1.0 / c.w } else { 0.0 };
        Projected {
            texel: Vec2::new((0.5 * c.x * inv_w + 0.5) * r, (0.5 - 0.5 * c.y * inv_w) * r),
            depth: self.view.depth(p),
            inv_w,
        }
    }

    /// Pass 1: every segment's ribbon (at least a texel wide, facing the light as `ribbon_vertex` turns it:
    /// towards the camera's position, or its view direction when orthographic) as two triangles; a texel
    /// takes the nearest depth of the triangles covering its centre.
    fn draw_nearest_depth(&mut self, strands: &Strands) {
        let rib = ribbons(strands);
        let view_back: Vec3 = self.view.transform.back().into();
        let corner = |v: usize| {
            let c = rib.centers[v];
            let to_eye = match self.source {
                LightSource::Directional(_) => view_back,
                LightSource::Point(at) => (at - c).normalize_or(view_back),
            };
            let side = rib.tangents[v].cross(to_eye).try_normalize().unwrap_or(Vec3::X);
            let drawn = rib.widths[v].max(self.view.texel_at(self.view.depth(c)));
            self.project(c + side * (0.5 * rib.sides[v] * drawn))
        };
        let corners: Vec<Projected> = (0..rib.centers.len()).map(corner).collect();
        let mut depth = std::mem::take(&mut self.first_depth);
        for tri in rib.indices.chunks_exact(3) {
            self.draw_triangle(&mut depth, [0, 1, 2].map(|k| corners[tri[k] as usize]));
        }
        self.first_depth = depth.into_iter().map(half_toward_zero).collect();
    }

    /// The maps with the head the material sees beside them: a sphere as it is, a mesh drawn into pass 1
    /// (`shaders/head_depth.wgsl`), its nearest depth per texel stored at half precision as the hair's is.
    pub fn with_head(mut self, head: Option<&HeadShape>) -> Self {
        let head = match head {
            None => return self,
            Some(HeadShape::Sphere(s)) => {
                self.head_sphere = Some(*s);
                return self;
            }
            Some(HeadShape::Mesh(m)) => m,
        };
        let corners: Vec<Projected> = head.positions().iter().map(|&p| self.project(p)).collect();
        let mut depth = std::mem::take(&mut self.head_depth);
        for tri in head.triangles() {
            self.draw_triangle(&mut depth, tri.map(|k| corners[k as usize]));
        }
        self.head_depth = depth.into_iter().map(half_toward_zero).collect();
        self
    }

    /// Whether the head shadows `world` from this light, as the material decides (the shaders' `head_shadows`): a
    /// sphere exactly; a mesh when its nearest depth in the point's texel lies more than [`HEAD_BIAS_TEXELS`]
    /// texels in front of the point.
    pub fn head_blocks(&self, world: Vec3) -> bool {
        if let Some(sphere) = self.head_sphere {
            return sphere.blocks(world, self.source.towards(world), self.source.distance(world));
        }
        self.texel_of(world)
            .is_some_and(|t| t.head_dz > HEAD_BIAS_TEXELS * self.view.texel_at(t.depth))
    }

    /// Nearest-depth raster of one triangle into `target` at texel centres, the depth interpolated
    /// perspective-correctly (affine in the world, as the GPU interpolates it); triangles reaching behind a point
    /// light are skipped.
    fn draw_triangle(&self, target: &mut [f32], p: [Projected; 3]) {
        if p.iter().any(|q| q.inv_w <= 0.0) {
            return;
        }
        let [p0, p1, p2] = p.map(|q| q.texel);
        let edge = |a: Vec2, b: Vec2, c: Vec2| (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
        let area = edge(p0, p1, p2);
        if area == 0.0 {
            return;
        }
        let r = self.resolution as f32;
        let lo = p0.min(p1).min(p2).floor().max(Vec2::ZERO);
        let hi = p0.max(p1).max(p2).ceil().min(Vec2::splat(r));
        let inv_w = Vec3::new(p[0].inv_w, p[1].inv_w, p[2].inv_w);
        let depth = Vec3::new(p[0].depth, p[1].depth, p[2].depth);
        for y in lo.y as u32..hi.y as u32 {
            for x in lo.x as u32..hi.x as u32 {
                let c = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                let w = Vec3::new(edge(p1, p2, c), edge(p2, p0, c), edge(p0, p1, c)) / area;
                if w.min_element() < 0.0 {
                    continue;
                }
                let world = w * inv_w;
                let z = world.dot(depth) / world.element_sum();
                let d = &mut target[(y * self.resolution + x) as usize];
                *d = d.min(z);
            }
        }
    }

    /// Pass 2: each segment's walk adds its rounded fixed-point crossings, and crossings × position, to the
    /// layer its depth past the first hair falls in, and crossings × the share of the texel the fibre covers
    /// (its width in texels, at most 1) to the texel's overlap. Segments reaching behind a point light are
    /// skipped, as the GPU skips them.
    fn accumulate(&mut self, strands: &Strands) {
        let ends = self.ends;
        for (_, i) in strands.segments() {
            let (a, b) = (self.project(strands.points[i]), self.project(strands.points[i + 1]));
            if a.inv_w <= 0.0 || b.inv_w <= 0.0 {
                continue;
            }
            let radii = (strands.radius[i], strands.radius[i + 1]);
            for (t, depth, width, crossings) in segment_samples(
                a.texel,
                b.texel,
                (a.depth, b.depth),
                radii,
                self.view.texel,
                self.resolution,
            ) {
                let at = (t.y * self.resolution + t.x) as usize;
                let (layer, position) = layer_position(depth - self.first_depth[at], &ends[..self.layers]);
                self.counts[at][layer] += fixed(crossings);
                self.moments[at][layer] += fixed(crossings * position);
                self.overlaps[at] += fixed(crossings * width.min(1.0));
            }
        }
    }

    /// The material's lookup for a point on a fibre `width` wide: what lies between it and the light. The
    /// traced shadow ray skips the fibre it starts on, but pass 2 counted that fibre at its centre line, in the
    /// layer around the point: so the lookup is made one fibre width towards the light, and the fibre's own
    /// expected crossing there (its texel share, min(1, width in texels)) is taken out of its layer's share.
    /// Nothing outside the map (or behind a point light).
    pub fn shadow_path(&self, world: Vec3, width: f32) -> ShadowPath {
        self.lookup(world, width)
            .map_or(ShadowPath::poisson(0.0), |(texel, n, _)| texel.path(n))
    }

    /// The fibres behind the same point along the light (away from it), for the local backscatter's depth
    /// of hair: the texel's total count less [`LightMaps::shadow_path`]'s n and the fibre itself; ∞ outside
    /// the map (nothing known, so the semi-infinite volume).
    pub fn hair_behind(&self, world: Vec3, width: f32) -> f32 {
        self.lookup(world, width)
            .map_or(f32::INFINITY, |(texel, n, own)| (texel.total() - n - own).max(0.0))
    }

    /// The texel one fibre width towards the light from `world`, the count n in front of the point without
    /// the fibre's own crossing, and that fibre's texel share.
    fn lookup(&self, world: Vec3, width: f32) -> Option<(Texel<'_>, f32, f32)> {
        let texel = self.texel_of(world + self.source.towards(world) * width)?;
        let mut n = texel.count(texel.dz);
        let own = (width / self.view.texel_at(texel.depth)).min(1.0);
        let (k, t) = layer_position(texel.dz, texel.ends);
        if texel.dz >= 0.0 && texel.counts[k] > 0.0 {
            n -= own.min(texel.counts[k]) * layer_share(t, texel.counts[k], texel.moments[k]);
        }
        Some((texel, n, own))
    }

    /// The scene-unit depth of the hair along the light (the maps' view box).
    pub fn span(&self) -> f32 {
        self.view.span
    }

    /// The texel a world point falls in, unfixed, and the point's depth in it; `None` outside the map.
    fn texel_of(&self, world: Vec3) -> Option<Texel<'_>> {
        let p = self.project(world);
        let r = self.resolution as f32;
        if p.inv_w <= 0.0 || p.texel.x < 0.0 || p.texel.y < 0.0 || p.texel.x >= r || p.texel.y >= r {
            return None;
        }
        let at = (p.texel.y as u32 * self.resolution + p.texel.x as u32) as usize;
        let unfix = |words: &[u32; MAX_LAYERS]| words.map(|c| c as f32 / COUNT_SCALE);
        Some(Texel {
            counts: unfix(&self.counts[at]),
            moments: unfix(&self.moments[at]),
            ends: &self.ends[..self.layers],
            overlap: self.overlaps[at] as f32 / COUNT_SCALE,
            depth: p.depth,
            dz: p.depth - self.first_depth[at],
            head_dz: p.depth - self.head_depth[at],
        })
    }
}

/// One texel of the maps, unfixed, as seen from a point in it (on the stack: the cone's march reads 24 a sample).
struct Texel<'a> {
    /// Every layer's count and moment; those past the layers in use (`ends.len()`) are not read.
    counts: [f32; MAX_LAYERS],
    moments: [f32; MAX_LAYERS],
    /// Cumulative ends of the layers in use.
    ends: &'a [f32],
    overlap: f32,
    /// The point's map depth.
    depth: f32,
    /// The point's depth past the texel's first hair.
    dz: f32,
    /// The point's depth past the texel's nearest head-mesh surface.
    head_dz: f32,
}

impl Texel<'_> {
    /// The cumulative count at `dz` past the first hair.
    fn count(&self, dz: f32) -> f32 {
        let l = self.ends.len();
        layered_count(dz, &self.counts[..l], &self.moments[..l], self.ends)
    }

    /// The count over all the layers in use: every fibre a ray through the texel crosses.
    fn total(&self) -> f32 {
        self.counts[..self.ends.len()].iter().sum()
    }

    /// The shadow path of `n` crossings of this texel's fibres.
    fn path(&self, n: f32) -> ShadowPath {
        ShadowPath::Count {
            n: n.max(0.0),
            coverage: mean_coverage(self.overlap, self.total()),
        }
    }
}

/// The maps as a density for the forward light along the cone: at a point, the hair count towards the light and the
/// count's growth over `len` along the light around it. Directional lights only look along one texel column; for a
/// point light the depth axis stands in for the ray's.
impl HairMedium for LightMaps {
    fn at(&self, q: Vec3, len: f32) -> MediumAt {
        let Some(texel) = self.texel_of(q) else {
            return MediumAt {
                n: 0.0,
                crossings: 0.0,
                lit: true,
            };
        };
        let grown = texel.count(texel.dz + 0.5 * len) - texel.count(texel.dz - 0.5 * len);
        MediumAt {
            n: texel.count(texel.dz).max(0.0),
            crossings: grown.max(0.0),
            lit: !self.head_blocks(q),
        }
    }
}

/// `x` stored at half precision as lavapipe stores it in the Rgba16Float target: rounded towards zero. Rounded
/// to nearest instead, the twin's n was off the GPU's by more than 0.05 fibres on 0.17 % of the twin test's
/// pixels (directional light) and 0.79 % (point light), against 0.04 % and 0.17 % (`tests/gpu_twin.rs`).
fn half_toward_zero(x: f32) -> f32 {
    let h = half::f16::from_f32(x);
    if h.to_f32().abs() > x.abs() {
        half::f16::from_bits(h.to_bits() - 1).to_f32()
    } else {
        h.to_f32()
    }
}

/// The crossing-weighted mean share of the texel its fibres cover (`overlap` / `count`, 0 without hair).
fn mean_coverage(overlap: f32, count: f32) -> f32 {
    if count > 0.0 {
        (overlap / count).clamp(0.0, 1.0)
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layered_count_spreads_each_layer_around_its_mean() {
        let (counts, ends) = ([2.0, 4.0, 8.0], [1.0, 2.0, 4.0]);
        // Hair spread evenly (mean position ½): a linear share over the whole layer.
        let even = [1.0, 2.0, 4.0];
        assert_eq!(layered_count(-1.0, &counts, &even, &ends), 0.0);
        assert_eq!(layered_count(0.5, &counts, &even, &ends), 1.0);
        assert_eq!(layered_count(1.5, &counts, &even, &ends), 4.0);
        assert_eq!(layered_count(3.0, &counts, &even, &ends), 10.0);
        assert_eq!(layered_count(9.0, &counts, &even, &ends), 14.0);
        // The last layer's hair in its front tenth (mean 0.05, spread over 0–0.1): a point a fifth of the way
        // in is behind all of it, one at 0.05 behind half.
        let front = [1.0, 2.0, 0.4];
        assert_eq!(layered_count(2.4, &counts, &front, &ends), 14.0);
        assert!((layered_count(2.1, &counts, &front, &ends) - 10.0).abs() < 1e-5);
        // Hair at the layer's end (mean 1): a step there.
        let back = [1.0, 2.0, 8.0];
        assert_eq!(layered_count(3.9, &counts, &back, &ends), 6.0);
        assert_eq!(layered_count(4.5, &counts, &back, &ends), 14.0);
    }

    #[test]
    fn layer_position_counts_from_the_layer_start() {
        let ends = [1.0, 2.0, 4.0];
        assert_eq!(layer_position(0.25, &ends), (0, 0.25));
        assert_eq!(layer_position(1.0, &ends), (1, 0.0));
        assert_eq!(layer_position(3.0, &ends), (2, 0.5));
        assert_eq!(
            layer_position(9.0, &ends),
            (2, 1.0),
            "past the last layer: the last, at its end"
        );
        assert_eq!(layer_position(-0.1, &ends), (0, 0.0));
    }

    #[test]
    fn segment_walk_adds_width_times_length() {
        for (a, b) in [
            (Vec2::new(3.2, 4.9), Vec2::new(11.7, 8.1)),
            (Vec2::new(5.5, 5.5), Vec2::new(5.6, 5.7)),
            (Vec2::new(2.0, 9.0), Vec2::new(2.0, 1.0)),
        ] {
            let samples = segment_samples(a, b, (0.1, 0.3), (0.04, 0.02), Vec2::new(1.0, 0.0), 16);
            let total: f32 = samples.iter().map(|s| s.3).sum();
            let expected = 0.06 * (b - a).length();
            assert!(
                (total - expected).abs() < 1e-3 * expected.max(1e-3),
                "{a} → {b}: {total} vs {expected}"
            );
            assert!(samples.iter().all(|s| (0.1..=0.3).contains(&s.1)));
        }
        let clipped = segment_samples(
            Vec2::new(-4.0, 2.0),
            Vec2::new(4.0, 2.0),
            (0.0, 0.0),
            (0.5, 0.5),
            Vec2::new(1.0, 0.0),
            16,
        );
        assert_eq!(clipped.len(), 4, "samples outside the map are dropped");
    }

    /// A slab of parallel strands lit head-on, by a directional light and by a point light 1 m in front: the
    /// first depth is the slab's near face, and points behind the slab see, on average, every row's expected
    /// crossings (width / spacing), as exact counting would.
    #[test]
    fn maps_count_a_slab_of_strands() {
        for source in [
            LightSource::Directional(Vec3::NEG_Z),
            LightSource::Point(Vec3::new(0.0, 0.0, -1.0)),
        ] {
            count_a_slab(source);
        }
    }

    fn count_a_slab(source: LightSource) {
        let (rows, radius, gap, spacing) = (5, 2e-4, 4e-3, 2e-3);
        let lines: Vec<[Vec3; 2]> = (0..rows)
            .flat_map(|k| {
                (0..40).map(move |j| {
                    let (x, z) = (-0.04 + spacing * j as f32, gap * k as f32);
                    [Vec3::new(x, -0.04, z), Vec3::new(x, 0.04, z)]
                })
            })
            .collect();
        let strands = Strands::from_polylines(lines.iter().map(|l| l.as_slice()), radius);
        let settings = DeepOpacitySettings {
            resolution: 128,
            ..DeepOpacitySettings::default()
        };
        let maps = LightMaps::build(&strands, source, &settings);
        let read = |p: Vec3| match maps.shadow_path(p, 0.0) {
            ShadowPath::Count { n, coverage } => (n, coverage),
            other => panic!("maps read {other:?}"),
        };
        // Light travels +z: the first row (z = 0) is nearest. Behind the last row, averaged across the strands,
        // a point sees five rows of 2r / spacing expected crossings each; where there is hair, of fibres
        // covering 2r / texel of a texel each.
        let behind: Vec<(f32, f32)> = (0..300)
            .map(|k| read(Vec3::new(-0.03 + 2e-4 * k as f32, 0.01, 0.05)))
            .collect();
        let mean_n = behind.iter().map(|b| b.0).sum::<f32>() / 300.0;
        let expected = rows as f32 * 2.0 * radius / spacing;
        assert!(
            (mean_n - expected).abs() < 0.05 * expected,
            "{source:?}: {mean_n} vs {expected}"
        );
        let texel = maps.view.texel_at(maps.view.depth(Vec3::new(0.0, 0.0, 0.008)));
        let covered: Vec<f32> = behind.iter().filter(|b| b.0 > 0.0).map(|b| b.1).collect();
        let coverage = covered.iter().sum::<f32>() / covered.len() as f32;
        assert!(
            (coverage - 2.0 * radius / texel).abs() < 0.05 * coverage,
            "{coverage} vs {}",
            2.0 * radius / texel
        );
        assert_eq!(
            read(Vec3::new(0.0, 0.0, -0.01)).0,
            0.0,
            "nothing lies in front of the first row"
        );
        // On a fibre of the last row, stacked behind the four in front: their crossings, not its own.
        let width = 2.0 * radius;
        let on_fibre: f32 = (0..100)
            .map(
                |k| match maps.shadow_path(Vec3::new(-0.04 + spacing * 20.0, -0.03 + 6e-4 * k as f32, 0.016), width) {
                    ShadowPath::Count { n, .. } => n,
                    other => panic!("maps read {other:?}"),
                },
            )
            .sum::<f32>()
            / 100.0;
        let in_front = (rows - 1) as f32 * (width / texel).min(1.0);
        assert!(
            (on_fibre - in_front).abs() < 0.03 * in_front,
            "{on_fibre} vs {in_front}"
        );
        let covered = maps.first_depth.iter().filter(|&&d| d < NO_HAIR_DEPTH).count();
        let first_row = maps.view.depth(Vec3::ZERO);
        let near = maps
            .first_depth
            .iter()
            .filter(|&&d| (d - first_row).abs() < 1e-3)
            .count();
        let nearer = maps.first_depth.iter().filter(|&&d| d < first_row - 1e-3).count();
        assert_eq!(nearer, 0, "{source:?}: no hair lies in front of the first row");
        // Seen from a point light, the rows behind show through the first row's gaps (their rays diverge).
        let seen = if matches!(source, LightSource::Directional(_)) {
            covered
        } else {
            covered / 2
        };
        assert!(
            covered > 0 && near >= seen,
            "{source:?}: the drawn texels see the first row: {near} of {covered}"
        );
    }
}
