//! The camera and lights as the user steers them (panel sliders, mouse orbits), in angles; `app` applies
//! them to the scene and `ui` edits them, so both depend on this module and not on each other.

use bevy::prelude::*;

use crate::render::lights::{HairLight, LightSource};

/// The orbiting camera.
#[derive(Resource, Clone, Debug, PartialEq)]
pub struct ViewRig {
    /// Point orbited, scene units.
    pub target: Vec3,
    /// Distance from the target, scene units.
    pub distance: f32,
    /// Azimuth about +y, degrees.
    pub azimuth_deg: f32,
    /// Elevation above the horizontal, degrees.
    pub elevation_deg: f32,
    /// Vertical field of view, degrees.
    pub fov_y_deg: f32,
}

/// One light as the panel edits it: angles and intensity of a [`HairLight`] (and a point light's distance).
#[derive(Clone, Debug, PartialEq)]
pub struct LightControl {
    /// Azimuth about +y of the direction towards the light (from the pivot, for a point light), degrees.
    pub azimuth_deg: f32,
    /// Elevation of that direction, degrees.
    pub elevation_deg: f32,
    /// A point light's distance from the pivot, scene units; `None` for a directional light.
    pub distance: Option<f32>,
    /// The point a point light turns about (the hair's centre at start-up), scene units.
    pub pivot: Vec3,
    /// Colour (linear RGB); times the intensity it is the light's power.
    pub color: Vec3,
    /// Intensity for a white colour: W/m² (directional) or W/sr (point).
    pub intensity: f32,
}
/// The lights as the panel edits them.
#[derive(Resource, Clone, Debug, Default, PartialEq)]
pub struct LightRig(pub Vec<LightControl>);

/// Unit direction at an azimuth about +y (from +z towards +x) and an elevation above the horizontal, degrees.
pub fn from_angles(azimuth_deg: f32, elevation_deg: f32) -> Vec3 {
    let (a, e) = (azimuth_deg.to_radians(), elevation_deg.to_radians());
    Vec3::new(e.cos() * a.sin(), e.sin(), e.cos() * a.cos())
}

impl LightControl {
    /// The control for a light; a point light's angles and distance are taken about `pivot`.
    pub fn of(light: &HairLight, pivot: Vec3) -> Self {
        let (d, distance) = match light.source {
            LightSource::Directional(towards) => (towards.normalize_or(Vec3::Y), None),
            LightSource::Point(at) => ((at - pivot).normalize_or(Vec3::Y), Some(at.distance(pivot))),
        };
        let intensity = light.power.max_element().max(1e-6);
        Self {
            azimuth_deg: d.x.atan2(d.z).to_degrees(),
            elevation_deg: d.y.clamp(-1.0, 1.0).asin().to_degrees(),
            distance,
            pivot,
            color: light.power / intensity,
            intensity,
        }
    }

    /// Where the light is, as the controls place it.
    pub fn source(&self) -> LightSource {
        let direction = from_angles(self.azimuth_deg, self.elevation_deg);
        match self.distance {
            None => LightSource::Directional(direction),
            Some(r) => LightSource::Point(self.pivot + r * direction),
        }
    }

    /// Sets the light's place and power.
    pub fn apply(&self, light: &mut HairLight) {
        let (source, power) = (self.source(), self.color * self.intensity);
        let moved = match (light.source, source) {
            (LightSource::Directional(a), LightSource::Directional(b))
            | (LightSource::Point(a), LightSource::Point(b)) => a.distance(b) > 1e-6,
            _ => true,
        };
        // Only a real change touches the component, so the deep opacity maps rebuild only then.
        if moved || light.power != power {
            light.source = source;
            light.power = power;
        }
    }
}
