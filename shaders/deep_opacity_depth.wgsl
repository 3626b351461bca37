// Deep opacity pass 1: the nearest hair's depth along the light's travel direction (scene units).

#import hair::ribbon::{Vertex, RibbonOut, ribbon_vertex}
#import hair::types::DomPass

@group(#{MATERIAL_BIND_GROUP}) @binding(0) var<uniform> pass_info: DomPass;

@vertex
fn vertex(v: Vertex) -> RibbonOut {
    return ribbon_vertex(v);
}

@fragment
fn fragment(in: RibbonOut) -> @location(0) vec4<f32> {
    return vec4<f32>(dot(in.world_position, -pass_info.direction.xyz), 0.0, 0.0, 1.0);
}
