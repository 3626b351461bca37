#define_import_path hair::cone

// Forward light along the specular cone through the deep opacity maps: the GPU twin of
// `dual::neighbours::cone_through_medium` with `LightMaps` as the medium. Light scattered by a fibre keeps its
// component along the (locally parallel) strands and turns about them by δ, so the forward light reaching a
// fibre last left a fibre on ω_i turned about its tangent; δ by a midpoint rule weighted by the forward
// deflection density after the crossings the light made, the first fibre on each turned ray by a march through
// the maps' density.

#import hair::types::PI
#import hair::fiber::{Angles, fiber_angles}
#import hair::dual_scattering::{hair, ROW_A_F, ROW_BETA_F_SQ, ROW_FORWARD_MEAN, lerp_theta, lerp_theta_phi, azimuthal_base, exp_m1, path_forward, resolve_with, widened_lobes}
#import hair::deep_opacity::hair_medium

// neighbours::CONE_DEFLECTIONS, neighbours::CONE_STEPS, neighbours::CONE_OPAQUE_DEPTH,
// neighbours::SPREAD_CROSSINGS.
const CONE_DEFLECTIONS: u32 = 4u;
const CONE_STEPS: u32 = 6u;
const CONE_OPAQUE_DEPTH: f32 = 9.0;
const SPREAD_CROSSINGS: u32 = 32u;

// neighbours::turned: ω_i turned about unit `u` by `delta`.
fn turned(wi: vec3<f32>, u: vec3<f32>, delta: f32) -> vec3<f32> {
    let along = u * dot(wi, u);
    let perp = wi - along;
    return along + perp * cos(delta) + cross(u, perp) * sin(delta);
}

// The deflections (first, count) a fragment at `pixel` takes in frame `frame`: with DUAL_CONE_INTERLEAVED (the
// camera averages a multiple of CONE_DEFLECTIONS² samples, `Progressive::interleaves_cone`) one, held for
// CONE_DEFLECTIONS frames (so that its samples' sub-pixel offsets spread over the whole pixel) and cycling
// through all of them over any CONE_DEFLECTIONS² consecutive frames, a different one in each pixel of a 2×2
// block (interleaved sampling; twin `progressive::interleaved_deflection`); otherwise all of them.
fn cone_deflections(pixel: vec2<u32>, frame: u32) -> vec2<u32> {
#ifdef DUAL_CONE_INTERLEAVED
    return vec2<u32>((frame / CONE_DEFLECTIONS + (pixel.x & 1u) + 2u * (pixel.y & 1u)) % CONE_DEFLECTIONS, 1u);
#else
    return vec2<u32>(0u, CONE_DEFLECTIONS);
#endif
}

// neighbours::deflection: the midpoint rule's k-th point on |δ| < π/2.
fn deflection(k: u32) -> f32 {
    return ((f32(k) + 0.5) / f32(CONE_DEFLECTIONS) - 0.5) * PI;
}

// neighbours::deflection_weight: w_1(δ) = Σ_p N_p(θ, π + δ) (channels summed) over its mean on |δ| < π/2.
fn deflection_weight(theta: f32, delta: f32) -> f32 {
    let mean = lerp_theta(ROW_FORWARD_MEAN, theta).x;
    if mean <= 0.0 {
        return 0.0;
    }
    var density = 0.0;
    for (var p = 0u; p < 4u; p++) {
        density += dot(lerp_theta_phi(azimuthal_base(p), theta, PI + delta), vec3<f32>(1.0));
    }
    return density / mean;
}

// Start of w_k's (θ, |δ|) table (k = 2 … SPREAD_CROSSINGS), after the eight N_p and N^G_p tables
// (`render::luts::pack_tables`).
fn spread_base(k: u32) -> u32 {
    return azimuthal_base(8u) + (k - 2u) * hair.n_theta * hair.n_phi;
}

// neighbours::spread_weight: w_k(δ) at `crossings` = k ≥ 1 (interpolated between whole k, held at
// SPREAD_CROSSINGS), `single` being w_1 = deflection_weight(theta, delta).
fn spread_weight(theta: f32, delta: f32, crossings: f32, single: f32) -> f32 {
    let c = clamp(crossings, 1.0, f32(SPREAD_CROSSINGS));
    let k = min(u32(floor(c)), SPREAD_CROSSINGS - 1u);
    var lo = single;
    if k >= 2u {
        lo = lerp_theta_phi(spread_base(k), theta, delta).x;
    }
    let hi = lerp_theta_phi(spread_base(k + 1u), theta, delta).x;
    return mix(lo, hi, c - f32(k));
}

// neighbours::cone_through_medium, the fibre's own response, for light `l` at a fibre at `p`
// (tangent `tangent`, unit view `wo`, `width` wide) lit from unit `wi`, whose own shadow look-up gave the texel
// `coverage`: RGB, 1/sr; multiply by cos θ_i and E. The march runs from one fibre width to the maps' depth span
// (neighbours::ConeMarch). The quadrature's deflections `first` … `first + count − 1` (mod CONE_DEFLECTIONS),
// each weighted 1/count: all of them, or one a sample when samples interleave them (`cone_deflections`).
fn cone_light(l: u32, p: vec3<f32>, tangent: vec3<f32>, wo: vec3<f32>, wi: vec3<f32>, width: f32, coverage: f32, first: u32, count: u32) -> vec3<f32> {
    let u = normalize(tangent);
    let theta_i = asin(clamp(dot(wi, u), -1.0, 1.0));
    let af = lerp_theta(ROW_A_F, theta_i);
    let through = path_forward(theta_i);
    let beta_f_sq = lerp_theta(ROW_BETA_F_SQ, theta_i).x;
    let last = hair.lights[l].texel.z;
    let ratio = pow(max(last / width, 1.0), 1.0 / f32(CONE_STEPS));
    var sum = vec3<f32>(0.0);
    for (var i = 0u; i < count; i++) {
        let delta = deflection((first + i) % CONE_DEFLECTIONS);
        let single = deflection_weight(theta_i, delta);
        let dir = normalize(turned(wi, u, delta));
        var tau = 0.0;
        var light = vec3<f32>(0.0);
        var spread = 0.0;
        var near = width;
        for (var j = 0u; j < CONE_STEPS && tau < CONE_OPAQUE_DEPTH; j++) {
            let far = near * ratio;
            let medium = hair_medium(l, p + dir * (0.5 * (near + far)), far - near);
            if medium.y > 0.0 {
                // neighbours' `received`: (1 − s) + s T_f, and the variance s T̄_f σ_f² that light carries; none
                // where the head shadows the fibre met.
                if medium.z > 0.0 {
                    let w = spread_weight(theta_i, delta, medium.x + 1.0, single);
                    let meet = exp(-tau) * -exp_m1(vec3<f32>(-medium.y)).x * w;
                    let r = resolve_with(through, beta_f_sq, medium.x, coverage);
                    light += meet * ((1.0 - r.s) + r.s * r.tf);
                    spread += meet * r.s * dot(r.tf, vec3<f32>(1.0 / 3.0)) * r.sigma_f_sq;
                }
                tau += medium.y;
            }
            near = far;
        }
        let mean = dot(light, vec3<f32>(1.0 / 3.0));
        if mean <= 0.0 {
            continue;
        }
        // neighbours::cone_response: a_f × the own lobe, widened by β_f²(θ_i) and the met light's σ².
        let a = fiber_angles(u, dir, wo);
        let sigma = beta_f_sq + spread / mean;
        sum += af * widened_lobes(a, sigma, false) * light / f32(count);
    }
    return sum;
}
