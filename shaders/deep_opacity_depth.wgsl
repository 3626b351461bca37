// Deep opacity pass 1: the nearest hair's map depth (scene units) in R: along a directional light's travel, or a
// point light's view depth. Drawn with blending by minimum, so R and G (a head mesh's, `head_depth.wgsl`) each keep
// their own nearest.

#import hair::ribbon::{Vertex, LightDepthOut, light_depth_vertex}
#import hair::types::{DomPass, NO_DEPTH}

@group(#{MATERIAL_BIND_GROUP}) @binding(0) var<uniform> pass_info: DomPass;

@vertex
fn vertex(v: Vertex) -> LightDepthOut {
    return light_depth_vertex(v, pass_info.depth_axis);
}

@fragment
fn fragment(in: LightDepthOut) -> @location(0) vec4<f32> {
    return vec4<f32>(in.depth, NO_DEPTH, 0.0, 1.0);
}
