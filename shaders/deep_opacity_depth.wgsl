// Deep opacity pass 1: the nearest hair's depth along the light's travel direction (scene units).

#import hair::ribbon::{Vertex, LightDepthOut, light_depth_vertex}
#import hair::types::DomPass

@group(#{MATERIAL_BIND_GROUP}) @binding(0) var<uniform> pass_info: DomPass;

@vertex
fn vertex(v: Vertex) -> LightDepthOut {
    return light_depth_vertex(v, pass_info.direction.xyz);
}

@fragment
fn fragment(in: LightDepthOut) -> @location(0) vec4<f32> {
    return vec4<f32>(in.depth, 0.0, 0.0, 1.0);
}
