// Progressive accumulation (`render::progressive`): adds this frame's sub-pixel jittered image to the view's
// running sum and writes the mean, so each pixel converges to the average over its footprint. A frame that adds
// nothing (converged, the hair not drawn) writes the stored mean again.

struct Accumulate {
    // x: width, y: height (pixels), z: samples in the mean after this frame, w: 1 when this frame adds one.
    info: vec4<u32>,
};

@group(0) @binding(0) var<uniform> pass_info: Accumulate;
@group(0) @binding(1) var frame: texture_2d<f32>;
@group(0) @binding(2) var<storage, read_write> sums: array<vec4<f32>>;
@group(0) @binding(3) var mean: texture_storage_2d<rgba16float, write>;

@compute @workgroup_size(8, 8)
fn accumulate(@builtin(global_invocation_id) id: vec3<u32>) {
    let info = pass_info.info;
    if id.x >= info.x || id.y >= info.y {
        return;
    }
    let i = id.y * info.x + id.x;
    var sum = sums[i];
    if info.w == 1u {
        let c = textureLoad(frame, vec2<i32>(id.xy), 0);
        // The first sample of a restart replaces whatever the sum held.
        sum = select(sum + c, c, info.z <= 1u);
        sums[i] = sum;
    }
    textureStore(mean, vec2<i32>(id.xy), sum / f32(max(info.z, 1u)));
}
