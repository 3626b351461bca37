//! Quadrature rules shared by the fibre integrals and the table bake.

use std::f64::consts::PI;

/// One node of a quadrature rule: abscissa and weight.
#[derive(Clone, Copy, Debug)]
pub struct Node {
    /// Abscissa.
    pub x: f32,
    /// Weight.
    pub w: f32,
}

/// n-point Gauss–Legendre rule on [−1, 1] (Newton on P_n, f64 inside); exact for polynomials of degree 2n − 1.
pub fn gauss_legendre(n: usize) -> Vec<Node> {
    (0..n)
        .map(|i| {
            let mut x = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut dp = 1.0;
            for _ in 0..100 {
                let (p, d) = legendre(n, x);
                dp = d;
                let dx = p / d;
                x -= dx;
                if dx.abs() < 1e-15 {
                    break;
                }
            }
            Node {
                x: x as f32,
                w: (2.0 / ((1.0 - x * x) * dp * dp)) as f32,
            }
        })
        .collect()
}

/// P_n(x) and P_n'(x) by the three-term recurrence.
fn legendre(n: usize, x: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, x);
    for k in 2..=n {
        let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
        p0 = p1;
        p1 = p2;
    }
    if n == 0 {
        return (1.0, 0.0);
    }
    (p1, n as f64 * (x * p1 - p0) / (x * x - 1.0))
}

/// Nodes for ∫ φ(t) F(t) dt with φ the standard normal density: the trapezoid rule on t ∈ [−5, 5]
/// (spectrally accurate for smooth F under a Gaussian). The weights sum to 1 within 1e-6.
pub fn standard_normal(n: usize) -> Vec<Node> {
    let h = 10.0 / (n - 1) as f64;
    (0..n)
        .map(|i| {
            let t = -5.0 + h * i as f64;
            let end = if i == 0 || i == n - 1 { 0.5 } else { 1.0 };
            Node {
                x: t as f32,
                w: (end * h * (-0.5 * t * t).exp() / (2.0 * PI).sqrt()) as f32,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn legendre_integrates_polynomials_exactly() {
        let q = gauss_legendre(8);
        let int = |f: &dyn Fn(f32) -> f32| q.iter().map(|n| n.w * f(n.x)).sum::<f32>();
        assert!((int(&|_| 1.0) - 2.0).abs() < 1e-6);
        assert!((int(&|x| x.powi(14)) - 2.0 / 15.0).abs() < 1e-6);
        assert!((int(&|x| x.powi(3))).abs() < 1e-6);
    }

    #[test]
    fn normal_rule_moments() {
        let q = standard_normal(41);
        let m = |k: i32| q.iter().map(|n| n.w * n.x.powi(k)).sum::<f32>();
        assert!((m(0) - 1.0).abs() < 1e-5 && m(1).abs() < 1e-6 && (m(2) - 1.0).abs() < 1e-4);
    }
}
