#define_import_path hair::types

// Mirrors `render::material::HairUniform` (Rust, encase layout) field by field.

const PI: f32 = 3.141592653589793;
const TAU: f32 = 6.283185307179586;
// fiber::frame::MAX_INCLINATION: 89.5° in radians.
const MAX_INCLINATION: f32 = 1.5620696;
// dual::shading::MIN_VARIANCE.
const MIN_VARIANCE: f32 = 1e-6;
const MAX_LIGHTS: u32 = 2u;

struct GpuLight {
    // World → the light's orthographic clip space (deep opacity map look-ups).
    clip_from_world: mat4x4<f32>,
    // xyz: unit direction towards the light; w: 1 when the light has deep opacity maps.
    direction: vec4<f32>,
    // rgb: irradiance, W/m²; w: one deep-opacity map texel's side, scene units.
    irradiance: vec4<f32>,
};

struct HairUniform {
    // α_p, β_p² of R, TT, TRT, residual (θ_h convention, radians / radians²).
    lobe_alpha: vec4<f32>,
    lobe_beta_sq: vec4<f32>,
    // Chiang's longitudinal variances v_p.
    chiang_v: vec4<f32>,
    // Cumulative far ends of deep-opacity layers 1–4 and 5–8, scene units past the first hair.
    layer_ends_lo: vec4<f32>,
    layer_ends_hi: vec4<f32>,
    // 0 Marschner, 1 Chiang.
    model: u32,
    // Chiang scale tilt α, radians.
    chiang_tilt: f32,
    d_f: f32,
    d_b: f32,
    n_theta: u32,
    n_phi: u32,
    light_count: u32,
    dom_layers: u32,
    lights: array<GpuLight, 2>,
};

// Mirrors `render::deep_opacity::DomPass`: the uniform of both deep-opacity passes.
struct DomPass {
    // World → the light's orthographic clip space.
    clip_from_world: mat4x4<f32>,
    // xyz: unit direction towards the light; w: one texel's width, scene units.
    direction: vec4<f32>,
    layer_ends_lo: vec4<f32>,
    layer_ends_hi: vec4<f32>,
    // x: layers in use, y: map resolution (texels a side), z: segments (pass 2 only).
    info: vec4<u32>,
};

// render::deep_opacity::COUNT_SCALE: fixed-point scale of the accumulated counts.
const COUNT_SCALE: f32 = 4096.0;
