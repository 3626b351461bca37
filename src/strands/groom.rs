//! Procedural grooms, deterministic from a seed: straight, wavy or curly strands grown from a sphere-cap
//! scalp, bent down by gravity, kept outside the head, optionally clumped. Saved as `*.groom.ron`.
//!
//! Every strand draws from its own random stream (seed, strand index), so the result does not depend on
//! thread count or order: strands are generated in parallel with rayon.

use std::f32::consts::TAU;

use glam::{Quat, Vec3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::Strands;
use super::parting::Parting;

/// Most points a recipe may ask for (strands × points per strand): 50M, 800 MB of strands.
pub const MAX_GROOM_POINTS: u64 = 50_000_000;

/// SplitMix64 (Steele et al. 2014): a tiny, fast, seedable generator for grooms and tests.
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator starting from `seed`.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    /// The stream for item `index` of kind `stream` under `seed`: independent of any other item's.
    pub fn stream(seed: u64, stream: u64, index: u64) -> Self {
        let mut g = Self(seed ^ stream.wrapping_mul(0xd6e8_feb8_6659_fd93));
        Self(g.next_u64() ^ index.wrapping_mul(0x9e37_79b9_7f4a_7c15))
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Uniform integer in [0, n) (0 when n = 0).
    pub fn below(&mut self, n: u64) -> u64 {
        if n == 0 { 0 } else { self.next_u64() % n }
    }
}

/// How strands curl around their centre line.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Style {
    /// No offset from the gravity-bent centre line.
    Straight,
    /// A planar sine wave across the strand.
    Wavy {
        /// Wave amplitude, scene units (metres; e.g. 0.008).
        amplitude: f32,
        /// Wavelength along the strand, scene units (e.g. 0.06).
        wavelength: f32,
    },
    /// A helix around the centre line.
    Curly {
        /// Helix radius, scene units (e.g. 0.006).
        radius: f32,
        /// Length of one turn along the strand, scene units (e.g. 0.025).
        pitch: f32,
    },
}

/// Where strands grow: a spherical cap (the scalp).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scalp {
    /// Centre of the head sphere, scene units.
    pub center: Vec3,
    /// Radius of the head sphere, scene units (metres; a head is ≈ 0.1).
    pub radius: f32,
    /// Axis of the cap (normalised on use); tilt it back (−z) to free the forehead.
    pub axis: Vec3,
    /// Half-angle of the cap around the axis, degrees, (0, 180].
    pub cap_angle_deg: f32,
}

impl Default for Scalp {
    fn default() -> Self {
        Self {
            center: Vec3::ZERO,
            radius: 0.1,
            axis: Vec3::new(0.0, 1.0, -0.35),
            cap_angle_deg: 95.0,
        }
    }
}

/// Strands pulled toward guide strands, tips most.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Clumping {
    /// Number of clumps (guide strands); 0 disables clumping. At most 10,000.
    pub clumps: u32,
    /// Pull toward the guide at the tip, unitless [0, 1]; it grows linearly from 0 at the root.
    pub strength: f32,
}

/// A procedural groom: everything that defines it, as read from a `*.groom.ron` file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GroomRecipe {
    /// Random seed; the same recipe and seed always give the same strands.
    pub seed: u64,
    /// Strand shape.
    pub style: Style,
    /// Number of strands, ≥ 1.
    pub strands: u32,
    /// Points per strand, [2, 1024].
    pub points_per_strand: u32,
    /// Strand length, scene units (metres; e.g. 0.25).
    pub length: f32,
    /// Random shortening, fraction of `length` in [0, 1): each strand is length × (1 − jitter × U[0, 1)).
    #[serde(default)]
    pub length_jitter: f32,
    /// Fibre radius at the root, scene units (human hair ≈ 4e-5 m).
    pub radius: f32,
    /// Tip radius as a fraction of the root radius, (0, 1].
    #[serde(default = "default_tip_scale")]
    pub tip_radius_scale: f32,
    /// How fast strands bend down, 1/scene unit (≥ 0): at arc length s the growth direction is
    /// normalize(scalp normal + gravity × s × (0.15 outward − y)); 40 /m turns a strand down within ≈ 3 cm,
    /// after which it lies on the head (points inside it are pushed to its surface) and then hangs.
    #[serde(default = "default_gravity")]
    pub gravity: f32,
    /// The scalp the strands grow from.
    #[serde(default)]
    pub scalp: Scalp,
    /// Clumping toward guide strands.
    #[serde(default)]
    pub clumping: Clumping,
    /// A parting, if any.
    #[serde(default)]
    pub parting: Option<Parting>,
}

fn default_tip_scale() -> f32 {
    0.5
}
fn default_gravity() -> f32 {
    40.0
}

impl Default for GroomRecipe {
    /// 15K wavy, 32-point, 25 cm strands, lightly clumped: the default scene's groom.
    fn default() -> Self {
        Self {
            seed: 1,
            style: Style::Wavy {
                amplitude: 0.008,
                wavelength: 0.06,
            },
            strands: 15_000,
            points_per_strand: 32,
            length: 0.25,
            length_jitter: 0.3,
            radius: 4e-5,
            tip_radius_scale: default_tip_scale(),
            gravity: default_gravity(),
            scalp: Scalp::default(),
            clumping: Clumping {
                clumps: 300,
                strength: 0.4,
            },
            parting: None,
        }
    }
}

/// A recipe that does not parse or has a field out of range.
#[derive(Debug, Error)]
pub enum GroomError {
    /// RON syntax or an unknown/missing field (with line and column).
    #[error("groom recipe: {0}")]
    Parse(Box<ron::error::SpannedError>),
    /// A field out of range, named as in the RON file.
    #[error("groom recipe field `{field}` = {value}: {expected}")]
    Field {
        /// Dotted field path, e.g. `style.wavelength`.
        field: &'static str,
        /// The value as written.
        value: String,
        /// What it must be.
        expected: &'static str,
    },
}

pub(super) fn check(field: &'static str, value: f32, ok: bool, expected: &'static str) -> Result<(), GroomError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(GroomError::Field {
            field,
            value: value.to_string(),
            expected,
        })
    }
}

/// Each component of `v` finite, named by `fields` (x, y, z).
pub(super) fn check_finite(fields: [&'static str; 3], v: Vec3) -> Result<(), GroomError> {
    for (f, x) in fields.into_iter().zip(v.to_array()) {
        check(f, x, true, "must be finite")?;
    }
    Ok(())
}

/// Smooth 0→1 ramp between `a` and `b`.
fn smoothstep(a: f32, b: f32, x: f32) -> f32 {
    let t = ((x - a) / (b - a)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

impl GroomRecipe {
    /// Parses a `*.groom.ron` file's bytes and validates the recipe.
    pub fn from_ron(bytes: &[u8]) -> Result<Self, GroomError> {
        let recipe: Self = ron::de::from_bytes(bytes).map_err(|e| GroomError::Parse(Box::new(e)))?;
        recipe.validate()?;
        Ok(recipe)
    }

    /// Checks every field; the first bad one is returned with its name.
    pub fn validate(&self) -> Result<(), GroomError> {
        let field = |field, value: String, expected| Err(GroomError::Field { field, value, expected });
        if self.strands == 0 {
            return field("strands", "0".into(), "must be ≥ 1");
        }
        if !(2..=1024).contains(&self.points_per_strand) {
            return field(
                "points_per_strand",
                self.points_per_strand.to_string(),
                "must be in [2, 1024]",
            );
        }
        if u64::from(self.strands) * u64::from(self.points_per_strand) > MAX_GROOM_POINTS {
            return field(
                "strands",
                self.strands.to_string(),
                "strands × points_per_strand must be ≤ 50M",
            );
        }
        if self.clumping.clumps > 10_000 {
            return field("clumping.clumps", self.clumping.clumps.to_string(), "must be ≤ 10000");
        }
        check("length", self.length, self.length > 0.0, "must be > 0")?;
        check(
            "length_jitter",
            self.length_jitter,
            (0.0..1.0).contains(&self.length_jitter),
            "must be in [0, 1)",
        )?;
        check("radius", self.radius, self.radius > 0.0, "must be > 0")?;
        let tip = self.tip_radius_scale;
        check("tip_radius_scale", tip, tip > 0.0 && tip <= 1.0, "must be in (0, 1]")?;
        check("gravity", self.gravity, self.gravity >= 0.0, "must be ≥ 0")?;
        check(
            "clumping.strength",
            self.clumping.strength,
            (0.0..=1.0).contains(&self.clumping.strength),
            "must be in [0, 1]",
        )?;
        let s = &self.scalp;
        check_finite(["scalp.center.x", "scalp.center.y", "scalp.center.z"], s.center)?;
        check("scalp.radius", s.radius, s.radius > 0.0, "must be > 0")?;
        check(
            "scalp.axis",
            s.axis.length(),
            s.axis.length() > 1e-6,
            "must be a finite, non-zero vector",
        )?;
        let cap = s.cap_angle_deg;
        check(
            "scalp.cap_angle_deg",
            cap,
            cap > 0.0 && cap <= 180.0,
            "must be in (0, 180]",
        )?;
        if let Some(p) = &self.parting {
            p.validate()?;
        }
        match self.style {
            Style::Straight => Ok(()),
            Style::Wavy { amplitude, wavelength } => {
                check("style.amplitude", amplitude, amplitude >= 0.0, "must be ≥ 0")?;
                check("style.wavelength", wavelength, wavelength > 0.0, "must be > 0")
            }
            Style::Curly { radius, pitch } => {
                check("style.radius", radius, radius >= 0.0, "must be ≥ 0")?;
                check("style.pitch", pitch, pitch > 0.0, "must be > 0")
            }
        }
    }

    /// Validates the recipe, then generates the groom.
    pub fn generate(&self) -> Result<Strands, GroomError> {
        self.validate()?;
        let n = self.points_per_strand as usize;
        let guides = self.grow(GUIDE_STREAM, self.clumping.clumps as usize);
        let mut points = self.grow(STRAND_STREAM, self.strands as usize);
        if !guides.is_empty() {
            let strength = self.clumping.strength;
            points.par_chunks_mut(n).for_each(|strand| {
                let nearest = guides.chunks(n).min_by(|a, b| {
                    a[0].distance_squared(strand[0])
                        .total_cmp(&b[0].distance_squared(strand[0]))
                });
                let Some(guide) = nearest else { return };
                for (j, (p, g)) in strand.iter_mut().zip(guide).enumerate() {
                    *p = self.push_out(p.lerp(*g, strength * j as f32 / (n - 1) as f32));
                }
            });
        }
        let tip = self.tip_radius_scale;
        let radius = (0..points.len())
            .map(|k| self.radius * (1.0 + (tip - 1.0) * (k % n) as f32 / (n - 1) as f32))
            .collect();
        let offsets = (0..=self.strands).map(|i| i * self.points_per_strand).collect();
        Ok(Strands {
            points,
            offsets,
            radius,
            color: None,
            transparency: None,
        })
    }

    /// `count` strands of the random stream `stream`, grown in parallel, flattened (`count × points_per_strand`).
    fn grow(&self, stream: u64, count: usize) -> Vec<Vec3> {
        let n = self.points_per_strand as usize;
        let mut points = vec![Vec3::ZERO; count * n];
        points.par_chunks_mut(n).enumerate().for_each(|(i, out)| {
            self.grow_strand(&mut SplitMix64::stream(self.seed, stream, i as u64), out);
        });
        points
    }

    /// Moves a point that is inside the head (sphere + 1 %) onto its surface.
    fn push_out(&self, p: Vec3) -> Vec3 {
        let (c, r) = (self.scalp.center, self.scalp.radius * 1.01);
        let q = p - c;
        if q.length_squared() < r * r && q.length_squared() > 0.0 {
            c + q * (r / q.length())
        } else {
            p
        }
    }

    /// A root direction on the cap with a density that thins toward the hairline (to 15 % at the edge).
    fn sample_root(&self, rng: &mut SplitMix64) -> Vec3 {
        let cap = self.scalp.cap_angle_deg.to_radians();
        let to_axis = Quat::from_rotation_arc(Vec3::Y, self.scalp.axis.normalize());
        let mut dir = Vec3::Y;
        for _ in 0..16 {
            let cos_t = 1.0 - rng.f32() * (1.0 - cap.cos());
            let phi = TAU * rng.f32();
            let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
            dir = to_axis * Vec3::new(sin_t * phi.cos(), cos_t, sin_t * phi.sin());
            let density = 1.0 - 0.85 * smoothstep(0.55, 1.0, cos_t.clamp(-1.0, 1.0).acos() / cap);
            let bare = self.parting.as_ref().is_some_and(|p| p.bare(dir));
            if rng.f32() < density && !bare {
                break;
            }
        }
        dir
    }

    /// Fills `out` with one strand: root on the scalp, gravity-bent centre line, style offset, kept outside the head.
    fn grow_strand(&self, rng: &mut SplitMix64, out: &mut [Vec3]) {
        let n = self.scalp_normal_frame(rng);
        let (normal, outward, across) = (n[0], n[1], n[2]);
        let length = self.length * (1.0 - self.length_jitter * rng.f32());
        let last = (out.len() - 1) as f32;
        let step = length / last;
        let phase = TAU * rng.f32();
        let mut centre = self.scalp.center + normal * self.scalp.radius;
        let comb = self.parting.as_ref().map_or(Vec3::ZERO, |p| p.push(normal));
        for (j, p) in out.iter_mut().enumerate() {
            let t = j as f32 / last;
            let s = t * length;
            let dir = (normal + comb + self.gravity * s * (0.15 * outward - Vec3::Y)).normalize_or(outward);
            let fade = smoothstep(0.0, 0.15, t);
            let offset = match self.style {
                Style::Straight => Vec3::ZERO,
                Style::Wavy { amplitude, wavelength } => across * (amplitude * (TAU * s / wavelength + phase).sin()),
                Style::Curly { radius, pitch } => {
                    let (sin, cos) = (TAU * s / pitch + phase).sin_cos();
                    radius * (across * cos + dir.cross(across).normalize_or_zero() * sin)
                }
            };
            *p = self.push_out(centre + offset * fade);
            centre = self.push_out(centre + dir * step);
        }
    }

    /// Root normal, its horizontal outward direction, and the horizontal direction across the strand.
    fn scalp_normal_frame(&self, rng: &mut SplitMix64) -> [Vec3; 3] {
        let normal = self.sample_root(rng);
        let horizontal = Vec3::new(normal.x, 0.0, normal.z);
        let outward = horizontal.try_normalize().unwrap_or_else(|| {
            let a = TAU * rng.f32();
            Vec3::new(a.cos(), 0.0, a.sin())
        });
        [normal, outward, Vec3::Y.cross(outward)]
    }
}

/// Random stream of the strands themselves.
const STRAND_STREAM: u64 = 0;
/// Random stream of the clump guides.
const GUIDE_STREAM: u64 = 1;

#[cfg(test)]
mod tests {
    use super::*;

    fn small(seed: u64, style: Style) -> GroomRecipe {
        GroomRecipe {
            seed,
            style,
            strands: 500,
            points_per_strand: 16,
            ..GroomRecipe::default()
        }
    }

    #[test]
    fn same_seed_same_groom_different_seed_different_groom() {
        for style in [
            Style::Straight,
            Style::Wavy {
                amplitude: 0.01,
                wavelength: 0.05,
            },
            Style::Curly {
                radius: 0.005,
                pitch: 0.02,
            },
        ] {
            let a = small(7, style.clone()).generate().unwrap();
            a.validate().unwrap();
            assert_eq!(a, small(7, style.clone()).generate().unwrap());
            let b = small(8, style).generate().unwrap();
            assert_ne!(a.points, b.points);
            assert_eq!((a.strand_count(), a.point_count()), (500, 8000));
        }
    }

    #[test]
    fn strands_start_on_the_scalp_stay_outside_and_hang_down() {
        let r = small(3, Style::Straight);
        let s = r.generate().unwrap();
        for range in s.ranges() {
            let pts = &s.points[range];
            assert!((pts[0].length() - 0.1).abs() < 2e-3, "root {}", pts[0]);
            assert!(pts.iter().all(|p| p.length() >= 0.1 * 1.01 - 1e-5));
            assert!(pts[pts.len() - 1].y < pts[0].y, "tip below root");
            let len: f32 = pts.windows(2).map(|w| w[0].distance(w[1])).sum();
            assert!(len <= 0.25 * 1.05 && len > 0.25 * 0.6, "length {len}");
        }
        assert_eq!(s.radius[0], 4e-5);
        assert!((s.radius[15] - 2e-5).abs() < 1e-10);
    }

    #[test]
    fn density_thins_toward_the_hairline() {
        let r = GroomRecipe {
            strands: 20_000,
            points_per_strand: 2,
            clumping: Clumping::default(),
            ..GroomRecipe::default()
        };
        let s = r.generate().unwrap();
        let axis = r.scalp.axis.normalize();
        let cap = r.scalp.cap_angle_deg.to_radians();
        // Roots per unit area in the inner half of the cap vs the outer fifth.
        let band = |lo: f32, hi: f32| {
            let count = s.ranges().filter(|rg| {
                let a = s.points[rg.start].normalize().dot(axis).clamp(-1.0, 1.0).acos() / cap;
                (lo..hi).contains(&a)
            });
            count.count() as f32 / ((lo * cap).cos() - (hi * cap).cos())
        };
        assert!(
            band(0.0, 0.5) > 2.5 * band(0.8, 1.0),
            "{} vs {}",
            band(0.0, 0.5),
            band(0.8, 1.0)
        );
    }

    #[test]
    fn bad_fields_are_named() {
        let e = GroomRecipe::from_ron(
            b"(seed: 1, style: Straight, strands: 10, points_per_strand: 1, length: 0.2, radius: 4e-5)",
        );
        assert!(matches!(
            e,
            Err(GroomError::Field {
                field: "points_per_strand",
                ..
            })
        ));
        let e = GroomRecipe::from_ron(b"(seed: 1, style: Wavy(amplitude: 0.01, wavelength: 0.0), strands: 10, points_per_strand: 8, length: 0.2, radius: 4e-5)");
        assert!(matches!(
            e,
            Err(GroomError::Field {
                field: "style.wavelength",
                ..
            })
        ));
        let e = GroomRecipe::from_ron(
            b"(seed: 1, style: Straight, strands: 10, points_per_strand: 8, length: 0.2, radius: 4e-5, colour: 3)",
        );
        assert!(e.unwrap_err().to_string().contains("colour"));
        let e = GroomRecipe::from_ron(
            b"(seed: 1, style: Straight, strands: 4000000000, points_per_strand: 32, length: 0.2, radius: 4e-5)",
        );
        assert!(matches!(e, Err(GroomError::Field { field: "strands", .. })));
    }

    #[test]
    fn shipped_default_groom_parses() {
        let path = crate::package_dir().join("assets/grooms/default.groom.ron");
        let r = GroomRecipe::from_ron(&std::fs::read(path).unwrap()).unwrap();
        assert!((10_000..=20_000).contains(&r.strands));
    }
}
