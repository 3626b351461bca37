//! The scene description (`*.scene.ron`): one file that the real-time app, the CPU reference renderers and
//! the benchmarks all read, so every method renders the same groom, look, camera and lights.
//!
//! Paths inside a scene (groom file, fibre preset) are relative to the scene file's directory.
//! Units: scene units are metres; radiometric quantities are linear RGB. Unknown fields are errors;
//! `lights`, `background`, `render`, `head` and `camera.up` may be left out. A bad field fails with its dotted
//! name, e.g. `assets/scenes/x.scene.ron: `lights[1].irradiance.g` = -1: must be finite and ≥ 0`.
//!
//! ```ron
//! (
//!     groom: File("../grooms/default.groom.ron"),        // or Procedural((seed: 1, style: Straight, ...))
//!     fiber: Preset("../presets/blond.fiber.ron"),        // or Inline((model: Chiang(()), absorption: ...))
//!     camera: (position: (0.0, -0.05, -0.8), target: (0.0, -0.05, 0.0), up: (0.0, 1.0, 0.0),
//!              fov_y_deg: 35.0, resolution: (512, 512)),   // vertical fov, degrees; pixels
//!     lights: [
//!         Directional(direction: (0.0, -0.45, -1.0), irradiance: (3.0, 3.0, 3.0)), // travel direction; W/m²
//!         Point(position: (0.6, -0.3, -0.6), intensity: (0.05, 0.05, 0.05)),         // metres; W/sr
//!     ],
//!     background: (0.02, 0.02, 0.025),                    // W/(m²·sr)
//!     render: (deep_opacity_layers: 8, theta_samples: 64, reference_samples: 256),
//!     head: Some(Scalp),          // or Some(Sphere(center: (0, 0, 0), radius: 0.1)), or Some(Mesh(file: "head.glb"))
//! )
//! ```

use std::path::{Path, PathBuf};

use glam::Vec3;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::fiber::FiberParams;
use crate::head::{HeadMesh, HeadMeshError, HeadShape, HeadSphere};
use crate::strands::groom::{GroomError, GroomRecipe};
use crate::strands::{GroomFileError, Strands, read_file, read_meshes};

/// A complete scene: what to draw, how it looks, from where, under which lights.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// The strands: a groom file or a procedural recipe.
    pub groom: GroomSource,
    /// The fibre look: a preset file or inline parameters.
    pub fiber: FiberSource,
    /// The camera.
    pub camera: CameraDesc,
    /// Lights; an empty list renders only the background.
    #[serde(default)]
    pub lights: Vec<Light>,
    /// Radiance seen where no hair is, and lighting the hair uniformly from every direction, W/(m²·sr), RGB.
    #[serde(default)]
    pub background: Vec3,
    /// Quality settings shared by the renderers.
    #[serde(default)]
    pub render: RenderSettings,
    /// The head, if any: every renderer hides and shadows the hair with it and draws it as skin (`head`).
    #[serde(default)]
    pub head: Option<Head>,
}

/// The head a scene puts under the hair.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Head {
    /// The procedural groom's scalp sphere, drawn slightly inside it so the roots show.
    Scalp,
    /// A sphere, scene units.
    Sphere {
        /// Centre.
        center: Vec3,
        /// Radius (> 0).
        radius: f32,
    },
    /// The triangle meshes of a glTF file (`.gltf` or `.glb`, relative to the scene file), scene units, node
    /// transforms applied; it may be the groom's own glTF file.
    Mesh {
        /// The file.
        file: PathBuf,
    },
}

/// Where the strands come from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum GroomSource {
    /// A `.hair`, `.gltf`/`.glb` or `*.groom.ron` file, relative to the scene file.
    File(PathBuf),
    /// A procedural recipe written inline.
    Procedural(GroomRecipe),
}

/// Where the fibre parameters come from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum FiberSource {
    /// A `*.fiber.ron` file holding a `FiberParams`, relative to the scene file (e.g. `../presets/blond.fiber.ron`).
    Preset(PathBuf),
    /// Fibre parameters written inline.
    Inline(FiberParams),
}

/// A pinhole camera.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraDesc {
    /// Eye position, scene units.
    pub position: Vec3,
    /// Point looked at, scene units (≠ position).
    pub target: Vec3,
    /// Up direction (not parallel to the view direction; need not be unit). Default +y.
    #[serde(default = "default_up")]
    pub up: Vec3,
    /// Vertical field of view, degrees, (0, 180).
    pub fov_y_deg: f32,
    /// Image size, pixels (width, height), each in [1, 16384].
    pub resolution: (u32, u32),
}

fn default_up() -> Vec3 {
    Vec3::Y
}

/// A light source.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Light {
    /// A distant light.
    Directional {
        /// Direction the light travels, from the light into the scene (as Bevy's light forward); non-zero,
        /// normalised on use.
        direction: Vec3,
        /// Irradiance on a surface facing the light, W/m², RGB (≥ 0).
        irradiance: Vec3,
    },
    /// A point light.
    Point {
        /// Position, scene units.
        position: Vec3,
        /// Radiant intensity, W/sr, RGB (≥ 0).
        intensity: Vec3,
    },
}

/// Quality settings shared by the real-time and reference renderers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RenderSettings {
    /// Deep-opacity-map layers, [1, 8] (paper: 3).
    pub deep_opacity_layers: u32,
    /// θ samples of the dual-scattering tables, [8, 1024].
    pub theta_samples: usize,
    /// Samples per pixel of the path-traced reference, ≥ 1.
    pub reference_samples: u32,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            deep_opacity_layers: 8,
            theta_samples: 64,
            reference_samples: 256,
        }
    }
}

/// A field out of range, named by its dotted path (e.g. `lights[1].irradiance.g`).
#[derive(Debug, Error, PartialEq)]
#[error("`{field}` = {value}: {expected}")]
pub struct FieldError {
    /// Dotted path of the field.
    pub field: String,
    /// The value as written.
    pub value: String,
    /// What it must be.
    pub expected: String,
}

/// Failure to load a scene or what it refers to, naming the file.
#[derive(Debug, Error)]
pub enum SceneError {
    /// A file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// RON syntax, or an unknown or missing field (with line and column).
    #[error("{path}: {source}")]
    Parse {
        /// The scene or preset file.
        path: PathBuf,
        /// What the parser says.
        source: Box<ron::error::SpannedError>,
    },
    /// A field is out of range.
    #[error("{path}: {source}")]
    Field {
        /// The scene or preset file.
        path: PathBuf,
        /// The field and what it must be.
        source: FieldError,
    },
    /// The groom file failed to load.
    #[error(transparent)]
    Groom(#[from] GroomFileError),
    /// The head file's triangles cannot be a head.
    #[error("{path}: {source}")]
    Head {
        /// The head file.
        path: PathBuf,
        /// What is wrong.
        source: HeadMeshError,
    },
}

fn field(field: impl Into<String>, value: impl ToString, expected: impl Into<String>) -> FieldError {
    FieldError {
        field: field.into(),
        value: value.to_string(),
        expected: expected.into(),
    }
}

/// A recipe error as a scene field error under `groom.`.
fn recipe_field(e: GroomError) -> FieldError {
    match e {
        GroomError::Field {
            field: f,
            value,
            expected,
        } => field(format!("groom.{f}"), value, expected),
        other => field("groom", "", other.to_string()),
    }
}

fn check_vec(name: &str, v: Vec3, ok: impl Fn(f32) -> bool, expected: &str) -> Result<(), FieldError> {
    for (c, x) in ["x", "y", "z"].iter().zip(v.to_array()) {
        if !(x.is_finite() && ok(x)) {
            return Err(field(format!("{name}.{c}"), x, expected));
        }
    }
    Ok(())
}

fn check_rgb(name: &str, v: Vec3) -> Result<(), FieldError> {
    for (c, x) in ["r", "g", "b"].iter().zip(v.to_array()) {
        if !(x.is_finite() && x >= 0.0) {
            return Err(field(format!("{name}.{c}"), x, "must be finite and ≥ 0"));
        }
    }
    Ok(())
}

impl Scene {
    /// Reads, parses and validates a scene file.
    pub fn load(path: &Path) -> Result<Self, SceneError> {
        let bytes = std::fs::read(path).map_err(|source| SceneError::Io {
            path: path.into(),
            source,
        })?;
        Self::from_ron(&bytes, path)
    }

    /// Parses and validates a scene from RON bytes; `path` names the file in errors.
    pub fn from_ron(bytes: &[u8], path: &Path) -> Result<Self, SceneError> {
        let scene: Self = ron::de::from_bytes(bytes).map_err(|e| SceneError::Parse {
            path: path.into(),
            source: Box::new(e),
        })?;
        scene.validate().map_err(|source| SceneError::Field {
            path: path.into(),
            source,
        })?;
        Ok(scene)
    }

    /// Checks every field (inline groom recipe and fibre included); the first bad one is returned.
    pub fn validate(&self) -> Result<(), FieldError> {
        if let GroomSource::Procedural(r) = &self.groom {
            r.validate().map_err(recipe_field)?;
        }
        if let FiberSource::Inline(p) = &self.fiber {
            p.validate()
                .map_err(|e| field(format!("fiber.{}", e.field), e.value, e.expected))?;
        }
        let c = &self.camera;
        check_vec("camera.position", c.position, |_| true, "must be finite")?;
        check_vec("camera.target", c.target, |_| true, "must be finite")?;
        check_vec("camera.up", c.up, |_| true, "must be finite")?;
        let view = c.target - c.position;
        if view.length() < 1e-6 {
            return Err(field("camera.target", c.target, "must differ from camera.position"));
        }
        if view.normalize().cross(c.up.normalize_or_zero()).length() < 1e-3 {
            return Err(field(
                "camera.up",
                c.up,
                "must be non-zero and not parallel to the view direction",
            ));
        }
        if !(c.fov_y_deg.is_finite() && c.fov_y_deg > 0.0 && c.fov_y_deg < 180.0) {
            return Err(field("camera.fov_y_deg", c.fov_y_deg, "must be in (0, 180)"));
        }
        for (name, v) in [
            ("camera.resolution.0", c.resolution.0),
            ("camera.resolution.1", c.resolution.1),
        ] {
            if !(1..=16384).contains(&v) {
                return Err(field(name, v, "must be in [1, 16384] pixels"));
            }
        }
        for (i, light) in self.lights.iter().enumerate() {
            match light {
                Light::Directional { direction, irradiance } => {
                    check_vec(
                        &format!("lights[{i}].direction"),
                        *direction,
                        |_| true,
                        "must be finite",
                    )?;
                    if direction.length() < 1e-6 {
                        return Err(field(format!("lights[{i}].direction"), direction, "must be non-zero"));
                    }
                    check_rgb(&format!("lights[{i}].irradiance"), *irradiance)?;
                }
                Light::Point { position, intensity } => {
                    check_vec(&format!("lights[{i}].position"), *position, |_| true, "must be finite")?;
                    check_rgb(&format!("lights[{i}].intensity"), *intensity)?;
                }
            }
        }
        check_rgb("background", self.background)?;
        if let Some(Head::Sphere { center, radius }) = &self.head {
            check_vec("head.center", *center, |_| true, "must be finite")?;
            if !(radius.is_finite() && *radius > 0.0) {
                return Err(field("head.radius", radius, "must be finite and > 0"));
            }
        }
        let r = &self.render;
        if !(1..=8).contains(&r.deep_opacity_layers) {
            return Err(field(
                "render.deep_opacity_layers",
                r.deep_opacity_layers,
                "must be in [1, 8]",
            ));
        }
        if !(8..=1024).contains(&r.theta_samples) {
            return Err(field("render.theta_samples", r.theta_samples, "must be in [8, 1024]"));
        }
        if r.reference_samples == 0 {
            return Err(field("render.reference_samples", 0, "must be ≥ 1"));
        }
        Ok(())
    }

    /// The scene's head as the renderers use it; `head: Scalp` needs a procedural groom (inline or a
    /// `*.groom.ron` file) and fails on any other, naming the field; `Mesh` reads its file.
    pub fn head_shape(&self, scene_path: &Path) -> Result<Option<HeadShape>, SceneError> {
        let scalp = || match &self.groom {
            GroomSource::Procedural(r) => Ok(r.scalp.clone()),
            GroomSource::File(f) if f.to_string_lossy().ends_with(".groom.ron") => {
                let path = Self::resolve(scene_path, f);
                let bytes = std::fs::read(&path).map_err(|source| SceneError::Io {
                    path: path.clone(),
                    source,
                })?;
                let recipe = GroomRecipe::from_ron(&bytes).map_err(|e| SceneError::Field {
                    path: path.clone(),
                    source: recipe_field(e),
                })?;
                Ok(recipe.scalp)
            }
            GroomSource::File(f) => Err(SceneError::Field {
                path: scene_path.into(),
                source: field(
                    "head",
                    "Scalp",
                    format!("needs a procedural groom; {} has no scalp", f.display()),
                ),
            }),
        };
        Ok(match &self.head {
            None => None,
            Some(Head::Scalp) => {
                let s = scalp()?;
                Some(HeadShape::Sphere(HeadSphere::in_scalp(s.center, s.radius)))
            }
            Some(Head::Sphere { center, radius }) => Some(HeadShape::Sphere(HeadSphere {
                centre: *center,
                radius: *radius,
            })),
            Some(Head::Mesh { file }) => {
                let path = Self::resolve(scene_path, file);
                let mesh = HeadMesh::new(&read_meshes(&path)?).map_err(|source| SceneError::Head { path, source })?;
                Some(HeadShape::Mesh(std::sync::Arc::new(mesh)))
            }
        })
    }

    /// A path written in the scene, resolved against the scene file's directory.
    pub fn resolve(scene_path: &Path, relative: &Path) -> PathBuf {
        scene_path.parent().unwrap_or(Path::new(".")).join(relative)
    }

    /// Loads or generates the scene's strands (validated); `scene_path` is where the scene was read from.
    pub fn strands(&self, scene_path: &Path) -> Result<Strands, SceneError> {
        match &self.groom {
            GroomSource::File(p) => Ok(read_file(&Self::resolve(scene_path, p))?),
            GroomSource::Procedural(recipe) => recipe.generate().map_err(|e| SceneError::Field {
                path: scene_path.into(),
                source: recipe_field(e),
            }),
        }
    }

    /// Loads the scene's fibre parameters (validated); `scene_path` is where the scene was read from.
    pub fn fiber_params(&self, scene_path: &Path) -> Result<FiberParams, SceneError> {
        match &self.fiber {
            FiberSource::Inline(p) => Ok(p.clone()),
            FiberSource::Preset(p) => {
                let path = Self::resolve(scene_path, p);
                let bytes = std::fs::read(&path).map_err(|source| SceneError::Io {
                    path: path.clone(),
                    source,
                })?;
                let params: FiberParams = ron::de::from_bytes(&bytes).map_err(|e| SceneError::Parse {
                    path: path.clone(),
                    source: Box::new(e),
                })?;
                params.validate().map_err(|e| SceneError::Field {
                    path,
                    source: field(e.field, e.value, e.expected),
                })?;
                Ok(params)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scenes() -> PathBuf {
        crate::package_dir().join("assets/scenes")
    }

    fn inline(extra: &str) -> String {
        format!(
            "(groom: Procedural((seed: 1, style: Straight, strands: 10, points_per_strand: 4, length: 0.2, radius: 4e-5)),
              fiber: Inline((model: Chiang((beta_m: 0.3, beta_n: 0.3, alpha_deg: 2.0)), absorption: Melanin(eumelanin: 0.3, pheomelanin: 0.0))),
              camera: (position: (0, 0, 1), target: (0, 0, 0), fov_y_deg: 30, resolution: (64, 48)),
              lights: [Directional(direction: (0, 0, -1), irradiance: (1, 1, 1)), Point(position: (1, 1, 1), intensity: (2, 2, 2))],
              {extra})"
        )
    }

    fn field_of(src: &str) -> String {
        match Scene::from_ron(src.as_bytes(), Path::new("t.scene.ron")) {
            Err(SceneError::Field { source, .. }) => source.field,
            other => panic!("expected a field error, got {other:?}"),
        }
    }

    #[test]
    fn inline_scene_parses_with_defaults_and_generates() {
        let s = Scene::from_ron(inline("").as_bytes(), Path::new("t.scene.ron")).unwrap();
        assert_eq!(s.render, RenderSettings::default());
        assert_eq!((s.camera.up, s.background), (Vec3::Y, Vec3::ZERO));
        assert_eq!(s.strands(Path::new("t.scene.ron")).unwrap().strand_count(), 10);
        s.fiber_params(Path::new("t.scene.ron")).unwrap();
    }

    #[test]
    fn bad_fields_are_named() {
        assert_eq!(
            field_of(&inline("").replace("fov_y_deg: 30", "fov_y_deg: 0")),
            "camera.fov_y_deg"
        );
        assert_eq!(
            field_of(&inline("").replace("(2, 2, 2)", "(2, -2, 2)")),
            "lights[1].intensity.g"
        );
        assert_eq!(
            field_of(&inline("").replace("length: 0.2", "length: -1")),
            "groom.length"
        );
        assert_eq!(
            field_of(&inline("").replace("beta_m: 0.3", "beta_m: 7")),
            "fiber.model.beta_m"
        );
        assert_eq!(
            field_of(&inline("").replace("target: (0, 0, 0)", "target: (0, 0, 1)")),
            "camera.target"
        );
        assert_eq!(field_of(&inline("render: (theta_samples: 2)")), "render.theta_samples");
        assert_eq!(field_of(&inline("background: (0.1, inf, 0)")), "background.g");
        let e = Scene::from_ron(inline("ligths: []").as_bytes(), Path::new("t.scene.ron")).unwrap_err();
        assert!(
            matches!(e, SceneError::Parse { .. }) && e.to_string().contains("ligths"),
            "{e}"
        );
    }

    #[test]
    fn shipped_scenes_are_valid_and_share_the_default_groom() {
        let mut names: Vec<_> = std::fs::read_dir(scenes())
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.is_file())
            .collect();
        names.sort();
        assert!(names.len() >= 10, "default + 3 lightings × 3 colours");
        let presets = ["blond", "brown", "black", "platinum", "white"];
        for path in names {
            let scene = Scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
            assert!(
                matches!(&scene.groom, GroomSource::File(p) if Scene::resolve(&path, p).exists()),
                "{path:?}"
            );
            let FiberSource::Preset(p) = &scene.fiber else {
                panic!("{path:?}: shipped scenes use presets")
            };
            let name = p.file_name().unwrap().to_string_lossy();
            assert!(
                presets.iter().any(|n| name == format!("{n}.fiber.ron")),
                "{path:?}: {name}"
            );
            scene.fiber_params(&path).unwrap_or_else(|e| panic!("{e}"));
        }
    }

    /// The accuracy suite: at least 12 valid scenes, spanning the four light directions and five colours.
    #[test]
    fn suite_scenes_are_valid_and_span_the_failure_axes() {
        let dir = scenes().join("suite");
        let mut names: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
        names.sort();
        assert!(names.len() >= 12, "{} suite scenes", names.len());
        let stems: Vec<String> = names
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        for axis in [
            "_front", "_back", "_side", "_top", "black_", "brown_", "auburn_", "blond_", "white_", "straight", "wavy",
            "curly", "sparse", "dense",
        ] {
            assert!(stems.iter().any(|s| s.contains(axis)), "no suite scene for {axis}");
        }
        for path in names {
            let scene = Scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
            scene.fiber_params(&path).unwrap_or_else(|e| panic!("{e}"));
            assert!(
                matches!(scene.groom, GroomSource::Procedural(_)),
                "{path:?}: suite grooms are recipes"
            );
        }
    }
}
