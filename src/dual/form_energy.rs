//! The energy of f_back's longitudinal form, E(θ_o, Δ, v): the integral f_back's derived form is divided by
//! (`dual::shading`), read from a small table that the CPU and the GPU share.
//!
//! ```text
//! E(θ_o, Δ, v) = ½ ∫ g(θ_h − Δ, v) cos²θ_i / cos²θ_d dθ_i  over θ_i ∈ [−π/2, π/2]
//!              = ∫ g(θ_h − Δ, v) cos²(2θ_h − θ_o) / cos²(θ_o − θ_h) dθ_h,   θ_h = (θ_i + θ_o)/2
//! ```
//!
//! It depends on the fibre only through Δ = Δ_b and v = σ_b² (+ σ_f²), so one table serves every look. A
//! 16-node rule per channel, light and fragment made f_back the costliest part of the straight-ray frame
//! (README, frame cost). For |θ_o| ≤ [`VIEW_LIMIT`] E is smooth and the table, trilinear in (θ_o, Δ, u) with
//! u = σ/(σ + [`WIDTH_SCALE`]) (σ from 0 to ∞ on [0, 1]), holds it to [`TABLE_TOLERANCE`]; nearer grazing views
//! the clip at θ_i = −90° meets the 1/cos²θ_d of the form within a few hundredths of a radian, steeper than any
//! small grid, so those (few) fibres keep the rule.

use std::f32::consts::FRAC_PI_2;
use std::sync::LazyLock;

use super::tables::MAX_BACKSCATTER_SHIFT;
use crate::fiber::marschner::gaussian;

/// The table covers views |θ_o| ≤ this (radians, 69°); beyond it [`form_energy`] takes the rule.
pub const VIEW_LIMIT: f32 = 1.2;
/// Nodes over θ_o ∈ ±[`VIEW_LIMIT`].
pub const VIEW_NODES: usize = 49;
/// Nodes over Δ ∈ ±[`MAX_BACKSCATTER_SHIFT`] (where the tables clamp Δ_b).
pub const SHIFT_NODES: usize = 25;
/// Nodes over u = σ/(σ + [`WIDTH_SCALE`]) ∈ [0, 1].
pub const WIDTH_NODES: usize = 33;
/// The lobe's standard deviation (radians) at the middle of the width axis.
pub const WIDTH_SCALE: f32 = 0.25;
/// The table against the integral where E ≥ 0.3 (`table_matches_the_integral`): relative error at most this.
pub const TABLE_TOLERANCE: f32 = 0.02;
/// Midpoint nodes of the rule beyond the table (and in `shaders/hair/dual_scattering.wgsl`).
pub const RULE_NODES: usize = 16;
/// Midpoint nodes the table is baked with.
const BAKE_NODES: usize = 256;
/// Half-width of the rule in the lobe's standard deviations.
pub const RULE_SPAN: f32 = 5.0;

/// E by the midpoint rule on `nodes` nodes over the lobe (±[`RULE_SPAN`] σ), clipped to θ_i ∈ [−π/2, π/2]
/// (`theta_o`, `delta` in radians, `variance` in radians²): the energy f_back's form (1 + cos φ)/(4π) g / cos²θ_d
/// delivers per unit of A_b under uniform light, which the clipping and the cos²θ_i/cos²θ_d take below 1
/// (0.76 at β 0.3). A spike (v = 0) gives the integrand at θ_h = Δ.
pub fn form_energy_rule(theta_o: f32, delta: f32, variance: f32, nodes: usize) -> f32 {
    let sd = variance.max(0.0).sqrt();
    let (clip_lo, clip_hi) = (0.5 * (theta_o - FRAC_PI_2), 0.5 * (theta_o + FRAC_PI_2));
    if sd == 0.0 {
        return if (clip_lo..clip_hi).contains(&delta) {
            ((2.0 * delta - theta_o).cos() / (theta_o - delta).cos()).powi(2)
        } else {
            0.0
        };
    }
    let lo = (delta - RULE_SPAN * sd).max(clip_lo);
    let hi = (delta + RULE_SPAN * sd).min(clip_hi);
    if hi <= lo {
        return 0.0;
    }
    let h = (hi - lo) / nodes as f32;
    (0..nodes)
        .map(|k| {
            let th = lo + (k as f32 + 0.5) * h;
            gaussian(th - delta, variance) * (2.0 * th - theta_o).cos().powi(2) / (theta_o - th).cos().powi(2)
        })
        .sum::<f32>()
        * h
}

/// E as the shading reads it: the table for |θ_o| ≤ [`VIEW_LIMIT`], the [`RULE_NODES`]-node rule beyond.
/// Twin: `form_energy` in `shaders/hair/dual_scattering.wgsl`.
pub fn form_energy(theta_o: f32, delta: f32, variance: f32) -> f32 {
    if theta_o.abs() <= VIEW_LIMIT {
        FORM_ENERGY.at(theta_o, delta, variance)
    } else {
        form_energy_rule(theta_o, delta, variance, RULE_NODES)
    }
}

/// E on the (θ_o, Δ, u) grid, index `(view · SHIFT_NODES + shift) · WIDTH_NODES + width`.
pub struct FormEnergy {
    values: Vec<f32>,
}

/// The one table (baked on first use: 40K integrals, about 10 ms).
pub static FORM_ENERGY: LazyLock<FormEnergy> = LazyLock::new(FormEnergy::bake);

/// The grid coordinate of `x` on `nodes` nodes spanning ±`half`, clamped to the grid: (lower node, fraction).
fn grid(x: f32, half: f32, nodes: usize) -> (usize, f32) {
    let f = (0.5 * (x / half + 1.0)).clamp(0.0, 1.0) * (nodes - 1) as f32;
    let k = (f.floor() as usize).min(nodes - 2);
    (k, f - k as f32)
}

/// The value at node `k` of `nodes` spanning ±`half`.
fn node_at(k: usize, half: f32, nodes: usize) -> f32 {
    half * (2.0 * k as f32 / (nodes - 1) as f32 - 1.0)
}

/// The width axis's coordinate of a lobe of standard deviation `sd`: u = σ/(σ + [`WIDTH_SCALE`]) on [0, 1], read
/// by [`grid`] as 2u − 1 on ±1.
fn width_coordinate(sd: f32) -> f32 {
    2.0 * sd / (sd + WIDTH_SCALE) - 1.0
}

impl FormEnergy {
    fn bake() -> Self {
        let mut values = Vec::with_capacity(VIEW_NODES * SHIFT_NODES * WIDTH_NODES);
        for i in 0..VIEW_NODES {
            for j in 0..SHIFT_NODES {
                for k in 0..WIDTH_NODES {
                    let u = k as f32 / (WIDTH_NODES - 1) as f32;
                    values.push(if k + 1 == WIDTH_NODES {
                        0.0 // σ = ∞: the lobe has spread over all θ
                    } else {
                        let sd = WIDTH_SCALE * u / (1.0 - u);
                        form_energy_rule(
                            node_at(i, VIEW_LIMIT, VIEW_NODES),
                            node_at(j, MAX_BACKSCATTER_SHIFT, SHIFT_NODES),
                            sd * sd,
                            BAKE_NODES,
                        )
                    });
                }
            }
        }
        Self { values }
    }

    /// E at node (view, shift, width).
    fn node(&self, view: usize, shift: usize, width: usize) -> f32 {
        self.values[(view * SHIFT_NODES + shift) * WIDTH_NODES + width]
    }

    /// E at the view's `theta_o` for a lobe at `delta` of `variance` (radians, radians²), trilinear between nodes
    /// (coordinates clamped to the table): width first, then view, then shift, as the shader does.
    pub fn at(&self, theta_o: f32, delta: f32, variance: f32) -> f32 {
        let (i, fi) = grid(theta_o, VIEW_LIMIT, VIEW_NODES);
        let (j, fj) = grid(delta, MAX_BACKSCATTER_SHIFT, SHIFT_NODES);
        let (k, fk) = grid(width_coordinate(variance.max(0.0).sqrt()), 1.0, WIDTH_NODES);
        let plane = |j: usize| {
            let [a, b, c, d] = self.corners(i, j, k);
            let (lo, hi) = (a + (b - a) * fk, c + (d - c) * fk);
            lo + (hi - lo) * fi
        };
        let (p0, p1) = (plane(j), plane(j + 1));
        p0 + (p1 - p0) * fj
    }

    /// The four values around cell (view, shift, width) in the view and width directions: E at (i, k), (i, k + 1),
    /// (i + 1, k), (i + 1, k + 1), the vec4 the GPU reads per cell.
    fn corners(&self, i: usize, j: usize, k: usize) -> [f32; 4] {
        [
            self.node(i, j, k),
            self.node(i, j, k + 1),
            self.node(i + 1, j, k),
            self.node(i + 1, j, k + 1),
        ]
    }

    /// Every cell's [`FormEnergy::corners`], index `(view · SHIFT_NODES + shift) · (WIDTH_NODES − 1) + width`
    /// (view < VIEW_NODES − 1, width < WIDTH_NODES − 1): the block `render::luts::pack_tables` uploads.
    pub fn cells(&self) -> Vec<[f32; 4]> {
        let mut out = Vec::with_capacity(FORM_CELLS);
        for i in 0..VIEW_NODES - 1 {
            for j in 0..SHIFT_NODES {
                for k in 0..WIDTH_NODES - 1 {
                    out.push(self.corners(i, j, k));
                }
            }
        }
        out
    }
}

/// The number of [`FormEnergy::cells`].
pub const FORM_CELLS: usize = (VIEW_NODES - 1) * SHIFT_NODES * (WIDTH_NODES - 1);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::strands::groom::SplitMix64;
    use std::f32::consts::PI;

    /// The rule against a fine midpoint rule over θ_i, for lobes from a spike to a radian wide: the shading's 16
    /// nodes within 0.5 % up to θ_o 1.2, 2 % at 1.55 (89°), where cos²θ_i/cos²θ_d rises from 0 to 2 within 0.03
    /// rad of the clip at θ_i = −90°, narrower than the nodes. 1 for a narrow lobe seen square on.
    #[test]
    fn rule_matches_a_fine_quadrature() {
        let fine = |theta_o: f32, delta: f32, v: f32| {
            let n = 200_000;
            let h = PI / n as f32;
            (0..n)
                .map(|k| {
                    let ti = -FRAC_PI_2 + (k as f32 + 0.5) * h;
                    let (th, td) = (0.5 * (ti + theta_o), 0.5 * (theta_o - ti));
                    (gaussian(th - delta, v) * (ti.cos() / td.cos()).powi(2)) as f64
                })
                .sum::<f64>() as f32
                * h
                * 0.5
        };
        for (theta_o, delta, v, tol) in [
            (0.0, 0.0, 1e-6, 0.005),
            (0.3, -0.05, 0.02, 0.005),
            (1.2, 0.1, 0.3, 0.005),
            (-0.8, 0.2, 1.0, 0.005),
            (1.55, 0.0, 0.01, 0.02),
        ] {
            for nodes in [RULE_NODES, BAKE_NODES] {
                let (e, f) = (form_energy_rule(theta_o, delta, v, nodes), fine(theta_o, delta, v));
                assert!(
                    (e - f).abs() < tol * f + 1e-4,
                    "{nodes} nodes, θ_o {theta_o}, Δ {delta}, v {v}: {e} vs {f}"
                );
            }
        }
        assert!((form_energy_rule(0.0, 0.0, 1e-4, RULE_NODES) - 1.0).abs() < 1e-3);
        assert!(
            (form_energy_rule(0.0, 0.0, 0.0, RULE_NODES) - 1.0).abs() < 1e-6,
            "a spike seen square on"
        );
    }

    /// The table against the fine rule at 100 000 random views within its range, shifts and widths (σ from 0.001
    /// to 3 rad): within [`TABLE_TOLERANCE`] wherever E ≥ 0.3 (1.7 % measured), and within 0.03 absolute below
    /// (0.027 measured; there the narrow lobe's E falls to 0 at the clip, and the light it needs is grazing).
    #[test]
    fn table_matches_the_integral() {
        let mut rng = SplitMix64::new(7);
        let (mut relative, mut absolute) = (0.0f32, 0.0f32);
        for _ in 0..100_000 {
            let theta_o = (rng.f32() * 2.0 - 1.0) * VIEW_LIMIT;
            let delta = (rng.f32() * 2.0 - 1.0) * MAX_BACKSCATTER_SHIFT;
            let v = 10f32.powf(-3.0 + 3.5 * rng.f32()).powi(2);
            let (table, exact) = (
                form_energy(theta_o, delta, v),
                form_energy_rule(theta_o, delta, v, BAKE_NODES),
            );
            if exact >= 0.3 {
                relative = relative.max((table - exact).abs() / exact);
            } else {
                absolute = absolute.max((table - exact).abs());
            }
        }
        assert!(relative <= TABLE_TOLERANCE, "worst relative error {relative}");
        assert!(absolute <= 0.03, "worst absolute error {absolute}");
    }

    /// Beyond the table's views the shading's E is the rule's, and at the edge the two agree.
    #[test]
    fn grazing_views_take_the_rule() {
        assert_eq!(
            form_energy(1.3, 0.05, 0.04),
            form_energy_rule(1.3, 0.05, 0.04, RULE_NODES)
        );
        let (table, rule) = (
            FORM_ENERGY.at(VIEW_LIMIT, 0.05, 0.04),
            form_energy_rule(VIEW_LIMIT, 0.05, 0.04, RULE_NODES),
        );
        assert!((table - rule).abs() < 0.01 * rule, "{table} vs {rule}");
        assert_eq!(FORM_ENERGY.cells().len(), FORM_CELLS);
    }
}
