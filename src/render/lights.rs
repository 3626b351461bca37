//! The lights the hair is shaded with, as the real-time renderer holds them, and how each light's deep opacity
//! maps see the hair: an orthographic box along a directional light, a perspective frustum from a point light.

use bevy::prelude::*;

use super::deep_opacity::HairBounds;
use crate::scene::Light;

/// Where a light is, as the real-time renderer places it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightSource {
    /// A distant light: the unit direction towards it.
    Directional(Vec3),
    /// A point light at this position, scene units.
    Point(Vec3),
}

impl LightSource {
    /// Unit direction from `p` towards the light (the shaders' `towards_light`).
    pub fn towards(&self, p: Vec3) -> Vec3 {
        match *self {
            LightSource::Directional(d) => d.normalize_or(Vec3::Y),
            LightSource::Point(at) => (at - p).normalize_or(Vec3::Y),
        }
    }

    /// Distance from `p` to the light (∞ for a directional light).
    pub fn distance(&self, p: Vec3) -> f32 {
        match *self {
            LightSource::Directional(_) => f32::INFINITY,
            LightSource::Point(at) => at.distance(p),
        }
    }

    /// As the shaders take it: (direction towards the light, 0) or (position, 1).
    pub fn homogeneous(&self) -> Vec4 {
        match *self {
            LightSource::Directional(d) => d.normalize_or(Vec3::Y).extend(0.0),
            LightSource::Point(at) => at.extend(1.0),
        }
    }
}

/// A light the hair is shaded with.
#[derive(Component, Clone, Debug, PartialEq)]
pub struct HairLight {
    /// Where it is.
    pub source: LightSource,
    /// Irradiance on a surface facing a directional light (W/m²), or a point light's intensity (W/sr), RGB.
    pub power: Vec3,
    /// Whether the light casts deep-opacity shadows.
    pub deep_opacity: bool,
}

impl HairLight {
    /// A scene's light, casting deep-opacity shadows.
    pub fn of_scene(light: &Light) -> Self {
        let (source, power) = match *light {
            Light::Directional { direction, irradiance } => (
                LightSource::Directional(-direction.normalize_or(Vec3::NEG_Y)),
                irradiance,
            ),
            Light::Point { position, intensity } => (LightSource::Point(position), intensity),
        };
        Self {
            source,
            power,
            deep_opacity: true,
        }
    }

    /// The scene's description of this light (what the CPU renderers take).
    pub fn to_scene(&self) -> Light {
        match self.source {
            LightSource::Directional(towards) => Light::Directional {
                direction: -towards.normalize_or(Vec3::Y),
                irradiance: self.power,
            },
            LightSource::Point(position) => Light::Point {
                position,
                intensity: self.power,
            },
        }
    }
}

/// Side and depth of every light view's box, scene units: the bounds' sphere diameter with a 5 % margin.
pub fn map_depth(bounds: HairBounds) -> f32 {
    (bounds.max - bounds.min).length().max(2e-3) * 1.05
}

/// Widest field of view of a point light's maps, radians (120°): a light inside the hair's bounds sees the hair
/// in front of it; what lies outside the cone is read as unshadowed.
pub const MAX_POINT_FOV: f32 = 2.0 * std::f32::consts::FRAC_PI_3;

/// How a light's maps see the hair: where the pass-1 camera is, its projection, and the maps' geometry.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MapView {
    /// The pass-1 camera's placement.
    pub transform: Transform,
    /// Its projection.
    pub projection: MapProjection,
    /// World → the light's clip space (the camera's own matrix).
    pub clip_from_world: Mat4,
    /// Map depth of a point p: `depth_axis.xyz · p + depth_axis.w`, scene units: along the light's travel
    /// (directional) or the view axis from the light (point: the view depth, linear in p and so exact to
    /// interpolate over a ribbon), counted from the bounds' centre, so that the hair's depths lie in
    /// [−span/2, span/2] wherever the groom is and keep their precision in the half-float target (counted from
    /// the origin or the light, a groom 10 m away would be stored to 8 mm).
    pub depth_axis: Vec4,
    /// A texel's side at map depth z is `texel.x + texel.y z`, scene units (constant for a directional light,
    /// proportional to the depth for a point light).
    pub texel: Vec2,
    /// Depth the layers span, scene units: the bounds' sphere diameter with a margin.
    pub span: f32,
}

/// The projection of a light's maps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MapProjection {
    /// A box `side` wide, high and deep around the bounds (directional light).
    Orthographic {
        /// Side of the box, scene units.
        side: f32,
    },
    /// A square frustum from the light's position (point light).
    Perspective {
        /// Field of view, radians.
        fov: f32,
        /// Near plane, scene units.
        near: f32,
    },
}

impl MapView {
    /// Map depth of `p`, scene units (`map_depth` in `shaders/hair/types.wgsl`).
    pub fn depth(&self, p: Vec3) -> f32 {
        self.depth_axis.truncate().dot(p) + self.depth_axis.w
    }

    /// A texel's side at map depth `depth`, scene units (`texel_side` in `shaders/hair/types.wgsl`).
    pub fn texel_at(&self, depth: f32) -> f32 {
        self.texel.x + self.texel.y * depth
    }
}

/// The view of a light's maps at `resolution` texels a side. Directional: looking along the light's travel at
/// the bounds' centre, an orthographic box around the bounds' sphere. Point: from the light towards the
/// centre, a square frustum just wide enough for the sphere (at most [`MAX_POINT_FOV`]).
pub fn light_view(source: LightSource, bounds: HairBounds, resolution: u32) -> MapView {
    let centre = 0.5 * (bounds.min + bounds.max);
    let span = map_depth(bounds);
    let radius = 0.5 * span;
    let r = resolution.max(1) as f32;
    let up_for = |d: Vec3| if d.y.abs() > 0.99 { Vec3::Z } else { Vec3::Y };
    match source {
        LightSource::Directional(towards) => {
            let dir = towards.normalize_or(Vec3::Y);
            let transform = Transform::from_translation(centre + dir * 2.0 * radius).looking_at(centre, up_for(dir));
            let clip_from_view = Mat4::orthographic_rh(-radius, radius, -radius, radius, 4.0 * radius, 0.0);
            MapView {
                transform,
                projection: MapProjection::Orthographic { side: span },
                clip_from_world: clip_from_view * transform.to_matrix().inverse(),
                depth_axis: (-dir).extend(dir.dot(centre)),
                texel: Vec2::new(span / r, 0.0),
                span,
            }
        }
        LightSource::Point(at) => {
            let to_centre = centre - at;
            let distance = to_centre.length();
            let axis = to_centre.try_normalize().unwrap_or(Vec3::NEG_Y);
            let half = if distance > radius {
                (1.05 * (radius / distance).asin()).min(0.5 * MAX_POINT_FOV)
            } else {
                0.5 * MAX_POINT_FOV
            };
            let fov = 2.0 * half;
            let near = (distance - radius).max(1e-3 * radius).max(1e-5);
            let transform = Transform::from_translation(at).looking_to(axis, up_for(axis));
            let clip_from_view = Mat4::perspective_infinite_reverse_rh(fov, 1.0, near);
            MapView {
                transform,
                projection: MapProjection::Perspective { fov, near },
                clip_from_world: clip_from_view * transform.to_matrix().inverse(),
                // View depth − distance; a texel is view depth × 2 tan(fov/2) / resolution wide.
                depth_axis: axis.extend(-axis.dot(at) - distance),
                texel: 2.0 * half.tan() / r * Vec2::new(distance, 1.0),
                span,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A point light's map depth is its view depth less the distance to the bounds' centre, and a step of
    /// `texel_at(depth)` across the view axis moves a point one texel in the map.
    #[test]
    fn point_light_maps_measure_view_depth_and_texels() {
        let b = HairBounds {
            min: Vec3::splat(-0.1),
            max: Vec3::splat(0.1),
        };
        let at = Vec3::new(0.5, 0.3, -0.6);
        let view = light_view(LightSource::Point(at), b, 256);
        for p in [Vec3::ZERO, Vec3::new(0.05, -0.08, 0.02), Vec3::new(-0.09, 0.1, 0.1)] {
            let c = view.clip_from_world * p.extend(1.0);
            assert!(
                (view.depth(p) - (c.w - at.length())).abs() < 1e-5,
                "{p}: {} vs {}",
                view.depth(p),
                c.w
            );
            let side = Vec3::from(view.transform.right()) * view.texel_at(view.depth(p));
            let q = view.clip_from_world * (p + side).extend(1.0);
            let texels = (q.x / q.w - c.x / c.w) * 0.5 * 256.0;
            assert!((texels - 1.0).abs() < 1e-3, "{p}: {texels} texels");
        }
    }

    #[test]
    fn light_view_sees_the_bounds() {
        let b = HairBounds {
            min: Vec3::splat(-0.1),
            max: Vec3::splat(0.1),
        };
        let sources = [
            LightSource::Directional(Vec3::new(0.3, 1.0, 0.2)),
            LightSource::Point(Vec3::new(0.5, 0.3, -0.6)),
        ];
        for source in sources {
            let view = light_view(source, b, 64);
            for corner in [b.min, b.max, Vec3::new(0.1, -0.1, 0.1)] {
                let c = view.clip_from_world * corner.extend(1.0);
                assert!(
                    c.w > 0.0 && c.x.abs() <= c.w && c.y.abs() <= c.w,
                    "{source:?}: {corner} → {c}"
                );
            }
        }
    }
}
