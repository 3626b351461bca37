//! The glTF strand writer: one embedded base64 buffer, LINE_STRIP primitives, `_WIDTH` = 2 × radius.

use std::collections::BTreeMap;

use data_encoding::BASE64;
use glam::Vec3;

use super::{
    Accessor, AssetInfo, Buffer, BufferView, FLOAT, GltfError, MODE_LINE_STRIP, MeshDef, Node, Primitive, Root,
    SceneDef,
};
use crate::strands::Strands;

/// How the writer lays out strands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StripLayout {
    /// One LINE_STRIP primitive per strand (spec-valid; large JSON for big grooms).
    PrimitivePerStrand,
    /// One LINE_STRIP primitive with u32 indices and 0xFFFFFFFF between strands (compact; not spec-valid).
    PrimitiveRestart,
}

/// Writes validated strands as a `.gltf` JSON document with one embedded base64 buffer
/// (POSITION, `_WIDTH` = 2 × radius, COLOR_0 when present, indices for the restart layout).
pub fn write(strands: &Strands, layout: StripLayout) -> Result<String, GltfError> {
    strands.validate()?;
    let n = strands.point_count() as u64;
    let mut bin: Vec<u8> = Vec::new();
    let mut root = Root {
        asset: AssetInfo {
            version: "2.0".into(),
            generator: Some("hair-lookdev".into()),
        },
        ..Root::default()
    };
    let view = |root: &mut Root, bin: &mut Vec<u8>, values: &mut dyn Iterator<Item = [u8; 4]>| {
        let start = bin.len() as u64;
        values.for_each(|v| bin.extend_from_slice(&v));
        root.buffer_views.push(BufferView {
            buffer: 0,
            byte_offset: start,
            byte_length: bin.len() as u64 - start,
            byte_stride: None,
        });
        root.buffer_views.len() - 1
    };
    let pos_view = view(
        &mut root,
        &mut bin,
        &mut strands.points.iter().flat_map(|p| p.to_array()).map(f32::to_le_bytes),
    );
    let width_view = view(
        &mut root,
        &mut bin,
        &mut strands.radius.iter().map(|r| (r * 2.0).to_le_bytes()),
    );
    let color_view = strands.color.as_ref().map(|c| {
        view(
            &mut root,
            &mut bin,
            &mut c.iter().flat_map(|c| c.to_array()).map(f32::to_le_bytes),
        )
    });
    let accessor = |root: &mut Root, view: usize, start: u64, count: u64, kind: &str, component_type: u32| {
        let (min, max) = if view == pos_view {
            let pts = &strands.points[start as usize..(start + count) as usize];
            let (lo, hi) = pts.iter().fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(*p), hi.max(*p))
            });
            (Some(lo.to_array().to_vec()), Some(hi.to_array().to_vec()))
        } else {
            (None, None)
        };
        let elem = if kind == "VEC3" { 12 } else { 4 };
        let a = Accessor {
            buffer_view: Some(view),
            byte_offset: start * elem,
            component_type,
            count,
            kind: kind.into(),
            min,
            max,
            sparse: None,
        };
        root.accessors.push(a);
        root.accessors.len() - 1
    };
    let primitive = |root: &mut Root, start: u64, count: u64, indices: Option<usize>| {
        let mut attributes = BTreeMap::new();
        attributes.insert(
            "POSITION".to_string(),
            accessor(root, pos_view, start, count, "VEC3", FLOAT),
        );
        attributes.insert(
            "_WIDTH".to_string(),
            accessor(root, width_view, start, count, "SCALAR", FLOAT),
        );
        if let Some(cv) = color_view {
            attributes.insert("COLOR_0".to_string(), accessor(root, cv, start, count, "VEC3", FLOAT));
        }
        Primitive {
            attributes,
            indices,
            mode: Some(MODE_LINE_STRIP),
        }
    };
    let primitives = match layout {
        StripLayout::PrimitivePerStrand => strands
            .ranges()
            .map(|r| primitive(&mut root, r.start as u64, r.len() as u64, None))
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
            let iv = view(&mut root, &mut bin, &mut idx.iter().map(|i| i.to_le_bytes()));
            let ia = accessor(&mut root, iv, 0, idx.len() as u64, "SCALAR", 5125);
            vec![primitive(&mut root, 0, n, Some(ia))]
        }
    };
    root.buffers.push(Buffer {
        uri: Some(format!("data:application/octet-stream;base64,{}", BASE64.encode(&bin))),
        byte_length: bin.len() as u64,
    });
    root.meshes.push(MeshDef { primitives });
    root.nodes.push(Node {
        mesh: Some(0),
        ..Node::default()
    });
    root.scenes.push(SceneDef { nodes: vec![0] });
    root.scene = Some(0);
    Ok(serde_json::to_string(&root)?)
}
