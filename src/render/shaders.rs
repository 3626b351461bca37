//! The one place that knows the WGSL files: they are compiled into the binary from the top-level `shaders/`
//! folder and registered as `Shader` assets at start-up (libraries by their `#define_import_path`).

use bevy::asset::uuid_handle;
use bevy::prelude::*;

/// Entry shader of [`super::material::HairMaterial`].
pub const HAIR_MATERIAL: Handle<Shader> = uuid_handle!("6f1b3d1e-3c0a-4f0e-9a53-1d2b7e9c0a01");
/// Depth prepass of [`super::material::HairMaterial`].
pub const HAIR_PREPASS: Handle<Shader> = uuid_handle!("6f1b3d1e-3c0a-4f0e-9a53-1d2b7e9c0a04");
/// Deep opacity pass 1 (nearest hair depth from the light).
pub const DOM_DEPTH: Handle<Shader> = uuid_handle!("6f1b3d1e-3c0a-4f0e-9a53-1d2b7e9c0a02");
/// Deep opacity pass 2 (per-layer hair counts), a compute shader.
pub const DOM_ACCUMULATE: Handle<Shader> = uuid_handle!("6f1b3d1e-3c0a-4f0e-9a53-1d2b7e9c0a05");

/// Deep opacity pass 1 of a head mesh ([`super::deep_opacity::DomDepthMaterial`] with `head`).
pub const HEAD_DEPTH: Handle<Shader> = uuid_handle!("6f1b3d1e-3c0a-4f0e-9a53-1d2b7e9c0a08");
/// The head's skin ([`super::material::HeadMaterial`]).
pub const HEAD_MATERIAL: Handle<Shader> = uuid_handle!("6f1b3d1e-3c0a-4f0e-9a53-1d2b7e9c0a07");

/// Progressive accumulation of jittered frames, a compute shader.
pub const PROGRESSIVE: Handle<Shader> = uuid_handle!("6f1b3d1e-3c0a-4f0e-9a53-1d2b7e9c0a06");

/// WGSL libraries: (path for error messages, source). Pure ones (no Bevy imports) are validated by naga in tests.
pub const LIBRARY: [(&str, &str); 6] = [
    ("shaders/hair/types.wgsl", include_str!("../../shaders/hair/types.wgsl")),
    ("shaders/hair/fiber.wgsl", include_str!("../../shaders/hair/fiber.wgsl")),
    (
        "shaders/hair/dual_scattering.wgsl",
        include_str!("../../shaders/hair/dual_scattering.wgsl"),
    ),
    (
        "shaders/hair/deep_opacity.wgsl",
        include_str!("../../shaders/hair/deep_opacity.wgsl"),
    ),
    ("shaders/hair/cone.wgsl", include_str!("../../shaders/hair/cone.wgsl")),
    (
        "shaders/hair/ribbon.wgsl",
        include_str!("../../shaders/hair/ribbon.wgsl"),
    ),
];

/// Entry shaders: (handle, path, source).
pub const ENTRIES: [(Handle<Shader>, &str, &str); 7] = [
    (
        HAIR_MATERIAL,
        "shaders/hair_material.wgsl",
        include_str!("../../shaders/hair_material.wgsl"),
    ),
    (
        HAIR_PREPASS,
        "shaders/hair_prepass.wgsl",
        include_str!("../../shaders/hair_prepass.wgsl"),
    ),
    (
        DOM_DEPTH,
        "shaders/deep_opacity_depth.wgsl",
        include_str!("../../shaders/deep_opacity_depth.wgsl"),
    ),
    (
        DOM_ACCUMULATE,
        "shaders/deep_opacity_accumulate.wgsl",
        include_str!("../../shaders/deep_opacity_accumulate.wgsl"),
    ),
    (
        HEAD_DEPTH,
        "shaders/head_depth.wgsl",
        include_str!("../../shaders/head_depth.wgsl"),
    ),
    (
        HEAD_MATERIAL,
        "shaders/head_material.wgsl",
        include_str!("../../shaders/head_material.wgsl"),
    ),
    (
        PROGRESSIVE,
        "shaders/progressive_accumulate.wgsl",
        include_str!("../../shaders/progressive_accumulate.wgsl"),
    ),
];

/// Registers every hair shader with the asset system; libraries stay loaded for the app's life (their strong
/// handles are forgotten on purpose, as Bevy's own `load_shader_library!` does).
pub fn register(app: &mut App) {
    let mut shaders = app.world_mut().resource_mut::<Assets<Shader>>();
    for (path, src) in LIBRARY {
        std::mem::forget(shaders.add(Shader::from_wgsl(src, path)));
    }
    for (handle, path, src) in ENTRIES {
        let _ = shaders.insert(handle.id(), Shader::from_wgsl(src, path));
    }
}
