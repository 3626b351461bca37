//! `hair-lookdev groom <file> [--stats] [--export-hair out.hair] [--export-gltf out.gltf]`: load a groom
//! (`.hair`, `.gltf`/`.glb`, `*.groom.ron`, or the groom of a `*.scene.ron`), print statistics, convert.

use std::io::Write;
use std::path::{Path, PathBuf};

use thiserror::Error;

use crate::scene::{Scene, SceneError};
use crate::strands::gltf::{GltfError, StripLayout};
use crate::strands::hair_file::HairError;
use crate::strands::{GroomFileError, Strands, gltf, hair_file, read_file};

/// Arguments of the `groom` subcommand.
#[derive(clap::Args, Clone, Debug, PartialEq)]
pub struct GroomArgs {
    /// Groom to read: a `.hair`, `.gltf`/`.glb`, `*.groom.ron` or `*.scene.ron` file.
    pub file: PathBuf,
    /// Print `key: value` statistics (strands, points, segments, bounds, memory).
    #[arg(long)]
    pub stats: bool,
    /// Write the strands as a `.hair` file.
    #[arg(long, value_name = "OUT.hair")]
    pub export_hair: Option<PathBuf>,
    /// Write the strands as a `.gltf` file (one LINE_STRIP primitive per strand, embedded buffer).
    #[arg(long, value_name = "OUT.gltf")]
    pub export_gltf: Option<PathBuf>,
}

/// Why the `groom` subcommand failed; every variant names the file.
#[derive(Debug, Error)]
pub enum CliError {
    /// The groom file could not be read.
    #[error(transparent)]
    Groom(#[from] GroomFileError),
    /// The scene file (or its groom) could not be read.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The strands cannot be written as `.hair`.
    #[error("{path}: {source}")]
    ExportHair {
        /// The output file.
        path: PathBuf,
        /// Why.
        source: HairError,
    },
    /// The strands cannot be written as glTF.
    #[error("{path}: {source}")]
    ExportGltf {
        /// The output file.
        path: PathBuf,
        /// Why.
        source: GltfError,
    },
    /// An output file or stdout could not be written.
    #[error("{path}: {source}")]
    Write {
        /// The output file (`-` for stdout).
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
}

/// Runs the subcommand, printing to stdout.
pub fn run(args: &GroomArgs) -> Result<(), CliError> {
    run_to(args, &mut std::io::stdout().lock())
}

/// Runs the subcommand, printing statistics to `out`.
pub fn run_to(args: &GroomArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let strands = load(&args.file)?;
    if args.stats {
        let text: String = stats(&strands).iter().map(|(k, v)| format!("{k}: {v}\n")).collect();
        out.write_all(text.as_bytes()).map_err(|source| CliError::Write {
            path: "-".into(),
            source,
        })?;
    }
    if let Some(path) = &args.export_hair {
        let bytes = hair_file::write(&strands).map_err(|source| CliError::ExportHair {
            path: path.clone(),
            source,
        })?;
        std::fs::write(path, bytes).map_err(|source| CliError::Write {
            path: path.clone(),
            source,
        })?;
    }
    if let Some(path) = &args.export_gltf {
        let json = gltf::write(&strands, StripLayout::PrimitivePerStrand).map_err(|source| CliError::ExportGltf {
            path: path.clone(),
            source,
        })?;
        std::fs::write(path, json).map_err(|source| CliError::Write {
            path: path.clone(),
            source,
        })?;
    }
    Ok(())
}

/// The strands of a groom file, or of a scene file's groom.
pub fn load(path: &Path) -> Result<Strands, CliError> {
    let is_scene = path
        .file_name()
        .is_some_and(|n| n.to_string_lossy().to_ascii_lowercase().ends_with(".scene.ron"));
    if is_scene {
        Ok(Scene::load(path)?.strands(path)?)
    } else {
        Ok(read_file(path)?)
    }
}

/// The `--stats` lines as (key, value): strands, points, segments, bounds_min, bounds_max (x y z, scene
/// units), radius_min, radius_max (scene units), color (yes/no), memory_bytes.
pub fn stats(s: &Strands) -> Vec<(&'static str, String)> {
    let (lo, hi) = s.bounds();
    let xyz = |v: glam::Vec3| format!("{} {} {}", v.x, v.y, v.z);
    let (rmin, rmax) = s
        .radius
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), r| (a.min(*r), b.max(*r)));
    vec![
        ("strands", s.strand_count().to_string()),
        ("points", s.point_count().to_string()),
        ("segments", s.segment_count().to_string()),
        ("bounds_min", xyz(lo)),
        ("bounds_max", xyz(hi)),
        ("radius_min", rmin.to_string()),
        ("radius_max", rmax.to_string()),
        ("color", if s.color.is_some() { "yes" } else { "no" }.to_string()),
        ("memory_bytes", s.memory_bytes().to_string()),
    ]
}
