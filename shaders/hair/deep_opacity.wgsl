#define_import_path hair::deep_opacity

// Deep opacity maps (Yuksel & Keyser 2008) read back at a shaded point: the hair count n between the light
// and the point, each layer's hair spread around its mean position in the layer, and the share of a texel its
// fibres cover. Twins: `render::dom_twin::layered_count`, `render::dom_twin::LightMaps::shadow_path`.

#import hair::types::{HairUniform, UNKNOWN_DEPTH, COUNT_SCALE, HEAD_BIAS_TEXELS, map_depth, texel_side, towards_light, head_blocks}
#import hair::dual_scattering::hair

// Per light: the nearest hair depth (pass 1) and the fixed-point layer counts, moments and overlap, 17 words per
// texel (pass 2).
@group(#{MATERIAL_BIND_GROUP}) @binding(2) var dom_depth_0: texture_2d<f32>;
@group(#{MATERIAL_BIND_GROUP}) @binding(3) var<storage, read> dom_counts_0: array<u32>;
@group(#{MATERIAL_BIND_GROUP}) @binding(4) var dom_depth_1: texture_2d<f32>;
@group(#{MATERIAL_BIND_GROUP}) @binding(5) var<storage, read> dom_counts_1: array<u32>;
@group(#{MATERIAL_BIND_GROUP}) @binding(6) var dom_depth_2: texture_2d<f32>;
@group(#{MATERIAL_BIND_GROUP}) @binding(7) var<storage, read> dom_counts_2: array<u32>;

// Light l's maps, texels a side.
fn map_size(l: u32) -> vec2<u32> {
    switch l {
        case 0u: { return textureDimensions(dom_depth_0); }
        case 1u: { return textureDimensions(dom_depth_1); }
        default: { return textureDimensions(dom_depth_2); }
    }
}

// Light l's nearest hair and head-mesh depths at a texel (pass 1's R and G).
fn map_first_depths(l: u32, texel: vec2<u32>) -> vec2<f32> {
    switch l {
        case 0u: { return textureLoad(dom_depth_0, texel, 0).rg; }
        case 1u: { return textureLoad(dom_depth_1, texel, 0).rg; }
        default: { return textureLoad(dom_depth_2, texel, 0).rg; }
    }
}

// Word `i` of light l's counts, unfixed.
fn map_word(l: u32, i: u32) -> f32 {
    switch l {
        case 0u: { return f32(dom_counts_0[i]) / COUNT_SCALE; }
        case 1u: { return f32(dom_counts_1[i]) / COUNT_SCALE; }
        default: { return f32(dom_counts_2[i]) / COUNT_SCALE; }
    }
}

fn layer_end(k: u32) -> f32 {
    if k < 4u {
        return hair.layer_ends_lo[k];
    }
    return hair.layer_ends_hi[k - 4u];
}

// The share of a layer's `count` in front of each position `t` in it (0 at its start, 1 at its end): the count
// spread uniformly over the widest interval inside the layer centred on its mean position `moment / count`.
fn layer_share(t: vec3<f32>, count: f32, moment: f32) -> vec3<f32> {
    let mean = clamp(moment / count, 0.0, 1.0);
    let half = min(mean, 1.0 - mean);
    return clamp((t - mean + half) / max(2.0 * half, 1e-6), vec3<f32>(0.0), vec3<f32>(1.0));
}

// Light l's texel under a world point and the point's depth in it (`LightMaps::texel_of`), before any count is
// read: the reads follow as far as a look-up needs (the cone's march makes 24 a fragment and light).
struct MapPoint {
    valid: bool,
    // The texel's first word.
    base: u32,
    // The point's map depth, and its depth past the texel's first hair.
    depth: f32,
    dz: f32,
    // Whether a head mesh lies in front of the point, more than HEAD_BIAS_TEXELS texels.
    behind_head: bool,
};

fn map_point(l: u32, world: vec3<f32>) -> MapPoint {
    var at: MapPoint;
    at.valid = false;
    let light = hair.lights[l];
    let clip = light.clip_from_world * vec4<f32>(world, 1.0);
    if clip.w <= 0.0 {
        return at;
    }
    let ndc = clip.xy / clip.w;
    let uv = vec2<f32>(0.5 * ndc.x + 0.5, 0.5 - 0.5 * ndc.y);
    if any(uv < vec2<f32>(0.0)) || any(uv >= vec2<f32>(1.0)) {
        return at;
    }
    let size = map_size(l);
    let texel = vec2<u32>(uv * vec2<f32>(size));
    at.base = (texel.y * size.x + texel.x) * 17u;
    at.depth = map_depth(light.depth_axis, world);
    let first = map_first_depths(l, texel);
    at.dz = at.depth - first.x;
    at.behind_head = first.y < at.depth - HEAD_BIAS_TEXELS * texel_side(light.texel, at.depth);
    at.valid = true;
    return at;
}

// Layer k's (count, moment) at the texel whose first word is `base`, unfixed.
fn layer_words(l: u32, base: u32, k: u32) -> vec2<f32> {
    return vec2<f32>(map_word(l, base + k), map_word(l, base + 8u + k));
}

// Cumulative counts at three ascending depths `dz` past the texel's first hair, in one walk of its layers, read
// only as far as the farthest depth: each layer's count spread around its mean position. A layer adds nothing
// in front of its start.
fn layered_count(l: u32, base: u32, dz: vec3<f32>) -> vec3<f32> {
    var n = vec3<f32>(0.0);
    var start = 0.0;
    for (var k = 0u; k < hair.dom_layers; k++) {
        if dz.z < start {
            break;
        }
        let end = layer_end(k);
        let cm = layer_words(l, base, k);
        if cm.x > 0.0 {
            n += cm.x * layer_share((dz - start) / max(end - start, 1e-9), cm.x, cm.y);
        }
        start = end;
    }
    return n;
}

// The shaded fibre's own expected crossing in front of `dz` (its texel share `own`, counted in the layer `dz` lies
// in): pass 2 counted it, the traced shadow ray skips it. Twin: `render::dom_twin::LightMaps::shadow_path`.
fn own_crossing(l: u32, base: u32, dz: f32, own: f32) -> f32 {
    var k = 0u;
    while k + 1u < hair.dom_layers && dz >= layer_end(k) {
        k++;
    }
    let start = select(0.0, layer_end(max(k, 1u) - 1u), k > 0u);
    let cm = layer_words(l, base, k);
    if dz < 0.0 || cm.x <= 0.0 {
        return 0.0;
    }
    let t = clamp((dz - start) / max(layer_end(k) - start, 1e-9), 0.0, 1.0);
    return min(own, cm.x) * layer_share(vec3<f32>(t), cm.x, cm.y).x;
}

// The texel's count over all its layers: every fibre a ray through it crosses.
fn map_total(l: u32, base: u32) -> f32 {
    var total = 0.0;
    for (var k = 0u; k < hair.dom_layers; k++) {
        total += map_word(l, base + k);
    }
    return total;
}

// The crossing-weighted mean share of the texel its fibres cover: overlap over the layers' `total` count
// (`map_total`). Twin: `render::dom_twin::mean_coverage`.
fn map_coverage(l: u32, base: u32, total: f32) -> f32 {
    let overlap = map_word(l, base + 16u);
    return select(0.0, clamp(overlap / total, 0.0, 1.0), total > 0.0);
}

// (n, coverage, behind) towards light `l` (unit direction `towards`, `towards_light`) of a point on a fibre
// `width` wide, read one fibre width towards the light and without the fibre's own crossing (pass 2 counted it
// at its centre line); `behind` the fibres past the point along the light (the texel's total less n and the
// fibre). Outside the map (0, 0, UNKNOWN_DEPTH). Twin: `render::dom_twin::LightMaps::{shadow_path, hair_behind}`.
fn hair_count(l: u32, world: vec3<f32>, towards: vec3<f32>, width: f32) -> vec3<f32> {
    let at = map_point(l, world + towards * width);
    if !at.valid {
        return vec3<f32>(0.0, 0.0, UNKNOWN_DEPTH);
    }
    let own = min(width / texel_side(hair.lights[l].texel, at.depth), 1.0);
    let n = layered_count(l, at.base, vec3<f32>(at.dz)).x - own_crossing(l, at.base, at.dz, own);
    let total = map_total(l, at.base);
    return vec3<f32>(max(n, 0.0), map_coverage(l, at.base, total), max(total - n - own, 0.0));
}

// Whether the head shadows `world` from light l, its maps' `at` there: a sphere exactly, a mesh through the maps
// (lights without maps only by a sphere). Twin: `render::dom_twin::LightMaps::head_blocks`.
fn head_shadows_at(l: u32, world: vec3<f32>, at: MapPoint) -> bool {
    let source = hair.lights[l].source;
    if hair.head.w > 0.0 {
        return head_blocks(hair.head, world, towards_light(source, world), source);
    }
    return hair.head.w < 0.0 && at.valid && at.behind_head;
}

// `head_shadows_at` looking the point up.
fn head_shadows(l: u32, world: vec3<f32>) -> bool {
    var at: MapPoint;
    at.valid = false;
    if hair.head.w < 0.0 && hair.lights[l].power.w > 0.5 {
        at = map_point(l, world);
    }
    return head_shadows_at(l, world, at);
}

// The maps as a density (`HairMedium for LightMaps`): at `q`, the count n towards light `l`, its growth over
// `len` along the light around it (the fibres a turned ray crosses over `len` there), and 1 where the light
// reaches q past the head, else 0; (0, 0, 1) outside.
fn hair_medium(l: u32, q: vec3<f32>, len: f32) -> vec3<f32> {
    let at = map_point(l, q);
    if !at.valid {
        return vec3<f32>(0.0, 0.0, 1.0);
    }
    let n = layered_count(l, at.base, at.dz + vec3<f32>(-0.5, 0.0, 0.5) * len);
    return vec3<f32>(max(n.y, 0.0), max(n.z - n.x, 0.0), select(1.0, 0.0, head_shadows_at(l, q, at)));
}
