// The dual-scattering hair material: camera-facing ribbons shaded per light with deep-opacity shadows.
// Debug outputs for the GPU-vs-CPU twin test, instead of radiance: HAIR_DEBUG_INPUTS (θ_i, θ_o, φ, n) of
// light 0, HAIR_DEBUG_POSITION (world position, n of light 0), HAIR_DEBUG_TANGENT (the tangent, the fibre's
// true width). The camera's
// target holds half floats, so a debug value is written rounded to half, or with HAIR_DEBUG_REMAINDER as what
// that rounding dropped; the test adds the two renders back into the f32.

#import bevy_pbr::mesh_view_bindings::{view, globals}
#import hair::ribbon::{Vertex, RibbonOut, ribbon_vertex}
#import hair::fiber::fiber_angles
#import hair::dual_scattering::{hair, shade}
#import hair::deep_opacity::{hair_count, head_shadows}
#import hair::cone::{cone_light, cone_deflections}
#import hair::types::{towards_light, light_falloff, UNKNOWN_DEPTH}

@vertex
fn vertex(v: Vertex) -> RibbonOut {
    return ribbon_vertex(v);
}

fn debug_part(v: vec4<f32>) -> vec4<f32> {
    let rounded = vec4<f32>(unpack2x16float(pack2x16float(v.xy)), unpack2x16float(pack2x16float(v.zw)));
#ifdef HAIR_DEBUG_REMAINDER
    return v - rounded;
#else
    return rounded;
#endif
}

@fragment
fn fragment(in: RibbonOut) -> @location(0) vec4<f32> {
    let wo = normalize(view.world_position - in.world_position);
    var radiance = vec3<f32>(0.0);
    var debug = vec4<f32>(0.0);
    let deflections = cone_deflections(vec2<u32>(in.clip_position.xy), globals.frame_count);
    for (var l = 0u; l < hair.light_count; l++) {
        let light = hair.lights[l];
        let wi = towards_light(light.source, in.world_position);
        if head_shadows(l, in.world_position) {
            continue;
        }
        let a = fiber_angles(in.tangent, wi, wo);
        var count = vec3<f32>(0.0, 0.0, UNKNOWN_DEPTH);
        if light.power.w > 0.5 {
            count = hair_count(l, in.world_position, wi, in.width);
        }
        let irradiance = light.power.rgb * light_falloff(light.source, in.world_position);
        var f = shade(a, count.x, count.y, count.z);
#ifdef DUAL_CONE_FORWARD
        if light.power.w > 0.5 {
            f += cone_light(l, in.world_position, in.tangent, wo, wi, in.width, count, deflections.x, deflections.y);
        }
#endif
        radiance += f * cos(a.theta_i) * irradiance;
        if l == 0u {
            debug = vec4<f32>(a.theta_i, a.theta_o, a.phi, count.x);
        }
    }
#ifdef HAIR_DEBUG_INPUTS
    return debug_part(debug);
#else ifdef HAIR_DEBUG_POSITION
    return debug_part(vec4<f32>(in.world_position, debug.w));
#else ifdef HAIR_DEBUG_TANGENT
    return debug_part(vec4<f32>(in.tangent, in.width));
#else
    return vec4<f32>(radiance, 1.0);
#endif
}
