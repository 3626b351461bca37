//! Hair strands as polylines: the geometry every renderer draws, read from `.hair`, glTF or a
//! procedural recipe, with bounds and validation. Pure Rust (glam); the Bevy glue is in [`loader`].
//!
//! Memory: a point costs 12 B (position) + 4 B (radius), +12 B with colour, +4 B with transparency,
//! and a strand 4 B (offset). A 100K-strand, 32-point groom without colour is 3.2M points:
//! 3.2M × 16 B + 100K × 4 B = 51.6 MB (51,600,004 bytes; 90 MB with per-point colour).

pub mod gltf;
pub mod groom;
pub mod hair_file;
pub mod loader;
pub mod parting;
pub mod ribbons;

use std::ops::Range;
use std::path::{Path, PathBuf};

use glam::Vec3;
use thiserror::Error;

/// Largest number of strands or points any reader accepts (2³¹ − 1), so offsets fit in `u32`.
pub const MAX_POINTS: u64 = i32::MAX as u64;

/// A set of hair strands: polylines of points with a radius at each point.
///
/// Strand `i` is `points[offsets[i] as usize..offsets[i + 1] as usize]`. Positions and radii are in scene
/// units (metres by the project's convention; `.hair` files from other tools often use centimetres).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Strands {
    /// Point positions, scene units.
    pub points: Vec<Vec3>,
    /// Strand start indices into `points`, plus one final entry equal to `points.len()` (length = strands + 1).
    pub offsets: Vec<u32>,
    /// Fibre radius at each point, scene units (> 0). `.hair` thickness and glTF `_WIDTH` are diameters: 2 × radius.
    pub radius: Vec<f32>,
    /// Optional linear-RGB colour per point (unitless, [0, 1] nominal); `None` lets the fibre look decide.
    pub color: Option<Vec<Vec3>>,
    /// Optional transparency per point (unitless, [0, 1]; 0 is opaque), as `.hair` files carry it.
    pub transparency: Option<Vec<f32>>,
}

/// An inconsistency in a [`Strands`], naming the field and the first bad index.
#[derive(Debug, Error, PartialEq)]
pub enum StrandsError {
    /// The groom has no strand at all.
    #[error("the groom has no strands")]
    Empty,
    /// An array's length does not match the point or strand count.
    #[error("`{field}` has {found} entries, expected {expected}")]
    Length {
        /// The array, e.g. `radius`.
        field: &'static str,
        /// Its length.
        found: usize,
        /// The length it must have.
        expected: usize,
    },
    /// Offsets do not start at 0, decrease, or do not end at the point count.
    #[error("`offsets[{index}]` = {value} is out of order (must start at 0, increase, and end at the point count)")]
    Offsets {
        /// Index into `offsets`.
        index: usize,
        /// The offending offset.
        value: u32,
    },
    /// A strand has fewer than two points.
    #[error("strand {strand} has {points} point(s); a strand needs at least 2")]
    TooFewPoints {
        /// Strand index.
        strand: usize,
        /// Its point count.
        points: usize,
    },
    /// A value is NaN or infinite, or out of its range.
    #[error("`{field}[{index}]` = {value}: {expected}")]
    BadValue {
        /// The array, e.g. `points` or `radius`.
        field: &'static str,
        /// Index of the point.
        index: usize,
        /// The value as printed.
        value: String,
        /// What it must be.
        expected: &'static str,
    },
}

impl Strands {
    /// Builds strands from one polyline per strand with a constant radius (scene units); not validated.
    pub fn from_polylines<'a>(lines: impl IntoIterator<Item = &'a [Vec3]>, radius: f32) -> Self {
        let mut s = Self {
            offsets: vec![0],
            ..Self::default()
        };
        for line in lines {
            s.points.extend_from_slice(line);
            s.offsets.push(s.points.len() as u32);
        }
        s.radius = vec![radius; s.points.len()];
        s
    }

    /// Number of strands.
    pub fn strand_count(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// Number of points over all strands.
    pub fn point_count(&self) -> usize {
        self.points.len()
    }

    /// Number of segments (points − strands): what a renderer draws.
    pub fn segment_count(&self) -> usize {
        self.point_count().saturating_sub(self.strand_count())
    }

    /// Index range of strand `i` in the per-point arrays.
    pub fn range(&self, i: usize) -> Range<usize> {
        self.offsets[i] as usize..self.offsets[i + 1] as usize
    }

    /// Iterator over the strands' index ranges, root first.
    pub fn ranges(&self) -> impl ExactSizeIterator<Item = Range<usize>> + '_ {
        self.offsets.windows(2).map(|w| w[0] as usize..w[1] as usize)
    }

    /// Every `k`-th strand (the 0th, the k-th, …) with all its per-point data: a sparser groom of the same
    /// extent (the benchmark's small groom).
    pub fn every_nth(&self, k: usize) -> Strands {
        fn pick<T: Copy>(keep: &[Range<usize>], v: &[T]) -> Vec<T> {
            keep.iter().flat_map(|r| v[r.clone()].iter().copied()).collect()
        }
        let keep: Vec<Range<usize>> = self.ranges().step_by(k.max(1)).collect();
        let mut offsets = vec![0u32];
        for r in &keep {
            offsets.push(offsets.last().copied().unwrap_or(0) + r.len() as u32);
        }
        Strands {
            points: pick(&keep, &self.points),
            offsets,
            radius: pick(&keep, &self.radius),
            color: self.color.as_deref().map(|c| pick(&keep, c)),
            transparency: self.transparency.as_deref().map(|t| pick(&keep, t)),
        }
    }

    /// A level of detail: every `k`-th strand, each `k`× as wide, so that the hair covers about as much of each
    /// pixel and map texel as before with 1/k of the ribbons (Unreal's and TressFX's strand LOD do the same).
    pub fn level_of_detail(&self, k: usize) -> Strands {
        let mut lod = self.every_nth(k);
        for r in &mut lod.radius {
            *r *= k.max(1) as f32;
        }
        lod
    }

    /// Every segment, in order, as (strand, index of its first point); it runs to the next point.
    pub fn segments(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.ranges()
            .enumerate()
            .flat_map(|(k, r)| (r.start..r.end - 1).map(move |i| (k, i)))
    }

    /// Axis-aligned bounds of the points, scene units, `(min, max)`; radii are not included.
    /// An empty groom gives `(+∞, −∞)`.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        point_bounds(self.points.iter().copied())
    }

    /// Heap memory held by the arrays, bytes (capacity × element size).
    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        self.points.capacity() * size_of::<Vec3>()
            + self.offsets.capacity() * size_of::<u32>()
            + self.radius.capacity() * size_of::<f32>()
            + self.color.as_ref().map_or(0, |c| c.capacity() * size_of::<Vec3>())
            + self
                .transparency
                .as_ref()
                .map_or(0, |t| t.capacity() * size_of::<f32>())
    }

    /// Releases spare capacity (after building the arrays by pushing), so [`Strands::memory_bytes`] is the payload.
    pub fn shrink_to_fit(&mut self) {
        self.points.shrink_to_fit();
        self.offsets.shrink_to_fit();
        self.radius.shrink_to_fit();
        self.color.iter_mut().for_each(Vec::shrink_to_fit);
        self.transparency.iter_mut().for_each(Vec::shrink_to_fit);
    }

    /// Checks counts, offsets, ≥ 2 points per strand, finite points, radius > 0, finite colour and
    /// transparency in [0, 1]; the first problem is returned.
    pub fn validate(&self) -> Result<(), StrandsError> {
        let n = self.points.len();
        if self.strand_count() == 0 {
            return Err(StrandsError::Empty);
        }
        let len = |field, found, expected| {
            if found == expected {
                Ok(())
            } else {
                Err(StrandsError::Length { field, found, expected })
            }
        };
        len("radius", self.radius.len(), n)?;
        if let Some(c) = &self.color {
            len("color", c.len(), n)?;
        }
        if let Some(t) = &self.transparency {
            len("transparency", t.len(), n)?;
        }
        if self.offsets[0] != 0 {
            return Err(StrandsError::Offsets {
                index: 0,
                value: self.offsets[0],
            });
        }
        for (strand, w) in self.offsets.windows(2).enumerate() {
            if w[1] < w[0] || w[1] as usize > n {
                return Err(StrandsError::Offsets {
                    index: strand + 1,
                    value: w[1],
                });
            }
            if w[1] - w[0] < 2 {
                return Err(StrandsError::TooFewPoints {
                    strand,
                    points: (w[1] - w[0]) as usize,
                });
            }
        }
        let last = self.offsets[self.offsets.len() - 1];
        if last as usize != n {
            return Err(StrandsError::Offsets {
                index: self.offsets.len() - 1,
                value: last,
            });
        }
        let bad = |field, index, value: String, expected| StrandsError::BadValue {
            field,
            index,
            value,
            expected,
        };
        if let Some(i) = self.points.iter().position(|p| !p.is_finite()) {
            return Err(bad("points", i, format!("{}", self.points[i]), "must be finite"));
        }
        if let Some(i) = self.radius.iter().position(|r| !(r.is_finite() && *r > 0.0)) {
            return Err(bad("radius", i, self.radius[i].to_string(), "must be finite and > 0"));
        }
        if let Some(i) = self.color.iter().flatten().position(|c| !c.is_finite()) {
            return Err(bad("color", i, "non-finite".into(), "must be finite"));
        }
        if let Some(i) = self
            .transparency
            .iter()
            .flatten()
            .position(|t| !(0.0..=1.0).contains(t))
        {
            return Err(bad("transparency", i, "out of range".into(), "must be in [0, 1]"));
        }
        Ok(())
    }
}

/// Which reader a groom file needs, from its name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GroomFormat {
    /// Cem Yuksel's binary `.hair`.
    Hair,
    /// glTF 2.0, `.gltf` (JSON) or `.glb` (binary).
    Gltf,
    /// A procedural recipe, `*.groom.ron`.
    GroomRon,
}

impl GroomFormat {
    /// The format for a file name, by extension (case-insensitive); `None` if it is none of them.
    pub fn from_path(path: &Path) -> Option<Self> {
        let name = path.file_name()?.to_string_lossy().to_ascii_lowercase();
        match () {
            _ if name.ends_with(".groom.ron") => Some(Self::GroomRon),
            _ if name.ends_with(".hair") => Some(Self::Hair),
            _ if name.ends_with(".gltf") || name.ends_with(".glb") => Some(Self::Gltf),
            _ => None,
        }
    }
}

/// Failure to read a groom file, naming the file.
#[derive(Debug, Error)]
pub enum GroomFileError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The name has none of the known extensions.
    #[error("{path}: unknown groom format (expected .hair, .gltf, .glb or .groom.ron)")]
    UnknownFormat {
        /// The file.
        path: PathBuf,
    },
    /// A head mesh file that is not glTF.
    #[error("{path}: a head mesh must be a .gltf or .glb file")]
    NotGltf {
        /// The file.
        path: PathBuf,
    },
    /// A `.hair` file is malformed.
    #[error("{path}: {source}")]
    Hair {
        /// The file.
        path: PathBuf,
        /// What is wrong, with the byte offset.
        source: hair_file::HairError,
    },
    /// A glTF file is malformed or has no strands.
    #[error("{path}: {source}")]
    Gltf {
        /// The file.
        path: PathBuf,
        /// What is wrong, with the JSON field.
        source: gltf::GltfError,
    },
    /// A groom recipe does not parse or has a bad field.
    #[error("{path}: {source}")]
    Groom {
        /// The file.
        path: PathBuf,
        /// What is wrong, naming the field.
        source: groom::GroomError,
    },
}

/// Axis-aligned bounds of points, `(min, max)`; none gives `(+∞, −∞)`.
pub fn point_bounds(points: impl IntoIterator<Item = Vec3>) -> (Vec3, Vec3) {
    (points.into_iter()).fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), p| {
        (lo.min(p), hi.max(p))
    })
}

/// Parses a groom file's bytes (`path` names it in errors). A glTF file must be self-contained here
/// (GLB or data URIs); [`read_file`] also fetches external buffers.
pub fn parse(format: GroomFormat, path: &Path, bytes: &[u8]) -> Result<Strands, GroomFileError> {
    parse_with_buffers(format, path, bytes, |_| Ok(None))
}

/// Reads and validates the strands of a `.hair`, glTF (external buffers read beside it) or `*.groom.ron`
/// file. Triangle meshes in a glTF file are dropped here (the Bevy loader keeps them).
pub fn read_file(path: &Path) -> Result<Strands, GroomFileError> {
    let format = GroomFormat::from_path(path).ok_or_else(|| GroomFileError::UnknownFormat {
        path: path.to_path_buf(),
    })?;
    let bytes = read_bytes(path)?;
    parse_with_buffers(format, path, &bytes, |uri| external_buffer(path, uri).map(Some))
}

/// The triangle meshes of a glTF file (`.gltf` with its external buffers read beside it, or `.glb`): a head.
pub fn read_meshes(path: &Path) -> Result<Vec<gltf::TriMesh>, GroomFileError> {
    if GroomFormat::from_path(path) != Some(GroomFormat::Gltf) {
        return Err(GroomFileError::NotGltf {
            path: path.to_path_buf(),
        });
    }
    let gltf_err = |source| GroomFileError::Gltf {
        path: path.to_path_buf(),
        source,
    };
    let doc = gltf::GltfDocument::parse(&read_bytes(path)?).map_err(gltf_err)?;
    let buffers = (doc.external_uris().iter())
        .map(|uri| external_buffer(path, uri))
        .collect::<Result<Vec<_>, _>>()?;
    doc.read_meshes(buffers).map_err(gltf_err)
}

fn read_bytes(path: &Path) -> Result<Vec<u8>, GroomFileError> {
    std::fs::read(path).map_err(|source| GroomFileError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// A glTF file's external buffer, named by its URI relative to the file.
fn external_buffer(gltf_path: &Path, uri: &str) -> Result<Vec<u8>, GroomFileError> {
    read_bytes(&gltf_path.parent().unwrap_or(Path::new(".")).join(gltf::decode_uri(uri)))
}

/// [`parse`], with `fetch` supplying a glTF file's external buffers by URI (`None`: not available).
fn parse_with_buffers(
    format: GroomFormat,
    path: &Path,
    bytes: &[u8],
    fetch: impl Fn(&str) -> Result<Option<Vec<u8>>, GroomFileError>,
) -> Result<Strands, GroomFileError> {
    let p = || path.to_path_buf();
    match format {
        GroomFormat::Hair => hair_file::read(bytes).map_err(|source| GroomFileError::Hair { path: p(), source }),
        GroomFormat::GroomRon => groom::GroomRecipe::from_ron(bytes)
            .and_then(|r| r.generate())
            .map_err(|source| GroomFileError::Groom { path: p(), source }),
        GroomFormat::Gltf => {
            let gltf_err = |source| GroomFileError::Gltf { path: p(), source };
            let doc = gltf::GltfDocument::parse(bytes).map_err(gltf_err)?;
            let mut buffers = Vec::new();
            for uri in doc.external_uris() {
                buffers.extend(fetch(&uri)?);
            }
            doc.read(buffers).map(|scene| scene.strands).map_err(gltf_err)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_strands() -> Strands {
        let a = [Vec3::ZERO, Vec3::X, Vec3::new(2.0, 1.0, 0.0)];
        let b = [Vec3::Y, Vec3::new(0.0, -3.0, 4.0)];
        Strands::from_polylines([&a[..], &b[..]], 0.5)
    }

    #[test]
    fn every_nth_strand_keeps_whole_strands() {
        let s = two_strands();
        let first = s.every_nth(2);
        first.validate().unwrap();
        assert_eq!(
            (first.strand_count(), first.points.clone()),
            (1, s.points[0..3].to_vec())
        );
        assert_eq!(s.every_nth(1), s);
    }

    #[test]
    fn level_of_detail_keeps_the_summed_width() {
        let s = two_strands();
        let lod = s.level_of_detail(2);
        assert_eq!(lod.points, s.every_nth(2).points);
        assert!(lod.radius.iter().all(|&r| r == 1.0), "0.5 × 2: {:?}", lod.radius);
        assert_eq!(s.level_of_detail(1), s);
    }

    #[test]
    fn counts_bounds_and_validation() {
        let s = two_strands();
        s.validate().unwrap();
        assert_eq!((s.strand_count(), s.point_count(), s.segment_count()), (2, 5, 3));
        assert_eq!(s.range(1), 3..5);
        assert_eq!(s.bounds(), (Vec3::new(0.0, -3.0, 0.0), Vec3::new(2.0, 1.0, 4.0)));
        assert_eq!(s.ranges().map(|r| r.len()).collect::<Vec<_>>(), vec![3, 2]);
    }

    #[test]
    fn validation_names_the_field() {
        let mut s = two_strands();
        s.points[4].y = f32::NAN;
        assert!(matches!(
            s.validate(),
            Err(StrandsError::BadValue {
                field: "points",
                index: 4,
                ..
            })
        ));
        let mut s = two_strands();
        s.radius[1] = 0.0;
        assert!(matches!(
            s.validate(),
            Err(StrandsError::BadValue {
                field: "radius",
                index: 1,
                ..
            })
        ));
        let mut s = two_strands();
        s.offsets = vec![0, 1, 5];
        assert_eq!(s.validate(), Err(StrandsError::TooFewPoints { strand: 0, points: 1 }));
        let mut s = two_strands();
        s.offsets = vec![0, 2, 4];
        assert!(matches!(s.validate(), Err(StrandsError::Offsets { index: 2, .. })));
        let mut s = two_strands();
        s.color = Some(vec![Vec3::ONE; 4]);
        assert!(matches!(s.validate(), Err(StrandsError::Length { field: "color", .. })));
        assert_eq!(Strands::default().validate(), Err(StrandsError::Empty));
    }

    #[test]
    fn memory_of_a_100k_by_32_groom_is_about_52_mb() {
        let pts = 100_000 * 32;
        let s = Strands {
            points: vec![Vec3::ZERO; pts],
            offsets: (0..=100_000).map(|i| i * 32).collect(),
            radius: vec![1.0; pts],
            color: None,
            transparency: None,
        };
        assert_eq!(s.memory_bytes(), 51_600_004);
    }

    #[test]
    fn format_from_extension() {
        assert_eq!(
            GroomFormat::from_path(Path::new("a/b.GROOM.ron")),
            Some(GroomFormat::GroomRon)
        );
        assert_eq!(GroomFormat::from_path(Path::new("x.hair")), Some(GroomFormat::Hair));
        assert_eq!(GroomFormat::from_path(Path::new("x.glb")), Some(GroomFormat::Gltf));
        assert_eq!(GroomFormat::from_path(Path::new("x.ron")), None);
    }
}
