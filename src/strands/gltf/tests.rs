//! Tests of the glTF strand reader and writer.

use super::*;
use crate::strands::groom::SplitMix64;

fn sample() -> Strands {
    let a = [
        Vec3::new(0.1, 0.2, 0.3),
        Vec3::new(1.0, -2.5, 3.25),
        Vec3::new(1e-7, 7.0, -0.0),
    ];
    let b = [Vec3::Y, Vec3::new(0.0, -3.0, 4.0)];
    let mut s = Strands::from_polylines([&a[..], &b[..]], 3.3e-5);
    s.radius[4] = 1.234_567e-4;
    s
}

fn read_str(json: &str) -> Result<GltfScene, GltfError> {
    GltfDocument::parse(json.as_bytes())?.read(Vec::new())
}

#[test]
fn round_trip_is_exact_in_both_layouts() {
    let mut s = sample();
    for layout in [StripLayout::PrimitivePerStrand, StripLayout::PrimitiveRestart] {
        assert_eq!(read_str(&write(&s, layout).unwrap()).unwrap().strands, s);
    }
    s.color = Some(vec![Vec3::new(0.9, 0.6, 0.3); 5]);
    assert_eq!(
        read_str(&write(&s, StripLayout::PrimitiveRestart).unwrap())
            .unwrap()
            .strands,
        s
    );
}

/// A tiny buffer: 4 positions (f32×3), then u16 indices.
#[test]
fn meshes_round_trip_and_a_head_file_needs_triangles() {
    let quad = TriMesh {
        positions: vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y],
        normals: Some(vec![Vec3::Z; 4]),
        indices: Some(vec![0, 1, 2, 0, 2, 3]),
    };
    let unindexed = TriMesh {
        positions: vec![Vec3::ZERO, Vec3::Z, Vec3::X],
        normals: None,
        indices: None,
    };
    let meshes = vec![quad.clone(), unindexed];
    let json = write_meshes(&meshes).unwrap();
    assert_eq!(
        GltfDocument::parse(json.as_bytes())
            .unwrap()
            .read_meshes(Vec::new())
            .unwrap(),
        meshes
    );
    // Mirrored by its node, the quad keeps facing +z: its winding is turned with it.
    let mirrored = write_meshes(&[TriMesh {
        normals: None,
        ..quad.clone()
    }])
    .unwrap()
    .replace(r#""mesh":0"#, r#""mesh":0,"scale":[-1.0,1.0,1.0]"#);
    let read = GltfDocument::parse(mirrored.as_bytes())
        .unwrap()
        .read_meshes(Vec::new())
        .unwrap();
    assert_eq!(read[0].positions[1], Vec3::NEG_X);
    assert_eq!(read[0].normals_or_smooth(), vec![Vec3::Z; 4]);
    // A groom reader wants strands; a head reader wants triangles.
    assert!(matches!(read_str(&json), Err(GltfError::NoStrands)));
    let strands_only = write(&sample(), StripLayout::PrimitivePerStrand).unwrap();
    let doc = GltfDocument::parse(strands_only.as_bytes()).unwrap();
    assert!(matches!(doc.read_meshes(Vec::new()), Err(GltfError::NoTriangles)));
    // Corners that do not make whole triangles, and normals that do not match the positions, name the field.
    for (mesh, field) in [
        (
            TriMesh {
                indices: Some(vec![0, 1, 2, 3]),
                ..quad.clone()
            },
            "meshes[0].primitives[0].indices",
        ),
        (
            TriMesh {
                normals: Some(vec![Vec3::Z; 3]),
                ..quad
            },
            "meshes[0].primitives[0].attributes",
        ),
    ] {
        let json = write_meshes(&[mesh]).unwrap();
        let err = GltfDocument::parse(json.as_bytes())
            .unwrap()
            .read_meshes(Vec::new())
            .unwrap_err();
        assert!(err.to_string().contains(field), "{err}");
    }
}

fn buffer_uri(floats: &[f32], u16s: &[u16]) -> (String, usize) {
    let mut b: Vec<u8> = floats.iter().flat_map(|f| f.to_le_bytes()).collect();
    b.extend(u16s.iter().flat_map(|i| i.to_le_bytes()));
    (
        format!("data:application/octet-stream;base64,{}", BASE64.encode(&b)),
        b.len(),
    )
}

const QUAD: [f32; 12] = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0, 0.0];

#[test]
fn triangles_load_as_meshes_and_node_transforms_apply() {
    let (uri, len) = buffer_uri(&QUAD, &[0, 1, 2, 0, 2, 3, 0, 1, 0xffff, 2, 3]);
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"buffers":[{{"uri":"{uri}","byteLength":{len}}}],
        "bufferViews":[{{"buffer":0,"byteLength":48}},{{"buffer":0,"byteOffset":48,"byteLength":12}},{{"buffer":0,"byteOffset":60,"byteLength":10}}],
        "accessors":[{{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3"}},
                     {{"bufferView":1,"componentType":5123,"count":6,"type":"SCALAR"}},
                     {{"bufferView":2,"componentType":5123,"count":5,"type":"SCALAR"}}],
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1}}]}},
                  {{"primitives":[{{"attributes":{{"POSITION":0}},"indices":2,"mode":3}}]}}],
        "nodes":[{{"mesh":0,"children":[1]}},{{"mesh":1,"translation":[0,0,5],"scale":[2,2,2]}}],
        "scenes":[{{"nodes":[0]}}]}}"#
    );
    let scene = read_str(&json).unwrap();
    assert_eq!(scene.meshes.len(), 1);
    assert_eq!(scene.meshes[0].indices.as_deref(), Some(&[0, 1, 2, 0, 2, 3][..]));
    assert_eq!(scene.meshes[0].normals_or_smooth(), vec![Vec3::Z; 4]);
    let s = scene.strands;
    assert_eq!(s.offsets, vec![0, 2, 4]);
    assert_eq!(s.points[1], Vec3::new(2.0, 0.0, 5.0));
    assert_eq!(s.points[2], Vec3::new(2.0, 2.0, 5.0));
    assert_eq!(s.radius[0], DEFAULT_RADIUS);
}

fn glb(json: &str, bin: &[u8]) -> Vec<u8> {
    let mut j = json.as_bytes().to_vec();
    j.resize(j.len().div_ceil(4) * 4, b' ');
    let mut out = b"glTF".to_vec();
    let total = 12 + 8 + j.len() + 8 + bin.len();
    for v in [2u32, total as u32, j.len() as u32, 0x4E4F_534A] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.extend_from_slice(&j);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(&0x004E_4942u32.to_le_bytes());
    out.extend_from_slice(bin);
    out
}

const GLB_JSON: &str = r#"{"asset":{"version":"2.0"},"buffers":[{"byteLength":48}],
    "bufferViews":[{"buffer":0,"byteLength":48}],
    "accessors":[{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3"}],
    "meshes":[{"primitives":[{"attributes":{"POSITION":0},"mode":3}]}]}"#;

#[test]
fn reads_glb_and_external_buffers() {
    let bin: Vec<u8> = QUAD.iter().flat_map(|f| f.to_le_bytes()).collect();
    let s = GltfDocument::parse(&glb(GLB_JSON, &bin))
        .unwrap()
        .read(Vec::new())
        .unwrap()
        .strands;
    assert_eq!((s.strand_count(), s.points[2]), (1, Vec3::new(1.0, 1.0, 0.0)));
    let ext = GLB_JSON.replace(r#"{"byteLength":48}"#, r#"{"uri":"hair%20data.bin","byteLength":48}"#);
    let doc = GltfDocument::parse(ext.as_bytes()).unwrap();
    assert_eq!(doc.external_uris(), vec!["hair%20data.bin".to_string()]);
    assert_eq!(decode_uri("hair%20data.bin"), "hair data.bin");
    assert_eq!(doc.read(vec![bin]).unwrap().strands, s);
}

#[test]
fn bad_files_name_the_field() {
    let (uri, len) = buffer_uri(&QUAD, &[]);
    let base = format!(
        r#"{{"asset":{{"version":"2.0"}},"buffers":[{{"uri":"{uri}","byteLength":{len}}}],
        "bufferViews":[{{"buffer":0,"byteLength":48}}],
        "accessors":[{{"bufferView":0,"componentType":5126,"count":COUNT,"type":"VEC3"}}],
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"mode":MODE}}]}}]}}"#
    );
    let case = |count: &str, mode: &str| {
        read_str(&base.replace("COUNT", count).replace("MODE", mode))
            .unwrap_err()
            .to_string()
    };
    assert!(case("5", "3").contains("accessors[0].count"), "{}", case("5", "3"));
    assert!(case("4000000000", "3").contains("accessors[0].count"));
    assert!(case("4", "1").contains("meshes[0].primitives[0].mode"));
    assert!(case("3", "4").contains("no LINE_STRIP"));
    assert!(case("4", "4").contains("multiple of 3"), "{}", case("4", "4"));
    assert!(case("1", "3").contains("at least 2"));
    let cyclic = GLB_JSON.replace(
        r#""meshes""#,
        r#""nodes":[{"mesh":0,"children":[0]}],"scenes":[{"nodes":[0]}],"meshes""#,
    );
    let bin: Vec<u8> = QUAD.iter().flat_map(|f| f.to_le_bytes()).collect();
    let e = GltfDocument::parse(&glb(&cyclic, &bin))
        .unwrap()
        .read(Vec::new())
        .unwrap_err();
    assert!(e.to_string().contains("nodes[0]"), "{e}");
    assert!(matches!(
        GltfDocument::parse(b"glTF\x02\0\0\0"),
        Err(GltfError::Glb { offset: 8, .. })
    ));
    // Cases the `gltf` crate's own checks would panic on: a declared length under the header's 12 bytes, and
    // an attribute naming an accessor that does not exist (its validator indexes the list unchecked).
    let mut short = glb(GLB_JSON, &bin);
    short[8..12].copy_from_slice(&4u32.to_le_bytes());
    assert!(matches!(
        GltfDocument::parse(&short),
        Err(GltfError::Glb { offset: 8, .. })
    ));
    let e = read_str(
        &base
            .replace(r#""POSITION":0"#, r#""POSITION":7"#)
            .replace("COUNT", "4")
            .replace("MODE", "3"),
    )
    .unwrap_err();
    assert!(e.to_string().contains("accessors[7]"), "{e}");
    let bad_chunk = GltfDocument::parse(&glb(GLB_JSON, &bin)[..30]).unwrap_err();
    assert!(bad_chunk.to_string().starts_with("GLB"), "{bad_chunk}");
}

/// Corrupted JSON text and GLB bytes: every case is an error or valid strands, never a panic.
#[test]
fn fuzz_corrupted_files_never_panic() {
    let json = write(&sample(), StripLayout::PrimitiveRestart).unwrap().into_bytes();
    let bin: Vec<u8> = QUAD.iter().flat_map(|f| f.to_le_bytes()).collect();
    let seeds = [json, glb(GLB_JSON, &bin)];
    let mut rng = SplitMix64::new(42);
    let digits = b"0123456789-.e\"[]{},:";
    for i in 0..10_000 {
        let mut f = seeds[i % 2].clone();
        for _ in 0..1 + rng.below(4) {
            if f.is_empty() {
                break;
            }
            let at = rng.below(f.len() as u64) as usize;
            match rng.below(3) {
                0 => f[at] = digits[rng.below(digits.len() as u64) as usize],
                1 => f[at] ^= 1 << rng.below(8),
                _ => f.truncate(at),
            }
        }
        if let Ok(scene) = GltfDocument::parse(&f).and_then(|d| d.read(Vec::new())) {
            scene.strands.validate().unwrap();
        }
    }
}
