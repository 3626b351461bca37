//! A parting in a procedural groom: a bare line over the top of the head where a plane through its centre cuts
//! the scalp, the roots beside it combed away from it (`groom::GroomRecipe::parting`).

use glam::Vec3;
use serde::{Deserialize, Serialize};

use super::groom::{GroomError, check, check_finite};

/// A parting: a bare line over the top of the head (roots facing up by at most 60° from +y), where a plane
/// through the head's centre cuts the scalp, with the roots beside it combed away from it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Parting {
    /// Normal of the plane (normalised on use); +x parts left from right on a head facing ±z.
    pub normal: Vec3,
    /// Where the line lies: the sine of its angle from the centre plane, in (−1, 1) (0: a centre parting,
    /// 0.3: a side parting 17° off).
    pub offset: f32,
    /// Half-width of the bare line, degrees of arc on the scalp, [0, 30].
    pub gap_deg: f32,
    /// How far the roots beside it are combed away (≥ 0): the growth direction gains `comb` × the unit
    /// direction away from the line, fading to nothing 30° from it.
    pub comb: f32,
}

impl Default for Parting {
    fn default() -> Self {
        Self {
            normal: Vec3::X,
            offset: 0.0,
            gap_deg: 1.5,
            comb: 1.5,
        }
    }
}

/// Roots facing up by at most this much from +y (cos 60°) may be parted.
const PARTED_UP: f32 = 0.5;
/// The comb fades to nothing this far from the parting line, radians (30°).
const COMB_REACH: f32 = std::f32::consts::FRAC_PI_6;

impl Parting {
    /// Signed angle of a root direction from the parting line (radians, > 0 on the normal's side), if the root
    /// is on the parted top of the head.
    fn angle(&self, root: Vec3) -> Option<f32> {
        let n = self.normal.normalize_or(Vec3::X);
        (root.y >= PARTED_UP).then(|| root.dot(n).clamp(-1.0, 1.0).asin() - self.offset.clamp(-0.999, 0.999).asin())
    }

    /// Whether a root lies on the bare line.
    pub(super) fn bare(&self, root: Vec3) -> bool {
        self.angle(root).is_some_and(|a| a.abs() < self.gap_deg.to_radians())
    }

    /// The comb's push on a root: `comb` × (1 − its angle from the line / 30°) along the scalp, away from it.
    pub(super) fn push(&self, root: Vec3) -> Vec3 {
        let Some(angle) = self.angle(root) else {
            return Vec3::ZERO;
        };
        let n = self.normal.normalize_or(Vec3::X);
        let away = (n - n.dot(root) * root).normalize_or_zero() * angle.signum();
        away * self.comb * (1.0 - angle.abs() / COMB_REACH).max(0.0)
    }

    /// Checks every field, named as in the groom file (`parting.gap_deg`).
    pub(super) fn validate(&self) -> Result<(), GroomError> {
        check_finite(
            ["parting.normal.x", "parting.normal.y", "parting.normal.z"],
            self.normal,
        )?;
        check(
            "parting.normal",
            self.normal.length(),
            self.normal.length() > 1e-6,
            "must be non-zero",
        )?;
        check(
            "parting.offset",
            self.offset,
            self.offset.abs() < 1.0,
            "must be in (−1, 1)",
        )?;
        check(
            "parting.gap_deg",
            self.gap_deg,
            (0.0..=30.0).contains(&self.gap_deg),
            "must be in [0, 30]",
        )?;
        check("parting.comb", self.comb, self.comb >= 0.0, "must be ≥ 0")?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::strands::groom::{Clumping, GroomRecipe};

    /// A parting leaves no roots on its line over the top of the head, and the strands beside it grow away.
    #[test]
    fn a_parting_is_bare_and_combed_away() {
        let parting = Parting::default();
        let r = GroomRecipe {
            strands: 6000,
            points_per_strand: 8,
            clumping: Clumping::default(),
            parting: Some(parting.clone()),
            ..GroomRecipe::default()
        };
        let s = r.generate().unwrap();
        let (mut on_line, mut near, mut away) = (0, 0, 0);
        for rg in s.ranges() {
            let root = s.points[rg.start].normalize();
            if root.y < 0.6 {
                continue;
            }
            let angle = root.x.asin();
            on_line += usize::from(angle.abs() < 0.9 * parting.gap_deg.to_radians());
            if angle.abs() < 0.2 {
                near += 1;
                // One point along (3.6 cm), the strand lies further from the parting plane, on the root's side.
                let next = s.points[rg.start + 1];
                away += usize::from(next.x * root.x.signum() > s.points[rg.start].x.abs());
            }
        }
        assert_eq!(on_line, 0, "roots on the bare line");
        assert!(
            near > 100 && away as f32 > 0.95 * near as f32,
            "{away} of {near} combed away"
        );
        let bad = GroomRecipe {
            parting: Some(Parting {
                gap_deg: 45.0,
                ..parting
            }),
            ..r
        };
        assert!(matches!(
            bad.validate(),
            Err(GroomError::Field {
                field: "parting.gap_deg",
                ..
            })
        ));
    }
}
