#define_import_path hair::deep_opacity

// Deep opacity maps (Yuksel & Keyser 2008) read back at a shaded point: the hair count n between the light
// and the point, interpolated within its layer. Twin: `render::deep_opacity::layered_count`.

#import hair::types::{HairUniform, COUNT_SCALE}
#import hair::dual_scattering::hair

// Per light: the nearest hair depth (pass 1) and the fixed-point layer counts, 8 per texel (pass 2).
@group(#{MATERIAL_BIND_GROUP}) @binding(2) var dom_depth_first: texture_2d<f32>;
@group(#{MATERIAL_BIND_GROUP}) @binding(3) var<storage, read> dom_counts_first: array<u32>;
@group(#{MATERIAL_BIND_GROUP}) @binding(4) var dom_depth_second: texture_2d<f32>;
@group(#{MATERIAL_BIND_GROUP}) @binding(5) var<storage, read> dom_counts_second: array<u32>;

fn layer_end(k: u32) -> f32 {
    if k < 4u {
        return hair.layer_ends_lo[k];
    }
    return hair.layer_ends_hi[k - 4u];
}

// Cumulative count at `dz` past the first hair: whole layers before it, a linear share of its own.
fn layered_count(dz: f32, counts_lo: vec4<f32>, counts_hi: vec4<f32>) -> f32 {
    var n = 0.0;
    var start = 0.0;
    for (var k = 0u; k < hair.dom_layers; k++) {
        let end = layer_end(k);
        let c = select(counts_hi[max(k, 4u) - 4u], counts_lo[min(k, 3u)], k < 4u);
        if dz >= end {
            n += c;
        } else {
            n += c * max(dz - start, 0.0) / max(end - start, 1e-9);
            break;
        }
        start = end;
    }
    return n;
}

// Hair count towards light `l` in front of `world` (0 outside its map).
fn hair_count(l: u32, world: vec3<f32>) -> f32 {
    let light = hair.lights[l];
    let clip = light.clip_from_world * vec4<f32>(world, 1.0);
    let ndc = clip.xy / clip.w;
    let uv = vec2<f32>(0.5 * ndc.x + 0.5, 0.5 - 0.5 * ndc.y);
    if any(uv < vec2<f32>(0.0)) || any(uv >= vec2<f32>(1.0)) {
        return 0.0;
    }
    var size: vec2<u32>;
    var first_depth_here: f32;
    var c: array<u32, 8>;
    if l == 0u {
        size = textureDimensions(dom_depth_first);
        let texel = vec2<u32>(uv * vec2<f32>(size));
        first_depth_here = textureLoad(dom_depth_first, texel, 0).r;
        let at = (texel.y * size.x + texel.x) * 8u;
        for (var k = 0u; k < hair.dom_layers; k++) {
            c[k] = dom_counts_first[at + k];
        }
    } else {
        size = textureDimensions(dom_depth_second);
        let texel = vec2<u32>(uv * vec2<f32>(size));
        first_depth_here = textureLoad(dom_depth_second, texel, 0).r;
        let at = (texel.y * size.x + texel.x) * 8u;
        for (var k = 0u; k < hair.dom_layers; k++) {
            c[k] = dom_counts_second[at + k];
        }
    }
    let lo = vec4<f32>(f32(c[0]), f32(c[1]), f32(c[2]), f32(c[3])) / COUNT_SCALE;
    let hi = vec4<f32>(f32(c[4]), f32(c[5]), f32(c[6]), f32(c[7])) / COUNT_SCALE;
    let depth = dot(world, -light.direction.xyz);
    return layered_count(depth - first_depth_here, lo, hi);
}
