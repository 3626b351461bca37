//! Dual-scattering tables: energy, resolution, closed-form accuracy, and stability where methods break.

use glam::Vec3;
use hair_lookdev::dual::intercept::{backscatter_form_energy, intercept};
use hair_lookdev::dual::series;
use hair_lookdev::dual::shading::{BackscatterNorm, HairBehind, PRINTED_FINITE_HAIR, shade_terms_with};
use hair_lookdev::dual::tables::{MAX_BACKSCATTER_SHIFT, MAX_BACKSCATTER_WIDTH, lerp_theta};
use hair_lookdev::dual::{DualTables, ShadowPath, TableDims, Terms, bake_tables, shade};
use hair_lookdev::fiber::frame::FiberAngles;
use hair_lookdev::fiber::{Absorption, ChiangLobes, FiberModel, FiberParams, MarschnerLobes};
use std::f32::consts::{FRAC_PI_2, PI};

fn chiang(sigma_a: Vec3, beta: f32) -> FiberParams {
    FiberParams {
        model: FiberModel::Chiang(ChiangLobes {
            beta_m: beta,
            beta_n: beta,
            alpha_deg: 2.0,
        }),
        absorption: Absorption::SigmaA(sigma_a),
        ..FiberParams::default()
    }
}

fn marschner(sigma_a: Vec3, beta_r_deg: f32) -> FiberParams {
    FiberParams {
        model: FiberModel::Marschner(MarschnerLobes {
            alpha_r_deg: -5.0,
            alpha_tt_deg: None,
            alpha_trt_deg: None,
            beta_r_deg,
            beta_tt_deg: None,
            beta_trt_deg: None,
            azimuthal_width_deg: 10.0,
        }),
        absorption: Absorption::SigmaA(sigma_a),
        ..FiberParams::default()
    }
}

#[test]
fn lossless_chiang_splits_all_energy_between_front_and_back() {
    let t = bake_tables(&chiang(Vec3::ZERO, 0.3), TableDims::default());
    for k in 0..t.dims.theta {
        let sum = t.a_f[k] + t.a_b[k];
        assert!(
            (sum - Vec3::ONE).abs().max_element() < 0.01,
            "θ {}°: a_f + a_b = {sum}",
            t.dims.theta_at(k).to_degrees()
        );
    }
}

#[test]
fn paper_a1_plus_a3_truncation_error() {
    let rel = |af: f64, ab: f64| (series::a1(af, ab) + series::a3(af, ab)) / series::all_orders(af, ab) - 1.0;
    // a_f 0.9, a_b 0.05: about −1 %.
    let e = rel(0.9, 0.05);
    assert!((-0.012..-0.008).contains(&e), "A1+A3 error at 0.9/0.05: {e}");
    // Blow-up regime: near-lossless fibres (a_b = 1 − a_f) lose 38–52 %.
    for af in [0.6, 0.7, 0.8, 0.9] {
        let e = rel(af, 1.0 - af);
        assert!((-0.53..-0.37).contains(&e), "near-lossless a_f {af}: {e}");
    }
}

/// Largest relative difference between the default bake and a 4× finer one, interpolated at the fine nodes,
/// for |θ| ≤ 80° and in the grazing band beyond; and the mean relative error of shading.
fn interpolation_error(params: &FiberParams) -> (f32, f32, f32) {
    let coarse = bake_tables(params, TableDims::default());
    let d = TableDims::default();
    let fine = bake_tables(
        params,
        TableDims {
            theta: 4 * d.theta,
            phi: 4 * d.phi,
            h: 4 * d.h,
        },
    );
    let (mut table_err, mut grazing_err) = (0.0f32, 0.0f32);
    for k in 0..fine.dims.theta {
        let theta = fine.dims.theta_at(k);
        for (c, f) in [
            (&coarse.a_f, &fine.a_f),
            (&coarse.a_b, &fine.a_b),
            (&coarse.a_b_paper, &fine.a_b_paper),
        ] {
            let diff = ((lerp_theta(&coarse.dims, c, theta) - f[k]).abs() / f[k].max(Vec3::splat(1e-3))).max_element();
            let band = if theta.abs() <= 80f32.to_radians() {
                &mut table_err
            } else {
                &mut grazing_err
            };
            *band = band.max(diff);
        }
    }
    // Shading over a grid of directions (θ_i × θ_o × φ), in and out of shadow: mean relative error.
    let (mut num, mut den) = (0.0f32, 0.0f32);
    for i in 0..16 {
        for (j, l) in (0..8).flat_map(|j| (0..12).map(move |l| (j, l))) {
            for &n in &[0.0, 3.0] {
                let a = FiberAngles {
                    theta_i: -1.3 + 2.6 * i as f32 / 15.0,
                    theta_o: -1.0 + 1.4 * j as f32 / 7.0,
                    phi: -PI + 2.0 * PI * l as f32 / 11.0,
                };
                let (x, y) = (
                    shade(&coarse, a, ShadowPath::poisson(n), Terms::STRAIGHT),
                    shade(&fine, a, ShadowPath::poisson(n), Terms::STRAIGHT),
                );
                num += (x - y).abs().element_sum();
                den += y.element_sum();
            }
        }
    }
    (table_err, grazing_err, num / den)
}

#[test]
fn default_resolution_is_close_to_a_four_times_finer_bake() {
    // Measured (table max for |θ| ≤ 80°, grazing band 80°–89.5°, shading mean): reported in the README.
    for params in [
        chiang(Vec3::new(0.2, 0.3, 0.5), 0.3),
        FiberParams::default(),
        marschner(Vec3::new(0.03, 0.07, 0.15), 5.0),
    ] {
        let (table, grazing, shading) = interpolation_error(&params);
        // Measured: 0.004 (Chiang), 0.018 and 0.020 (Marschner); grazing 0.006 and 0.106; shading 0.0011.
        assert!(table < 0.025, "{:?}: table interpolation error {table}", params.model);
        // Beyond 80° Marschner's lobes are clipped at θ_i = ±90° and A_b amplifies a_f's error 2/(1 − a_f²)-fold.
        assert!(
            grazing < 0.12,
            "{:?}: grazing-band interpolation error {grazing}",
            params.model
        );
        assert!(
            shading < 0.002,
            "{:?}: shading mean relative error {shading}",
            params.model
        );
        println!(
            "{:?}: table {table:.4}, grazing {grazing:.4}, shading {shading:.4}",
            params.model
        );
    }
}

fn assert_sane(t: &DualTables, what: &str) {
    let nonneg = |v: &[Vec3], name: &str| {
        for (k, x) in v.iter().enumerate() {
            assert!(x.is_finite() && x.min_element() >= 0.0, "{what}: {name}[{k}] = {x}");
        }
    };
    for (v, name) in [
        (&t.a_f, "a_f"),
        (&t.a_b, "a_b"),
        (&t.beta_f2, "beta_f2"),
        (&t.beta_b2, "beta_b2"),
        (&t.a_b_paper, "A_b"),
        (&t.a_b_all_orders, "A_b_all"),
        (&t.a_f_all_orders, "a_f_all"),
        (&t.sigma_b2, "sigma_b2"),
    ] {
        nonneg(v, name);
    }
    for p in 0..4 {
        nonneg(&t.azimuthal[p], "N");
        nonneg(&t.azimuthal_global[p], "N^G");
    }
    for k in 0..t.dims.theta {
        assert!(t.alpha_f[k].is_finite() && t.alpha_b[k].is_finite(), "{what}: α");
        assert!(
            t.a_b_paper[k].max_element() <= 1.0 && t.a_b_all_orders[k].max_element() <= 1.0,
            "{what}: A_b clamp"
        );
        assert!(
            (t.a_f_all_orders[k] - t.a_f[k]).min_element() >= -1e-6 && t.a_f_all_orders[k].max_element() <= 1.0,
            "{what}: a_f ≤ a′_f ≤ 1 at θ node {k}: {} vs {}",
            t.a_f_all_orders[k],
            t.a_f[k]
        );
        assert!(
            t.delta_b[k].abs().max_element() <= MAX_BACKSCATTER_SHIFT + 1e-6,
            "{what}: Δ_b clamp"
        );
        assert!(
            t.sigma_b2[k].max_element().sqrt() <= MAX_BACKSCATTER_WIDTH + 1e-6,
            "{what}: σ_b clamp"
        );
    }
    let near_pole = FRAC_PI_2 - 0.1f32.to_radians();
    let thetas = [-near_pole, -1.2, -0.3, 0.0, 0.5, 1.4, near_pole];
    for &ti in &thetas {
        for &to in &thetas {
            for &phi in &[0.0, 0.7, 2.0, PI] {
                for path in [
                    ShadowPath::poisson(0.0),
                    ShadowPath::poisson(0.5),
                    ShadowPath::poisson(40.0),
                    ShadowPath::Count { n: 3.0, coverage: 1.0 },
                    ShadowPath::Count {
                        n: 0.01,
                        coverage: 0.999,
                    },
                    ShadowPath::Accumulated {
                        n: 5.0,
                        neg_ln_af: Vec3::splat(0.4),
                        sigma_f2: 0.1,
                    },
                ] {
                    for terms in [
                        Terms::STRAIGHT,
                        Terms::SINGLE,
                        Terms {
                            all_orders: false,
                            ..Terms::STRAIGHT
                        },
                    ] {
                        let f = shade(
                            t,
                            FiberAngles {
                                theta_i: ti,
                                theta_o: to,
                                phi,
                            },
                            path,
                            terms,
                        );
                        assert!(
                            f.is_finite() && f.min_element() >= 0.0,
                            "{what}: shade({ti}, {to}, {phi}, {path:?}) = {f}"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn stable_where_methods_break() {
    let small = TableDims {
        theta: 32,
        phi: 32,
        h: 16,
    };
    let cases = [
        ("chiang lossless", chiang(Vec3::ZERO, 0.3)),
        ("chiang σ_a 1e-4", chiang(Vec3::splat(1e-4), 0.3)),
        ("chiang tiny β", chiang(Vec3::new(0.2, 0.3, 0.5), 0.01)),
        ("chiang rough", chiang(Vec3::new(0.2, 0.3, 0.5), 1.0)),
        ("marschner lossless", marschner(Vec3::ZERO, 7.5)),
        ("marschner β 0.5°", marschner(Vec3::new(0.15, 0.2, 0.3), 0.5)),
        ("marschner black", marschner(Vec3::splat(20.0), 7.5)),
    ];
    for (what, params) in &cases {
        params.validate().unwrap();
        assert_sane(&bake_tables(params, small), what);
        assert_sane(&bake_tables(params, TableDims::default()), what);
    }
}

#[test]
fn closed_forms_stay_finite_and_clamped_as_a_f_tends_to_one() {
    for af in [0.9f64, 0.99, 0.999, 0.9999] {
        let ab = 1.0 - af;
        let clamped = af.min(0.99);
        let a_b = series::a1(clamped, ab) + series::a3(clamped, ab);
        let shift = series::shift_paper(clamped, ab, 0.05, -0.1);
        let spread = series::spread_paper(clamped, ab, 0.01, 0.02, 0.7);
        assert!(
            a_b.is_finite() && (0.0..=1.0).contains(&a_b) && shift.is_finite() && spread.is_finite(),
            "a_f {af}"
        );
        assert!(series::all_orders(af, ab).is_finite() && series::all_orders(af, ab) <= af + 1e-9);
        // The default all-orders form needs no clamp: finite and ≤ a_f up to the lossless limit itself.
        let medium = series::medium_all_orders(af, ab);
        assert!(
            medium.is_finite() && (0.0..=af + 1e-9).contains(&medium),
            "a_f {af}: medium A_b {medium}"
        );
    }
}

/// ∫ d_b f_back cos θ_i dω_i against d_b A_b Q/R_∞ (deep hair), the energy the derived form is normalised to
/// (`dual::shading`, `dual::intercept`), at the lobe's peak θ_h = Δ_b(θ_d): the form is divided by its own
/// energy at the view, so narrow and wide lobes alike carry it (measured 0.95–0.97 of it at β 0.1, 0.3 and 0.6,
/// blond σ_a, θ_o 0.3: A_b, Δ_b, σ_b and Q change with θ_d across the lobe). Without that division the cos²θ_i/cos²θ_d factor and the clipping at θ_i = ±90° lost
/// 3–5 % at β 0.1, 21–26 % at β 0.3 and 49–54 % at β 0.6. The printed form (not divided by its energy E, and
/// with the paper's 0.7 × the look's d_b, `PRINTED_FINITE_HAIR`) gives 8 · 0.7 d_b A_b E.
#[test]
fn backscatter_lobe_carries_the_energy_a_b() {
    for beta in [0.1f32, 0.3, 0.6] {
        let t = bake_tables(&chiang(Vec3::new(0.1, 0.15, 0.25), beta), TableDims::default());
        let local = Terms {
            local_backscatter: true,
            global_forward: false,
            all_orders: false,
            cone_forward: false,
        };
        let theta_o = 0.3f32;
        let q = hair_lookdev::fiber::quadrature::gauss_legendre(200);
        let (mut derived, mut printed) = (Vec3::ZERO, Vec3::ZERO);
        let clear = ShadowPath::poisson(0.0);
        for n in &q {
            let ti = n.x * FRAC_PI_2;
            for j in 0..90 {
                let phi = -PI + 2.0 * PI * (j as f32 + 0.5) / 90.0;
                let a = FiberAngles {
                    theta_i: ti,
                    theta_o,
                    phi,
                };
                let w = n.w * FRAC_PI_2 * 2.0 * PI / 90.0 * ti.cos().powi(2);
                let lit = |norm| shade_terms_with(&t, a, clear, local, norm, HairBehind::uniform(&f32::INFINITY));
                derived += lit(BackscatterNorm::Derived).lit_multiple * w;
                printed += lit(BackscatterNorm::Printed).lit_multiple * w;
            }
        }
        let (delta, var) = (
            lerp_theta(&t.dims, &t.delta_b, theta_o),
            lerp_theta(&t.dims, &t.sigma_b2, theta_o),
        );
        let peak = |c: usize| {
            let (theta_i, theta_d) = (2.0 * delta[c] - theta_o, theta_o - delta[c]);
            (theta_i, t.d_b * lerp_theta(&t.dims, &t.a_b_paper, theta_d)[c])
        };
        let derived_expect = Vec3::from_array(std::array::from_fn(|c| {
            let (theta_i, ab) = peak(c);
            ab * intercept(&t.dims, &t.intercept, theta_i, f32::INFINITY)[c]
        }));
        let printed_expect = Vec3::from_array(std::array::from_fn(|c| {
            8.0 * PRINTED_FINITE_HAIR * peak(c).1 * backscatter_form_energy(theta_o, delta[c], var[c])
        }));
        for (form, got, expect) in [
            ("derived, against d_b A_b Q/R_∞", derived, derived_expect),
            ("printed, against 8 · 0.7 d_b A_b E", printed, printed_expect),
        ] {
            let ratio = got / expect;
            assert!(
                ratio.min_element() > 0.93 && ratio.max_element() < 1.01,
                "β {beta}, {form}: ∫ d_b f_back cos = {got}, expected {expect}"
            );
        }
    }
}

/// N^G_p(θ, Δφ) is the mean of N_p over the half circle centred on the light's azimuth, [Δφ − π/2, Δφ + π/2]
/// (forward-scattered light arrives from the light's side), checked by direct quadrature of N_p to 2 % of the
/// row's peak; the opposite half circle, which the tables once used, is off by up to 7× on a Chiang fibre.
#[test]
fn global_azimuthal_table_averages_the_half_circle_towards_the_light() {
    for params in [
        chiang(Vec3::new(0.1, 0.2, 0.4), 0.3),
        marschner(Vec3::new(0.15, 0.2, 0.3), 7.5),
    ] {
        let dims = TableDims::default();
        let t = bake_tables(&params, dims);
        let fiber = hair_lookdev::fiber::Fiber::new(&params);
        let h = hair_lookdev::fiber::quadrature::gauss_legendre(dims.h);
        for k in [dims.theta / 2, dims.theta * 3 / 4] {
            let theta = dims.theta_at(k);
            for j in [0, dims.phi / 3, dims.phi - 1] {
                let delta = dims.phi_at(j);
                let n = 720;
                let phis: Vec<f32> = (0..n)
                    .map(|i| delta - FRAC_PI_2 + PI * (i as f32 + 0.5) / n as f32)
                    .collect();
                let rows = fiber.azimuthal(theta, &phis, &h);
                for (p, row) in rows.iter().enumerate().take(3) {
                    let mean = row.iter().sum::<Vec3>() / n as f32;
                    let table = t.azimuthal_global[p][k * dims.phi + j];
                    let row = &t.azimuthal_global[p][k * dims.phi..(k + 1) * dims.phi];
                    let scale = row.iter().fold(0.0f32, |m, v| m.max(v.max_element())).max(1e-6);
                    let err = (table - mean).abs().max_element() / scale;
                    assert!(
                        err < 0.02,
                        "{}: lobe {p} θ {theta} Δφ {delta}: table {table}, mean {mean}",
                        fiber.model_name()
                    );
                }
            }
        }
    }
}

/// M^G_p widened by σ_f² is the fibre's own lobe at σ_f² = 0 and stays normalised however wide (Chiang:
/// ∫ M cos θ_i dθ_i = 1; Marschner: ∫ ½g dθ_i = 1 away from grazing).
#[test]
fn widened_lobes_reduce_to_the_fibre_and_stay_normalised() {
    for params in [chiang(Vec3::splat(0.3), 0.3), marschner(Vec3::splat(0.3), 7.5)] {
        let f = hair_lookdev::fiber::Fiber::new(&params);
        let chiang = matches!(f, hair_lookdev::fiber::Fiber::Chiang(_));
        for p in 0..3 {
            for (ti, to) in [(0.1f32, -0.2f32), (0.9, 0.3), (-1.2, 0.5)] {
                assert_eq!(f.longitudinal_widened(p, ti, to, 0.0), f.longitudinal(p, ti, to));
            }
            for extra in [0.005f32, 0.02] {
                let q = hair_lookdev::fiber::quadrature::gauss_legendre(400);
                let area: f32 = q
                    .iter()
                    .map(|n| {
                        let ti = n.x * FRAC_PI_2;
                        let m = f.longitudinal_widened(p, ti, 0.1, extra);
                        n.w * FRAC_PI_2 * if chiang { m * ti.cos() } else { m }
                    })
                    .sum();
                assert!(
                    (area - 1.0).abs() < 0.02,
                    "{} lobe {p} +{extra}: area {area}",
                    f.model_name()
                );
            }
        }
    }
}

/// The local backscatter leaves towards the light's side: f_back's azimuthal shape (1 + cos φ) is largest
/// facing the light (φ = 0) and vanishes on the far side (φ = π), where back-lit hair is seen.
#[test]
fn backscatter_leaves_towards_the_light() {
    let t = bake_tables(&chiang(Vec3::new(0.1, 0.15, 0.25), 0.3), TableDims::default());
    let local = Terms {
        local_backscatter: true,
        global_forward: false,
        all_orders: true,
        cone_forward: false,
    };
    let back = |phi: f32| {
        let a = FiberAngles {
            theta_i: -0.2,
            theta_o: 0.25,
            phi,
        };
        hair_lookdev::dual::shade_terms(&t, a, ShadowPath::poisson(0.0), local).lit_multiple
    };
    let (front, side, far) = (back(0.0), back(FRAC_PI_2), back(PI));
    assert!(
        far.max_element() < 1e-6 * front.max_element(),
        "far side {far} vs {front}"
    );
    assert!(
        ((front - 2.0 * side) / front).abs().max_element() < 1e-4,
        "φ = 0: {front}, π/2: {side}"
    );
}

/// What a_f and a_b mean, checked against a direct quadrature of the fibre: a_f(θ) = ∫_{|φ|>π/2} S cos θ' dω'
/// and a_b(θ) the same over |φ| < π/2, with ω at inclination θ (the module doc of `dual::tables`). Swapping
/// the halves, or integrating the wrong direction, fails this; so does a Marschner fibre returning more than it
/// receives (a_f + a_b ≤ 1, the bake's energy bound).
#[test]
fn front_and_back_attenuation_are_the_fibre_integrated_over_each_half() {
    let gl = hair_lookdev::fiber::quadrature::gauss_legendre(192);
    for params in [
        chiang(Vec3::new(0.2, 0.3, 0.5), 0.3),
        chiang(Vec3::splat(0.05), 0.6),
        marschner(Vec3::new(0.15, 0.2, 0.3), 7.5),
    ] {
        let t = bake_tables(&params, TableDims::default());
        for k in [
            t.dims.theta / 2,
            t.dims.theta * 5 / 8,
            t.dims.theta * 3 / 4,
            t.dims.theta / 5,
        ] {
            let theta = t.dims.theta_at(k);
            let (mut front, mut back) = (Vec3::ZERO, Vec3::ZERO);
            let n_phi = 360;
            for node in &gl {
                let ti = node.x * FRAC_PI_2;
                for j in 0..n_phi {
                    let phi = -PI + 2.0 * PI * (j as f32 + 0.5) / n_phi as f32;
                    let a = FiberAngles {
                        theta_i: ti,
                        theta_o: theta,
                        phi,
                    };
                    let w = node.w * FRAC_PI_2 * (2.0 * PI / n_phi as f32) * ti.cos().powi(2);
                    let f = t.fiber.eval(a) * w;
                    if phi.abs() > FRAC_PI_2 { front += f } else { back += f }
                }
            }
            let excess = (front + back).max(Vec3::ONE);
            let (front, back) = (front / excess, back / excess);
            // Measured: within 0.0015 for Chiang, 0.006 for Marschner near grazing.
            let close = |a: Vec3, b: Vec3| (a - b).abs().max_element() <= 0.008;
            assert!(
                close(t.a_f[k], front) && close(t.a_b[k], back),
                "θ {:.1}°: a_f {} vs {front}, a_b {} vs {back}",
                theta.to_degrees(),
                t.a_f[k],
                t.a_b[k]
            );
            assert!(
                (t.a_f[k] + t.a_b[k]).max_element() <= 1.0 + 1e-5,
                "energy bound at {theta}"
            );
        }
    }
}

/// SplitMix64 for the property test.
fn next_unit(state: &mut u64) -> f32 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
}

/// Property test: 10,000 random looks drawn over the whole range `FiberParams::validate` accepts (both models,
/// every lobe width and shift, σ_a from 0 to 50, melanin or colour, η in (1, 4), any density factors) bake
/// tables with no NaN, Inf or negative entry, and shade finite and non-negative at random directions, in and
/// out of shadow, with every term switch.
#[test]
fn ten_thousand_random_valid_looks_stay_finite() {
    let mut g = 0x5eed_u64;
    let dims = TableDims { theta: 8, phi: 8, h: 4 };
    for look in 0..10_000 {
        let mut u = || next_unit(&mut g);
        let width = |u: f32| 0.01 + 89.99 * u * u; // (0°, 90°], dense near narrow lobes
        let model = if u() < 0.5 {
            FiberModel::Chiang(ChiangLobes {
                beta_m: 1e-3 + (1.0 - 1e-3) * u(),
                beta_n: 1e-3 + (1.0 - 1e-3) * u(),
                alpha_deg: 90.0 * u() - 45.0,
            })
        } else {
            let free = |u: f32, v: f32| (u < 0.3).then_some(v);
            FiberModel::Marschner(MarschnerLobes {
                alpha_r_deg: 90.0 * u() - 45.0,
                alpha_tt_deg: free(u(), 90.0 * u() - 45.0),
                alpha_trt_deg: free(u(), 90.0 * u() - 45.0),
                beta_r_deg: width(u()),
                beta_tt_deg: free(u(), width(u())),
                beta_trt_deg: free(u(), width(u())),
                azimuthal_width_deg: width(u()),
            })
        };
        let absorption = match (u() * 3.0) as u32 {
            0 => Absorption::SigmaA(Vec3::new(50.0 * u().powi(3), 50.0 * u().powi(3), 50.0 * u().powi(3))),
            1 => Absorption::Melanin {
                eumelanin: 10.0 * u().powi(2),
                pheomelanin: 3.0 * u().powi(2),
            },
            _ => Absorption::Color(Vec3::new(u(), u(), u())),
        };
        let params = FiberParams {
            model,
            absorption,
            eta: 1.0 + 3.0 * (0.001 + 0.998 * u()),
            d_f: u(),
            d_b: u(),
        };
        if params.validate().is_err() {
            continue; // the draws sit inside the documented ranges; a rounding edge is not a look
        }
        let t = bake_tables(&params, dims);
        let finite = |v: &[Vec3]| v.iter().all(|x| x.is_finite() && x.min_element() >= 0.0);
        assert!(
            finite(&t.a_f)
                && finite(&t.a_b)
                && finite(&t.a_b_paper)
                && finite(&t.a_b_all_orders)
                && finite(&t.a_f_all_orders),
            "look {look}: {params:?}"
        );
        assert!(
            finite(&t.sigma_b2) && t.delta_b.iter().all(|x| x.is_finite()),
            "look {look}: {params:?}"
        );
        for _ in 0..8 {
            let a = FiberAngles {
                theta_i: PI * (u() - 0.5),
                theta_o: PI * (u() - 0.5),
                phi: 2.0 * PI * (u() - 0.5),
            };
            let path = if u() < 0.5 {
                ShadowPath::Count {
                    n: 10.0 * u(),
                    coverage: u(),
                }
            } else {
                ShadowPath::Accumulated {
                    n: 10.0 * u(),
                    neg_ln_af: Vec3::splat(5.0 * u()),
                    sigma_f2: u(),
                }
            };
            let k = (u() * 8.0) as u32;
            let terms = Terms {
                local_backscatter: k & 1 != 0,
                global_forward: k & 2 != 0,
                all_orders: k & 4 != 0,
                cone_forward: false,
            };
            let f = shade(&t, a, path, terms);
            assert!(
                f.is_finite() && f.min_element() >= 0.0,
                "look {look}: {params:?} {a:?} {path:?} → {f}"
            );
        }
    }
}
