//! glTF 2.0 strands: `LINE_STRIP` primitives (one per strand, or one with primitive-restart indices),
//! an optional `_WIDTH` attribute (diameter, scene units; radius = width / 2) and optional `COLOR_0`;
//! triangle primitives in the same file (a head, a scalp) come back as [`TriMesh`]es.
//!
//! A small reader of its own on `serde_json`: every offset, stride and count is checked against the
//! buffers before anything is sliced or allocated, so a malformed file gives an error naming the JSON
//! field, never a panic. Node transforms of the default scene are applied. Sparse accessors, accessors
//! without a buffer view and primitive modes other than LINE_STRIP (3) and TRIANGLES (4) are rejected.
//! The writer embeds one base64 buffer. Primitive-restart indices are what some hair tools write, but the
//! glTF 2.0 spec forbids them, so [`StripLayout::PrimitivePerStrand`] is the spec-valid layout.

use std::collections::BTreeMap;

use data_encoding::BASE64;
use glam::{Mat3, Mat4, Quat, Vec3};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::{Strands, StrandsError};

mod write;
pub use write::{StripLayout, write};

/// Radius given to strands without a `_WIDTH` attribute, scene units (40 µm, a human hair).
pub const DEFAULT_RADIUS: f32 = 4e-5;
/// glTF primitive mode of a line strip.
pub const MODE_LINE_STRIP: u32 = 3;
/// glTF primitive mode of a triangle list (the default).
pub const MODE_TRIANGLES: u32 = 4;
const FLOAT: u32 = 5126;

/// What is wrong with a glTF file, naming the JSON field (e.g. `accessors[2].count`).
#[derive(Debug, Error)]
pub enum GltfError {
    /// The JSON does not parse or lacks a required field (with line and column).
    #[error("glTF JSON: {0}")]
    Json(#[from] serde_json::Error),
    /// The GLB container is malformed.
    #[error("GLB at byte offset {offset}: {expected}")]
    Glb {
        /// Where, bytes.
        offset: usize,
        /// What was expected there.
        expected: &'static str,
    },
    /// A field is out of range or unsupported.
    #[error("glTF `{field}`: {expected}")]
    Field {
        /// JSON path of the field.
        field: String,
        /// What it must be.
        expected: String,
    },
    /// The file has no LINE_STRIP primitive.
    #[error("glTF has no LINE_STRIP primitives: no strands")]
    NoStrands,
    /// The strands read do not form a valid groom.
    #[error("glTF strands: {0}")]
    Invalid(#[from] StrandsError),
}

fn field_err(field: impl Into<String>, expected: impl Into<String>) -> GltfError {
    GltfError::Field {
        field: field.into(),
        expected: expected.into(),
    }
}

#[derive(Debug, Default, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
struct Root {
    asset: AssetInfo,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    buffers: Vec<Buffer>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    buffer_views: Vec<BufferView>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    accessors: Vec<Accessor>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    meshes: Vec<MeshDef>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    nodes: Vec<Node>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    scenes: Vec<SceneDef>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    scene: Option<usize>,
}

#[derive(Debug, Default, Serialize, Deserialize)]
struct AssetInfo {
    version: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    generator: Option<String>,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
struct Buffer {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    uri: Option<String>,
    byte_length: u64,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
struct BufferView {
    buffer: usize,
    #[serde(default)]
    byte_offset: u64,
    byte_length: u64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    byte_stride: Option<u64>,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
struct Accessor {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    buffer_view: Option<usize>,
    #[serde(default)]
    byte_offset: u64,
    component_type: u32,
    count: u64,
    #[serde(rename = "type")]
    kind: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    min: Option<Vec<f32>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    max: Option<Vec<f32>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    sparse: Option<serde_json::Value>,
}

#[derive(Debug, Serialize, Deserialize)]
struct MeshDef {
    primitives: Vec<Primitive>,
}

#[derive(Debug, Serialize, Deserialize)]
struct Primitive {
    attributes: BTreeMap<String, usize>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    indices: Option<usize>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    mode: Option<u32>,
}

#[derive(Debug, Default, Serialize, Deserialize)]
struct Node {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    mesh: Option<usize>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    children: Vec<usize>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    matrix: Option<[f32; 16]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    translation: Option<[f32; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    rotation: Option<[f32; 4]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    scale: Option<[f32; 3]>,
}

#[derive(Debug, Default, Serialize, Deserialize)]
struct SceneDef {
    #[serde(default)]
    nodes: Vec<usize>,
}

/// A triangle mesh from the same file (head, scalp), in scene units, node transform applied.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriMesh {
    /// Vertex positions, scene units.
    pub positions: Vec<Vec3>,
    /// Unit vertex normals, if the file has them.
    pub normals: Option<Vec<Vec3>>,
    /// Triangle-list indices into `positions`; `None` means consecutive triples.
    pub indices: Option<Vec<u32>>,
}

impl TriMesh {
    /// The file's normals, or area-weighted smooth normals computed from the triangles (unit or zero).
    pub fn normals_or_smooth(&self) -> Vec<Vec3> {
        if let Some(n) = &self.normals {
            return n.clone();
        }
        let all: Vec<u32>;
        let tris = match &self.indices {
            Some(i) => i.as_slice(),
            None => {
                all = (0..self.positions.len() as u32).collect();
                &all
            }
        };
        let mut n = vec![Vec3::ZERO; self.positions.len()];
        for t in tris.chunks_exact(3) {
            let [a, b, c] = [t[0], t[1], t[2]].map(|i| i as usize);
            let face = (self.positions[b] - self.positions[a]).cross(self.positions[c] - self.positions[a]);
            [a, b, c].into_iter().for_each(|v| n[v] += face);
        }
        n.iter().map(|v| v.normalize_or_zero()).collect()
    }
}

/// Everything read from a glTF file: the strands and any triangle meshes.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GltfScene {
    /// All LINE_STRIP primitives as strands, validated.
    pub strands: Strands,
    /// All TRIANGLES primitives.
    pub meshes: Vec<TriMesh>,
}

/// A parsed glTF (`.gltf` JSON or `.glb`) whose external buffers may still need to be fetched.
#[derive(Debug)]
pub struct GltfDocument {
    root: Root,
    bin: Option<Vec<u8>>,
}

/// Decodes `%XX` escapes in a relative URI (invalid escapes are kept as written).
pub fn decode_uri(uri: &str) -> String {
    let b = uri.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let hex = b
            .get(i + 1..i + 3)
            .and_then(|h| std::str::from_utf8(h).ok())
            .and_then(|h| u8::from_str_radix(h, 16).ok());
        match (b[i], hex) {
            (b'%', Some(v)) => {
                out.push(v);
                i += 3;
            }
            (c, _) => {
                out.push(c);
                i += 1;
            }
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

fn glb_u32(bytes: &[u8], at: usize) -> Result<u32, GltfError> {
    let b = bytes.get(at..at + 4).ok_or(GltfError::Glb {
        offset: at,
        expected: "4 more bytes",
    })?;
    Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

impl GltfDocument {
    /// Parses `.gltf` JSON or a `.glb` container (detected by its `glTF` magic).
    pub fn parse(bytes: &[u8]) -> Result<Self, GltfError> {
        if !bytes.starts_with(b"glTF") {
            return Ok(Self {
                root: serde_json::from_slice(bytes)?,
                bin: None,
            });
        }
        if glb_u32(bytes, 4)? != 2 {
            return Err(GltfError::Glb {
                offset: 4,
                expected: "container version 2",
            });
        }
        let total = (glb_u32(bytes, 8)? as usize).min(bytes.len());
        let (mut json, mut bin, mut at) = (None, None, 12usize);
        while at + 8 <= total {
            let len = glb_u32(bytes, at)? as usize;
            let kind = glb_u32(bytes, at + 4)?;
            let data = at
                .checked_add(8 + len)
                .and_then(|end| bytes.get(at + 8..end.min(total).max(at + 8)));
            let data = data.filter(|d| d.len() == len).ok_or(GltfError::Glb {
                offset: at,
                expected: "a chunk within the file",
            })?;
            match kind {
                0x4E4F_534A if json.is_none() => json = Some(data),
                0x004E_4942 if bin.is_none() => bin = Some(data.to_vec()),
                _ => {}
            }
            at += 8 + len;
        }
        let json = json.ok_or(GltfError::Glb {
            offset: 12,
            expected: "a JSON chunk",
        })?;
        Ok(Self {
            root: serde_json::from_slice(json)?,
            bin,
        })
    }

    /// The relative URIs of the external buffers, in buffer order: fetch them for [`GltfDocument::read`].
    pub fn external_uris(&self) -> Vec<String> {
        self.root
            .buffers
            .iter()
            .filter_map(|b| b.uri.clone())
            .filter(|u| !u.starts_with("data:"))
            .collect()
    }

    /// Reads strands and triangle meshes, given the external buffers' bytes in [`GltfDocument::external_uris`] order.
    pub fn read(self, external: Vec<Vec<u8>>) -> Result<GltfScene, GltfError> {
        let mut external = external.into_iter();
        let mut bin = self.bin;
        let buffers = (self.root.buffers.iter().enumerate())
            .map(|(i, b)| {
                let f = format!("buffers[{i}]");
                let data = match &b.uri {
                    None => bin
                        .take()
                        .ok_or_else(|| field_err(&f, "no uri and no GLB binary chunk"))?,
                    Some(u) if u.starts_with("data:") => {
                        let b64 = u
                            .split_once(";base64,")
                            .map(|(_, d)| d)
                            .ok_or_else(|| field_err(&f, "data URI must be base64"))?;
                        BASE64
                            .decode(b64.as_bytes())
                            .map_err(|e| field_err(format!("{f}.uri"), format!("bad base64: {e}")))?
                    }
                    Some(_) => external
                        .next()
                        .ok_or_else(|| field_err(format!("{f}.uri"), "external buffer not supplied"))?,
                };
                if (data.len() as u64) < b.byte_length {
                    return Err(field_err(
                        format!("{f}.byteLength"),
                        format!("{} bytes declared, {} present", b.byte_length, data.len()),
                    ));
                }
                Ok(data)
            })
            .collect::<Result<Vec<_>, _>>()?;
        Reader {
            root: &self.root,
            buffers,
        }
        .scene()
    }
}

struct Reader<'a> {
    root: &'a Root,
    buffers: Vec<Vec<u8>>,
}

/// Bytes of one accessor: the element stream.
struct Elements<'a> {
    data: &'a [u8],
    stride: usize,
    size: usize,
    count: usize,
}

impl Elements<'_> {
    fn get(&self, i: usize) -> &[u8] {
        &self.data[i * self.stride..i * self.stride + self.size]
    }
}

fn components(kind: &str) -> Option<usize> {
    Some(match kind {
        "SCALAR" => 1,
        "VEC2" => 2,
        "VEC3" => 3,
        "VEC4" => 4,
        _ => return None,
    })
}

impl Reader<'_> {
    fn accessor(
        &self,
        index: usize,
        component_types: &[u32],
        kinds: &[&str],
    ) -> Result<(Elements<'_>, &Accessor), GltfError> {
        let f = format!("accessors[{index}]");
        let a = self
            .root
            .accessors
            .get(index)
            .ok_or_else(|| field_err(&f, "no such accessor"))?;
        if a.sparse.is_some() {
            return Err(field_err(format!("{f}.sparse"), "sparse accessors are not supported"));
        }
        if !component_types.contains(&a.component_type) {
            return Err(field_err(
                format!("{f}.componentType"),
                format!("must be one of {component_types:?}"),
            ));
        }
        if !kinds.contains(&a.kind.as_str()) {
            return Err(field_err(format!("{f}.type"), format!("must be one of {kinds:?}")));
        }
        let comp = match a.component_type {
            5120 | 5121 => 1,
            5122 | 5123 => 2,
            _ => 4,
        };
        let size = comp * components(&a.kind).unwrap_or(1);
        let vi = a.buffer_view.ok_or_else(|| {
            field_err(
                format!("{f}.bufferView"),
                "accessors without a buffer view are not supported",
            )
        })?;
        let v = self
            .root
            .buffer_views
            .get(vi)
            .ok_or_else(|| field_err(format!("{f}.bufferView"), "no such buffer view"))?;
        let buf = self
            .buffers
            .get(v.buffer)
            .ok_or_else(|| field_err(format!("bufferViews[{vi}].buffer"), "no such buffer"))?;
        let view_end = v
            .byte_offset
            .checked_add(v.byte_length)
            .filter(|e| *e <= buf.len() as u64);
        let view_end = view_end.ok_or_else(|| {
            field_err(
                format!("bufferViews[{vi}]"),
                "byteOffset + byteLength exceeds the buffer",
            )
        })?;
        let view = &buf[v.byte_offset as usize..view_end as usize];
        let stride = v.byte_stride.unwrap_or(size as u64);
        if stride < size as u64 {
            return Err(field_err(
                format!("bufferViews[{vi}].byteStride"),
                format!("must be ≥ the element size {size}"),
            ));
        }
        let needed = match a.count {
            0 => Some(0),
            n => (n - 1)
                .checked_mul(stride)
                .and_then(|x| x.checked_add(size as u64))
                .and_then(|x| x.checked_add(a.byte_offset)),
        };
        if needed.is_none_or(|n| n > view.len() as u64) {
            return Err(field_err(
                format!("{f}.count"),
                format!(
                    "{} elements from byteOffset {} exceed buffer view {vi}",
                    a.count, a.byte_offset
                ),
            ));
        }
        let data = view.get(a.byte_offset as usize..).unwrap_or_default();
        Ok((
            Elements {
                data,
                stride: stride as usize,
                size,
                count: a.count as usize,
            },
            a,
        ))
    }

    /// Float vectors of an attribute; the first `n` components of each element.
    fn floats(&self, index: usize, kinds: &[&str], n: usize) -> Result<Vec<[f32; 4]>, GltfError> {
        let (e, _) = self.accessor(index, &[FLOAT], kinds)?;
        Ok((0..e.count)
            .map(|i| {
                let b = e.get(i);
                let mut v = [1.0; 4];
                for (c, out) in v.iter_mut().enumerate().take(n.min(b.len() / 4)) {
                    *out = f32::from_le_bytes([b[4 * c], b[4 * c + 1], b[4 * c + 2], b[4 * c + 3]]);
                }
                v
            })
            .collect())
    }

    /// Indices and the restart value of their component type, each checked to be < `vertices` (or restart).
    fn indices(&self, index: usize, vertices: usize) -> Result<(Vec<u32>, u32), GltfError> {
        let (e, a) = self.accessor(index, &[5121, 5123, 5125], &["SCALAR"])?;
        let restart = match a.component_type {
            5121 => 0xff,
            5123 => 0xffff,
            _ => u32::MAX,
        };
        let out: Vec<u32> = (0..e.count)
            .map(|i| e.get(i).iter().rev().fold(0u32, |acc, b| (acc << 8) | u32::from(*b)))
            .collect();
        if let Some(bad) = out.iter().position(|&i| i != restart && i as usize >= vertices) {
            return Err(field_err(
                format!("accessors[{index}]"),
                format!("index {} at {bad} ≥ vertex count {vertices}", out[bad]),
            ));
        }
        Ok((out, restart))
    }

    /// Mesh instances (mesh index, world transform) of the default scene.
    fn instances(&self) -> Result<Vec<(usize, Mat4)>, GltfError> {
        let r = self.root;
        if r.nodes.is_empty() {
            return Ok((0..r.meshes.len()).map(|m| (m, Mat4::IDENTITY)).collect());
        }
        let roots: Vec<usize> = match r.scenes.get(r.scene.unwrap_or(0)) {
            Some(s) => s.nodes.clone(),
            None => (0..r.nodes.len())
                .filter(|i| !r.nodes.iter().any(|n| n.children.contains(i)))
                .collect(),
        };
        let mut seen = vec![false; r.nodes.len()];
        let mut stack: Vec<(usize, Mat4)> = roots.into_iter().map(|n| (n, Mat4::IDENTITY)).collect();
        let mut out = Vec::new();
        while let Some((i, parent)) = stack.pop() {
            let f = format!("nodes[{i}]");
            let node = r.nodes.get(i).ok_or_else(|| field_err(&f, "no such node"))?;
            if std::mem::replace(&mut seen[i], true) {
                return Err(field_err(f, "a node may appear only once in the scene tree"));
            }
            let local = match node.matrix {
                Some(m) => Mat4::from_cols_array(&m),
                None => Mat4::from_scale_rotation_translation(
                    node.scale.map_or(Vec3::ONE, Vec3::from),
                    node.rotation
                        .map_or(Quat::IDENTITY, |q| Quat::from_array(q).normalize()),
                    node.translation.map_or(Vec3::ZERO, Vec3::from),
                ),
            };
            let world = parent * local;
            if let Some(m) = node.mesh {
                out.push((m, world));
            }
            stack.extend(node.children.iter().map(|&c| (c, world)));
        }
        Ok(out)
    }

    fn scene(&self) -> Result<GltfScene, GltfError> {
        let mut strands = Strands {
            offsets: vec![0],
            ..Strands::default()
        };
        let mut colors: Vec<Vec3> = Vec::new();
        let mut meshes = Vec::new();
        for (m, world) in self.instances()? {
            let mesh = self
                .root
                .meshes
                .get(m)
                .ok_or_else(|| field_err(format!("meshes[{m}]"), "no such mesh"))?;
            for (p, prim) in mesh.primitives.iter().enumerate() {
                let f = format!("meshes[{m}].primitives[{p}]");
                let pos = *prim
                    .attributes
                    .get("POSITION")
                    .ok_or_else(|| field_err(format!("{f}.attributes"), "POSITION is required"))?;
                let positions: Vec<Vec3> = self
                    .floats(pos, &["VEC3"], 3)?
                    .iter()
                    .map(|v| world.transform_point3(Vec3::new(v[0], v[1], v[2])))
                    .collect();
                let indices = prim.indices.map(|i| self.indices(i, positions.len())).transpose()?;
                match prim.mode.unwrap_or(MODE_TRIANGLES) {
                    MODE_LINE_STRIP => {
                        let scale = world.determinant().abs().cbrt();
                        let radius = match prim.attributes.get("_WIDTH") {
                            Some(&w) => self
                                .floats(w, &["SCALAR"], 1)?
                                .iter()
                                .map(|w| w[0] * 0.5 * scale)
                                .collect(),
                            None => vec![DEFAULT_RADIUS; positions.len()],
                        };
                        let color = match prim.attributes.get("COLOR_0") {
                            Some(&c) => Some(
                                self.floats(c, &["VEC3", "VEC4"], 3)?
                                    .iter()
                                    .map(|c| Vec3::new(c[0], c[1], c[2]))
                                    .collect::<Vec<_>>(),
                            ),
                            None => None,
                        };
                        if radius.len() != positions.len() || color.as_ref().is_some_and(|c| c.len() != positions.len())
                        {
                            return Err(field_err(
                                format!("{f}.attributes"),
                                "all attributes must have POSITION's count",
                            ));
                        }
                        if color.is_some() && colors.len() < strands.points.len() {
                            colors.resize(strands.points.len(), Vec3::ONE);
                        }
                        let all: Vec<u32> = (0..positions.len() as u32).collect();
                        let (order, restart) = indices.unwrap_or((all, u32::MAX));
                        for strip in order.split(|&i| i == restart).filter(|s| !s.is_empty()) {
                            for &i in strip {
                                strands.points.push(positions[i as usize]);
                                strands.radius.push(radius[i as usize]);
                                if let Some(c) = &color {
                                    colors.push(c[i as usize]);
                                } else if !colors.is_empty() {
                                    colors.push(Vec3::ONE);
                                }
                            }
                            let end = u32::try_from(strands.points.len())
                                .map_err(|_| field_err(&f, "more than 2³² points"))?;
                            strands.offsets.push(end);
                        }
                    }
                    MODE_TRIANGLES => {
                        let normal_matrix = Mat3::from_mat4(world).inverse().transpose();
                        let normals = match prim.attributes.get("NORMAL") {
                            Some(&n) => Some(
                                self.floats(n, &["VEC3"], 3)?
                                    .iter()
                                    .map(|v| (normal_matrix * Vec3::new(v[0], v[1], v[2])).normalize_or_zero())
                                    .collect(),
                            ),
                            None => None,
                        };
                        meshes.push(TriMesh {
                            positions,
                            normals,
                            indices: indices.map(|(i, _)| i),
                        });
                    }
                    other => {
                        return Err(field_err(
                            format!("{f}.mode"),
                            format!("{other} is unsupported: use 3 (LINE_STRIP) or 4 (TRIANGLES)"),
                        ));
                    }
                }
            }
        }
        if strands.strand_count() == 0 {
            return Err(GltfError::NoStrands);
        }
        if !colors.is_empty() {
            colors.resize(strands.points.len(), Vec3::ONE);
            strands.color = Some(colors);
        }
        strands.validate()?;
        strands.shrink_to_fit();
        Ok(GltfScene { strands, meshes })
    }
}

#[cfg(test)]
mod tests;
