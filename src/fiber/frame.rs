//! The one place the fibre angle conventions live.
//!
//! Directions point away from the fibre (ω_i towards the light, ω_o towards the viewer). With the unit
//! tangent u: sin θ = ω·u, θ ∈ [−π/2, π/2] (positive towards the tip); φ is the azimuth around u.
//! φ = φ_i − φ_o wrapped to [−π, π] (pbrt's sign): φ = 0 is backscattering towards the light,
//! |φ| > π/2 is the forward half. θ_h = (θ_i + θ_o)/2, θ_d = (θ_o − θ_i)/2 (Marschner 2003).

use glam::Vec3;
use std::f32::consts::{PI, TAU};

/// Largest |θ| the lobes are evaluated at (radians, 89.5°): 1/cos θ and 1/cos²θ_d stay below ~1.3e4.
pub const MAX_INCLINATION: f32 = 89.5 * PI / 180.0;

/// A direction expressed in a fibre's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FiberDir {
    /// Inclination θ to the normal plane, radians, clamped to ±[`MAX_INCLINATION`].
    pub theta: f32,
    /// Azimuth φ around the tangent, radians, in [−π, π].
    pub phi: f32,
}

impl FiberDir {
    /// A direction from its angles (θ clamped to ±[`MAX_INCLINATION`]).
    pub fn new(theta: f32, phi: f32) -> Self {
        Self {
            theta: theta.clamp(-MAX_INCLINATION, MAX_INCLINATION),
            phi: wrap_angle(phi),
        }
    }

    /// Unit vector in the local frame (x = tangent, y and z span the normal plane, φ measured from y towards z).
    pub fn to_local(self) -> Vec3 {
        let (s, c) = self.theta.sin_cos();
        Vec3::new(s, c * self.phi.cos(), c * self.phi.sin())
    }

    /// Angles of a local-frame unit vector (x = tangent).
    pub fn from_local(w: Vec3) -> Self {
        Self::new(w.x.clamp(-1.0, 1.0).asin(), w.z.atan2(w.y))
    }
}

/// An orthonormal frame around a fibre tangent.
#[derive(Clone, Copy, Debug)]
pub struct FiberFrame {
    /// Unit tangent (local x).
    pub u: Vec3,
    /// First normal-plane axis (local y).
    pub v: Vec3,
    /// Second normal-plane axis (local z).
    pub w: Vec3,
}

impl FiberFrame {
    /// Frame around `tangent`; `reference` fixes the azimuth origin (any vector not parallel to the tangent).
    pub fn new(tangent: Vec3, reference: Vec3) -> Self {
        let u = tangent.normalize();
        let mut v = reference - u * reference.dot(u);
        if v.length_squared() < 1e-12 {
            v = u.any_orthonormal_vector();
        }
        let v = v.normalize();
        Self { u, v, w: u.cross(v) }
    }

    /// World → local.
    pub fn to_local(&self, d: Vec3) -> Vec3 {
        Vec3::new(d.dot(self.u), d.dot(self.v), d.dot(self.w))
    }

    /// Local → world.
    pub fn to_world(&self, l: Vec3) -> Vec3 {
        self.u * l.x + self.v * l.y + self.w * l.z
    }
}

/// The angles every fibre lobe is a function of, for one pair (ω_i, ω_o).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FiberAngles {
    /// Light inclination θ_i, radians.
    pub theta_i: f32,
    /// View inclination θ_o, radians.
    pub theta_o: f32,
    /// Relative azimuth φ = φ_i − φ_o, radians in [−π, π].
    pub phi: f32,
}

impl FiberAngles {
    /// Angles of two directions around a tangent (world space, any lengths).
    pub fn from_world(tangent: Vec3, wi: Vec3, wo: Vec3) -> Self {
        let frame = FiberFrame::new(tangent, wo);
        Self::from_dirs(
            FiberDir::from_local(frame.to_local(wi.normalize())),
            FiberDir::from_local(frame.to_local(wo.normalize())),
        )
    }

    /// Angles from two local directions.
    pub fn from_dirs(i: FiberDir, o: FiberDir) -> Self {
        Self {
            theta_i: i.theta,
            theta_o: o.theta,
            phi: wrap_angle(i.phi - o.phi),
        }
    }

    /// The same pair with light and view exchanged (for reciprocity).
    pub fn swapped(self) -> Self {
        Self {
            theta_i: self.theta_o,
            theta_o: self.theta_i,
            phi: wrap_angle(-self.phi),
        }
    }

    /// Half angle θ_h = (θ_i + θ_o)/2: where the longitudinal lobes are centred (at α_p).
    pub fn theta_h(self) -> f32 {
        0.5 * (self.theta_i + self.theta_o)
    }

    /// Difference angle θ_d = (θ_o − θ_i)/2.
    pub fn theta_d(self) -> f32 {
        0.5 * (self.theta_o - self.theta_i)
    }
}

/// Wraps an angle to [−π, π] (±π both stand for the same direction).
pub fn wrap_angle(a: f32) -> f32 {
    a - TAU * (a / TAU).round()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn local_round_trip_and_world_angles() {
        let d = FiberDir::new(0.4, -2.0);
        let back = FiberDir::from_local(d.to_local());
        assert!((back.theta - 0.4).abs() < 1e-5 && (back.phi + 2.0).abs() < 1e-5);
        // Light and viewer on the same side, mirrored about the normal plane: θ_h = 0, φ = 0 (backscatter).
        let t = Vec3::Y;
        let a = FiberAngles::from_world(t, Vec3::new(0.0, 0.5, 1.0), Vec3::new(0.0, -0.5, 1.0));
        assert!(a.theta_h().abs() < 1e-6 && a.phi.abs() < 1e-6);
        assert!((a.theta_i - 0.5f32.atan()).abs() < 1e-5);
        // Light behind the fibre: forward half.
        let f = FiberAngles::from_world(t, Vec3::new(0.0, 0.0, 1.0), Vec3::new(0.0, 0.0, -1.0));
        assert!((f.phi.abs() - PI).abs() < 1e-5);
    }

    #[test]
    fn wrap_is_in_range() {
        for k in -20..20 {
            let w = wrap_angle(k as f32 * 0.77);
            assert!(
                w.abs() <= PI + 1e-6
                    && ((w - k as f32 * 0.77) / TAU)
                        .fract()
                        .abs()
                        .min(1.0 - ((w - k as f32 * 0.77) / TAU).fract().abs())
                        < 1e-4
            );
        }
    }
}
