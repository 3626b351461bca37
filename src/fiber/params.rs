//! `FiberParams`: everything that defines one hair fibre's look, as saved in RON, with validation.

use glam::Vec3;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Eumelanin absorption per unit concentration, per unit fibre radius (pbrt-v3/v4 `HairBSDF::SigmaAFromConcentration`).
pub const EUMELANIN_SIGMA_A: Vec3 = Vec3::new(0.419, 0.697, 1.37);
/// Pheomelanin absorption per unit concentration, per unit fibre radius (pbrt-v3/v4).
pub const PHEOMELANIN_SIGMA_A: Vec3 = Vec3::new(0.187, 0.4, 1.05);

/// The complete description of a fibre: scattering model, absorption, index of refraction and the
/// dual-scattering density factors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FiberParams {
    /// Which single-fibre scattering function and its lobe parameters.
    pub model: FiberModel,
    /// How the absorption coefficient σ_a is given.
    pub absorption: Absorption,
    /// Index of refraction of the cortex (unitless, > 1; 1.55 for keratin).
    #[serde(default = "default_eta")]
    pub eta: f32,
    /// Forward-scattering density factor d_f (unitless, [0, 1]; the paper uses 0.7).
    #[serde(default = "default_density")]
    pub d_f: f32,
    /// Backward-scattering density factor d_b (unitless, [0, 1]): a dimmer on the local backscatter. 1 is the
    /// model as derived, whose finite-hair intercept (`dual::intercept`) stands for what the paper's 0.7 did.
    #[serde(default = "default_backscatter_density")]
    pub d_b: f32,
}

fn default_eta() -> f32 {
    1.55
}
fn default_density() -> f32 {
    0.7
}
fn default_backscatter_density() -> f32 {
    1.0
}

/// The single-fibre scattering model and the parameters only it uses.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum FiberModel {
    /// Marschner et al. 2003: Gaussian longitudinal lobes in θ_h, not energy-normalised.
    Marschner(MarschnerLobes),
    /// Chiang et al. 2016 (d'Eon 2011 longitudinal lobe): energy conserving; the model of pbrt, Cycles, Mitsuba 3.
    Chiang(ChiangLobes),
}

/// Marschner lobe shapes. TT and TRT follow the Marschner relations unless overridden:
/// α_TT = −α_R/2, α_TRT = −3α_R/2, β_TT = β_R/2, β_TRT = 2β_R.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MarschnerLobes {
    /// Longitudinal shift of R, degrees (paper: −10 … −5).
    pub alpha_r_deg: f32,
    /// Longitudinal shift of TT, degrees; `None` derives −α_R/2.
    #[serde(default)]
    pub alpha_tt_deg: Option<f32>,
    /// Longitudinal shift of TRT, degrees; `None` derives −3α_R/2.
    #[serde(default)]
    pub alpha_trt_deg: Option<f32>,
    /// Longitudinal width (standard deviation) of R, degrees (paper: 5 … 10).
    pub beta_r_deg: f32,
    /// Longitudinal width of TT, degrees; `None` derives β_R/2.
    #[serde(default)]
    pub beta_tt_deg: Option<f32>,
    /// Longitudinal width of TRT, degrees; `None` derives 2β_R.
    #[serde(default)]
    pub beta_trt_deg: Option<f32>,
    /// Width (standard deviation) of the Gaussian that smooths the azimuthal distribution, degrees.
    /// It stands in for Marschner's caustic fudge (k_G, w_c, Δη', Δh_M), see `marschner.rs`.
    #[serde(default = "default_azimuthal_width")]
    pub azimuthal_width_deg: f32,
}

fn default_azimuthal_width() -> f32 {
    10.0
}

/// Chiang 2016 lobe parameters, named and defaulted as pbrt-v4 names them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChiangLobes {
    /// Longitudinal roughness β_m (unitless, (0, 1]; pbrt default 0.3).
    #[serde(default = "default_roughness")]
    pub beta_m: f32,
    /// Azimuthal roughness β_n (unitless, (0, 1]; pbrt default 0.3).
    #[serde(default = "default_roughness")]
    pub beta_n: f32,
    /// Scale tilt α, degrees (pbrt default 2).
    #[serde(default = "default_tilt")]
    pub alpha_deg: f32,
}

fn default_roughness() -> f32 {
    0.3
}
fn default_tilt() -> f32 {
    2.0
}

/// How the absorption coefficient σ_a (per unit fibre radius, RGB) is given.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Absorption {
    /// σ_a directly, per unit radius (paper presets: (0.03, 0.07, 0.15) … (0.3, 0.6, 1.2)).
    SigmaA(Vec3),
    /// Melanin concentrations (unitless); σ_a = eu·(0.419, 0.697, 1.37) + pheo·(0.187, 0.4, 1.05) (pbrt).
    Melanin {
        /// Eumelanin concentration (≈0.3 blond, 1.3 brown, 8 black).
        eumelanin: f32,
        /// Pheomelanin concentration (adds red).
        pheomelanin: f32,
    },
    /// A target multiple-scattering colour (linear RGB in (0, 1)), inverted to σ_a by Chiang 2016 eq. 9.
    Color(Vec3),
}

/// A fibre parameter out of its valid range, naming the field and the value.
#[derive(Debug, Error, PartialEq)]
#[error("fibre parameter `{field}` = {value}: {expected}")]
pub struct ParamError {
    /// Dotted path of the offending field, e.g. `model.beta_r_deg`.
    pub field: String,
    /// The rejected value, as written.
    pub value: String,
    /// What the field must be.
    pub expected: &'static str,
}

fn check(field: &str, value: f32, ok: bool, expected: &'static str) -> Result<(), ParamError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(ParamError {
            field: field.to_owned(),
            value: value.to_string(),
            expected,
        })
    }
}

fn check_vec(field: &str, v: Vec3, ok: impl Fn(f32) -> bool, expected: &'static str) -> Result<(), ParamError> {
    for (c, x) in ["r", "g", "b"].iter().zip(v.to_array()) {
        check(&format!("{field}.{c}"), x, ok(x), expected)?;
    }
    Ok(())
}

const MAX_ANGLE_DEG: f32 = 45.0;

impl FiberParams {
    /// Checks every field; the first bad one is returned with its name and value.
    pub fn validate(&self) -> Result<(), ParamError> {
        check("eta", self.eta, self.eta > 1.0 && self.eta < 4.0, "must be in (1, 4)")?;
        check("d_f", self.d_f, (0.0..=1.0).contains(&self.d_f), "must be in [0, 1]")?;
        check("d_b", self.d_b, (0.0..=1.0).contains(&self.d_b), "must be in [0, 1]")?;
        match &self.absorption {
            Absorption::SigmaA(s) => check_vec("absorption.sigma_a", *s, |x| x >= 0.0, "must be ≥ 0")?,
            Absorption::Melanin { eumelanin, pheomelanin } => {
                check("absorption.eumelanin", *eumelanin, *eumelanin >= 0.0, "must be ≥ 0")?;
                check(
                    "absorption.pheomelanin",
                    *pheomelanin,
                    *pheomelanin >= 0.0,
                    "must be ≥ 0",
                )?;
            }
            Absorption::Color(c) => check_vec("absorption.color", *c, |x| x > 0.0 && x <= 1.0, "must be in (0, 1]")?,
        }
        let angle = |field: &str, a: f32| check(field, a, a.abs() <= MAX_ANGLE_DEG, "must be in [−45°, 45°]");
        let width = |field: &str, b: f32| check(field, b, b > 0.0 && b <= 90.0, "must be in (0°, 90°]");
        match &self.model {
            FiberModel::Marschner(m) => {
                angle("model.alpha_r_deg", m.alpha_r_deg)?;
                m.alpha_tt_deg.map_or(Ok(()), |a| angle("model.alpha_tt_deg", a))?;
                m.alpha_trt_deg.map_or(Ok(()), |a| angle("model.alpha_trt_deg", a))?;
                width("model.beta_r_deg", m.beta_r_deg)?;
                m.beta_tt_deg.map_or(Ok(()), |b| width("model.beta_tt_deg", b))?;
                m.beta_trt_deg.map_or(Ok(()), |b| width("model.beta_trt_deg", b))?;
                width("model.azimuthal_width_deg", m.azimuthal_width_deg)?;
            }
            FiberModel::Chiang(c) => {
                let rough = |f: &str, b: f32| check(f, b, b > 0.0 && b <= 1.0, "must be in (0, 1]");
                rough("model.beta_m", c.beta_m)?;
                rough("model.beta_n", c.beta_n)?;
                angle("model.alpha_deg", c.alpha_deg)?;
            }
        }
        Ok(())
    }

    /// σ_a per unit radius (RGB) from whichever absorption input is set.
    pub fn sigma_a(&self) -> Vec3 {
        match &self.absorption {
            Absorption::SigmaA(s) => *s,
            Absorption::Melanin { eumelanin, pheomelanin } => sigma_a_from_melanin(*eumelanin, *pheomelanin),
            Absorption::Color(c) => sigma_a_from_color(*c, self.azimuthal_roughness()),
        }
    }

    /// β_n used by the colour inversion: Chiang's own, or 0.3 (pbrt's default) for Marschner.
    fn azimuthal_roughness(&self) -> f32 {
        match &self.model {
            FiberModel::Chiang(c) => c.beta_n,
            FiberModel::Marschner(_) => 0.3,
        }
    }
}

/// A fibre RON file that could not be read, parsed or validated; names the file and the field.
#[derive(Debug, Error)]
pub enum FiberFileError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// Not valid RON for `FiberParams` (the message names the field and gives line:column).
    #[error("{path}:{error}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// The parser's error with its position.
        error: Box<ron::error::SpannedError>,
    },
    /// Parsed, but a value is out of range.
    #[error("{path}: {error}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The offending field.
        error: ParamError,
    },
}

impl FiberParams {
    /// Parses and validates RON text; `origin` names the source in errors.
    pub fn from_ron(text: &str, origin: &Path) -> Result<Self, FiberFileError> {
        let params: Self = ron::from_str(text).map_err(|error| FiberFileError::Parse {
            path: origin.to_owned(),
            error: Box::new(error),
        })?;
        params.validate().map_err(|error| FiberFileError::Invalid {
            path: origin.to_owned(),
            error,
        })?;
        Ok(params)
    }

    /// Reads, parses and validates a fibre RON file.
    pub fn load(path: &Path) -> Result<Self, FiberFileError> {
        let text = std::fs::read_to_string(path).map_err(|source| FiberFileError::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::from_ron(&text, path)
    }

    /// Pretty RON text of these parameters (what [`FiberParams::from_ron`] reads back).
    pub fn to_ron(&self) -> String {
        ron::ser::to_string_pretty(self, ron::ser::PrettyConfig::default()).expect("FiberParams always serialises")
    }
}

/// σ_a = eu·σ_eu + pheo·σ_pheo with pbrt's constants ([`EUMELANIN_SIGMA_A`], [`PHEOMELANIN_SIGMA_A`]).
pub fn sigma_a_from_melanin(eumelanin: f32, pheomelanin: f32) -> Vec3 {
    eumelanin * EUMELANIN_SIGMA_A + pheomelanin * PHEOMELANIN_SIGMA_A
}

/// Chiang 2016 eq. 9: σ_a = (ln C / (5.969 − 0.215β_n + 2.532β_n² − 10.73β_n³ + 5.574β_n⁴ + 0.245β_n⁵))².
pub fn sigma_a_from_color(color: Vec3, beta_n: f32) -> Vec3 {
    let b = beta_n;
    let d = 5.969 - 0.215 * b + 2.532 * b.powi(2) - 10.73 * b.powi(3) + 5.574 * b.powi(4) + 0.245 * b.powi(5);
    let f = |c: f32| (c.max(1e-4).ln() / d).powi(2);
    Vec3::new(f(color.x), f(color.y), f(color.z))
}

impl Default for FiberParams {
    /// Blond Marschner fibre: the paper's σ_a (0.15, 0.2, 0.3), α_R −5°, β_R 7.5°.
    fn default() -> Self {
        Self {
            model: FiberModel::Marschner(MarschnerLobes {
                alpha_r_deg: -5.0,
                alpha_tt_deg: None,
                alpha_trt_deg: None,
                beta_r_deg: 7.5,
                beta_tt_deg: None,
                beta_trt_deg: None,
                azimuthal_width_deg: default_azimuthal_width(),
            }),
            absorption: Absorption::SigmaA(Vec3::new(0.15, 0.2, 0.3)),
            eta: default_eta(),
            d_f: default_density(),
            d_b: default_backscatter_density(),
        }
    }
}

impl Default for ChiangLobes {
    fn default() -> Self {
        Self {
            beta_m: default_roughness(),
            beta_n: default_roughness(),
            alpha_deg: default_tilt(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_valid() {
        FiberParams::default().validate().unwrap();
    }

    #[test]
    fn rejects_nan_negative_and_out_of_range_naming_the_field() {
        let mut p = FiberParams {
            absorption: Absorption::SigmaA(Vec3::new(0.1, f32::NAN, 0.2)),
            ..FiberParams::default()
        };
        assert_eq!(p.validate().unwrap_err().field, "absorption.sigma_a.g");
        p.absorption = Absorption::SigmaA(Vec3::new(-0.1, 0.1, 0.2));
        assert_eq!(p.validate().unwrap_err().field, "absorption.sigma_a.r");
        let mut p = FiberParams::default();
        if let FiberModel::Marschner(m) = &mut p.model {
            m.beta_r_deg = -1.0;
        }
        let e = p.validate().unwrap_err();
        assert_eq!((e.field.as_str(), e.value.as_str()), ("model.beta_r_deg", "-1"));
        let p = FiberParams {
            eta: 1.0,
            ..FiberParams::default()
        };
        assert_eq!(p.validate().unwrap_err().field, "eta");
        let p = FiberParams {
            d_b: 1.5,
            ..FiberParams::default()
        };
        assert_eq!(p.validate().unwrap_err().field, "d_b");
    }

    #[test]
    fn ron_round_trip_and_errors_name_the_field() {
        let p = FiberParams::default();
        assert_eq!(FiberParams::from_ron(&p.to_ron(), Path::new("x")).unwrap(), p);
        let missing = "(model: Marschner((alpha_r_deg: -5.0)), absorption: SigmaA((0.1, 0.2, 0.3)))";
        let e = FiberParams::from_ron(missing, Path::new("look.ron"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("look.ron") && e.contains("beta_r_deg"), "{e}");
        let nan = "(model: Marschner((alpha_r_deg: -5.0, beta_r_deg: NaN)), absorption: SigmaA((0.1, 0.2, 0.3)))";
        let e = FiberParams::from_ron(nan, Path::new("look.ron"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("model.beta_r_deg") && e.contains("NaN"), "{e}");
    }

    /// Against published numbers rather than the code's own expression: pbrt-v4's per-concentration melanin
    /// absorption (eumelanin (0.419, 0.697, 1.37), pheomelanin (0.187, 0.4, 1.05)), and Chiang et al. 2016
    /// eq. 9 worked by hand at β_n = 0.3 and 0.8 (denominators 5.888415 and 4.287112).
    #[test]
    fn melanin_and_colour_match_published_values() {
        let close = |a: Vec3, b: Vec3, tol: f32| (a - b).abs().max_element() <= tol * b.max_element();
        assert!(close(
            sigma_a_from_melanin(1.0, 0.0),
            Vec3::new(0.419, 0.697, 1.37),
            1e-6
        ));
        assert!(close(sigma_a_from_melanin(0.0, 1.0), Vec3::new(0.187, 0.4, 1.05), 1e-6));
        assert!(close(
            sigma_a_from_melanin(1.3, 0.5),
            Vec3::new(0.6382, 1.1061, 2.306),
            1e-5
        ));
        let warm = Vec3::new(0.8, 0.5, 0.2);
        let at_03 = Vec3::new(0.001_436_058, 0.013_856_52, 0.074_705_34);
        let at_08 = Vec3::new(0.002_709_187, 0.026_140_94, 0.140_935);
        assert!(
            close(sigma_a_from_color(warm, 0.3), at_03, 1e-5),
            "{}",
            sigma_a_from_color(warm, 0.3)
        );
        assert!(
            close(sigma_a_from_color(warm, 0.8), at_08, 1e-5),
            "{}",
            sigma_a_from_color(warm, 0.8)
        );
        assert!(
            sigma_a_from_color(Vec3::ONE, 0.3).max_element() < 1e-9,
            "white: no absorption"
        );
    }
}
