//! Physical invariants of the two fibre models: white furnace, reciprocity, sampling consistency.

use glam::Vec3;
use hair_lookdev::fiber::chiang::Chiang;
use hair_lookdev::fiber::frame::{FiberAngles, FiberDir};
use hair_lookdev::fiber::quadrature::gauss_legendre;
use hair_lookdev::fiber::{Absorption, ChiangLobes, Fiber, FiberModel, FiberParams, MarschnerLobes};
use std::f32::consts::{FRAC_PI_2, PI, TAU};

/// ∫ F(θ_i, φ) cos²θ_i dθ_i dφ over the sphere: Gauss–Legendre in θ_i, midpoint in φ (stratified).
fn sphere_integral(n_theta: usize, n_phi: usize, f: impl Fn(f32, f32) -> Vec3) -> Vec3 {
    let q = gauss_legendre(n_theta);
    let mut sum = Vec3::ZERO;
    for n in &q {
        let ti = n.x * FRAC_PI_2;
        for j in 0..n_phi {
            let phi = -PI + TAU * (j as f32 + 0.5) / n_phi as f32;
            sum += f(ti, phi) * (n.w * FRAC_PI_2 * TAU / n_phi as f32 * ti.cos().powi(2));
        }
    }
    sum
}

fn chiang(sigma_a: Vec3, alpha_deg: f32) -> Chiang {
    Chiang::new(
        &ChiangLobes {
            alpha_deg,
            ..ChiangLobes::default()
        },
        sigma_a,
        1.55,
    )
}

#[test]
fn white_furnace_near_field_integrates_to_one() {
    let c = chiang(Vec3::ZERO, 2.0);
    for &to in &[-60.0f32, -20.0, 0.0, 30.0, 70.0] {
        for &h in &[-0.9, -0.3, 0.0, 0.5, 0.95] {
            let wo = FiberDir::new(to.to_radians(), 0.4);
            let e = sphere_integral(256, 360, |ti, phi| c.eval_near(h, FiberDir::new(ti, phi + wo.phi), wo));
            assert!((e - Vec3::ONE).abs().max_element() < 0.01, "θo {to}° h {h}: {e}");
        }
    }
}

#[test]
fn white_furnace_far_field_integrates_to_one() {
    let params = FiberParams {
        model: FiberModel::Chiang(ChiangLobes::default()),
        absorption: Absorption::SigmaA(Vec3::ZERO),
        ..FiberParams::default()
    };
    let fiber = Fiber::new(&params);
    for &to in &[-45.0f32, 0.0, 20.0, 60.0] {
        let to = to.to_radians();
        let e = sphere_integral(128, 180, |ti, phi| {
            fiber.eval(FiberAngles {
                theta_i: ti,
                theta_o: to,
                phi,
            })
        });
        assert!(
            (e - Vec3::ONE).abs().max_element() < 0.01,
            "θo {}°: {e}",
            to.to_degrees()
        );
    }
}

#[test]
fn marschner_is_reciprocal() {
    let mut params = FiberParams::default();
    if let FiberModel::Marschner(m) = &mut params.model {
        *m = MarschnerLobes {
            alpha_tt_deg: Some(3.0),
            beta_trt_deg: Some(12.0),
            ..m.clone()
        };
    }
    let fiber = Fiber::new(&params);
    let mut checked = 0;
    for i in 0..40 {
        let a = FiberAngles {
            theta_i: ((i * 37 % 100) as f32 / 100.0 - 0.5) * 2.8,
            theta_o: ((i * 61 % 100) as f32 / 100.0 - 0.5) * 2.8,
            phi: ((i * 23 % 100) as f32 / 100.0 - 0.5) * TAU,
        };
        let (f, g) = (fiber.eval(a), fiber.eval(a.swapped()));
        if f.max_element() > 1e-6 {
            checked += 1;
        }
        assert!(
            (f - g).abs().max_element() <= 1e-4 * f.max_element().max(1e-6),
            "{a:?}: {f} vs {g}"
        );
    }
    assert!(checked > 20, "the sweep must hit the lobes");
}

#[test]
fn chiang_is_reciprocal_on_the_specular_cone_without_tilt() {
    // pbrt's model takes A_p and the tilt at θ_o, so exact reciprocity holds only for θ_i = −θ_o and α = 0.
    let params = FiberParams {
        model: FiberModel::Chiang(ChiangLobes {
            alpha_deg: 0.0,
            ..ChiangLobes::default()
        }),
        absorption: Absorption::SigmaA(Vec3::new(0.2, 0.4, 0.8)),
        ..FiberParams::default()
    };
    let fiber = Fiber::new(&params);
    for &(t, phi) in &[(0.1f32, 0.3f32), (0.7, 2.5), (-1.1, -1.0), (1.4, 3.0)] {
        let a = FiberAngles {
            theta_i: -t,
            theta_o: t,
            phi,
        };
        let (f, g) = (fiber.eval(a), fiber.eval(a.swapped()));
        assert!(
            (f - g).abs().max_element() <= 1e-5 * f.max_element(),
            "{a:?}: {f} vs {g}"
        );
    }
}

/// SplitMix64, for reproducible uniform numbers in [0, 1).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f32 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
    }
}

#[test]
fn sampling_matches_quadrature() {
    let c = chiang(Vec3::new(0.2, 0.3, 0.5), 2.0);
    let mut rng = Rng(7);
    for &(to, h) in &[(0.5f32, 0.3f32), (-1.0, -0.8), (0.0, 0.0)] {
        let wo = FiberDir::new(to, 1.0);
        let quad = sphere_integral(256, 360, |ti, phi| c.eval_near(h, FiberDir::new(ti, phi + wo.phi), wo));
        let pdf_total = sphere_integral(256, 360, |ti, phi| {
            Vec3::splat(c.pdf(h, FiberDir::new(ti, phi + wo.phi), wo) / ti.cos())
        });
        let n = 200_000;
        let mc: Vec3 = (0..n)
            .map(|_| {
                let s = c.sample(h, wo, [rng.next(), rng.next(), rng.next(), rng.next()]);
                if s.pdf > 0.0 { s.f_cos / s.pdf } else { Vec3::ZERO }
            })
            .sum::<Vec3>()
            / n as f32;
        assert!(
            ((mc - quad) / quad).abs().max_element() < 0.02,
            "θo {to} h {h}: sampled {mc} vs quadrature {quad}"
        );
        assert!((pdf_total.x - 1.0).abs() < 0.01, "pdf integrates to {}", pdf_total.x);
    }
}

/// pbrt-v4's sampled white furnace (`HairBSDF, WhiteFurnaceSampled`): with σ_a = 0 the sampling pdf is the
/// BCSDF times cos θ_i itself, so every sample carries f cos θ_i / pdf = 1, over a sweep of β_m × β_n, random
/// views and offsets h, and the edges h = ±1 included.
#[test]
fn lossless_samples_carry_unit_weight_over_a_width_sweep() {
    let mut rng = Rng(11);
    let widths = [0.1f32, 0.3, 0.5, 0.7, 0.9];
    for &beta_m in &widths {
        for &beta_n in &widths {
            let lobes = ChiangLobes {
                beta_m,
                beta_n,
                ..ChiangLobes::default()
            };
            let c = Chiang::new(&lobes, Vec3::ZERO, 1.55);
            for k in 0..400 {
                let h = match k {
                    0 => -1.0,
                    1 => 1.0,
                    _ => 2.0 * rng.next() - 1.0,
                };
                let wo = FiberDir::new(PI * (rng.next() - 0.5), TAU * rng.next() - PI);
                let s = c.sample(h, wo, [rng.next(), rng.next(), rng.next(), rng.next()]);
                assert!(
                    s.pdf.is_finite() && s.f_cos.is_finite(),
                    "β_m {beta_m} β_n {beta_n} h {h}: {s:?}"
                );
                if s.pdf > 0.0 {
                    let w = s.f_cos / s.pdf;
                    assert!(
                        (w - Vec3::ONE).abs().max_element() < 0.01,
                        "β_m {beta_m} β_n {beta_n} h {h} wo {wo:?}: weight {w}"
                    );
                }
            }
        }
    }
}
