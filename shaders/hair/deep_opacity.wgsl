#define_import_path hair::deep_opacity

// Deep opacity maps (Yuksel & Keyser 2008) read back at a shaded point: the hair count n between the light
// and the point, interpolated within its layer. Twin: `render::deep_opacity::layered_count`.

#import hair::types::HairUniform
#import hair::dual_scattering::hair

@group(#{MATERIAL_BIND_GROUP}) @binding(2) var dom_depth_first: texture_2d<f32>;
@group(#{MATERIAL_BIND_GROUP}) @binding(3) var dom_layers_lo_first: texture_2d<f32>;
@group(#{MATERIAL_BIND_GROUP}) @binding(4) var dom_layers_hi_first: texture_2d<f32>;
@group(#{MATERIAL_BIND_GROUP}) @binding(5) var dom_depth_second: texture_2d<f32>;
@group(#{MATERIAL_BIND_GROUP}) @binding(6) var dom_layers_lo_second: texture_2d<f32>;
@group(#{MATERIAL_BIND_GROUP}) @binding(7) var dom_layers_hi_second: texture_2d<f32>;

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
    var lo: vec4<f32>;
    var hi: vec4<f32>;
    if l == 0u {
        size = textureDimensions(dom_depth_first);
        let texel = vec2<i32>(uv * vec2<f32>(size));
        first_depth_here = textureLoad(dom_depth_first, texel, 0).r;
        lo = textureLoad(dom_layers_lo_first, texel, 0);
        hi = select(vec4<f32>(0.0), textureLoad(dom_layers_hi_first, texel, 0), hair.dom_layers > 4u);
    } else {
        size = textureDimensions(dom_depth_second);
        let texel = vec2<i32>(uv * vec2<f32>(size));
        first_depth_here = textureLoad(dom_depth_second, texel, 0).r;
        lo = textureLoad(dom_layers_lo_second, texel, 0);
        hi = select(vec4<f32>(0.0), textureLoad(dom_layers_hi_second, texel, 0), hair.dom_layers > 4u);
    }
    let depth = dot(world, -light.direction.xyz);
    return layered_count(depth - first_depth_here, lo, hi);
}
