#define_import_path hair::fiber

// The GPU half of `fiber/`: angles around the tangent and the longitudinal lobes. Each function names its
// Rust twin; the numbers must agree (tests/gpu_twin.rs).

#import hair::types::{PI, TAU, MAX_INCLINATION}

struct Angles {
    theta_i: f32,
    theta_o: f32,
    // φ = φ_i − φ_o in [−π, π].
    phi: f32,
};

// frame::wrap_angle
fn wrap_angle(a: f32) -> f32 {
    return a - TAU * round(a / TAU);
}

// frame::FiberAngles::from_world (azimuth origin at ω_o, θ clamped to ±MAX_INCLINATION).
fn fiber_angles(tangent: vec3<f32>, wi: vec3<f32>, wo: vec3<f32>) -> Angles {
    let u = normalize(tangent);
    var v = wo - u * dot(wo, u);
    if dot(v, v) < 1e-12 {
        v = select(vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 1.0, 0.0), abs(u.x) > 0.9);
        v = v - u * dot(v, u);
    }
    v = normalize(v);
    let w = cross(u, v);
    let li = normalize(wi);
    let lo = normalize(wo);
    var a: Angles;
    a.theta_i = clamp(asin(clamp(dot(li, u), -1.0, 1.0)), -MAX_INCLINATION, MAX_INCLINATION);
    a.theta_o = clamp(asin(clamp(dot(lo, u), -1.0, 1.0)), -MAX_INCLINATION, MAX_INCLINATION);
    a.phi = wrap_angle(atan2(dot(li, w), dot(li, v)) - atan2(dot(lo, w), dot(lo, v)));
    return a;
}

// marschner::gaussian
fn gaussian(x: f32, variance: f32) -> f32 {
    return exp(-0.5 * x * x / variance) / sqrt(TAU * variance);
}

// chiang::BESSEL_SPLIT
const BESSEL_SPLIT: f32 = 3.75;

// chiang::bessel_i0_small (Abramowitz & Stegun 9.8.1)
fn bessel_i_zero_small(x: f32) -> f32 {
    let t = (x / BESSEL_SPLIT) * (x / BESSEL_SPLIT);
    return 1.0 + t * (3.515623 + t * (3.0899424 + t * (1.2067492 + t * (0.2659732 + t * (0.0360768 + t * 0.0045813)))));
}

// chiang::bessel_i0_scaled_large (Abramowitz & Stegun 9.8.2): √x e^{−x} I0(x) for x ≥ 3.75
fn bessel_i_zero_scaled_large(x: f32) -> f32 {
    let u = BESSEL_SPLIT / x;
    return 0.3989423 + u * (0.01328592 + u * (0.00225319 + u * (-0.00157565 + u * (0.00916281
        + u * (-0.02057706 + u * (0.02635537 + u * (-0.01647633 + u * 0.00392377)))))));
}

// chiang::bessel_i0
fn bessel_i_zero(x: f32) -> f32 {
    if x <= BESSEL_SPLIT {
        return bessel_i_zero_small(x);
    }
    return exp(x) / sqrt(x) * bessel_i_zero_scaled_large(x);
}

// chiang::log_bessel_i0
fn log_bessel_i_zero(x: f32) -> f32 {
    if x <= BESSEL_SPLIT {
        return log(bessel_i_zero_small(x));
    }
    return x - 0.5 * log(x) + log(bessel_i_zero_scaled_large(x));
}

// chiang::deon_lobe
fn deon_lobe(sin_i: f32, cos_i: f32, sin_o: f32, cos_o: f32, v: f32) -> f32 {
    let a = cos_i * cos_o / v;
    let b = sin_i * sin_o / v;
    if v <= 0.1 {
        return exp(log_bessel_i_zero(a) - b - 1.0 / v + 0.6931472 + log(1.0 / (2.0 * v)));
    }
    return exp(-b) * bessel_i_zero(a) / (sinh(1.0 / v) * 2.0 * v);
}

// Marschner::longitudinal / Chiang::longitudinal (model 0 / 1).
fn longitudinal(model: u32, p: u32, alpha: f32, beta_sq: f32, chiang_v: f32, chiang_tilt: f32, a: Angles) -> f32 {
    if model == 0u {
        if p >= 3u {
            return 0.0;
        }
        return 0.5 * gaussian(0.5 * (a.theta_i + a.theta_o) - alpha, beta_sq);
    }
    let rot = array<f32, 4>(-2.0, 1.0, 4.0, 0.0);
    let to = a.theta_o + rot[p] * chiang_tilt;
    return deon_lobe(sin(a.theta_i), cos(a.theta_i), sin(to), abs(cos(to)), chiang_v);
}

// Fiber::cos_factor
fn cos_factor(model: u32, a: Angles) -> f32 {
    if model == 0u {
        let c = cos(0.5 * (a.theta_o - a.theta_i));
        return 1.0 / (c * c);
    }
    return 1.0 / cos(a.theta_i);
}

// Fiber::azimuthal_inclination
fn azimuthal_inclination(model: u32, a: Angles) -> f32 {
    return select(a.theta_o, 0.5 * (a.theta_o - a.theta_i), model == 0u);
}
