#define_import_path hair::cone

// Forward light along the specular cone through the deep opacity maps: the GPU twin of
// `dual::neighbours::cone_through_medium` with `LightMaps` as the medium. Light scattered by a fibre keeps its
// component along the (locally parallel) strands and turns about them by δ, so the forward light reaching a
// fibre last left a fibre on ω_i turned about its tangent; δ by a midpoint rule weighted by the forward
// deflection density after the crossings the light made, the first fibre on each turned ray by a march through
// the maps' density.

#import hair::types::PI
#import hair::fiber::{Angles, fiber_angles}
#import hair::dual_scattering::{hair, ROW_A_F, ROW_BETA_F_SQ, ROW_FORWARD_MEAN, lerp_theta, lerp_theta_phi, azimuthal_base, backscatter, exp_m1, path_forward, resolve_with, widened_lobes}
#import hair::deep_opacity::hair_medium

// neighbours::CONE_DEFLECTIONS, neighbours::CONE_STEPS, neighbours::CONE_OPAQUE_DEPTH,
// deflection::SPREAD_CROSSINGS.
const CONE_DEFLECTIONS: u32 = 8u;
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
// through all of them over any CONE_DEFLECTIONS² consecutive frames, every other one in the pixels of a 2×2
// block (interleaved sampling, two from each side; twin `progressive::interleaved_deflection`); otherwise all.
fn cone_deflections(pixel: vec2<u32>, frame: u32) -> vec2<u32> {
#ifdef DUAL_CONE_INTERLEAVED
    return vec2<u32>((frame / CONE_DEFLECTIONS + 2u * ((pixel.x & 1u) + 2u * (pixel.y & 1u))) % CONE_DEFLECTIONS, 1u);
#else
    return vec2<u32>(0u, CONE_DEFLECTIONS);
#endif
}

// neighbours::deflection: the midpoint rule's k-th point on (−π, π).
fn deflection(k: u32) -> f32 {
    return ((f32(k) + 0.5) / f32(CONE_DEFLECTIONS) - 0.5) * 2.0 * PI;
}

// deflection::deflection_weight: w_1(δ) = Σ_p N_p(θ, π + δ) (channels summed) over its mean on |δ| < π/2.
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

// Start of w°_k's (θ, |δ|) table (k = 2 … SPREAD_CROSSINGS), after the eight N_p and N^G_p tables
// (`render::luts::pack_tables`).
fn arrival_base(k: u32) -> u32 {
    return azimuthal_base(8u) + (k - 2u) * hair.n_theta * hair.n_phi;
}

// deflection::arrival_weight: w°_k(δ) at `crossings` = k ≥ 1 (interpolated between whole k, held at
// SPREAD_CROSSINGS), δ on (−π, π); w°_1 = 2 deflection_weight on |δ| < π/2, 0 beyond.
fn arrival_weight(theta: f32, delta: f32, crossings: f32) -> f32 {
    let d = abs(delta);
    let c = clamp(crossings, 1.0, f32(SPREAD_CROSSINGS));
    let k = min(u32(floor(c)), SPREAD_CROSSINGS - 1u);
    var lo = 0.0;
    if k >= 2u {
        lo = lerp_theta_phi(arrival_base(k), theta, d).x;
    } else if d < 0.5 * PI {
        lo = 2.0 * deflection_weight(theta, d);
    }
    let hi = lerp_theta_phi(arrival_base(k + 1u), theta, d).x;
    return mix(lo, hi, c - f32(k));
}

// neighbours::cone_through_medium and the shadowed share's local backscatter of neighbours::shade_in_medium, for
// light `l` at a fibre at `p` (tangent `tangent`, unit view `wo`, `width` wide) lit from unit `wi`, whose own
// shadow look-up gave `count` (n, coverage, behind): RGB, 1/sr; multiply by cos θ_i and E. The march runs from
// one fibre width to the maps' depth span (neighbours::ConeMarch). The quadrature's deflections `first` …
// `first + deflections − 1` (mod CONE_DEFLECTIONS), each weighted 1/deflections: all, or one a sample when samples
// interleave them (`cone_deflections`); a far-side one's depth of hair behind weighs twice that in the mean over
// the far side.
fn cone_light(l: u32, p: vec3<f32>, tangent: vec3<f32>, wo: vec3<f32>, wi: vec3<f32>, width: f32, count: vec3<f32>, first: u32, deflections: u32) -> vec3<f32> {
    let u = normalize(tangent);
    let theta_i = asin(clamp(dot(wi, u), -1.0, 1.0));
    let af = lerp_theta(ROW_A_F, theta_i);
    let through = path_forward(theta_i);
    let beta_f_sq = lerp_theta(ROW_BETA_F_SQ, theta_i).x;
    let last = hair.lights[l].texel.z;
    let ratio = pow(max(last / width, 1.0), 1.0 / f32(CONE_STEPS));
    let own = resolve_with(through, beta_f_sq, count.x, count.y);
    let lit_angles = fiber_angles(u, wi, wo);
    var sum = vec3<f32>(0.0);
    for (var i = 0u; i < deflections; i++) {
        let delta = deflection((first + i) % CONE_DEFLECTIONS);
        let far_side = abs(delta) > 0.5 * PI;
        let dir = normalize(turned(wi, u, delta));
        var tau = 0.0;
        var light = vec3<f32>(0.0);
        var spread = 0.0;
        var near = width;
        for (var j = 0u; j < CONE_STEPS && (tau < CONE_OPAQUE_DEPTH || far_side); j++) {
            let far = near * ratio;
            let medium = hair_medium(l, p + dir * (0.5 * (near + far)), far - near);
            if medium.y > 0.0 {
                // neighbours' `received`: (1 − s) + s T_f, and the variance s T̄_f σ_f² that light carries; none
                // where the head shadows the fibre met.
                if medium.z > 0.0 {
                    let w = arrival_weight(theta_i, delta, medium.x + 1.0);
                    let meet = exp(-tau) * -exp_m1(vec3<f32>(-medium.y)).x * w;
                    let r = resolve_with(through, beta_f_sq, medium.x, count.y);
                    light += meet * ((1.0 - r.s) + r.s * r.tf);
                    spread += meet * r.s * dot(r.tf, vec3<f32>(1.0 / 3.0)) * r.sigma_f_sq;
                }
                tau += medium.y;
            }
            near = far;
        }
#ifdef DUAL_LOCAL_BACKSCATTER
        // shading::shade_terms_with's shadowed_back, one of its HairBehind::shadowed depths: the hair behind
        // along this far-side ray, −τ cos δ.
        if far_side && own.s > 0.0 {
            let back = hair.d_b * backscatter(lit_angles, own.sigma_f_sq, -tau * cos(delta));
            sum += own.s * own.tf * back * 2.0 / f32(deflections);
        }
#endif
        let mean = dot(light, vec3<f32>(1.0 / 3.0));
        if mean <= 0.0 {
            continue;
        }
        // neighbours::cone_response: a_f × the own lobe, widened by β_f²(θ_i) and the met light's σ².
        let a = fiber_angles(u, dir, wo);
        let sigma = beta_f_sq + spread / mean;
        sum += af * widened_lobes(a, sigma, false) * light / f32(deflections);
    }
    return sum;
}
