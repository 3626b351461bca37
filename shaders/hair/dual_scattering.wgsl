#define_import_path hair::dual_scattering

// The GPU twin of `dual::shading::shade` and the table look-ups of `dual::tables`.
// Shader defs: DUAL_LOCAL_BACKSCATTER, DUAL_GLOBAL_FORWARD, DUAL_ALL_ORDERS (the `Terms` switches).

#import hair::types::{PI, MAX_INCLINATION, MIN_VARIANCE, MIN_FORM_ENERGY, HairUniform}
#import hair::fiber::{Angles, gaussian, longitudinal, cos_factor, azimuthal_inclination, wrap_angle}

@group(#{MATERIAL_BIND_GROUP}) @binding(0) var<uniform> hair: HairUniform;
// `render::luts::pack_tables`: rows over θ (a_f, β_f² channel mean, A_b paper, A_b all orders, Δ_b, σ_b², the
// forward deflection density's mean, a_f over all orders, then the intercept Q(M)/R_∞ at each of the
// INTERCEPT_DEPTHS), then N_p and N^G_p, each [lobe][θ][φ].
@group(#{MATERIAL_BIND_GROUP}) @binding(1) var<storage, read> tables: array<vec4<f32>>;

const ROW_A_F: u32 = 0u;
const ROW_BETA_F_SQ: u32 = 1u;
const ROW_A_B_PAPER: u32 = 2u;
const ROW_A_B_ALL: u32 = 3u;
const ROW_DELTA_B: u32 = 4u;
const ROW_SIGMA_B_SQ: u32 = 5u;
const ROW_FORWARD_MEAN: u32 = 6u;
const ROW_A_F_ALL: u32 = 7u;
const ROW_INTERCEPT: u32 = 8u;
const THETA_ROWS: u32 = 17u;
// dual::intercept::INTERCEPT_DEPTHS: 0.25 · 2^d fibres, d = 0 … INTERCEPT_LAST.
const INTERCEPT_FIRST_DEPTH: f32 = 0.25;
const INTERCEPT_LAST: u32 = 8u;
const FORM_NODES: u32 = 16u;
const FORM_SPAN: f32 = 5.0;

// TableDims::theta_index
fn theta_index(theta: f32) -> f32 {
    let u = asin(clamp(theta / MAX_INCLINATION, -1.0, 1.0)) / (0.5 * PI);
    return clamp(0.5 * (u + 1.0) * f32(hair.n_theta - 1u), 0.0, f32(hair.n_theta - 1u));
}

// tables::lerp_theta on row `row`.
fn lerp_theta(row: u32, theta: f32) -> vec3<f32> {
    let t = theta_index(theta);
    let k = min(u32(floor(t)), hair.n_theta - 2u);
    let f = t - f32(k);
    let base = row * hair.n_theta;
    return mix(tables[base + k].xyz, tables[base + k + 1u].xyz, f);
}

// tables::lerp_theta_phi on the 2D table starting at `base`.
fn lerp_theta_phi(base: u32, theta: f32, phi: f32) -> vec3<f32> {
    let np = hair.n_phi;
    let u = clamp(abs(wrap_angle(phi)) / PI * f32(np - 1u), 0.0, f32(np - 1u));
    let j = min(u32(floor(u)), np - 2u);
    let g = u - f32(j);
    let t = theta_index(theta);
    let k = min(u32(floor(t)), hair.n_theta - 2u);
    let f = t - f32(k);
    let row_lo = mix(tables[base + k * np + j].xyz, tables[base + k * np + j + 1u].xyz, g);
    let row_hi = mix(tables[base + (k + 1u) * np + j].xyz, tables[base + (k + 1u) * np + j + 1u].xyz, g);
    return mix(row_lo, row_hi, f);
}

fn azimuthal_base(p: u32) -> u32 {
    return THETA_ROWS * hair.n_theta + p * hair.n_theta * hair.n_phi;
}

fn azimuthal_global_base(p: u32) -> u32 {
    return azimuthal_base(4u) + p * hair.n_theta * hair.n_phi;
}

// Fiber::eval_with with N_p from the table: the fibre itself, f_s^dir.
fn fiber_direct(a: Angles) -> vec3<f32> {
    let theta_n = azimuthal_inclination(hair.model, a);
    var sum = vec3<f32>(0.0);
    for (var p = 0u; p < 4u; p++) {
        let m = longitudinal(hair.model, p, hair.lobe_alpha[p], hair.lobe_beta_sq[p], hair.chiang_v[p], hair.chiang_tilt, a);
        sum += m * lerp_theta_phi(azimuthal_base(p), theta_n, a.phi);
    }
    return sum * cos_factor(hair.model, a);
}

// intercept::intercept: Q(M)/R_∞ at θ_i with `behind` fibres behind, log-linear in M between the baked depths.
fn intercept(theta_i: f32, behind: f32) -> vec3<f32> {
    let x = min(log2(max(behind / INTERCEPT_FIRST_DEPTH, 1.0)), f32(INTERCEPT_LAST));
    let d = min(u32(floor(x)), INTERCEPT_LAST - 1u);
    return mix(lerp_theta(ROW_INTERCEPT + d, theta_i), lerp_theta(ROW_INTERCEPT + d + 1u, theta_i), x - f32(d));
}

// intercept::backscatter_form_energy: ½∫ g(θ_h − Δ, v) cos²θ_i / cos²θ_d dθ_i at the view's θ_o.
fn form_energy(theta_o: f32, delta: f32, variance: f32) -> f32 {
    let sd = sqrt(variance);
    let lo = max(delta - FORM_SPAN * sd, 0.5 * (theta_o - 0.5 * PI));
    let hi = min(delta + FORM_SPAN * sd, 0.5 * (theta_o + 0.5 * PI));
    if hi <= lo {
        return 0.0;
    }
    let h = (hi - lo) / f32(FORM_NODES);
    var sum = 0.0;
    for (var k = 0u; k < FORM_NODES; k++) {
        let th = lo + (f32(k) + 0.5) * h;
        let ci = cos(2.0 * th - theta_o);
        let cd = cos(theta_o - th);
        sum += gaussian(th - delta, variance) * ci * ci / (cd * cd);
    }
    return sum * h;
}

// shading::backscatter (derived form): f_back with extra variance `spread`, azimuthal shape (1 + cos φ)/(2π),
// divided by its own energy at the view and scaled by the intercept of a fibre with `behind` fibres behind it.
fn backscatter(a: Angles, spread: f32, behind: f32) -> vec3<f32> {
    let theta_d = 0.5 * (a.theta_o - a.theta_i);
#ifdef DUAL_ALL_ORDERS
    let ab = lerp_theta(ROW_A_B_ALL, theta_d);
#else
    let ab = lerp_theta(ROW_A_B_PAPER, theta_d);
#endif
    let delta = lerp_theta(ROW_DELTA_B, theta_d);
    let var_b = max(lerp_theta(ROW_SIGMA_B_SQ, theta_d) + vec3<f32>(spread), vec3<f32>(MIN_VARIANCE));
    let th = 0.5 * (a.theta_i + a.theta_o);
    let g = vec3<f32>(
        gaussian(th - delta.x, var_b.x),
        gaussian(th - delta.y, var_b.y),
        gaussian(th - delta.z, var_b.z),
    );
    let energy = max(vec3<f32>(
        form_energy(a.theta_o, delta.x, var_b.x),
        form_energy(a.theta_o, delta.y, var_b.y),
        form_energy(a.theta_o, delta.z, var_b.z),
    ), vec3<f32>(MIN_FORM_ENERGY));
    let c = cos(theta_d);
    return ab * intercept(a.theta_i, behind) * g * (1.0 + cos(a.phi)) / (4.0 * PI * c * c * energy);
}

// e^x − 1 without cancellation near 0.
fn exp_m1(x: vec3<f32>) -> vec3<f32> {
    return select(exp(x) - 1.0, x * (1.0 + 0.5 * x), abs(x) < vec3<f32>(1e-3));
}

// ln(1 + x) without cancellation near 0.
fn ln_1p(x: vec3<f32>) -> vec3<f32> {
    return select(log(1.0 + x), x * (1.0 - 0.5 * x), abs(x) < vec3<f32>(1e-3));
}

// shading::COVERAGE_RANGE.
const MIN_COVERAGE: f32 = 1e-6;
const MAX_COVERAGE: f32 = 0.999;

// The shadow state (shading::resolve) of a Count path: s, T_f, σ_f².
struct Resolved {
    s: f32,
    tf: vec3<f32>,
    sigma_f_sq: f32,
};

// DualTables::path_forward: T_f's factor per fibre crossed, over all orders or the paper's a_f.
fn path_forward(theta: f32) -> vec3<f32> {
#ifdef DUAL_ALL_ORDERS
    return lerp_theta(ROW_A_F_ALL, theta);
#else
    return lerp_theta(ROW_A_F, theta);
#endif
}

// shading::resolve with ShadowPath::Count { n, coverage }, every fibre at `theta_i`. The crossings are binomial,
// m = n/c fibres each met with probability c: s = 1 − (1 − c)^m, T_f = d_f ((1 − c + c a_f)^m − (1 − c)^m)/s
// (a_f: `path_forward`), σ_f² = n β_f²/s.
fn resolve(theta_i: f32, n: f32, coverage: f32) -> Resolved {
    return resolve_with(path_forward(theta_i), lerp_theta(ROW_BETA_F_SQ, theta_i).x, n, coverage);
}

// `resolve` with T_f's factor per crossing (`path_forward`) and β_f²(θ_i) (channel mean) already looked up,
// for loops at one θ_i.
fn resolve_with(af: vec3<f32>, beta_f_sq: f32, n: f32, coverage: f32) -> Resolved {
    let nn = max(n, 0.0);
    let c = clamp(coverage, MIN_COVERAGE, MAX_COVERAGE);
    let m = nn / c;
    let ln_clear = m * ln_1p(vec3<f32>(-c)).x;
    var r: Resolved;
    r.s = -exp_m1(vec3<f32>(ln_clear)).x;
    if r.s <= 0.0 {
        r.s = 0.0;
        r.tf = vec3<f32>(hair.d_f);
        r.sigma_f_sq = 0.0;
        return r;
    }
    // e^{B + d}(1 − e^{−d}) with B = ln_clear, d = m ln(1 + c a_f/(1 − c)): no 0 × ∞ when wide fibres stack.
    let d = m * ln_1p(c * af / (1.0 - c));
    r.tf = hair.d_f * exp(ln_clear + d) * -exp_m1(-d) / r.s;
    r.sigma_f_sq = nn * beta_f_sq / r.s;
    return r;
}

// shading::widened_lobes: Σ_p M_p(β_p² + σ_f²) N_p × cos factor, N_p from the fibre's own table, or N^G_p
// with `global`. M_p widened as Fiber::longitudinal_widened does: the variance plus σ_f² (×4 for d'Eon's v).
fn widened_lobes(a: Angles, sigma_f_sq: f32, global: bool) -> vec3<f32> {
    let theta_n = azimuthal_inclination(hair.model, a);
    var sum = vec3<f32>(0.0);
    for (var p = 0u; p < 4u; p++) {
        let m = longitudinal(hair.model, p, hair.lobe_alpha[p], hair.lobe_beta_sq[p] + sigma_f_sq, hair.chiang_v[p] + 4.0 * sigma_f_sq, hair.chiang_tilt, a);
        let base = select(azimuthal_base(p), azimuthal_global_base(p), global);
        sum += m * lerp_theta_phi(base, theta_n, a.phi);
    }
    return sum * cos_factor(hair.model, a);
}

// shading::shade_terms_with with ShadowPath::Count { n, coverage } and `behind` fibres behind the point along the
// light, summed: F = F_direct + F_scatter, RGB, 1/sr.
// With DUAL_CONE_FORWARD the global terms are left out here: `hair::cone` adds the fibre's own response to the
// forward light and its local backscatter s T_f d_b f_back^sc, with the depth of hair behind from the maps.
fn shade(a: Angles, n: f32, coverage: f32, behind: f32) -> vec3<f32> {
    let r = resolve(a.theta_i, n, coverage);
    var local_back = vec3<f32>(0.0);
#ifdef DUAL_LOCAL_BACKSCATTER
    local_back = hair.d_b * backscatter(a, 0.0, behind);
#endif
    var f = (1.0 - r.s) * (fiber_direct(a) + local_back);
#ifdef DUAL_GLOBAL_FORWARD
#ifndef DUAL_CONE_FORWARD
    if r.s > 0.0 {
        var scattered = widened_lobes(a, r.sigma_f_sq, true);
#ifdef DUAL_LOCAL_BACKSCATTER
        scattered += hair.d_b * backscatter(a, r.sigma_f_sq, behind);
#endif
        f += r.s * r.tf * scattered;
    }
#endif
#endif
    return f;
}
