//! The hair volume's two-stream closed forms (`dual::series`) against random walks: a 1-D walk in units of
//! fibres crossed, and a planar walk with the fibre's own azimuthal scattering.

use glam::Vec3;
use hair_lookdev::dual::series;
use hair_lookdev::dual::tables::{lerp_theta, lerp_theta_phi};
use hair_lookdev::dual::{TableDims, bake_tables};
use hair_lookdev::fiber::{Absorption, ChiangLobes, FiberModel, FiberParams};
use std::f32::consts::PI;

/// A Chiang fibre with the default lobes (β 0.3, α 2°) and grey absorption `sigma_a`.
fn chiang(sigma_a: f32) -> FiberParams {
    FiberParams {
        model: FiberModel::Chiang(ChiangLobes::default()),
        absorption: Absorption::SigmaA(Vec3::splat(sigma_a)),
        ..FiberParams::default()
    }
}

/// The all-orders A_b of a random hair volume (`series::medium_all_orders`) against an independent oracle: a
/// 1-D random walk in units of fibres crossed (exponential free paths, each crossing goes on with a_f, turns
/// round with a_b, is absorbed otherwise), counting what leaves at the top, times a_f. The layered stack's
/// all-orders sum would be far off for dark fibres (0.028 against 0.054 at a_f .35, a_b .07).
#[test]
fn medium_backscatter_matches_a_random_walk() {
    let mut rng = hair_lookdev::strands::groom::SplitMix64::new(7);
    for (af, ab) in [(0.35, 0.07), (0.7, 0.15), (0.8, 0.1), (0.55, 0.3)] {
        let walks = 200_000;
        let mut out = 0usize;
        for _ in 0..walks {
            let (mut depth, mut down) = (0.0f64, true);
            loop {
                let step = -(1.0 - rng.f32() as f64).max(1e-12).ln();
                depth += if down { step } else { -step };
                if depth < 0.0 {
                    out += 1;
                    break;
                }
                let u = rng.f32() as f64;
                if u < ab {
                    down = !down;
                } else if u >= af + ab {
                    break;
                }
            }
        }
        let walk = af * out as f64 / walks as f64;
        let closed = series::medium_all_orders(af, ab);
        assert!(
            (walk - closed).abs() < 0.01 * closed + 0.001,
            "a_f {af} a_b {ab}: walk {walk}, closed form {closed}"
        );
    }
    assert_eq!(series::medium_all_orders(0.5, 0.0), 0.0);
    assert!(
        (series::medium_all_orders(0.7, 0.3) - 0.7).abs() < 1e-6,
        "lossless: all light returns"
    );
}

/// The same two-stream R_∞ against the fibre's own geometry: a random walk in the plane normal to parallel
/// strands (the specular cone keeps every path there), one crossing per unit length in any direction, each event
/// turning the walk by φ − π with φ drawn from Σ_p N_p(θ, φ) and keeping its albedo. Near-white fibres, whose
/// backscatter takes many events, meet the closed form (σ_a 0.02: 1.003 of it); absorbing ones return less, since
/// the first events' azimuthal structure matters when few follow (σ_a 0.15: 0.94, 0.6: 0.80, 2: 0.73).
#[test]
fn medium_reflectance_matches_a_planar_walk_of_the_fibre_when_light() {
    let ratio = |sigma_a: f32| {
        let t = bake_tables(&chiang(sigma_a), TableDims::default());
        let theta = 20f32.to_radians();
        let nodes = 720;
        let dphi = 2.0 * PI / nodes as f32;
        let density: Vec<f32> = (0..nodes)
            .map(|j| {
                let phi = (j as f32 + 0.5) * dphi;
                t.azimuthal
                    .iter()
                    .map(|n| lerp_theta_phi(&t.dims, n, theta, phi).x)
                    .sum()
            })
            .collect();
        let albedo = density.iter().sum::<f32>() * dphi;
        let mut cdf = vec![0.0f32];
        for d in &density {
            cdf.push(cdf.last().unwrap() + d * dphi / albedo);
        }
        let (af, ab) = (
            lerp_theta(&t.dims, &t.a_f, theta).x,
            lerp_theta(&t.dims, &t.a_b, theta).x,
        );
        let closed = series::medium_all_orders(af as f64, ab as f64) / af as f64;
        let mut rng = hair_lookdev::strands::groom::SplitMix64::new(11);
        let walks = 100_000;
        let mut out = 0.0f64;
        for _ in 0..walks {
            let (mut depth, mut heading, mut weight) = (0.0f32, 0.0f32, 1.0f32);
            loop {
                depth += -(1.0 - rng.f32()).max(1e-12).ln() * heading.cos();
                if depth < 0.0 {
                    out += weight as f64;
                    break;
                }
                weight *= albedo;
                if weight < 1e-3 {
                    if rng.f32() < 0.5 {
                        break;
                    }
                    weight *= 2.0;
                }
                let u = rng.f32();
                let j = cdf.partition_point(|&c| c < u).clamp(1, nodes) - 1;
                heading += (j as f32 + rng.f32()) * dphi - PI;
            }
        }
        out / walks as f64 / closed
    };
    let near_white = ratio(0.02);
    assert!(
        (near_white - 1.0).abs() < 0.03,
        "near-white: walk / closed form {near_white}"
    );
    let brown = ratio(0.6);
    assert!(
        brown < 0.9,
        "an absorbing fibre returns less than the two-stream: {brown}"
    );
}
