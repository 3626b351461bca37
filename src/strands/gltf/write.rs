//! The glTF strand writer: one embedded base64 buffer, LINE_STRIP primitives, `_WIDTH` = 2 × radius, built as
//! the `gltf` crate's JSON document and serialised by it.

use std::collections::BTreeMap;

use data_encoding::BASE64;
use glam::Vec3;
use gltf::json::accessor::{ComponentType, GenericComponentType, Type};
use gltf::json::mesh::{Mode, Primitive, Semantic};
use gltf::json::validation::{Checked, USize64};
use gltf::json::{Accessor, Asset, Buffer, Index, Mesh, Node, Root, Scene, buffer::View};

use super::{GltfError, TriMesh};
use crate::strands::{Strands, point_bounds};

/// How the writer lays out strands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StripLayout {
    /// One LINE_STRIP primitive per strand (spec-valid; large JSON for big grooms).
    PrimitivePerStrand,
    /// One LINE_STRIP primitive with u32 indices and 0xFFFFFFFF between strands (compact; not spec-valid).
    PrimitiveRestart,
}

/// Appends `values` to the buffer as a new buffer view; returns its index.
fn push_view(root: &mut Root, bin: &mut Vec<u8>, values: impl Iterator<Item = [u8; 4]>) -> Index<View> {
    let start = bin.len();
    values.for_each(|v| bin.extend_from_slice(&v));
    root.push(View {
        buffer: Index::new(0),
        byte_length: USize64::from(bin.len() - start),
        byte_offset: Some(USize64::from(start)),
        byte_stride: None,
        target: None,
        extensions: None,
        extras: Default::default(),
    })
}

/// An accessor of `count` elements of `kind` from element `start` of a view of 4-byte components.
fn push_accessor(
    root: &mut Root,
    view: Index<View>,
    (start, count): (usize, usize),
    (kind, component): (Type, ComponentType),
    bounds: Option<(Vec3, Vec3)>,
) -> Index<Accessor> {
    let value = |v: Vec3| gltf::json::Value::from(v.to_array().to_vec());
    root.push(Accessor {
        buffer_view: Some(view),
        byte_offset: Some(USize64::from(start * 4 * kind.multiplicity())),
        count: USize64::from(count),
        component_type: Checked::Valid(GenericComponentType(component)),
        type_: Checked::Valid(kind),
        min: bounds.map(|b| value(b.0)),
        max: bounds.map(|b| value(b.1)),
        normalized: false,
        sparse: None,
        extensions: None,
        extras: Default::default(),
    })
}

/// Writes validated strands as a `.gltf` JSON document with one embedded base64 buffer
/// (POSITION with its bounds, `_WIDTH` = 2 × radius, COLOR_0 when present, indices for the restart layout).
pub fn write(strands: &Strands, layout: StripLayout) -> Result<String, GltfError> {
    strands.validate()?;
    let (mut root, mut bin) = (new_root(), Vec::new());
    let pos_view = push_view(&mut root, &mut bin, floats(&strands.points).into_iter());
    let width_view = push_view(
        &mut root,
        &mut bin,
        strands.radius.iter().map(|r| (r * 2.0).to_le_bytes()),
    );
    let color_view = (strands.color.as_ref()).map(|c| push_view(&mut root, &mut bin, floats(c).into_iter()));
    let primitive = |root: &mut Root, start: usize, count: usize, indices: Option<Index<Accessor>>| {
        let pts = &strands.points[start..start + count];
        let bounds = point_bounds(pts.iter().copied());
        let float = |kind| (kind, ComponentType::F32);
        let mut attributes = BTreeMap::new();
        let range = (start, count);
        attributes.insert(
            Checked::Valid(Semantic::Positions),
            push_accessor(root, pos_view, range, float(Type::Vec3), Some(bounds)),
        );
        attributes.insert(
            Checked::Valid(Semantic::Extras("WIDTH".into())),
            push_accessor(root, width_view, range, float(Type::Scalar), None),
        );
        if let Some(cv) = color_view {
            attributes.insert(
                Checked::Valid(Semantic::Colors(0)),
                push_accessor(root, cv, range, float(Type::Vec3), None),
            );
        }
        Primitive {
            attributes,
            indices,
            mode: Checked::Valid(Mode::LineStrip),
            material: None,
            targets: None,
            extensions: None,
            extras: Default::default(),
        }
    };
    let primitives = match layout {
        StripLayout::PrimitivePerStrand => strands
            .ranges()
            .map(|r| primitive(&mut root, r.start, r.len(), None))
            .collect(),
        StripLayout::PrimitiveRestart => {
            let idx: Vec<u32> = strands
                .ranges()
                .enumerate()
                .flat_map(|(s, r)| {
                    (s > 0)
                        .then_some(u32::MAX)
                        .into_iter()
                        .chain(r.start as u32..r.end as u32)
                })
                .collect();
            let iv = push_view(&mut root, &mut bin, idx.iter().map(|i| i.to_le_bytes()));
            let ia = push_accessor(&mut root, iv, (0, idx.len()), (Type::Scalar, ComponentType::U32), None);
            vec![primitive(&mut root, 0, strands.point_count(), Some(ia))]
        }
    };
    finish(root, bin, primitives)
}

/// Writes triangle meshes (a head) as a `.gltf` JSON document with one embedded base64 buffer: POSITION with
/// its bounds, NORMAL when the mesh has normals, u32 indices when it has them; one TRIANGLES primitive each.
pub fn write_meshes(meshes: &[TriMesh]) -> Result<String, GltfError> {
    let (mut root, mut bin) = (new_root(), Vec::new());
    let mut primitives = Vec::new();
    for mesh in meshes {
        let n = mesh.positions.len();
        let bounds = point_bounds(mesh.positions.iter().copied());
        let float = |kind| (kind, ComponentType::F32);
        let mut attributes = BTreeMap::new();
        let pos_view = push_view(&mut root, &mut bin, floats(&mesh.positions).into_iter());
        let positions = push_accessor(&mut root, pos_view, (0, n), float(Type::Vec3), Some(bounds));
        attributes.insert(Checked::Valid(Semantic::Positions), positions);
        if let Some(normals) = &mesh.normals {
            let view = push_view(&mut root, &mut bin, floats(normals).into_iter());
            let accessor = push_accessor(&mut root, view, (0, normals.len()), float(Type::Vec3), None);
            attributes.insert(Checked::Valid(Semantic::Normals), accessor);
        }
        let indices = (mesh.indices.as_ref()).map(|i| {
            let view = push_view(&mut root, &mut bin, i.iter().map(|i| i.to_le_bytes()));
            push_accessor(&mut root, view, (0, i.len()), (Type::Scalar, ComponentType::U32), None)
        });
        primitives.push(Primitive {
            attributes,
            indices,
            mode: Checked::Valid(Mode::Triangles),
            material: None,
            targets: None,
            extensions: None,
            extras: Default::default(),
        });
    }
    finish(root, bin, primitives)
}

fn new_root() -> Root {
    Root {
        asset: Asset {
            generator: Some("hair-lookdev".into()),
            ..Asset::default()
        },
        ..Root::default()
    }
}

/// Little-endian bytes of each component of `v`.
fn floats(v: &[Vec3]) -> Vec<[u8; 4]> {
    v.iter().flat_map(|p| p.to_array()).map(f32::to_le_bytes).collect()
}

/// Embeds the buffer and puts the primitives in one mesh on one node of the default scene.
fn finish(mut root: Root, bin: Vec<u8>, primitives: Vec<Primitive>) -> Result<String, GltfError> {
    root.push(Buffer {
        byte_length: USize64::from(bin.len()),
        uri: Some(format!("data:application/octet-stream;base64,{}", BASE64.encode(&bin))),
        extensions: None,
        extras: Default::default(),
    });
    let mesh = root.push(Mesh {
        primitives,
        weights: None,
        extensions: None,
        extras: Default::default(),
    });
    let node = root.push(Node {
        mesh: Some(mesh),
        ..Node::default()
    });
    let scene = root.push(Scene {
        nodes: vec![node],
        extensions: None,
        extras: Default::default(),
    });
    root.scene = Some(scene);
    Ok(root.to_string()?)
}
