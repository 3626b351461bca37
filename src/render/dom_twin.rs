//! CPU twin of the deep opacity maps, stage by stage: pass 1's nearest hair depth (the light-facing ribbons
//! rasterised at texel centres and stored at half precision, as the Rgba16Float target stores them), pass 2's
//! fixed-point counts (the segment walk of `shaders/deep_opacity_accumulate.wgsl`) and the material's lookup
//! (`hair_count` in `shaders/hair/deep_opacity.wgsl`). `tests/gpu_twin.rs` compares its n with the GPU's per pixel.

use glam::{Mat4, UVec2, Vec2, Vec3};

use super::deep_opacity::{COUNT_SCALE, DeepOpacitySettings, HairBounds, MAX_LAYERS, NO_HAIR_DEPTH, light_view};
use crate::strands::Strands;
use crate::strands::ribbons::ribbons;

/// Cumulative hair count at `dz` past the first hair: whole layers before it plus a linear share of its own
/// (the CPU twin of `layered_count` in `shaders/hair/deep_opacity.wgsl`).
pub fn layered_count(dz: f32, counts: &[f32], ends: &[f32]) -> f32 {
    let (mut n, mut start) = (0.0, 0.0);
    for (c, &end) in counts.iter().zip(ends) {
        if dz >= end {
            n += c;
        } else {
            n += c * (dz - start).max(0.0) / (end - start).max(1e-9);
            break;
        }
        start = end;
    }
    n
}

/// Pass 2's walk of one segment, the CPU twin of `accumulate` in `shaders/deep_opacity_accumulate.wgsl`: the
/// (texel, depth along the light, expected crossings) samples of a segment with ends `a`, `b` at map texel
/// coordinates (x, y), depths along the light `da`, `db` and widths `wa`, `wb` in texels. The crossings sum to
/// the mean width × the projected length, as a rasterised ribbon's coverage does.
pub fn segment_samples(
    a: Vec2,
    b: Vec2,
    (da, db): (f32, f32),
    (wa, wb): (f32, f32),
    resolution: u32,
) -> Vec<(UVec2, f32, f32)> {
    let span = (b - a).abs();
    let steps = (span.max_element().ceil() as u32).max(1);
    let share = (b - a).length() / steps as f32;
    (0..steps)
        .filter_map(|s| {
            let t = (s as f32 + 0.5) / steps as f32;
            let p = a.lerp(b, t);
            (p.cmpge(Vec2::ZERO).all() && p.cmplt(Vec2::splat(resolution as f32)).all())
                .then(|| (p.as_uvec2(), da + t * (db - da), (wa + t * (wb - wa)) * share))
        })
        .collect()
}

/// One light's maps as the GPU builds them.
#[derive(Clone, Debug)]
pub struct LightMaps {
    /// Texels per side.
    pub resolution: u32,
    /// World → the light's orthographic clip space (as `light_view` gives it).
    pub clip_from_world: Mat4,
    /// Unit direction towards the light.
    pub towards_light: Vec3,
    /// Pass 1: nearest hair depth along the light's travel per texel, scene units ([`NO_HAIR_DEPTH`] where none).
    pub first_depth: Vec<f32>,
    /// Pass 2: fixed-point crossings per texel and layer (× [`COUNT_SCALE`]).
    pub counts: Vec<[u32; MAX_LAYERS]>,
    /// Layers in use.
    layers: usize,
    /// Cumulative layer ends in use, scene units past the first hair.
    ends: [f32; MAX_LAYERS],
}

impl LightMaps {
    /// Builds both passes for `strands` lit from `towards_light`, over the strands' bounds as `spawn_hair` sets them.
    pub fn build(strands: &Strands, towards_light: Vec3, settings: &DeepOpacitySettings) -> Self {
        let (min, max) = strands.bounds();
        let dir = towards_light.normalize_or(Vec3::Y);
        let (transform, size, clip_from_world) = light_view(dir, HairBounds { min, max });
        let r = settings.resolution;
        let mut maps = Self {
            resolution: r,
            clip_from_world,
            towards_light: dir,
            first_depth: vec![NO_HAIR_DEPTH; (r * r) as usize],
            counts: vec![[0; MAX_LAYERS]; (r * r) as usize],
            layers: settings.layers.clamp(1, MAX_LAYERS as u32) as usize,
            ends: settings.resolved_ends(size),
        };
        maps.draw_nearest_depth(strands, transform.back().into(), size / r as f32);
        maps.accumulate(strands, size / r as f32);
        maps
    }

    /// Texel coordinates (x right, y down) and depth along the light's travel of a world point.
    fn project(&self, p: Vec3) -> Vec3 {
        let c = self.clip_from_world * p.extend(1.0);
        let r = self.resolution as f32;
        Vec3::new((0.5 * c.x + 0.5) * r, (0.5 - 0.5 * c.y) * r, p.dot(-self.towards_light))
    }

    /// Pass 1: every segment's ribbon (at least a texel wide, facing the light as `ribbon_vertex` turns it)
    /// as two triangles; a texel takes the nearest depth of the triangles covering its centre.
    fn draw_nearest_depth(&mut self, strands: &Strands, view_back: Vec3, texel: f32) {
        let rib = ribbons(strands);
        let corner = |v: usize| {
            let side = rib.tangents[v].cross(view_back).try_normalize().unwrap_or(Vec3::X);
            let drawn = rib.widths[v].max(texel);
            self.project(rib.centers[v] + side * (0.5 * rib.sides[v] * drawn))
        };
        let corners: Vec<Vec3> = (0..rib.centers.len()).map(corner).collect();
        for tri in rib.indices.chunks_exact(3) {
            self.draw_triangle([0, 1, 2].map(|k| corners[tri[k] as usize]));
        }
        for d in &mut self.first_depth {
            *d = half::f16::from_f32(*d).to_f32();
        }
    }

    /// Nearest-depth raster of one triangle (texel xy, depth z) at texel centres; depth is affine (orthographic).
    fn draw_triangle(&mut self, [p0, p1, p2]: [Vec3; 3]) {
        let edge = |a: Vec3, b: Vec3, c: Vec2| (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
        let area = edge(p0, p1, p2.truncate());
        if area == 0.0 {
            return;
        }
        let r = self.resolution as f32;
        let lo = p0.min(p1).min(p2).truncate().floor().max(Vec2::ZERO);
        let hi = p0.max(p1).max(p2).truncate().ceil().min(Vec2::splat(r));
        for y in lo.y as u32..hi.y as u32 {
            for x in lo.x as u32..hi.x as u32 {
                let c = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                let w = Vec3::new(edge(p1, p2, c), edge(p2, p0, c), edge(p0, p1, c)) / area;
                if w.min_element() < 0.0 {
                    continue;
                }
                let z = w.dot(Vec3::new(p0.z, p1.z, p2.z));
                let d = &mut self.first_depth[(y * self.resolution + x) as usize];
                *d = d.min(z);
            }
        }
    }

    /// Pass 2: each segment's walk adds its rounded fixed-point crossings to the layer its depth past the
    /// first hair falls in (past the last layer in use: the last).
    fn accumulate(&mut self, strands: &Strands, texel: f32) {
        let layers = self.layers;
        for (_, i) in strands.segments() {
            let (a, b) = (self.project(strands.points[i]), self.project(strands.points[i + 1]));
            let widths = (2.0 * strands.radius[i] / texel, 2.0 * strands.radius[i + 1] / texel);
            for (t, depth, crossings) in
                segment_samples(a.truncate(), b.truncate(), (a.z, b.z), widths, self.resolution)
            {
                let at = (t.y * self.resolution + t.x) as usize;
                let dz = depth - self.first_depth[at];
                let past = self.ends.iter().filter(|&&e| dz >= e).count();
                self.counts[at][past.min(layers - 1)] += (crossings * COUNT_SCALE + 0.5) as u32;
            }
        }
    }

    /// The material's lookup: the hair count between `world` and the light (0 outside the map).
    pub fn hair_count(&self, world: Vec3) -> f32 {
        let p = self.project(world);
        let r = self.resolution as f32;
        if p.x < 0.0 || p.y < 0.0 || p.x >= r || p.y >= r {
            return 0.0;
        }
        let at = (p.y as u32 * self.resolution + p.x as u32) as usize;
        let counts = self.counts[at].map(|c| c as f32 / COUNT_SCALE);
        layered_count(
            p.z - self.first_depth[at],
            &counts[..self.layers],
            &self.ends[..self.layers],
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layered_count_interpolates_within_a_layer() {
        let counts = [2.0, 4.0, 8.0];
        let ends = [1.0, 2.0, 4.0];
        assert_eq!(layered_count(-1.0, &counts, &ends), 0.0);
        assert_eq!(layered_count(0.5, &counts, &ends), 1.0);
        assert_eq!(layered_count(1.5, &counts, &ends), 4.0);
        assert_eq!(layered_count(3.0, &counts, &ends), 10.0);
        assert_eq!(layered_count(9.0, &counts, &ends), 14.0);
    }

    #[test]
    fn segment_walk_adds_width_times_length() {
        for (a, b) in [
            (Vec2::new(3.2, 4.9), Vec2::new(11.7, 8.1)),
            (Vec2::new(5.5, 5.5), Vec2::new(5.6, 5.7)),
            (Vec2::new(2.0, 9.0), Vec2::new(2.0, 1.0)),
        ] {
            let samples = segment_samples(a, b, (0.1, 0.3), (0.08, 0.04), 16);
            let total: f32 = samples.iter().map(|s| s.2).sum();
            let expected = 0.06 * (b - a).length();
            assert!(
                (total - expected).abs() < 1e-3 * expected.max(1e-3),
                "{a} → {b}: {total} vs {expected}"
            );
            assert!(samples.iter().all(|s| (0.1..=0.3).contains(&s.1)));
        }
        let clipped = segment_samples(Vec2::new(-4.0, 2.0), Vec2::new(4.0, 2.0), (0.0, 0.0), (1.0, 1.0), 16);
        assert_eq!(clipped.len(), 4, "samples outside the map are dropped");
    }

    /// A slab of parallel strands lit head-on: the first depth is the slab's near face, and points behind the
    /// slab see, on average, every row's expected crossings (width / spacing), as exact counting would.
    #[test]
    fn maps_count_a_slab_of_strands() {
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
        let maps = LightMaps::build(&strands, Vec3::NEG_Z, &settings);
        // Light travels +z: the first row (z = 0) is nearest. Behind the last row, averaged across the strands,
        // a point sees five rows of 2r / spacing expected crossings each.
        let behind: f32 = (0..300)
            .map(|k| maps.hair_count(Vec3::new(-0.03 + 2e-4 * k as f32, 0.01, 0.05)))
            .sum::<f32>()
            / 300.0;
        let expected = rows as f32 * 2.0 * radius / spacing;
        assert!((behind - expected).abs() < 0.05 * expected, "{behind} vs {expected}");
        let front = maps.hair_count(Vec3::new(0.0, 0.0, -0.01));
        assert_eq!(front, 0.0, "nothing lies in front of the first row");
        let covered = maps.first_depth.iter().filter(|&&d| d < NO_HAIR_DEPTH).count();
        let near = maps.first_depth.iter().filter(|&&d| d.abs() < 1e-3).count();
        assert!(
            covered > 0 && near == covered,
            "every drawn texel sees the first row: {near} of {covered}"
        );
    }
}
