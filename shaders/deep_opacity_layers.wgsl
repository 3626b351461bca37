// Deep opacity pass 2: every hair fragment adds its coverage to the layer its depth falls in, counted from
// the first hair (pass 1). Layers past the last go into the last. Additive blending (set in Rust).

#import hair::ribbon::{Vertex, RibbonOut, ribbon_vertex}
#import hair::types::DomPass

@group(#{MATERIAL_BIND_GROUP}) @binding(0) var<uniform> pass_info: DomPass;
@group(#{MATERIAL_BIND_GROUP}) @binding(1) var first_depth: texture_2d<f32>;

@vertex
fn vertex(v: Vertex) -> RibbonOut {
    return ribbon_vertex(v);
}

fn layer_end(k: u32) -> f32 {
    if k < 4u {
        return pass_info.layer_ends_lo[k];
    }
    return pass_info.layer_ends_hi[k - 4u];
}

@fragment
fn fragment(in: RibbonOut) -> @location(0) vec4<f32> {
    let texel = vec2<i32>(in.clip_position.xy);
    let first_depth_here = textureLoad(first_depth, texel, 0).r;
    let dz = dot(in.world_position, -pass_info.direction.xyz) - first_depth_here;
    let count = pass_info.layers.y;
    var layer = count - 1u;
    for (var k = 0u; k < count; k++) {
        if dz < layer_end(k) {
            layer = k;
            break;
        }
    }
    let first = pass_info.layers.x;
    if layer < first || layer >= first + 4u {
        return vec4<f32>(0.0);
    }
    var out = vec4<f32>(0.0);
    out[layer - first] = in.coverage;
    return out;
}
