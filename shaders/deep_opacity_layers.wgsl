// Deep opacity pass 2: every hair fragment adds its coverage to the layer its depth falls in, counted from
// the first hair (pass 1). Layers past the last go into the last. Additive blending (set in Rust).

#import hair::ribbon::{Vertex, LightDepthOut, light_depth_vertex}
#import hair::types::DomPass

@group(#{MATERIAL_BIND_GROUP}) @binding(0) var<uniform> pass_info: DomPass;
@group(#{MATERIAL_BIND_GROUP}) @binding(1) var first_depth: texture_2d<f32>;

@vertex
fn vertex(v: Vertex) -> LightDepthOut {
    return light_depth_vertex(v, pass_info.direction.xyz);
}

@fragment
fn fragment(in: LightDepthOut) -> @location(0) vec4<f32> {
    let dz = in.depth - textureLoad(first_depth, vec2<i32>(in.clip_position.xy), 0).r;
    // The layer is the number of layer ends at or before dz (the ends increase), capped at the last in use.
    let past = dot(step(pass_info.layer_ends_lo, vec4<f32>(dz)), vec4<f32>(1.0))
        + dot(step(pass_info.layer_ends_hi, vec4<f32>(dz)), vec4<f32>(1.0));
    let layer = min(f32(pass_info.layers.y) - 1.0, past) - f32(pass_info.layers.x);
    return in.coverage * vec4<f32>(vec4<f32>(layer) == vec4<f32>(0.0, 1.0, 2.0, 3.0));
}
