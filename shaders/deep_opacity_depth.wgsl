// Deep opacity pass 1: the nearest hair's depth along the light's travel direction (scene units).

#import hair::ribbon::{Vertex, RibbonOut, ribbon_vertex}

struct DomPass {
    // xyz: unit direction towards the light.
    direction: vec4<f32>,
    layer_ends_lo: vec4<f32>,
    layer_ends_hi: vec4<f32>,
    // x: first layer of this target (0 or 4), y: layer count.
    layers: vec4<u32>,
};
@group(#{MATERIAL_BIND_GROUP}) @binding(0) var<uniform> pass_info: DomPass;

@vertex
fn vertex(v: Vertex) -> RibbonOut {
    return ribbon_vertex(v);
}

@fragment
fn fragment(in: RibbonOut) -> @location(0) vec4<f32> {
    return vec4<f32>(dot(in.world_position, -pass_info.direction.xyz), 0.0, 0.0, 1.0);
}
