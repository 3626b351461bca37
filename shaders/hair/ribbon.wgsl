#define_import_path hair::ribbon

// Camera-facing ribbons expanded from the strand centre line (`strands::ribbons`), shared by the hair
// material and deep-opacity pass 1. Ribbons are at least MIN_PIXELS wide (so one sample never loses thin
// hair), or at their true width with HAIR_TRUE_WIDTH (cameras that average jittered samples, where a thin
// fibre covers the pixel centre in the share of samples its width covers). `coverage` is the true width over
// the drawn width (what deep-opacity pass 2 counts per texel).

#import bevy_pbr::mesh_functions::get_world_from_local
#import bevy_pbr::mesh_view_bindings::view
#import bevy_pbr::view_transformations::position_world_to_clip
#import hair::types::map_depth

#ifdef HAIR_TRUE_WIDTH
const MIN_PIXELS: f32 = 0.0;
#else
const MIN_PIXELS: f32 = 1.0;
#endif

struct Vertex {
    @builtin(instance_index) instance_index: u32,
    @location(0) position: vec3<f32>,
    @location(1) tangent: vec3<f32>,
    // (side ∈ {−1, +1}, full width in scene units)
    @location(2) side_width: vec2<f32>,
};

struct RibbonOut {
    @builtin(position) clip_position: vec4<f32>,
    @location(0) world_position: vec3<f32>,
    @location(1) tangent: vec3<f32>,
    @location(2) coverage: f32,
    // True fibre width, scene units.
    @location(3) width: f32,
};

fn is_orthographic() -> bool {
    return view.clip_from_view[3][3] == 1.0;
}

fn ribbon_vertex(v: Vertex) -> RibbonOut {
    let world_from_local = get_world_from_local(v.instance_index);
    let centre = (world_from_local * vec4<f32>(v.position, 1.0)).xyz;
    let tangent = normalize((world_from_local * vec4<f32>(v.tangent, 0.0)).xyz);
    let ortho = is_orthographic();
    let to_eye = select(normalize(view.world_position - centre), normalize(view.world_from_view[2].xyz), ortho);
    var side = cross(tangent, to_eye);
    if dot(side, side) < 1e-12 {
        side = cross(tangent, select(vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 1.0, 0.0), abs(tangent.x) > 0.9));
    }
    side = normalize(side);
    // One pixel in scene units at the centre's depth.
    let clip = position_world_to_clip(centre);
    let w = select(clip.w, 1.0, ortho);
    let pixel = 2.0 * w / (view.clip_from_view[1][1] * view.viewport.w);
    let drawn = max(v.side_width.y, MIN_PIXELS * pixel);
    let world = centre + side * (0.5 * v.side_width.x * drawn);
    var out: RibbonOut;
    out.clip_position = position_world_to_clip(world);
    out.world_position = world;
    out.tangent = tangent;
    out.coverage = v.side_width.y / drawn;
    out.width = v.side_width.y;
    return out;
}

// What deep-opacity pass 1 needs of a ribbon seen from a light: its map depth (scene units, `map_depth`; linear
// in the position, so interpolating it is exact).
struct LightDepthOut {
    @builtin(position) clip_position: vec4<f32>,
    @location(0) depth: f32,
};

// `depth_axis`: the maps' depth axis (`DomPass::depth_axis`).
fn light_depth_vertex(v: Vertex, depth_axis: vec4<f32>) -> LightDepthOut {
    let ribbon = ribbon_vertex(v);
    var out: LightDepthOut;
    out.clip_position = ribbon.clip_position;
    out.depth = map_depth(depth_axis, ribbon.world_position);
    return out;
}
