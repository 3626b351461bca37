//! The camera and lights as the user steers them (panel sliders, mouse orbits), in angles; `app` applies
//! them to the scene and `ui` edits them, so both depend on this module and not on each other.

use bevy::prelude::*;

use crate::render::deep_opacity::HairLight;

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

/// One light as the panel edits it: angles and intensity of a [`HairLight`].
#[derive(Clone, Debug, PartialEq)]
pub struct LightControl {
    /// Azimuth of the direction towards the light about +y, degrees.
    pub azimuth_deg: f32,
    /// Elevation of the direction towards the light, degrees.
    pub elevation_deg: f32,
    /// Irradiance colour (linear RGB) times intensity is the light's irradiance.
    pub color: Vec3,
    /// Intensity, W/m² for a white colour.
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
    /// The control for a light.
    pub fn of(light: &HairLight) -> Self {
        let d = light.direction.normalize();
        let intensity = light.irradiance.max_element().max(1e-6);
        Self {
            azimuth_deg: d.x.atan2(d.z).to_degrees(),
            elevation_deg: d.y.clamp(-1.0, 1.0).asin().to_degrees(),
            color: light.irradiance / intensity,
            intensity,
        }
    }

    /// Direction towards the light and irradiance.
    pub fn apply(&self, light: &mut HairLight) {
        let direction = from_angles(self.azimuth_deg, self.elevation_deg);
        let irradiance = self.color * self.intensity;
        // Only a real change touches the component, so the deep opacity maps rebuild only then.
        if light.direction.distance(direction) > 1e-6 || light.irradiance != irradiance {
            light.direction = direction;
            light.irradiance = irradiance;
        }
    }
}
