//! The head the hair grows on, as every renderer treats it: an opaque sphere or triangle mesh that hides the
//! hair behind it, shadows the hair it stands between the light and, and is drawn as diffuse skin lit by the
//! lights. It does not light the hair (absorbing what reaches it), and the hair does not shadow it: dual
//! scattering models neither, so the path tracer leaves both out too and every method sees the same scene.

mod mesh;

use std::sync::Arc;

pub use mesh::{HeadMesh, HeadMeshError, MeshHit};

use glam::Vec3;

use crate::scene::Light;
use crate::strands::gltf::TriMesh;

/// The head sphere is drawn this much smaller than the scalp the strands grow from (so roots are not hidden).
pub const HEAD_SCALE: f32 = 0.97;
/// The skin's diffuse albedo, linear RGB.
pub const SKIN_ALBEDO: Vec3 = Vec3::new(0.42, 0.27, 0.21);

/// An opaque sphere, scene units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeadSphere {
    /// Centre.
    pub centre: Vec3,
    /// Radius (> 0).
    pub radius: f32,
}

impl HeadSphere {
    /// The head drawn inside a scalp sphere of this centre and radius.
    pub fn in_scalp(centre: Vec3, radius: f32) -> Self {
        Self {
            centre,
            radius: HEAD_SCALE * radius,
        }
    }

    /// Distance along unit `dir` from `origin` to where the ray enters the sphere, if ahead (t > 0); a ray
    /// starting inside it meets it at once (t = 0). The shaders' `head_hit`.
    pub fn hit(&self, origin: Vec3, dir: Vec3) -> Option<f32> {
        let oc = origin - self.centre;
        let b = oc.dot(dir);
        let c = oc.length_squared() - self.radius * self.radius;
        if c <= 0.0 {
            return Some(0.0);
        }
        let disc = b * b - c;
        (disc >= 0.0 && b < 0.0).then(|| -b - disc.sqrt())
    }

    /// Whether the head lies on the segment from `origin` along unit `dir`, `length` long (the light's
    /// distance; infinite for a directional light).
    pub fn blocks(&self, origin: Vec3, dir: Vec3, length: f32) -> bool {
        self.hit(origin, dir).is_some_and(|t| t < length)
    }

    /// A UV sphere of `rings` × `segments` quads with the sphere's normals: how the real-time path draws it.
    pub fn tessellated(&self, rings: u32, segments: u32) -> TriMesh {
        let mut positions = Vec::new();
        for r in 0..=rings {
            let polar = std::f32::consts::PI * r as f32 / rings as f32;
            for s in 0..=segments {
                let azimuth = std::f32::consts::TAU * s as f32 / segments as f32;
                let unit = Vec3::new(polar.sin() * azimuth.cos(), polar.cos(), polar.sin() * azimuth.sin());
                positions.push(self.centre + self.radius * unit);
            }
        }
        let row = segments + 1;
        let indices = (0..rings)
            .flat_map(|r| (0..segments).map(move |s| (r, s)))
            .flat_map(|(r, s)| {
                let (a, b) = (r * row + s, (r + 1) * row + s);
                // Counter-clockwise seen from outside, glTF's front faces.
                [a, a + 1, b, a + 1, b + 1, b]
            })
            .collect();
        TriMesh {
            normals: Some(
                positions
                    .iter()
                    .map(|&p| (p - self.centre).normalize_or(Vec3::Y))
                    .collect(),
            ),
            positions,
            indices: Some(indices),
        }
    }
}

/// A head of either kind.
#[derive(Clone, Debug, PartialEq)]
pub enum HeadShape {
    /// A sphere (exact ray tests; the shaders test it analytically too).
    Sphere(HeadSphere),
    /// Triangles from a glTF file (the real-time path shadows with it through the deep opacity maps).
    Mesh(Arc<HeadMesh>),
}

impl HeadShape {
    /// Where a ray from `origin` along unit `dir` first meets the head (a sphere's t is 0 from inside it; a
    /// closed mesh is met on its far side), with the skin's unit normal there.
    pub fn hit(&self, origin: Vec3, dir: Vec3) -> Option<MeshHit> {
        match self {
            Self::Sphere(s) => s.hit(origin, dir).map(|t| MeshHit {
                t,
                normal: (origin + t * dir - s.centre).normalize_or(Vec3::Y),
            }),
            Self::Mesh(m) => m.hit(origin, dir, f32::INFINITY),
        }
    }

    /// Whether the head lies on the segment from `origin` along unit `dir`, `length` long (the light's
    /// distance; infinite for a directional light).
    pub fn blocks(&self, origin: Vec3, dir: Vec3, length: f32) -> bool {
        match self {
            Self::Sphere(s) => s.blocks(origin, dir, length),
            Self::Mesh(m) => m.hit(origin, dir, length).is_some(),
        }
    }
}

impl HeadShape {
    /// The head as triangles to draw: a sphere as a UV sphere of 32 × 64 quads, a mesh as it is.
    pub fn surface(&self) -> TriMesh {
        match self {
            Self::Sphere(s) => s.tessellated(32, 64),
            Self::Mesh(m) => TriMesh {
                positions: m.positions().to_vec(),
                normals: Some(m.normals().to_vec()),
                indices: Some(m.triangles().iter().flatten().copied().collect()),
            },
        }
    }
}

/// Radiance of the skin at a surface point `p` of unit `normal`, W/(m²·sr): Lambert, albedo [`SKIN_ALBEDO`],
/// under `lights` (the skin shadows itself through the cosine only; nothing else shadows it). The shaders'
/// `skin_radiance`.
pub fn skin_radiance(p: Vec3, normal: Vec3, lights: &[Light]) -> Vec3 {
    let irradiance: Vec3 = lights
        .iter()
        .map(|l| {
            let (towards, _, e) = crate::reference::light_sample(l, p);
            e * normal.dot(towards).max(0.0)
        })
        .sum();
    SKIN_ALBEDO / std::f32::consts::PI * irradiance
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rays_meet_the_sphere_where_they_should() {
        let head = HeadSphere {
            centre: Vec3::new(0.0, 0.0, 1.0),
            radius: 0.5,
        };
        assert_eq!(head.hit(Vec3::ZERO, Vec3::Z), Some(0.5));
        assert_eq!(head.hit(Vec3::ZERO, Vec3::NEG_Z), None, "behind the ray");
        assert_eq!(head.hit(Vec3::ZERO, Vec3::X), None, "beside it");
        assert_eq!(head.hit(Vec3::new(0.0, 0.0, 1.2), Vec3::X), Some(0.0), "from inside");
        assert!(head.blocks(Vec3::ZERO, Vec3::Z, f32::INFINITY));
        assert!(!head.blocks(Vec3::ZERO, Vec3::Z, 0.4), "a light in front of the head");
        // Lit from +x: the lit pole gets albedo/π × E, the far pole nothing.
        let light = Light::Directional {
            direction: Vec3::NEG_X,
            irradiance: Vec3::splat(2.0),
        };
        let shape = HeadShape::Sphere(head);
        let pole = shape.hit(Vec3::new(1.0, 0.0, 1.0), Vec3::NEG_X).unwrap();
        assert_eq!((pole.t, pole.normal), (0.5, Vec3::X));
        let lit = skin_radiance(Vec3::new(0.5, 0.0, 1.0), pole.normal, std::slice::from_ref(&light));
        assert!((lit - SKIN_ALBEDO * 2.0 / std::f32::consts::PI).abs().max_element() < 1e-6);
        assert_eq!(
            skin_radiance(Vec3::new(-0.5, 0.0, 1.0), Vec3::NEG_X, &[light]),
            Vec3::ZERO
        );
    }
}
