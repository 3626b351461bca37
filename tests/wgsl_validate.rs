//! Every WGSL library without Bevy imports, composed and validated by naga under every shader-def combination
//! the material ships, and the deep-opacity compute shader (the Bevy-facing entry shaders are compiled for
//! real by `tests/gpu_twin.rs`).

use std::collections::HashMap;

use hair_lookdev::render::shaders::{ENTRIES, LIBRARY};
use naga_oil::compose::{ComposableModuleDescriptor, Composer, NagaModuleDescriptor, ShaderDefValue};

/// Library modules with no Bevy imports (ribbon.wgsl needs Bevy's view and mesh bindings).
const PURE: [&str; 5] = [
    "shaders/hair/types.wgsl",
    "shaders/hair/fiber.wgsl",
    "shaders/hair/dual_scattering.wgsl",
    "shaders/hair/deep_opacity.wgsl",
    "shaders/hair/cone.wgsl",
];

/// A fragment entry point that calls everything the material calls.
const ENTRY: &str = r#"
#import hair::fiber::fiber_angles
#import hair::dual_scattering::shade
#import hair::deep_opacity::hair_count
#import hair::cone::{cone_light, cone_deflections}
#import hair::types::{towards_light, light_falloff, head_blocks}

@fragment
fn main(@location(0) p: vec3<f32>, @location(1) t: vec3<f32>, @location(2) w: f32) -> @location(0) vec4<f32> {
    let source = vec4<f32>(0.0, 1.0, 0.0, 1.0);
    let wi = towards_light(source, p);
    let a = fiber_angles(t, wi, normalize(p));
    let count = hair_count(0u, p, wi, w) + hair_count(1u, p, wi, w) + hair_count(2u, p, wi, w);
    let lit = select(light_falloff(source, p), 0.0, head_blocks(vec4<f32>(0.0, 0.0, 0.0, 0.1), p, wi, source));
    var f = shade(a, count.x, count.y, count.z);
#ifdef DUAL_CONE_FORWARD
    let d = cone_deflections(vec2<u32>(p.xy), 7u);
    f += cone_light(0u, p, t, normalize(p), wi, w, count, d.x, d.y);
#endif
    return vec4<f32>(f * lit, 1.0);
}
"#;

#[test]
fn every_library_and_def_combination_validates() {
    let defs = [
        "DUAL_LOCAL_BACKSCATTER",
        "DUAL_GLOBAL_FORWARD",
        "DUAL_ALL_ORDERS",
        "DUAL_CONE_FORWARD",
        "DUAL_CONE_INTERLEAVED",
        "HAIR_DEBUG_INPUTS",
    ];
    for mask in 0..(1u32 << defs.len()) {
        let mut shader_defs: HashMap<String, ShaderDefValue> = defs
            .iter()
            .enumerate()
            .filter(|(i, _)| mask & (1 << i) != 0)
            .map(|(_, d)| (d.to_string(), ShaderDefValue::Bool(true)))
            .collect();
        shader_defs.insert("MATERIAL_BIND_GROUP".into(), ShaderDefValue::UInt(3));
        let mut composer = Composer::default();
        for (path, source) in LIBRARY.iter().filter(|(p, _)| PURE.contains(p)) {
            let added = composer.add_composable_module(ComposableModuleDescriptor {
                source,
                file_path: path,
                shader_defs: shader_defs.clone(),
                ..Default::default()
            });
            if let Err(e) = added {
                panic!("{path} (defs {mask:05b}): {}", e.emit_to_string(&composer));
            }
        }
        let made = composer.make_naga_module(NagaModuleDescriptor {
            source: ENTRY,
            file_path: "entry.wgsl",
            shader_defs,
            ..Default::default()
        });
        let module = match made {
            Ok(m) => m,
            Err(e) => panic!("entry (defs {mask:05b}): {}", e.emit_to_string(&composer)),
        };
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::default(),
        )
        .validate(&module)
        .unwrap_or_else(|e| panic!("validation (defs {mask:05b}): {e:?}"));
    }
}

#[test]
fn the_compute_shaders_validate() {
    for file in ["deep_opacity_accumulate.wgsl", "progressive_accumulate.wgsl"] {
        let mut composer = Composer::default();
        let (path, types) = LIBRARY.iter().find(|(p, _)| p.ends_with("types.wgsl")).unwrap();
        composer
            .add_composable_module(ComposableModuleDescriptor {
                source: types,
                file_path: path,
                ..Default::default()
            })
            .unwrap();
        let (_, path, source) = ENTRIES.iter().find(|(_, p, _)| p.ends_with(file)).unwrap();
        let module = composer
            .make_naga_module(NagaModuleDescriptor {
                source,
                file_path: path,
                ..Default::default()
            })
            .unwrap_or_else(|e| panic!("{path}: {}", e.emit_to_string(&composer)));
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::default(),
        )
        .validate(&module)
        .unwrap_or_else(|e| panic!("{path}: {e:?}"));
        assert!(
            module
                .entry_points
                .iter()
                .any(|e| e.name == "accumulate" && e.stage == naga::ShaderStage::Compute),
            "{path}"
        );
    }
}

#[test]
fn the_library_lists_every_shader_file() {
    let dir = hair_lookdev::package_dir().join("shaders/hair");
    let mut on_disk: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| format!("shaders/hair/{}", e.unwrap().file_name().to_string_lossy()))
        .collect();
    let mut listed: Vec<String> = LIBRARY.iter().map(|(p, _)| p.to_string()).collect();
    on_disk.sort();
    listed.sort();
    assert_eq!(
        on_disk, listed,
        "every file in shaders/hair/ is registered in render::shaders::LIBRARY, by name"
    );
}

/// The value of `const NAME: T = VALUE;` in a WGSL source, as a number (a `u` suffix dropped).
fn wgsl_const(source: &str, name: &str) -> f64 {
    let line = (source.lines())
        .find(|l| l.trim_start().starts_with(&format!("const {name}:")))
        .unwrap_or_else(|| panic!("no const {name}"));
    let value = line
        .split('=')
        .nth(1)
        .expect("a const has a value")
        .trim()
        .trim_end_matches(';');
    value
        .trim_end_matches('u')
        .parse()
        .unwrap_or_else(|_| panic!("{name} = {value}"))
}

/// The constants the shaders repeat from Rust (WGSL cannot import them) equal their Rust twins.
#[test]
fn shader_constants_equal_their_rust_twins() {
    use hair_lookdev::dual::deflection::SPREAD_CROSSINGS;
    use hair_lookdev::dual::neighbours::{CONE_DEFLECTIONS, CONE_OPAQUE_DEPTH, CONE_STEPS};
    use hair_lookdev::render::deep_opacity::{COUNT_SCALE, HEAD_BIAS_TEXELS, NO_HAIR_DEPTH};
    use hair_lookdev::render::luts::THETA_ROWS;
    use hair_lookdev::render::material::MAX_LIGHTS;
    let source = |path: &str| LIBRARY.iter().find(|(p, _)| *p == path).expect("a library file").1;
    let types = source("shaders/hair/types.wgsl");
    let cone = source("shaders/hair/cone.wgsl");
    let dual = source("shaders/hair/dual_scattering.wgsl");
    for (wgsl, name, rust) in [
        (types, "COUNT_SCALE", COUNT_SCALE as f64),
        (types, "NO_DEPTH", NO_HAIR_DEPTH as f64),
        (types, "HEAD_BIAS_TEXELS", HEAD_BIAS_TEXELS as f64),
        (types, "MAX_LIGHTS", MAX_LIGHTS as f64),
        (cone, "CONE_DEFLECTIONS", CONE_DEFLECTIONS as f64),
        (cone, "CONE_STEPS", CONE_STEPS as f64),
        (cone, "CONE_OPAQUE_DEPTH", CONE_OPAQUE_DEPTH as f64),
        (cone, "SPREAD_CROSSINGS", SPREAD_CROSSINGS as f64),
        (dual, "THETA_ROWS", THETA_ROWS as f64),
    ] {
        assert_eq!(wgsl_const(wgsl, name), rust, "{name}");
    }
}
