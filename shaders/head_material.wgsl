// The head: diffuse skin under the hair's lights (Lambert at the mesh's interpolated normal; it shadows itself
// through the cosine only, nothing else shadows it, and it does not light the hair). Twin: `head::skin_radiance`.

#import bevy_pbr::forward_io::VertexOutput
#import hair::types::{HairUniform, PI, towards_light, light_falloff}

@group(#{MATERIAL_BIND_GROUP}) @binding(0) var<uniform> hair: HairUniform;

@fragment
fn fragment(in: VertexOutput) -> @location(0) vec4<f32> {
    let p = in.world_position.xyz;
    let normal = normalize(in.world_normal);
    var irradiance = vec3<f32>(0.0);
    for (var l = 0u; l < hair.light_count; l++) {
        let light = hair.lights[l];
        let wi = towards_light(light.source, p);
        irradiance += light.power.rgb * light_falloff(light.source, p) * max(dot(normal, wi), 0.0);
    }
    return vec4<f32>(hair.skin_albedo.rgb / PI * irradiance, 1.0);
}
