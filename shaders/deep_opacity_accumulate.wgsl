// Deep opacity pass 2, as a compute pass over the strand segments: each segment walks the map texels along its
// projected centre line (one sample per texel step of its longer axis) and adds the fibre's expected crossings
// there (true width × length in texels, shared over the samples) to the layer its depth falls in, counted from
// the first hair (pass 1). Layers past the last go into the last. Counts are fixed point (COUNT_SCALE), added
// atomically. A rasterised 1-texel ribbon with coverage = true width / drawn width adds the same total.
// Twin of the look-up: `render::deep_opacity::layered_count`; of the walk: `render::deep_opacity::segment_samples`.

#import hair::types::{DomPass, COUNT_SCALE}

@group(0) @binding(0) var<uniform> pass_info: DomPass;
// Two per segment: (p0, r0), (p1, r1), scene units.
@group(0) @binding(1) var<storage, read> segments: array<vec4<f32>>;
@group(0) @binding(2) var first_depth: texture_2d<f32>;
// (y · resolution + x) · 8 + layer.
@group(0) @binding(3) var<storage, read_write> counts: array<atomic<u32>>;

@compute @workgroup_size(64)
fn accumulate(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= pass_info.info.z {
        return;
    }
    let a = segments[2u * id.x];
    let b = segments[2u * id.x + 1u];
    let resolution = f32(pass_info.info.y);
    let texel_size = pass_info.direction.w;
    let ca = pass_info.clip_from_world * vec4<f32>(a.xyz, 1.0);
    let cb = pass_info.clip_from_world * vec4<f32>(b.xyz, 1.0);
    let ta = vec2<f32>(0.5 * ca.x + 0.5, 0.5 - 0.5 * ca.y) * resolution;
    let tb = vec2<f32>(0.5 * cb.x + 0.5, 0.5 - 0.5 * cb.y) * resolution;
    let da = dot(a.xyz, -pass_info.direction.xyz);
    let db = dot(b.xyz, -pass_info.direction.xyz);
    let span = abs(tb - ta);
    let steps = max(1u, u32(ceil(max(span.x, span.y))));
    let share = length(tb - ta) / f32(steps);
    for (var s = 0u; s < steps; s++) {
        let t = (f32(s) + 0.5) / f32(steps);
        let p = mix(ta, tb, t);
        if any(p < vec2<f32>(0.0)) || any(p >= vec2<f32>(resolution)) {
            continue;
        }
        let texel = vec2<i32>(p);
        let width = 2.0 * mix(a.w, b.w, t) / texel_size;
        let dz = mix(da, db, t) - textureLoad(first_depth, texel, 0).r;
        // The layer is the number of layer ends at or before dz (the ends increase), capped at the last in use.
        let past = dot(step(pass_info.layer_ends_lo, vec4<f32>(dz)), vec4<f32>(1.0))
            + dot(step(pass_info.layer_ends_hi, vec4<f32>(dz)), vec4<f32>(1.0));
        let layer = u32(min(f32(pass_info.info.x) - 1.0, past));
        let at = (u32(texel.y) * pass_info.info.y + u32(texel.x)) * 8u + layer;
        atomicAdd(&counts[at], u32(width * share * COUNT_SCALE + 0.5));
    }
}
