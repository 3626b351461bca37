//! Backscattering in a layered model of the hair volume, exactly and in the paper's closed forms.
//!
//! Fibres 0 (the shaded one), 1, 2, … are stacked below the surface; light moving through a fibre goes on
//! (forward, a_f) or turns round (backward, a_b). A path that enters at fibre 0 and leaves upwards after an odd
//! number of backward events is backscattered light; the single event at fibre 0 is single scattering and is
//! excluded. Shifts and variances add along a path: shift = n_b α_b + n_f α_f, variance = n_b β_b² + n_f β_f².
//!
//! Sign of the α_b term, decided by the exact series: the 1+3-backscatter model gives
//! Δ_b = α_b (1 + 3y)/(1 + y) + … with y = a_b²/(1 − a_f²)², i.e. α_b (1 **+** 2a_b²/(1 − a_f²)²) to first order
//! in y. The printed (1 − …) that every implementation copies is a sign slip; [`shift_paper`] uses "+".

/// A_1 = a_b a_f² / (1 − a_f²): paths with one backward event (exact).
pub fn a1(af: f64, ab: f64) -> f64 {
    let x = af * af;
    ab * x / (1.0 - x)
}

/// A_3 = a_b³ a_f² / (1 − a_f²)³: paths with three backward events (exact).
pub fn a3(af: f64, ab: f64) -> f64 {
    let x = af * af;
    ab.powi(3) * x / (1.0 - x).powi(3)
}

/// A_5 = a_b⁵ a_f² (1 + a_f²) / (1 − a_f²)⁵: paths with five backward events (exact).
pub fn a5(af: f64, ab: f64) -> f64 {
    let x = af * af;
    ab.powi(5) * x * (1.0 + x) / (1.0 - x).powi(5)
}

/// All orders: R = [(1 + a_b² − a_f²) − √D]/(2a_b) − a_b, D = (1−a_f−a_b)(1−a_f+a_b)(1+a_f−a_b)(1+a_f+a_b),
/// the reflectance of a semi-infinite stack less its top fibre's own backscatter. D is clamped at 0 where
/// a_f + a_b > 1 (no physical fibre; the series diverges there).
pub fn all_orders(af: f64, ab: f64) -> f64 {
    if ab <= 0.0 {
        return 0.0;
    }
    let d = ((1.0 - af - ab) * (1.0 - af + ab) * (1.0 + af - ab) * (1.0 + af + ab)).max(0.0);
    (1.0 + ab * ab - af * af - d.sqrt()) / (2.0 * ab) - ab
}

/// Backscatter of a random hair volume over all orders, as the default shading uses it: A_b = a_f R with
/// R = [(1 − a_f) − κ] / a_b, κ = √((1 − a_f)² − a_b²).
///
/// Derivation. In a random volume a ray meets fibres at random, so in units of fibres crossed (depth μ) the
/// downward and upward fluxes D, U obey the two-stream equations dD/dμ = −(1 − a_f)D + a_b U,
/// −dU/dμ = −(1 − a_f)U + a_b D: each crossing is an event that goes on (a_f), turns round (a_b) or is absorbed.
/// With D(0) = 1 and U bounded, U(0) = R as above (U ∝ e^{−κμ}), the volume's reflectance over all orders.
/// Unlike the layered stack of [`all_orders`] it lets light reach the fibres behind the shaded one through
/// the gaps beside it instead of only through it, which is what the path tracer shows at lit points
/// (dark hair: R ≈ a_b/2 against the stack's a_f a_b). The returned light then passes the shaded fibre
/// towards the light's side, forward for it: the factor a_f. Lossless (a_f + a_b = 1): κ = 0, R = 1, A_b = a_f.
pub fn medium_all_orders(af: f64, ab: f64) -> f64 {
    if ab <= 0.0 {
        return 0.0;
    }
    let (c, kappa) = two_stream(af, ab);
    (af * (c - kappa) / ab).clamp(0.0, 1.0)
}

/// The two-stream volume's loss per fibre crossed c = 1 − a_f and its decay rate κ = √(c² − a_b²) (D, U ∝ e^{−κμ}),
/// shared by [`medium_all_orders`] and [`medium_forward`]; κ clamped at 0 where a_f + a_b > 1.
fn two_stream(af: f64, ab: f64) -> (f64, f64) {
    let c = (1.0 - af).max(0.0);
    (c, (c * c - ab * ab).max(0.0).sqrt())
}

/// Forward transmittance per fibre crossed over all orders, in the random hair volume of [`medium_all_orders`]:
/// a′_f = 1 − κ, κ = √((1 − a_f)² − a_b²).
///
/// Derivation. In that volume's two-stream equations the light entering at the top (D(0) = 1, U bounded) goes
/// on away from the light as D(μ) = e^{−κμ} at μ fibres deep: it counts the paths that turned round an even
/// number of times, not only those that went forward at every fibre (the paper's T_f = Π a_f, which is
/// e^{−(1 − a_f)μ} in the same volume). The volume's crossings are Poisson, E[x^N] = e^{−μ(1 − x)}, so a factor
/// x per crossing reproduces D(μ) exactly for x = 1 − κ; used per crossing it keeps the deep opacity maps'
/// binomial count and the traced count of [`crate::dual::ShadowPath`] as they are. With a_b = 0 it is a_f
/// (the paper's T_f); lossless (a_f + a_b = 1) it is 1, the flux a conservative volume keeps at every depth.
pub fn medium_forward(af: f64, ab: f64) -> f64 {
    1.0 - two_stream(af, ab).1
}

/// Δ_b of the 1+3-backscatter model, exactly: Σ_paths w·shift / (A_1 + A_3), in the units of α.
pub fn shift_exact(af: f64, ab: f64, alpha_f: f64, alpha_b: f64) -> f64 {
    let x = af * af;
    let (s1_b, s3_b) = (ab * x / (1.0 - x), 3.0 * ab.powi(3) * x / (1.0 - x).powi(3));
    let s1_f = 2.0 * ab * x / (1.0 - x).powi(2);
    let s3_f = 2.0 * ab.powi(3) * x * (1.0 + 2.0 * x) / (1.0 - x).powi(4);
    (alpha_b * (s1_b + s3_b) + alpha_f * (s1_f + s3_f)) / (a1(af, ab) + a3(af, ab))
}

/// The paper's Δ_b with the corrected denominators (docs/physics.md) and the sign of the α_b term fixed:
/// Δ_b ≈ α_b (1 + 2a_b²/(1−a_f²)²) + α_f (2(1−a_f²)² + 4a_f²a_b²)/(1−a_f²)³.
pub fn shift_paper(af: f64, ab: f64, alpha_f: f64, alpha_b: f64) -> f64 {
    let q = 1.0 - af * af;
    alpha_b * (1.0 + 2.0 * ab * ab / (q * q)) + alpha_f * (2.0 * q * q + 4.0 * af * af * ab * ab) / q.powi(3)
}

/// σ_b of the 1+3-backscatter model, exactly: Σ_paths w·√variance / (A_1 + A_3) (summed to convergence).
pub fn spread_exact(af: f64, ab: f64, beta_f2: f64, beta_b2: f64) -> f64 {
    let x = af * af;
    let (mut sum, mut xm) = (0.0, x);
    // m = number of forward pairs; one-back paths have m = i, three-back paths m = i + k with multiplicity m(m+1)/2.
    for m in 1..200_000u32 {
        let m_f = m as f64;
        let one = ab * xm * (beta_b2 + 2.0 * m_f * beta_f2).sqrt();
        let three = ab.powi(3) * xm * 0.5 * m_f * (m_f + 1.0) * (3.0 * beta_b2 + 2.0 * m_f * beta_f2).sqrt();
        sum += one + three;
        if (one + three) < 1e-17 * sum && m > 10 {
            break;
        }
        xm *= x;
    }
    sum / (a1(af, ab) + a3(af, ab))
}

/// The paper's σ_b (docs/physics.md, item 2): (1 + d_b a_f²)(a_b√(2β_f²+β_b²) + a_b³√(2β_f²+3β_b²)) /
/// (a_b + a_b³(2β_f + 3β_b)); its a_b → 0 limit where a_b vanishes.
pub fn spread_paper(af: f64, ab: f64, beta_f2: f64, beta_b2: f64, d_b: f64) -> f64 {
    let density = 1.0 + d_b * af * af;
    if ab < 1e-9 {
        return density * (2.0 * beta_f2 + beta_b2).sqrt();
    }
    let num = ab * (2.0 * beta_f2 + beta_b2).sqrt() + ab.powi(3) * (2.0 * beta_f2 + 3.0 * beta_b2).sqrt();
    let den = ab + ab.powi(3) * (2.0 * beta_f2.sqrt() + 3.0 * beta_b2.sqrt());
    density * num / den
}

/// Exact sums over the layered model by dynamic programming over events, split by number of backward events.
#[derive(Clone, Debug)]
pub struct LayeredSums {
    /// Σ w over escaping paths with n_b = 1, 3, 5, … (index (n_b − 1)/2); the lone top-fibre event excluded.
    pub attenuation: Vec<f64>,
    /// Σ w · n_f over the same paths.
    pub forward_events: Vec<f64>,
}

/// Sums every path of up to `max_events` events with at most `2·orders − 1` backward events.
pub fn layered_sums(af: f64, ab: f64, orders: usize, max_events: usize) -> LayeredSums {
    let nb = 2 * orders; // backward-event counts 0..2·orders−1
    let layers = max_events + 2;
    // state[dir][n_b][layer] = (Σ w, Σ w n_f) of paths about to meet `layer` moving down (0) or up (1).
    let zero = vec![vec![vec![(0.0f64, 0.0f64); layers]; nb]; 2];
    let mut state = zero.clone();
    state[0][0][0] = (1.0, 0.0);
    let mut out = LayeredSums {
        attenuation: vec![0.0; orders],
        forward_events: vec![0.0; orders],
    };
    for _ in 0..max_events {
        let mut next = zero.clone();
        for (dir, planes) in state.iter().enumerate() {
            for (b, row) in planes.iter().enumerate() {
                for (l, &(w, wf)) in row.iter().enumerate().take(layers - 1) {
                    if w == 0.0 {
                        continue;
                    }
                    // Forward: same direction, one more forward event.
                    let fwd = (af * w, af * (wf + w));
                    // Backward: reverse, one more backward event.
                    let back = (ab * w, ab * wf);
                    let (l_fwd, l_back) = if dir == 0 {
                        (Some(l + 1), l.checked_sub(1))
                    } else {
                        (l.checked_sub(1), Some(l + 1))
                    };
                    let mut deposit = |d: usize, b2: usize, target: Option<usize>, v: (f64, f64), from_top: bool| {
                        if b2 >= nb {
                            return;
                        }
                        match target {
                            Some(t) => {
                                let s = &mut next[d][b2][t];
                                s.0 += v.0;
                                s.1 += v.1;
                            }
                            // Left through the top, moving up: escaped (odd n_b only).
                            None if d == 1 && !from_top => {
                                out.attenuation[b2 / 2] += v.0;
                                out.forward_events[b2 / 2] += v.1;
                            }
                            None => {}
                        }
                    };
                    let lone = dir == 0 && b == 0 && l == 0; // backscatter at fibre 0 with no forward event
                    deposit(dir, b, l_fwd, fwd, false);
                    deposit(1 - dir, b + 1, l_back, back, lone);
                }
            }
        }
        state = next;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The two-stream volume integrated from its top with the reflectance [`medium_all_orders`] derives (U(0) = R,
    /// R = A_b / a_f) carries D(μ) = E[(a′_f)^N] for Poisson N of mean μ: the two closed forms are one solution.
    /// And a′_f is the paper's a_f without backscatter, 1 without loss, between the two otherwise.
    #[test]
    fn medium_forward_is_the_two_stream_flux_per_crossing() {
        for &(af, ab) in &[(0.5, 0.1), (0.72, 0.23), (0.3, 0.02), (0.8, 0.15)] {
            let c = 1.0 - af;
            let r = medium_all_orders(af, ab) / af;
            let (mut d, mut u) = (1.0f64, r);
            let h = 1e-3;
            let slope = |d: f64, u: f64| (-c * d + ab * u, c * u - ab * d);
            for _ in 0..3000 {
                let k1 = slope(d, u);
                let k2 = slope(d + 0.5 * h * k1.0, u + 0.5 * h * k1.1);
                let k3 = slope(d + 0.5 * h * k2.0, u + 0.5 * h * k2.1);
                let k4 = slope(d + h * k3.0, u + h * k3.1);
                d += h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
                u += h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
            }
            let poisson = (-3.0 * (1.0 - medium_forward(af, ab))).exp();
            assert!(
                (d - poisson).abs() < 1e-6 * poisson.max(1e-3),
                "a_f {af}, a_b {ab}: D(3) {d} vs {poisson}"
            );
            assert!((u - r * d).abs() < 1e-6, "U stays R D: {u} vs {}", r * d);
            let x = medium_forward(af, ab);
            assert!(af < x && x < 1.0, "a_f {af}, a_b {ab}: a′_f {x}");
        }
        assert!((medium_forward(0.6, 0.0) - 0.6).abs() < 1e-12);
        assert!(
            (medium_forward(0.7, 0.3) - 1.0).abs() < 1e-6,
            "lossless: √ of a rounding-sized κ²"
        );
    }

    #[test]
    fn closed_forms_match_exact_path_sums() {
        for &(af, ab) in &[(0.5, 0.1), (0.7, 0.2), (0.8, 0.1), (0.9, 0.05)] {
            let s = layered_sums(af, ab, 3, 700);
            assert!((s.attenuation[0] - a1(af, ab)).abs() < 1e-9, "A1 at {af},{ab}");
            assert!((s.attenuation[1] - a3(af, ab)).abs() < 1e-9, "A3 at {af},{ab}");
            assert!((s.attenuation[2] - a5(af, ab)).abs() < 1e-9, "A5 at {af},{ab}");
            // Δ_b's forward-event moments: Σ w n_f over one- and three-back paths, against the closed form.
            let shift = (s.forward_events[0] + s.forward_events[1]) / (s.attenuation[0] + s.attenuation[1]);
            let shift_b = (s.attenuation[0] + 3.0 * s.attenuation[1]) / (s.attenuation[0] + s.attenuation[1]);
            assert!((shift_b + shift - shift_exact(af, ab, 1.0, 1.0)).abs() < 1e-8);
        }
    }

    #[test]
    fn all_orders_is_the_sum_of_every_order() {
        for &(af, ab) in &[(0.5, 0.1), (0.7, 0.2), (0.9, 0.05)] {
            let s = layered_sums(af, ab, 30, 600);
            let total: f64 = s.attenuation.iter().sum();
            assert!(
                (total - all_orders(af, ab)).abs() < 1e-7,
                "{af},{ab}: {total} vs {}",
                all_orders(af, ab)
            );
        }
    }

    #[test]
    fn paper_approximations_against_exact_series() {
        // Δ_b: the corrected closed form against the exact 1+3 model, α_f = −α_b/2-like shifts (radians).
        let (alpha_f, alpha_b) = (0.05, -0.1);
        for &(af, ab) in &[(0.5, 0.1), (0.7, 0.2), (0.9, 0.05)] {
            let (e, p) = (
                shift_exact(af, ab, alpha_f, alpha_b),
                shift_paper(af, ab, alpha_f, alpha_b),
            );
            assert!(
                (e - p).abs() < 0.02 * e.abs().max(0.05),
                "Δ_b at {af},{ab}: exact {e} paper {p}"
            );
            // The printed "1 −" sign is further from the exact series than "1 +".
            let q = 1.0 - af * af;
            let printed = p - 4.0 * alpha_b * ab * ab / (q * q);
            assert!((printed - e).abs() > (p - e).abs());
        }
        // σ_b: the paper's fit (d_b = 0) is narrower than the exact square-root average of the 1 + 3 model,
        // the more so as a_f → 1: measured 0.90, 0.75 and 0.49 of it at these points.
        let (bf2, bb2) = (0.02, 0.01);
        for &(af, ab, ratio) in &[(0.5, 0.1, 0.90), (0.7, 0.2, 0.75), (0.9, 0.05, 0.49)] {
            let e = spread_exact(af, ab, bf2, bb2);
            let p = spread_paper(af, ab, bf2, bb2, 0.0);
            assert!(
                e.is_finite() && (p / e - ratio).abs() < 0.02,
                "σ_b at {af},{ab}: exact {e} paper {p}"
            );
        }
    }
}
