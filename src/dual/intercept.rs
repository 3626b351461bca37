//! The local backscatter of finite hair: how much of the light the hair behind a lit fibre sends back reaches
//! that fibre, against the semi-infinite two-stream volume A_b is computed for, and the energy of f_back's form.
//!
//! A_b (`series::medium_all_orders`) is a planar flux: the light leaving the top of a semi-infinite two-stream
//! volume, per unit of the light entering it. A fibre inside the hair is a cylinder, met by returning light from
//! any azimuth alike, so it intercepts that light's scalar flux; and the hair behind it is finite (M fibres
//! deep along the light), and its light spreads sideways in the plane across the strands. Both are baked here by
//! a random walk in that plane (the specular cone keeps every path there): a slab of parallel fibres, crossed
//! once per unit length in any direction, entered at normal incidence; each event keeps the walk going with
//! the fibre's albedo and turns it by φ − π, φ drawn from Σ_p N_p(θ, φ) of the fibre's own tables. The
//! intercept of a slab M deep is
//!
//! ```text
//! Q(M) = E[ Σ over upward segments of  w ∫ e^{−z} dℓ ] / (1 − e^{−M}),   z ∈ [0, M] the depth in fibres crossed
//! ```
//!
//! the track-length estimate of the returning scalar flux weighted by where the lit fibres are (density e^{−z},
//! normalised over the slab). The table holds Q(M)/R_∞ with R_∞ the two-stream reflectance of the same fibre,
//! so that A_b Q/R_∞ is the backscatter a lit fibre with M fibres behind it receives. In deep hair at θ 20°
//! (Chiang, β 0.3) that is 1.51 A_b for σ_a 0.02, 1.25 for 0.15 and 0.83 for 0.6: above 1 the scalar flux, below
//! it the two-stream's overestimate of what absorbing hair returns. Less in thin hair. Measured against the
//! path tracer in the README's accuracy section.

use glam::Vec3;
use rayon::prelude::*;
use std::f32::consts::{FRAC_PI_2, PI};

use super::series;
use super::tables::{TableDims, lerp_theta, lerp_theta_phi};
use crate::fiber::cross_section::N_LOBES;
use crate::strands::groom::SplitMix64;

/// Depths of hair behind a lit fibre (fibres crossed along the light) the intercept is baked at: 0.25 · 2^d,
/// d = 0 … 8, looked up log-linearly between them and clamped at the ends. The deepest, 64 fibres, stands for
/// deep hair: the walks stop there, so that near-lossless fibres' walks end.
pub const INTERCEPT_DEPTHS: [f32; 9] = [0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0];
/// Walks per θ node (all depths and channels share them): about 2 % noise on Q.
const WALKS: usize = 4096;
/// Bins over the full circle of turn angles φ the walk draws from.
const TURN_BINS: usize = 256;
/// A walk carrying less than this (largest channel) is kept with probability ½ and doubled (Russian roulette).
const ROULETTE: f32 = 0.05;
/// Midpoint nodes over f_back's lobe (±[`FORM_SPAN`] standard deviations) in [`backscatter_form_energy`].
const FORM_NODES: usize = 16;
/// Half-width of that integral in standard deviations.
const FORM_SPAN: f32 = 5.0;

/// Q(M)/R_∞ per depth of [`INTERCEPT_DEPTHS`] (outer) and θ node (inner), RGB, for the fibre whose N_p are
/// `azimuthal` (θ the light's inclination). Symmetric in θ like N_p, so half is walked and mirrored.
pub fn bake_intercept(dims: &TableDims, azimuthal: &[Vec<Vec3>; N_LOBES]) -> Vec<Vec<Vec3>> {
    let rows: Vec<[Vec3; INTERCEPT_DEPTHS.len()]> = (dims.theta / 2..dims.theta)
        .into_par_iter()
        .map(|k| intercept_at(dims, azimuthal, dims.theta_at(k)))
        .collect();
    (0..INTERCEPT_DEPTHS.len())
        .map(|d| {
            (0..dims.theta)
                .map(|k| rows[k.max(dims.theta - 1 - k) - dims.theta / 2][d])
                .collect()
        })
        .collect()
}

/// The walks of [`bake_intercept`] at inclination `theta`: Q(M)/R_∞ per depth. Every θ (and every bake) draws
/// the same random numbers, so the table's noise is smooth in θ and a finer bake interpolates to the same values.
fn intercept_at(dims: &TableDims, azimuthal: &[Vec<Vec3>; N_LOBES], theta: f32) -> [Vec3; INTERCEPT_DEPTHS.len()] {
    let dphi = 2.0 * PI / TURN_BINS as f32;
    let density: Vec<Vec3> = (0..TURN_BINS)
        .map(|j| {
            let phi = (j as f32 + 0.5) * dphi;
            azimuthal
                .iter()
                .map(|n| lerp_theta_phi(dims, n, theta, phi))
                .sum::<Vec3>()
        })
        .collect();
    // Turns drawn from the channels' summed density, each channel's weight corrected by its own.
    let total: f32 = density.iter().map(|d| d.element_sum()).sum();
    let mut cdf = vec![0.0f32];
    for d in &density {
        cdf.push(cdf.last().unwrap() + d.element_sum() / total.max(1e-30));
    }
    let gain: Vec<Vec3> = density
        .iter()
        .map(|d| *d * total / d.element_sum().max(1e-30))
        .collect();
    let mut rng = SplitMix64::new(0x1a7e_5ca7);
    let deepest = INTERCEPT_DEPTHS[INTERCEPT_DEPTHS.len() - 1];
    let clear = INTERCEPT_DEPTHS.map(|m| (-m).exp());
    let mut q = [[0.0f32; 3]; INTERCEPT_DEPTHS.len()];
    for _ in 0..WALKS {
        let (mut z, mut heading, mut w) = (0.0f32, 0.0f32, [1.0f32; 3]);
        // The slabs the walk is still inside: those deeper than any depth it has reached.
        let mut first_alive = 0;
        loop {
            let dir = heading.cos();
            let next = z - (1.0 - rng.f32()).max(1e-12).ln() * dir;
            if dir < 0.0 {
                // ∫ e^{−z} dℓ over the segment's part in [0, M]: (e^{−max(next, 0)} − e^{−min(z, M)}) / |cos|.
                let (top, bottom) = ((-next.max(0.0)).exp(), (-z).exp());
                for (d, acc) in q.iter_mut().enumerate().skip(first_alive) {
                    let along = (top - bottom.max(clear[d])).max(0.0) / -dir;
                    for c in 0..3 {
                        acc[c] += w[c] * along;
                    }
                }
            }
            if next < 0.0 || next > deepest {
                break;
            }
            while INTERCEPT_DEPTHS[first_alive] < next {
                first_alive += 1;
            }
            z = next;
            let u = rng.f32();
            let j = cdf.partition_point(|&c| c < u).clamp(1, TURN_BINS) - 1;
            for c in 0..3 {
                w[c] *= gain[j][c] * dphi;
            }
            if w.iter().fold(0.0f32, |a, &b| a.max(b)) < ROULETTE {
                if rng.f32() < 0.5 {
                    break;
                }
                w = w.map(|x| 2.0 * x);
            }
            heading += (j as f32 + rng.f32()) * dphi - PI;
        }
    }
    // The two-stream R_∞ of the same turn density: forward for |φ| > π/2.
    let (mut af, mut ab) = (Vec3::ZERO, Vec3::ZERO);
    for (j, d) in density.iter().enumerate() {
        if ((j as f32 + 0.5) * dphi).cos() < 0.0 {
            af += *d * dphi;
        } else {
            ab += *d * dphi;
        }
    }
    let r_inf = Vec3::from_array(std::array::from_fn(|c| {
        let (f, b) = (af[c] as f64, ab[c] as f64);
        if f > 0.0 {
            (series::medium_all_orders(f, b) / f) as f32
        } else {
            0.0
        }
    }));
    std::array::from_fn(|d| {
        let lit = -(-INTERCEPT_DEPTHS[d]).exp_m1();
        let qd = Vec3::from_array(q[d]) / (WALKS as f32 * lit);
        Vec3::from_array(std::array::from_fn(|c| {
            if r_inf[c] > 1e-6 { qd[c] / r_inf[c] } else { 0.0 }
        }))
    })
}

/// Q(M)/R_∞ at the light's inclination `theta` with `behind` fibres of hair behind the fibre along the light
/// (∞ or anything past the deepest baked depth: deep hair); log-linear in M between the baked depths.
pub fn intercept(dims: &TableDims, table: &[Vec<Vec3>], theta: f32, behind: f32) -> Vec3 {
    let last = (INTERCEPT_DEPTHS.len() - 1) as f32;
    let x = (behind / INTERCEPT_DEPTHS[0]).max(1.0).log2().min(last);
    let d = (x.floor() as usize).min(INTERCEPT_DEPTHS.len() - 2);
    lerp_theta(dims, &table[d], theta).lerp(lerp_theta(dims, &table[d + 1], theta), x - d as f32)
}

/// ½∫ g(θ_h − Δ, v) cos²θ_i / cos²θ_d dθ_i over θ_i ∈ [−π/2, π/2] at the view's `theta_o` (radians, v in
/// radians²): the energy f_back's form (1 + cos φ)/(4π) g / cos²θ_d delivers per unit of A_b under uniform light,
/// which the clipping at ±90° and the cos²θ_i/cos²θ_d take below 1 (0.76 at β 0.3). With θ_h = (θ_i + θ_o)/2
/// it is ∫ g(θ_h − Δ) cos²(2θ_h − θ_o)/cos²(θ_o − θ_h) dθ_h, by the midpoint rule over the lobe.
pub fn backscatter_form_energy(theta_o: f32, delta: f32, variance: f32) -> f32 {
    let sd = variance.sqrt();
    let lo = (delta - FORM_SPAN * sd).max(0.5 * (theta_o - FRAC_PI_2));
    let hi = (delta + FORM_SPAN * sd).min(0.5 * (theta_o + FRAC_PI_2));
    if hi <= lo {
        return 0.0;
    }
    let h = (hi - lo) / FORM_NODES as f32;
    (0..FORM_NODES)
        .map(|k| {
            let th = lo + (k as f32 + 0.5) * h;
            crate::fiber::marschner::gaussian(th - delta, variance) * (2.0 * th - theta_o).cos().powi(2)
                / (theta_o - th).cos().powi(2)
        })
        .sum::<f32>()
        * h
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dual::bake_tables;
    use crate::fiber::{Absorption, ChiangLobes, FiberModel, FiberParams};

    fn tables(sigma_a: f32) -> crate::dual::DualTables {
        let params = FiberParams {
            model: FiberModel::Chiang(ChiangLobes::default()),
            absorption: Absorption::SigmaA(Vec3::splat(sigma_a)),
            ..FiberParams::default()
        };
        bake_tables(
            &params,
            TableDims {
                theta: 16,
                phi: 32,
                h: 16,
            },
        )
    }

    /// A fibre in deep hair intercepts the returning scalar flux, more than the planar flux R_∞ (up to 2× for
    /// an isotropic return), and the more so the lighter the fibre (its backscatter takes many events, which
    /// spread the light's directions). An absorbing fibre gets less than R_∞: the two-stream overestimates what
    /// such hair returns (`tests/two_stream.rs`). A lit fibre in thin hair gets less, since less hair sends light back.
    #[test]
    fn deep_hair_returns_more_to_a_fibre_than_the_planar_flux_thin_hair_less() {
        let theta = 20f32.to_radians();
        let deep = |sigma_a: f32| {
            let t = tables(sigma_a);
            intercept(&t.dims, &t.intercept, theta, f32::INFINITY).x
        };
        let (white, blond, brown) = (deep(0.02), deep(0.15), deep(0.6));
        assert!(white > 1.3 && white < 2.0, "near-white: {white}");
        assert!(white > blond && blond > brown, "{white} {blond} {brown}");
        assert!(brown > 0.7 && brown < 1.1, "brown: {brown}");
        let t = tables(0.02);
        let at = |m: f32| intercept(&t.dims, &t.intercept, theta, m).x;
        assert!(
            at(0.25) < at(2.0) && at(2.0) < at(64.0),
            "{} {} {}",
            at(0.25),
            at(2.0),
            at(64.0)
        );
        assert_eq!(at(64.0), at(f32::INFINITY));
        assert_eq!(at(0.0), at(0.25));
    }

    /// The form's energy by its 16-node rule against a fine midpoint rule over θ_i, for lobes from a spike to a
    /// radian wide: within 0.5 % up to θ_o 1.2, 2 % at 1.55 (89°), where cos²θ_i/cos²θ_d rises from 0 to 2
    /// within 0.03 rad of the clip at θ_i = −90°, narrower than the nodes. 1 for a narrow lobe seen square on.
    #[test]
    fn form_energy_matches_a_fine_quadrature() {
        let fine = |theta_o: f32, delta: f32, v: f32| {
            let n = 200_000;
            let h = PI / n as f32;
            (0..n)
                .map(|k| {
                    let ti = -FRAC_PI_2 + (k as f32 + 0.5) * h;
                    let (th, td) = (0.5 * (ti + theta_o), 0.5 * (theta_o - ti));
                    (crate::fiber::marschner::gaussian(th - delta, v) * (ti.cos() / td.cos()).powi(2)) as f64
                })
                .sum::<f64>() as f32
                * h
                * 0.5
        };
        let cases = [
            (0.0, 0.0, 1e-6, 0.005),
            (0.3, -0.05, 0.02, 0.005),
            (1.2, 0.1, 0.3, 0.005),
            (-0.8, 0.2, 1.0, 0.005),
            (1.55, 0.0, 0.01, 0.02),
        ];
        for (theta_o, delta, v, tol) in cases {
            let (e, f) = (backscatter_form_energy(theta_o, delta, v), fine(theta_o, delta, v));
            assert!(
                (e - f).abs() < tol * f + 1e-4,
                "θ_o {theta_o}, Δ {delta}, v {v}: {e} vs {f}"
            );
        }
        assert!((backscatter_form_energy(0.0, 0.0, 1e-4) - 1.0).abs() < 1e-3);
    }
}
