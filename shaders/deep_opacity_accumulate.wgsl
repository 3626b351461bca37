// Deep opacity pass 2, as a compute pass over the strand segments: each segment walks the map texels along its
// projected centre line (one sample per texel step of its longer axis) and adds the fibre's expected crossings
// there (true width × length in texels, shared over the samples) to the layer its depth falls in, counted from
// the first hair (pass 1), and the crossings × the sample's position in that layer (0 at its start, 1 at its
// end) to the layer's moment, and the crossings × the share of the texel the fibre covers (its width in texels,
// at most 1) to the texel's overlap. Depths past the last layer go into the last, at its end. Sums are fixed point
// (COUNT_SCALE), added atomically. A rasterised 1-texel ribbon with coverage = true width / drawn width adds the
// same total. Twins: `render::dom_twin::segment_samples` (the walk), `render::dom_twin::layer_position`.

#import hair::types::{DomPass, COUNT_SCALE, map_depth, texel_side}

@group(0) @binding(0) var<uniform> pass_info: DomPass;
// Two per segment: (p0, r0), (p1, r1), scene units.
@group(0) @binding(1) var<storage, read> segments: array<vec4<f32>>;
@group(0) @binding(2) var first_depth: texture_2d<f32>;
// (y · resolution + x) · 17 + layer: the count; + 8: the moment; + 16: the texel's overlap.
@group(0) @binding(3) var<storage, read_write> counts: array<atomic<u32>>;

fn layer_end(k: u32) -> f32 {
    if k < 4u {
        return pass_info.layer_ends_lo[k];
    }
    return pass_info.layer_ends_hi[k - 4u];
}

@compute @workgroup_size(64)
fn accumulate(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= pass_info.info.z {
        return;
    }
    let a = segments[2u * id.x];
    let b = segments[2u * id.x + 1u];
    let resolution = f32(pass_info.info.y);
    let ca = pass_info.clip_from_world * vec4<f32>(a.xyz, 1.0);
    let cb = pass_info.clip_from_world * vec4<f32>(b.xyz, 1.0);
    // A segment reaching behind a point light is not in its maps.
    if ca.w <= 0.0 || cb.w <= 0.0 {
        return;
    }
    let ta = vec2<f32>(0.5 * ca.x / ca.w + 0.5, 0.5 - 0.5 * ca.y / ca.w) * resolution;
    let tb = vec2<f32>(0.5 * cb.x / cb.w + 0.5, 0.5 - 0.5 * cb.y / cb.w) * resolution;
    let da = map_depth(pass_info.depth_axis, a.xyz);
    let db = map_depth(pass_info.depth_axis, b.xyz);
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
        let depth = mix(da, db, t);
        let width = 2.0 * mix(a.w, b.w, t) / texel_side(pass_info.texel, depth);
        let dz = depth - textureLoad(first_depth, texel, 0).r;
        // The layer is the number of layer ends at or before dz (the ends increase), capped at the last in use.
        let past = dot(step(pass_info.layer_ends_lo, vec4<f32>(dz)), vec4<f32>(1.0))
            + dot(step(pass_info.layer_ends_hi, vec4<f32>(dz)), vec4<f32>(1.0));
        let layer = u32(min(f32(pass_info.info.x) - 1.0, past));
        let start = select(0.0, layer_end(max(layer, 1u) - 1u), layer > 0u);
        let position = clamp((dz - start) / max(layer_end(layer) - start, 1e-9), 0.0, 1.0);
        let crossings = width * share;
        let base = (u32(texel.y) * pass_info.info.y + u32(texel.x)) * 17u;
        atomicAdd(&counts[base + layer], u32(crossings * COUNT_SCALE + 0.5));
        atomicAdd(&counts[base + 8u + layer], u32(crossings * position * COUNT_SCALE + 0.5));
        atomicAdd(&counts[base + 16u], u32(crossings * min(width, 1.0) * COUNT_SCALE + 0.5));
    }
}
