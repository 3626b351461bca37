#define_import_path hair::types

// Mirrors `render::material::HairUniform` (Rust, encase layout) field by field.

const PI: f32 = 3.141592653589793;
const TAU: f32 = 6.283185307179586;
// fiber::frame::MAX_INCLINATION: 89.5° in radians.
const MAX_INCLINATION: f32 = 1.5620696;
// dual::shading::MIN_VARIANCE.
const MIN_VARIANCE: f32 = 1e-6;
// dual::shading::MIN_FORM_ENERGY.
const MIN_FORM_ENERGY: f32 = 0.1;
// Fibres behind a point where nothing is known (the CPU's ∞): past the intercept's deepest depth, deep hair.
const UNKNOWN_DEPTH: f32 = 1.0e6;
const MAX_LIGHTS: u32 = 3u;

struct GpuLight {
    // World → the light's clip space (deep opacity map look-ups): orthographic, or perspective for a point light.
    clip_from_world: mat4x4<f32>,
    // xyz: unit direction towards the light (w 0), or its position (w 1).
    source: vec4<f32>,
    // rgb: irradiance, W/m² (directional) or intensity, W/sr (point); w: 1 when the light has deep opacity maps.
    power: vec4<f32>,
    // The maps' depth of p: dot(xyz, p) + w, scene units.
    depth_axis: vec4<f32>,
    // A map texel's side at map depth z: x + y z, scene units; zw unused.
    texel: vec4<f32>,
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
    // The head sphere: centre, radius; w 0: no head; w −1: a head mesh, drawn into the deep opacity maps (pass 1's
    // G), which shadows the hair through them. Either hides and shadows the hair.
    head: vec4<f32>,
    // The head's skin albedo, rgb.
    skin_albedo: vec4<f32>,
    lights: array<GpuLight, 3>,
};

// Mirrors `render::deep_opacity::DomPass`: the uniform of both deep-opacity passes.
struct DomPass {
    // World → the light's clip space.
    clip_from_world: mat4x4<f32>,
    // The maps' depth of p: dot(xyz, p) + w, scene units.
    depth_axis: vec4<f32>,
    // A texel's side at map depth z: x + y z, scene units; zw unused.
    texel: vec4<f32>,
    layer_ends_lo: vec4<f32>,
    layer_ends_hi: vec4<f32>,
    // x: layers in use, y: map resolution (texels a side), z: segments (pass 2 only).
    info: vec4<u32>,
};

// Map depth of a world point: along a directional light's travel, or along a point light's view axis (its view
// depth, linear in p). Twin: `render::lights::MapView::depth`.
fn map_depth(depth_axis: vec4<f32>, p: vec3<f32>) -> f32 {
    return dot(depth_axis.xyz, p) + depth_axis.w;
}

// A map texel's side at map depth `depth`, scene units. Twin: `MapView::texel_at`.
fn texel_side(texel: vec4<f32>, depth: f32) -> f32 {
    return texel.x + texel.y * depth;
}

// Unit direction from p towards a light given as (direction, 0) or (position, 1). Twin: `LightSource::towards`.
fn towards_light(source: vec4<f32>, p: vec3<f32>) -> vec3<f32> {
    return normalize(source.xyz - source.w * p);
}

// Distance along unit `dir` from `origin` to where the ray enters the head sphere (0 from inside), or −1 when it
// misses it or there is no head. Twin: `head::HeadSphere::hit`.
fn head_hit(head: vec4<f32>, origin: vec3<f32>, dir: vec3<f32>) -> f32 {
    if head.w <= 0.0 {
        return -1.0;
    }
    let oc = origin - head.xyz;
    let b = dot(oc, dir);
    let c = dot(oc, oc) - head.w * head.w;
    if c <= 0.0 {
        return 0.0;
    }
    let disc = b * b - c;
    if disc < 0.0 || b >= 0.0 {
        return -1.0;
    }
    return -b - sqrt(disc);
}

// Whether the head stands between p and a light given as (direction, 0) or (position, 1), `towards` the unit
// direction to it (`towards_light`). Twin: `head::HeadSphere::blocks` with the light's distance.
fn head_blocks(head: vec4<f32>, p: vec3<f32>, towards: vec3<f32>, source: vec4<f32>) -> bool {
    let t = head_hit(head, p, towards);
    if t < 0.0 {
        return false;
    }
    return source.w == 0.0 || t < distance(source.xyz, p);
}

// What a surface at p facing the light receives per unit of its power: 1, or 1/r² for a point light.
// Twin: the irradiance of `reference::light_sample` over the light's power.
fn light_falloff(source: vec4<f32>, p: vec3<f32>) -> f32 {
    if source.w == 0.0 {
        return 1.0;
    }
    let d = source.xyz - p;
    return 1.0 / max(dot(d, d), 1e-12);
}

// render::deep_opacity::COUNT_SCALE: fixed-point scale of the accumulated counts.
const COUNT_SCALE: f32 = 4096.0;
// render::deep_opacity::NO_HAIR_DEPTH: pass 1's depth where nothing was drawn (hair in R, a head mesh in G).
const NO_DEPTH: f32 = 1.0e4;
// render::deep_opacity::HEAD_BIAS_TEXELS: how far, in texels, a head mesh must lie in front of a point to shadow it.
const HEAD_BIAS_TEXELS: f32 = 2.0;
