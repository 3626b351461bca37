//! glTF 2.0 strands: `LINE_STRIP` primitives (one per strand, or one with primitive-restart indices),
//! an optional `_WIDTH` attribute (diameter, scene units; radius = width / 2) and optional `COLOR_0`;
//! triangle primitives in the same file (a head, a scalp) come back as [`TriMesh`]es.
//!
//! The `gltf` crate parses the GLB container and the JSON into its typed document (and serialises the
//! writer's). Its validator and accessor readers are not used: the validator indexes `accessors[…]` unchecked
//! (a POSITION index out of range panics) and rejects POSITION accessors without `min`/`max`, which hair tools
//! omit, and the readers truncate an accessor that overruns its view instead of failing. So every index, offset,
//! stride and count is checked here against the buffers before anything is sliced or allocated, and a
//! malformed file gives an error naming the JSON field, never a panic. Node transforms of the default scene
//! are applied. Sparse accessors, accessors
//! without a buffer view and primitive modes other than LINE_STRIP (3) and TRIANGLES (4) are rejected.
//! The writer embeds one base64 buffer. Primitive-restart indices are what some hair tools write, but the
//! glTF 2.0 spec forbids them, so [`StripLayout::PrimitivePerStrand`] is the spec-valid layout.

use data_encoding::BASE64;
use glam::{Mat3, Mat4, Quat, Vec3};
use gltf::json::Root;
use gltf::json::accessor::{ComponentType, Type};
use gltf::json::mesh::{Mode, Semantic};
use gltf::json::validation::Checked;
use thiserror::Error;

use super::{Strands, StrandsError};

mod write;
pub use write::{StripLayout, write, write_meshes};

/// Radius given to strands without a `_WIDTH` attribute, scene units (40 µm, a human hair).
pub const DEFAULT_RADIUS: f32 = 4e-5;

/// What is wrong with a glTF file, naming the JSON field (e.g. `accessors[2].count`).
#[derive(Debug, Error)]
pub enum GltfError {
    /// The JSON does not parse or lacks a required field (with line and column).
    #[error("glTF JSON: {0}")]
    Json(#[from] serde_json::Error),
    /// The GLB header is too short or declares a length under its own 12 bytes.
    #[error("GLB at byte offset {offset}: {expected}")]
    Glb {
        /// Where, bytes.
        offset: usize,
        /// What was expected there.
        expected: &'static str,
    },
    /// The GLB chunks are malformed (as the `gltf` crate's container reader reports it).
    #[error("GLB: {0}")]
    Container(#[from] gltf::Error),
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
    /// A head file has no TRIANGLES primitive.
    #[error("glTF has no TRIANGLES primitives: no head mesh")]
    NoTriangles,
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
    /// The file's normals, or [`TriMesh::smooth_normals`].
    pub fn normals_or_smooth(&self) -> Vec<Vec3> {
        self.normals.clone().unwrap_or_else(|| self.smooth_normals())
    }

    /// Area-weighted smooth normals computed from the triangles (unit or zero).
    pub fn smooth_normals(&self) -> Vec<Vec3> {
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
                root: Root::from_slice(bytes)?,
                bin: None,
            });
        }
        // The crate subtracts the 12-byte header from the declared length unchecked: check it first.
        if glb_u32(bytes, 8)? < 12 {
            return Err(GltfError::Glb {
                offset: 8,
                expected: "a total length of at least the 12-byte header",
            });
        }
        let glb = gltf::Glb::from_slice(bytes)?;
        Ok(Self {
            root: Root::from_slice(&glb.json)?,
            bin: glb.bin.map(|b| b.into_owned()),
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
        let (mut strands, meshes) = self.contents(external)?;
        if strands.strand_count() == 0 {
            return Err(GltfError::NoStrands);
        }
        strands.validate()?;
        strands.shrink_to_fit();
        Ok(GltfScene { strands, meshes })
    }

    /// Reads the triangle meshes alone (a head file; its strands, if any, are not read into a groom).
    pub fn read_meshes(self, external: Vec<Vec<u8>>) -> Result<Vec<TriMesh>, GltfError> {
        let (_, meshes) = self.contents(external)?;
        if meshes.is_empty() {
            return Err(GltfError::NoTriangles);
        }
        Ok(meshes)
    }

    /// Every primitive: the strands (not yet validated) and the triangle meshes.
    fn contents(self, external: Vec<Vec<u8>>) -> Result<(Strands, Vec<TriMesh>), GltfError> {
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
                if (data.len() as u64) < b.byte_length.0 {
                    return Err(field_err(
                        format!("{f}.byteLength"),
                        format!("{} bytes declared, {} present", b.byte_length.0, data.len()),
                    ));
                }
                Ok(data)
            })
            .collect::<Result<Vec<_>, _>>()?;
        Reader {
            root: &self.root,
            buffers,
        }
        .contents()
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

impl Reader<'_> {
    fn accessor(
        &self,
        index: usize,
        component_types: &[ComponentType],
        kinds: &[Type],
    ) -> Result<Elements<'_>, GltfError> {
        let f = format!("accessors[{index}]");
        let a = self
            .root
            .accessors
            .get(index)
            .ok_or_else(|| field_err(&f, "no such accessor"))?;
        if a.sparse.is_some() {
            return Err(field_err(format!("{f}.sparse"), "sparse accessors are not supported"));
        }
        let component = match a.component_type {
            Checked::Valid(c) if component_types.contains(&c.0) => c.0,
            _ => {
                let allowed: Vec<u32> = component_types.iter().map(|c| c.as_gl_enum()).collect();
                return Err(field_err(
                    format!("{f}.componentType"),
                    format!("must be one of {allowed:?}"),
                ));
            }
        };
        let kind = match a.type_ {
            Checked::Valid(k) if kinds.contains(&k) => k,
            _ => return Err(field_err(format!("{f}.type"), format!("must be one of {kinds:?}"))),
        };
        let size = component.size() * kind.multiplicity();
        let vi = a.buffer_view.map(|v| v.value()).ok_or_else(|| {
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
            .get(v.buffer.value())
            .ok_or_else(|| field_err(format!("bufferViews[{vi}].buffer"), "no such buffer"))?;
        let view_start = v.byte_offset.map_or(0, |o| o.0);
        let view_end = view_start
            .checked_add(v.byte_length.0)
            .filter(|e| *e <= buf.len() as u64);
        let view_end = view_end.ok_or_else(|| {
            field_err(
                format!("bufferViews[{vi}]"),
                "byteOffset + byteLength exceeds the buffer",
            )
        })?;
        let view = &buf[view_start as usize..view_end as usize];
        let stride = v.byte_stride.map_or(size as u64, |s| s.0 as u64);
        if stride < size as u64 {
            return Err(field_err(
                format!("bufferViews[{vi}].byteStride"),
                format!("must be ≥ the element size {size}"),
            ));
        }
        let (count, offset) = (a.count.0, a.byte_offset.map_or(0, |o| o.0));
        let needed = match count {
            0 => Some(0),
            n => (n - 1)
                .checked_mul(stride)
                .and_then(|x| x.checked_add(size as u64))
                .and_then(|x| x.checked_add(offset)),
        };
        if needed.is_none_or(|n| n > view.len() as u64) {
            return Err(field_err(
                format!("{f}.count"),
                format!("{count} elements from byteOffset {offset} exceed buffer view {vi}"),
            ));
        }
        let data = view.get(offset as usize..).unwrap_or_default();
        Ok(Elements {
            data,
            stride: stride as usize,
            size,
            count: count as usize,
        })
    }

    /// Float vectors of an attribute; the first `n` components of each element.
    fn floats(&self, index: usize, kinds: &[Type], n: usize) -> Result<Vec<[f32; 4]>, GltfError> {
        let e = self.accessor(index, &[ComponentType::F32], kinds)?;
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
        let e = self.accessor(
            index,
            &[ComponentType::U8, ComponentType::U16, ComponentType::U32],
            &[Type::Scalar],
        )?;
        // The restart value is the all-ones index of the component's width (1, 2 or 4 bytes).
        let restart = u32::MAX >> (32 - 8 * e.size);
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
        let children = |n: &gltf::json::Node| n.children.iter().flatten().map(|c| c.value()).collect::<Vec<_>>();
        let roots: Vec<usize> = match r.scenes.get(r.scene.map_or(0, |s| s.value())) {
            Some(s) => s.nodes.iter().map(|n| n.value()).collect(),
            None => (0..r.nodes.len())
                .filter(|i| !r.nodes.iter().any(|n| children(n).contains(i)))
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
                        .map_or(Quat::IDENTITY, |q| Quat::from_array(q.0).normalize()),
                    node.translation.map_or(Vec3::ZERO, Vec3::from),
                ),
            };
            let world = parent * local;
            if let Some(m) = node.mesh {
                out.push((m.value(), world));
            }
            stack.extend(children(node).into_iter().map(|c| (c, world)));
        }
        Ok(out)
    }

    fn contents(&self) -> Result<(Strands, Vec<TriMesh>), GltfError> {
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
                let attribute = |s: Semantic| prim.attributes.get(&Checked::Valid(s)).map(|a| a.value());
                let pos = attribute(Semantic::Positions)
                    .ok_or_else(|| field_err(format!("{f}.attributes"), "POSITION is required"))?;
                let positions: Vec<Vec3> = self
                    .floats(pos, &[Type::Vec3], 3)?
                    .iter()
                    .map(|v| world.transform_point3(Vec3::new(v[0], v[1], v[2])))
                    .collect();
                let indices = (prim.indices)
                    .map(|i| self.indices(i.value(), positions.len()))
                    .transpose()?;
                match prim.mode {
                    Checked::Valid(Mode::LineStrip) => {
                        let scale = world.determinant().abs().cbrt();
                        let radius = match attribute(Semantic::Extras("WIDTH".into())) {
                            Some(w) => self
                                .floats(w, &[Type::Scalar], 1)?
                                .iter()
                                .map(|w| w[0] * 0.5 * scale)
                                .collect(),
                            None => vec![DEFAULT_RADIUS; positions.len()],
                        };
                        let color = match attribute(Semantic::Colors(0)) {
                            Some(c) => Some(
                                self.floats(c, &[Type::Vec3, Type::Vec4], 3)?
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
                    Checked::Valid(Mode::Triangles) => {
                        let normal_matrix = Mat3::from_mat4(world).inverse().transpose();
                        let normals = match attribute(Semantic::Normals) {
                            Some(n) => Some(
                                self.floats(n, &[Type::Vec3], 3)?
                                    .iter()
                                    .map(|v| (normal_matrix * Vec3::new(v[0], v[1], v[2])).normalize_or_zero())
                                    .collect(),
                            ),
                            None => None,
                        };
                        if normals.as_ref().is_some_and(|n: &Vec<Vec3>| n.len() != positions.len()) {
                            return Err(field_err(
                                format!("{f}.attributes"),
                                "NORMAL must have POSITION's count",
                            ));
                        }
                        let corners = indices.as_ref().map_or(positions.len(), |(i, _)| i.len());
                        if corners % 3 != 0 {
                            return Err(field_err(
                                format!("{f}.indices"),
                                format!("{corners} triangle corners: must be a multiple of 3"),
                            ));
                        }
                        // A mirroring transform turns the winding; glTF's front faces stay counter-clockwise
                        // (and smooth normals outward) with each triangle's order reversed.
                        let mut indices = indices.map(|(i, _)| i);
                        if world.determinant() < 0.0 {
                            let order = indices.take().unwrap_or_else(|| (0..positions.len() as u32).collect());
                            indices = Some(order.chunks_exact(3).flat_map(|t| [t[0], t[2], t[1]]).collect());
                        }
                        meshes.push(TriMesh {
                            positions,
                            normals,
                            indices,
                        });
                    }
                    other => {
                        let mode = match other {
                            Checked::Valid(m) => m.as_gl_enum().to_string(),
                            Checked::Invalid => "an unknown mode".into(),
                        };
                        return Err(field_err(
                            format!("{f}.mode"),
                            format!("{mode} is unsupported: use 3 (LINE_STRIP) or 4 (TRIANGLES)"),
                        ));
                    }
                }
            }
        }
        if !colors.is_empty() {
            colors.resize(strands.points.len(), Vec3::ONE);
            strands.color = Some(colors);
        }
        Ok((strands, meshes))
    }
}

#[cfg(test)]
mod tests;
