// Deep opacity pass 1 for a head mesh: its nearest map depth in G (R, the hair's, untouched), blended by minimum
// and drawn without depth test or write, so it neither hides hair from pass 1 nor is hidden by it.
// Twin: `render::dom_twin::LightMaps::with_head`.

#import bevy_pbr::mesh_functions::get_world_from_local
#import bevy_pbr::view_transformations::position_world_to_clip
#import hair::types::{DomPass, NO_DEPTH, map_depth}

@group(#{MATERIAL_BIND_GROUP}) @binding(0) var<uniform> pass_info: DomPass;

struct Vertex {
    @builtin(instance_index) instance_index: u32,
    @location(0) position: vec3<f32>,
};

struct HeadDepthOut {
    @builtin(position) clip_position: vec4<f32>,
    @location(0) depth: f32,
};

@vertex
fn vertex(v: Vertex) -> HeadDepthOut {
    let world = (get_world_from_local(v.instance_index) * vec4<f32>(v.position, 1.0)).xyz;
    var out: HeadDepthOut;
    out.clip_position = position_world_to_clip(world);
    out.depth = map_depth(pass_info.depth_axis, world);
    return out;
}

@fragment
fn fragment(in: HeadDepthOut) -> @location(0) vec4<f32> {
    return vec4<f32>(NO_DEPTH, in.depth, 0.0, 1.0);
}
