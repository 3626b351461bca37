//! How far forward light turns about the fibres it crosses: one crossing's deflection density w_1(δ) and the
//! arrival density w°_k(δ) of light that crossed k fibres, its k-fold circular convolution (the deflections
//! about locally parallel tangents add). The cone's quadrature weights ([`crate::dual::neighbours`]); baked
//! into [`DualTables`] at [`crate::dual::bake_tables`].

use glam::Vec3;
use std::f32::consts::{FRAC_PI_2, PI};

use super::tables::{DualTables, lerp_theta, lerp_theta_phi};
use crate::fiber::cross_section::N_LOBES;

/// Points of the midpoint rule for the mean of the forward deflection density.
const DEFLECTION_NODES: usize = 32;

/// The `k`-th of `n` midpoints on |δ| < π/2, radians (symmetric about 0).
pub fn midpoint_deflection(k: usize, n: usize) -> f32 {
    ((k as f32 + 0.5) / n as f32 - 0.5) * PI
}

/// Σ_p N_p(θ, π + δ), summed over channels: how much forward light a fibre sends at deflection δ.
fn forward_density(t: &DualTables, theta: f32, delta: f32) -> f32 {
    (0..N_LOBES)
        .map(|p| lerp_theta_phi(&t.dims, &t.azimuthal[p], theta, PI + delta).element_sum())
        .sum()
}

/// The forward deflection density's mean on |δ| < π/2 at each θ node of the tables (midpoint rule,
/// [`DEFLECTION_NODES`] points; [`DualTables::forward_density_mean`]). The density is linear in θ between
/// nodes, so its mean at any θ is the same interpolation of these.
pub(super) fn forward_density_means(t: &DualTables) -> Vec<Vec3> {
    (0..t.dims.theta)
        .map(|k| {
            let theta = t.dims.theta_at(k);
            let nodes = (0..DEFLECTION_NODES).map(|j| midpoint_deflection(j, DEFLECTION_NODES));
            Vec3::splat(nodes.map(|d| forward_density(t, theta, d)).sum::<f32>() / DEFLECTION_NODES as f32)
        })
        .collect()
}

/// w_1(δ): one crossing's forward deflection density at light inclination `theta`, over its mean on |δ| < π/2
/// (so a uniform δ weighted by it samples the density). 0 where the fibre sends nothing forward.
pub fn deflection_weight(t: &DualTables, theta: f32, delta: f32) -> f32 {
    let mean = lerp_theta(&t.dims, &t.forward_density_mean, theta).x;
    if mean > 0.0 {
        forward_density(t, theta, delta) / mean
    } else {
        0.0
    }
}

/// Crossings up to which [`DualTables::arrival_spread`] holds w°_k; more count as this many (by then a blond
/// Chiang fibre's w°_k is within 5 % of uniform: `arrival_spread_is_the_convolution_power_of_one_crossing`).
pub const SPREAD_CROSSINGS: usize = 32;
/// Harmonics of the forward deflection density kept for its convolution powers.
const SPREAD_HARMONICS: usize = 64;
/// Midpoints on |δ| < π/2 for the harmonics' quadrature.
const SPREAD_NODES: usize = 256;

/// w°_k(δ) for k = 2 … [`SPREAD_CROSSINGS`] on the tables' (θ, φ) grid with φ read as |δ| ∈ [0, π]
/// ([`DualTables::arrival_spread`]). Forward light that crossed k fibres was deflected at each, and the
/// deflections about locally parallel tangents add, so its arrival azimuth is the sum of k draws of one
/// crossing's forward density p(δ) (normalised on |δ| < π/2): the k-fold circular convolution, whose cosine
/// coefficients are c_m^k with c_m = ∫ p(δ) cos mδ dδ. So p_k(δ) = (1/2π)(1 + 2 Σ_m c_m^k cos mδ), and
/// w°_k = 2π p_k has unit mean over the whole circle.
pub(super) fn arrival_spreads(t: &DualTables) -> Vec<Vec<Vec3>> {
    let nodes: Vec<f32> = (0..SPREAD_NODES)
        .map(|j| midpoint_deflection(j, SPREAD_NODES))
        .collect();
    let harmonics_at = |delta: f32| -> Vec<f32> { (1..=SPREAD_HARMONICS).map(|m| (m as f32 * delta).cos()).collect() };
    let node_cosines: Vec<Vec<f32>> = nodes.iter().map(|&d| harmonics_at(d)).collect();
    let grid_cosines: Vec<Vec<f32>> = (0..t.dims.phi).map(|j| harmonics_at(t.dims.phi_at(j))).collect();
    let mut arrivals: Vec<Vec<Vec3>> = (2..=SPREAD_CROSSINGS)
        .map(|_| Vec::with_capacity(t.dims.theta * t.dims.phi))
        .collect();
    for node in 0..t.dims.theta {
        let theta = t.dims.theta_at(node);
        let density: Vec<f32> = nodes.iter().map(|&d| forward_density(t, theta, d)).collect();
        let total: f32 = density.iter().sum();
        let first: Vec<f32> = (0..SPREAD_HARMONICS)
            .map(|m| {
                let moment = node_cosines
                    .iter()
                    .zip(&density)
                    .map(|(cos, p)| p * cos[m])
                    .sum::<f32>();
                if total > 0.0 { moment / total } else { 0.0 }
            })
            .collect();
        let mut power = first.clone();
        for arrival in arrivals.iter_mut() {
            power.iter_mut().zip(&first).for_each(|(c, c1)| *c *= c1);
            arrival.extend(grid_cosines.iter().map(|cos| {
                let density = 1.0 + 2.0 * power.iter().zip(cos).map(|(c, x)| c * x).sum::<f32>();
                Vec3::splat(density.max(0.0))
            }));
        }
    }
    arrivals
}

/// w°_k(δ) at `crossings` = k (≥ 1, fractional counts interpolated between whole ones, more than
/// [`SPREAD_CROSSINGS`] held there), δ anywhere on the circle: the arrival azimuth density over the whole circle
/// (mean 1 there) of forward light that crossed k fibres ([`arrival_spreads`]). One crossing's light arrives
/// from the light's side only (2 w_1 there, [`deflection_weight`]; 0 beyond ±π/2); after many it arrives from
/// every azimuth, about half of it from the far side.
pub fn arrival_weight(t: &DualTables, theta: f32, delta: f32, crossings: f32) -> f32 {
    let delta = crate::fiber::frame::wrap_angle(delta).abs();
    between_crossings(crossings, |k| match k {
        1 if delta < FRAC_PI_2 => 2.0 * deflection_weight(t, theta, delta),
        1 => 0.0,
        _ => lerp_theta_phi(&t.dims, &t.arrival_spread[k - 2], theta, delta).x,
    })
}

/// A table of whole crossing counts `at(k)` (k = 1 … [`SPREAD_CROSSINGS`]) read at a fractional count:
/// linear between whole ones, at least one, held at the last.
fn between_crossings(crossings: f32, at: impl Fn(usize) -> f32) -> f32 {
    let c = crossings.clamp(1.0, SPREAD_CROSSINGS as f32);
    let k = (c.floor() as usize).min(SPREAD_CROSSINGS - 1);
    let f = c - k as f32;
    at(k) * (1.0 - f) + at(k + 1) * f
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dual::neighbours::{CONE_DEFLECTIONS, deflection};
    use crate::dual::{TableDims, bake_tables};
    use crate::fiber::FiberParams;

    /// The tables of a light, low-absorbing fibre (eumelanin 0.05), whose forward light is a narrow TT lobe.
    fn light_fibre_tables() -> DualTables {
        let params = FiberParams {
            absorption: crate::fiber::Absorption::Melanin {
                eumelanin: 0.05,
                pheomelanin: 0.0,
            },
            ..FiberParams::default()
        };
        bake_tables(&params, TableDims::default())
    }

    /// w(δ) has unit mean over the forward half circle (it reweights a uniform δ into the fibre's density)
    /// and peaks straight on for a light, low-absorbing fibre, whose forward light is TT.
    #[test]
    fn deflection_weight_is_a_normalised_forward_density() {
        let t = light_fibre_tables();
        let n = 2000;
        for theta in [0.0, 0.5, 1.2] {
            let mean = (0..n)
                .map(|j| deflection_weight(&t, theta, midpoint_deflection(j, n)))
                .sum::<f32>()
                / n as f32;
            assert!((mean - 1.0).abs() < 0.01, "mean of w at θ = {theta}: {mean}");
        }
        assert!(deflection_weight(&t, 0.2, 0.0) > 1.5 * deflection_weight(&t, 0.2, 1.4));
        for k in 0..CONE_DEFLECTIONS / 2 {
            let (a, b) = (deflection(k), deflection(CONE_DEFLECTIONS - 1 - k));
            assert_eq!(a, -b, "the quadrature is symmetric");
            assert!(
                (deflection_weight(&t, 0.2, a) - deflection_weight(&t, 0.2, b)).abs() < 1e-5,
                "w(δ) = w(−δ) at δ = {a}"
            );
        }
    }

    /// w°_k is one crossing's forward density convolved with itself k times: w°_2 against the convolution done
    /// by quadrature on the circle (each draw restricted to |δ| < π/2), unit mean over the circle for every k,
    /// whole k at whole crossings and in between at fractional ones, flattening as k grows (the light of dense
    /// hair arrives from every azimuth: N^G's uniform spread).
    #[test]
    fn arrival_spread_is_the_convolution_power_of_one_crossing() {
        let t = light_fibre_tables();
        let theta = 0.3;
        let w = |delta: f32, crossings: f32| arrival_weight(&t, theta, delta, crossings);
        let n = 720;
        // δ_j = 2πj/n wrapped to (−π, π], so that δ_i − δ_j is δ_{(i − j) mod n}.
        let grid: Vec<f32> = (0..n)
            .map(|j| crate::fiber::frame::wrap_angle(2.0 * PI * j as f32 / n as f32))
            .collect();
        let one: Vec<f32> = grid.iter().map(|&d| w(d, 1.0)).collect();
        let two: Vec<f32> = (0..n)
            .map(|i| (0..n).map(|j| one[j] * one[(i + n - j) % n]).sum::<f32>())
            .collect();
        let mean = two.iter().sum::<f32>() / n as f32;
        for i in (0..n).step_by(40) {
            let (want, got) = (two[i] / mean, w(grid[i], 2.0));
            assert!((got - want).abs() < 0.02, "w°_2({}) = {got}, convolved {want}", grid[i]);
        }
        let m = 2000;
        for k in [1.0, 2.0, 3.5, 6.0, SPREAD_CROSSINGS as f32] {
            let mean = (0..m).map(|j| w(2.0 * midpoint_deflection(j, m), k)).sum::<f32>() / m as f32;
            assert!((mean - 1.0).abs() < 0.01, "mean of w°_{k} over the circle: {mean}");
        }
        let peak: Vec<f32> = (1..=SPREAD_CROSSINGS)
            .map(|k| w(0.0, k as f32) / w(1.4, k as f32))
            .collect();
        assert!(peak.windows(2).all(|p| p[1] < p[0]), "flattens with k: {peak:?}");
        assert!(
            peak[0] > 1.5 && (peak[SPREAD_CROSSINGS - 1] - 1.0).abs() < 0.05,
            "{peak:?}"
        );
        let (a, b) = (w(0.4, 3.0), w(0.4, 4.0));
        assert!(
            (w(0.4, 3.25) - (0.75 * a + 0.25 * b)).abs() < 1e-6,
            "linear in the crossings between whole ones"
        );
        assert_eq!(w(0.4, 0.3), w(0.4, 1.0), "at least the one crossing");
        assert_eq!(w(0.4, 40.0), w(0.4, SPREAD_CROSSINGS as f32), "held beyond the table");
    }

    /// After one crossing the forward light arrives from the light's side only; after many about half of it
    /// comes from past ±π/2 (where a forward-half quadrature would fold it back onto the light's side).
    #[test]
    fn arrival_spread_keeps_the_light_deflected_past_the_forward_half() {
        let t = light_fibre_tables();
        let theta = 0.3;
        let m = 2000;
        let whole = |j: usize| 2.0 * midpoint_deflection(j, m);
        let far_share = |k: f32| {
            let far = (0..m)
                .filter(|&j| whole(j).abs() > FRAC_PI_2)
                .map(|j| arrival_weight(&t, theta, whole(j), k))
                .sum::<f32>();
            far / m as f32
        };
        assert_eq!(
            far_share(1.0),
            0.0,
            "one crossing's forward light comes from the light's side"
        );
        let shares: Vec<f32> = (1..=SPREAD_CROSSINGS).map(|k| far_share(k as f32)).collect();
        assert!(
            shares.windows(2).all(|s| s[1] >= s[0] - 1e-4),
            "grows with the crossings: {shares:?}"
        );
        assert!((shares[SPREAD_CROSSINGS - 1] - 0.5).abs() < 0.05, "{shares:?}");
        assert_eq!(
            arrival_weight(&t, theta, 2.5, 8.0),
            arrival_weight(&t, theta, -2.5, 8.0),
            "symmetric"
        );
    }
}
