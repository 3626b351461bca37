//! The head the hair grows on, as every renderer treats it: an opaque sphere that hides the hair behind it,
//! shadows the hair it stands between the light and, and is drawn as diffuse skin lit by the lights. It does
//! not light the hair (absorbing what reaches it), and the hair does not shadow it: dual scattering models
//! neither, so the path tracer leaves both out too and every method sees the same scene.

use glam::Vec3;

use crate::scene::Light;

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

    /// Radiance of the skin at surface point `p`, W/(m²·sr): Lambert, albedo [`SKIN_ALBEDO`], under `lights`
    /// (the sphere shadows itself through the cosine; nothing else shadows it). The shaders' `skin_radiance`.
    pub fn skin_radiance(&self, p: Vec3, lights: &[Light]) -> Vec3 {
        let normal = (p - self.centre).normalize_or(Vec3::Y);
        let irradiance: Vec3 = lights
            .iter()
            .map(|l| {
                let (towards, _, e) = crate::reference::light_sample(l, p);
                e * normal.dot(towards).max(0.0)
            })
            .sum();
        SKIN_ALBEDO / std::f32::consts::PI * irradiance
    }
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
        let lit = head.skin_radiance(Vec3::new(0.5, 0.0, 1.0), std::slice::from_ref(&light));
        assert!((lit - SKIN_ALBEDO * 2.0 / std::f32::consts::PI).abs().max_element() < 1e-6);
        assert_eq!(head.skin_radiance(Vec3::new(-0.5, 0.0, 1.0), &[light]), Vec3::ZERO);
    }
}
