// The dual-scattering hair material: camera-facing ribbons shaded per light with deep-opacity shadows.
// HAIR_DEBUG_INPUTS outputs (θ_i, θ_o, φ, n) of light 0 instead of radiance, for the GPU-vs-CPU twin test.

#import bevy_pbr::mesh_view_bindings::view
#import hair::ribbon::{Vertex, RibbonOut, ribbon_vertex}
#import hair::fiber::fiber_angles
#import hair::dual_scattering::{hair, shade}
#import hair::deep_opacity::hair_count

@vertex
fn vertex(v: Vertex) -> RibbonOut {
    return ribbon_vertex(v);
}

@fragment
fn fragment(in: RibbonOut) -> @location(0) vec4<f32> {
    let wo = normalize(view.world_position - in.world_position);
    var radiance = vec3<f32>(0.0);
    var debug = vec4<f32>(0.0);
    for (var l = 0u; l < hair.light_count; l++) {
        let light = hair.lights[l];
        let a = fiber_angles(in.tangent, light.direction.xyz, wo);
        var n = 0.0;
        if light.direction.w > 0.5 {
            n = hair_count(l, in.world_position);
        }
        radiance += shade(a, n) * cos(a.theta_i) * light.irradiance.rgb;
        if l == 0u {
            debug = vec4<f32>(a.theta_i, a.theta_o, a.phi, n);
        }
    }
#ifdef HAIR_DEBUG_INPUTS
    return debug;
#else
    return vec4<f32>(radiance, 1.0);
#endif
}
