//! Dual-scattering shading of one sample: the CPU twin of `shaders/hair/dual_scattering.wgsl`.
//!
//! ```text
//! s            = clamp(n, 0, 1)                 soft "behind hair" fraction (no popping as lights move)
//! M            = the depth of hair behind the point, in fibres (along the light where lit; over the far half
//!                circle where shadowed: `dual::neighbours::ConeLight::behind` through the maps)
//! T_f          = d_f · exp(−Σ_k −ln a′_f(θ_k))  (or d_f a′_f(θ_i)^n for disciplined hair)
//! σ_f²         = Σ_k β_f²(θ_k)                  (or n β_f²(θ_i))
//! f_s^dir      = S(ω_i, ω_o), the fibre itself, N_p from the table
//! f_s^sc       = Σ_p M_p(θ_i, θ_o; β_p² + σ_f²) N^G_p(θ, φ) × cos factor   (M_p widened, `Fiber::longitudinal_widened`)
//! f_back^dir   = A_b(θ_d) Q(M)/R_∞ g(θ_h − Δ_b(θ_d), σ_b²(θ_d))        (1 + cos φ) / (4π cos²θ_d E)
//! f_back^sc    = A_b(θ_d) Q(M)/R_∞ g(θ_h − Δ_b(θ_d), σ_b²(θ_d) + σ_f²) (1 + cos φ) / (4π cos²θ_d E)
//! F_direct     = (1 − s) (f_s^dir + d_b f_back^dir)
//! F_scatter    = s · T_f · (f_s^sc + d_b f_back^sc)
//! L_o          = (F_direct + F_scatter) cos θ_i L_light
//! ```
//! a′_f is the forward transmittance per crossing over all orders (`series::medium_forward`, with
//! [`Terms::all_orders`]; the paper's a_f without): light that turned round twice goes on away from the light too.
//! That F_scatter is the paper's ([`Terms::STRAIGHT`]). The default ([`Terms::DUAL`], `cone_forward`) replaces
//! its f_s^sc, at lit and shadowed fibres alike, by the forward light along the specular cone from the hair
//! around the fibre ([`crate::dual::neighbours`]), which needs the hair and so is added by the caller; its
//! s T_f d_b f_back^sc stays. The fibre's own lobes resolve the direction the forward light arrives from, which
//! the cone gives; f_back does not (it is the volume's answer to the light flux at the fibre's depth, whatever
//! its direction), and that flux is what T_f is (the two-stream D of `series::medium_forward`). At a lit
//! fibre (n = 0) the light entering the volume is the direct light alone: the forward light of the hair below
//! it is inside A_b already (the same two-stream), so the cone's light is not backscattered a second time.
//! (It was, until the measurement in the README's accuracy section: the near-white front- and top-lit scenes
//! were 19–21 % too bright, their lit fibres' backscatter 1.6× the path tracer's.)
//! Normalisation, derived rather than copied: every lobe here has unit area over θ_i (½g in θ_h, as the
//! fibre's M_p), so that ∫ S cos θ_i dω_i is an energy fraction. f_back's azimuthal shape (1 + cos φ)/(2π)
//! has unit mean over the circle, so ∫ f_back cos θ_i dω_i ≈ 2π · A_b/(4π) · 2 = A_b: the backscattered energy
//! is A_b, as its definition says. The shape, rather than the paper's uniform 1/(2π): light sent back by
//! the hair behind the shaded fibre leaves towards the light's side (φ = 0), none of it towards the far
//! side (φ = π); uniform, it lit back-lit hair from the wrong side (the path tracer's light there is 12–15×
//! smaller) and gave front-lit hair half what it gets. The cosine keeps it smooth in φ (no seam in the
//! real-time image as the light turns). Wider lobes lose energy to the cos²θ_i/cos²θ_d of the form and to the
//! clipping at θ_i = ±90° (21–26 % at Chiang's default β = 0.3, about half at β = 0.6), so the form is divided
//! by its own energy at the view, E(θ_o) ([`intercept::backscatter_form_energy`]). And A_b is a semi-infinite
//! volume's planar flux, which a fibre in finite hair does not receive: its energy is A_b Q(M)/R_∞, the share of
//! the hair's backscatter a lit fibre with M fibres behind it (along the light, `behind`) intercepts
//! ([`crate::dual::intercept`]). Divided by E alone, near-white hair was 32–57 % too bright; with Q(M)/R_∞ and
//! d_b = 1 the traced suite's worst scene went from 16.7 % to 12.6 % (README, "Accuracy"; docs/physics.md,
//! "Finite hair"). d_b (default 1) stays a dimmer on the whole term. The printed
//! 2A_b g/(π cos²θ_d) integrates to 8A_b with g in θ_h (erratum 3), and the printed π in F_scatter then
//! convolves a uniform forward spread (density 1/π over a half circle, total 1) with an azimuthally flat
//! f_back, which leaves f_back unchanged: no π belongs there. So the printed form weighs backscatter 8× (lit)
//! and 8π× (behind hair) what a uniform f_back of energy A_b does ([`BackscatterNorm::Printed`]); the
//! path-traced reference measures which is right (README, "Accuracy").
//!
//! M^G_p is the fibre's own lobe with its variance widened by σ_f² (½g for Marschner, d'Eon's normalised lobe
//! at v_p + 4σ_f² for Chiang), so f_s^sc equals f_s^dir at σ_f² = 0, as the spread of a light that crossed no
//! fibre must; a unit-area Gaussian times Chiang's 1/cos θ_i did not (it was cos θ_i too dark, 6× at 80°).
//! N^G_p averages N_p over the half circle centred on the light's azimuth (`dual::tables`).
//!
//! The paper's `(T_f − directFraction)·d_f` goes negative on a lit point when T_f already holds d_f; it is read
//! here as s·T_f with d_f counted once (the T_f → 1 blend of Unity/Unreal, with directFraction = 1 − s).

use glam::Vec3;
use std::f32::consts::PI;

use super::intercept;
use super::tables::{DualTables, lerp_theta, lerp_theta_phi};
use crate::fiber::cross_section::N_LOBES;
use crate::fiber::frame::FiberAngles;
use crate::fiber::marschner::gaussian;

/// Smallest variance a shading Gaussian is evaluated with (radians²): keeps β → 0 finite (a 0.06° spike).
pub const MIN_VARIANCE: f32 = 1e-6;
/// f_back's form is divided by at most 1/this of its energy: at grazing views (θ_o → 90°) the energy goes to 0
/// with the cos²θ_i of the light it would need, and the division must not blow up there.
pub const MIN_FORM_ENERGY: f32 = 0.1;
/// The printed form's stand-in for finite hair: the paper's d_b = 0.7, which the derived form replaces by
/// Q(M)/R_∞ (with d_b 1 by default). The printed form takes 0.7 × the look's d_b, so that the default look shades
/// it as the paper does and the slider still dims it.
pub const PRINTED_FINITE_HAIR: f32 = 0.7;

/// What the light went through on its way to the shaded point (read from deep opacity maps or traced).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ShadowPath {
    /// Only the number of fibres crossed: every fibre taken at the shaded point's θ_i ("disciplined" hair).
    Count {
        /// Expected fibres crossed, n ≥ 0 (fractional from map interpolation).
        n: f32,
        /// The share of a map texel one of those fibres covers, in [0, 1] (0: fibres far thinner than a texel).
        coverage: f32,
    },
    /// Each fibre's own inclination accumulated along the path.
    Accumulated {
        /// Fibres crossed.
        n: f32,
        /// Σ_k −ln a_f(θ_k), RGB, with a_f the per-crossing factor of T_f ([`DualTables::path_forward`]).
        neg_ln_af: Vec3,
        /// Σ_k β_f²(θ_k), radians².
        sigma_f2: f32,
    },
}

/// Which terms to include (the shader defs of the material).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Terms {
    /// Local multiple scattering: d_b f_back.
    pub local_backscatter: bool,
    /// Global multiple scattering: the F_scatter term for points behind hair.
    pub global_forward: bool,
    /// A_b over all orders in a random volume (`series::medium_all_orders`) instead of the paper's A_1 + A_3,
    /// and T_f's factor per crossing over all orders in the same volume (`series::medium_forward`) instead of a_f.
    pub all_orders: bool,
    /// The global forward light taken along the specular cone from the hair around the fibre, at lit and
    /// shadowed fibres alike ([`crate::dual::neighbours`]), instead of the paper's T_f along the straight
    /// shadow ray (shadowed fibres only), for the fibre's own lobes; its local backscatter stays s T_f d_b f_back^sc.
    /// [`shade_terms_with`] leaves that light out; the caller, who has the hair, adds it
    /// ([`ShadeTerms::with_cone_light`]).
    pub cone_forward: bool,
}

impl Terms {
    /// Full dual scattering, with A_b over all orders and the forward light along the cone (the default;
    /// `all_orders: false` is the paper's A_1 + A_3).
    pub const DUAL: Terms = Terms {
        local_backscatter: true,
        global_forward: true,
        all_orders: true,
        cone_forward: true,
    };
    /// [`Terms::DUAL`] with the paper's global term: T_f along the straight shadow ray.
    pub const STRAIGHT: Terms = Terms {
        cone_forward: false,
        ..Terms::DUAL
    };
    /// Single scattering with hard shadows through the hair.
    pub const SINGLE: Terms = Terms {
        local_backscatter: false,
        global_forward: false,
        all_orders: false,
        cone_forward: false,
    };

    /// Whether the global forward light comes along the cone (and so from the caller).
    pub fn along_cone(self) -> bool {
        self.global_forward && self.cone_forward
    }
}

impl Default for Terms {
    fn default() -> Self {
        Self::DUAL
    }
}

impl ShadowPath {
    /// n expected crossings of fibres far thinner than a map texel (Poisson crossings).
    pub fn poisson(n: f32) -> Self {
        ShadowPath::Count { n, coverage: 0.0 }
    }

    /// The share of a map texel each crossed fibre covers (0 for a traced path: its fibres are counted one by one).
    pub fn coverage(self) -> f32 {
        match self {
            ShadowPath::Count { coverage, .. } => coverage,
            ShadowPath::Accumulated { .. } => 0.0,
        }
    }

    /// s, the share of the light that crossed hair ([`resolve`]): 1 − (1 − c)^{n/c} for a count, clamp(n, 0, 1)
    /// for a traced path.
    pub fn shadowed(self) -> f32 {
        match self {
            ShadowPath::Count { n, coverage } => -Binomial::of(n, coverage).ln_clear.exp_m1(),
            ShadowPath::Accumulated { n, .. } => n.clamp(0.0, 1.0),
        }
    }
}

/// Coverage range [`resolve`] evaluates: above 0 (the Poisson limit, to f32 precision) and below 1 (where
/// the crossings stop being random).
const COVERAGE_RANGE: (f32, f32) = (1e-6, 0.999);

/// A count's crossings as [`resolve`] reads them: m = n/c fibres, each met with probability c.
struct Binomial {
    /// c, clamped to [`COVERAGE_RANGE`].
    c: f32,
    /// m = n/c (n ≥ 0).
    m: f32,
    /// ln P(N = 0) = m ln(1 − c).
    ln_clear: f32,
}

impl Binomial {
    fn of(n: f32, coverage: f32) -> Self {
        let c = coverage.clamp(COVERAGE_RANGE.0, COVERAGE_RANGE.1);
        let m = n.max(0.0) / c;
        Self {
            c,
            m,
            ln_clear: m * (-c).ln_1p(),
        }
    }
}

/// The shadow state resolved at the shaded point: s, T_f (RGB), σ_f².
///
/// `Count { n, coverage }` (the deep opacity maps): n is the expected number of fibres a shadow ray through
/// the texel crosses, and each fibre covers a share c of the texel, so a ray meets each of the m = n/c fibres
/// with probability c: N is binomial. Then s = P(N ≥ 1) = 1 − (1 − c)^m and, given N ≥ 1,
/// T_f = d_f E[a_f^N | N ≥ 1] = d_f ((1 − c + c a_f)^m − (1 − c)^m)/s and σ_f² = E[N | N ≥ 1] β_f² = n β_f²/s,
/// each fibre at the shaded point's θ_i. As c → 0 this is Poisson crossings (s = 1 − e^{−n},
/// T_f = d_f e^{−n}(e^{n a_f} − 1)/s). Raising a_f to the mean count (a_f^n, the paper's use of the maps) is
/// darker by Jensen's inequality wherever n is large and a_f small: with 8 layers spanning the hair, the four
/// back-lit suite scenes were 17–42 points of bias below traced shadow rays with a_f^n. Poisson crossings of
/// fibres about as wide as a texel leave too many rays clear: black_curly_back (0.4 mm fibres, 512² maps) was
/// 12 points brighter than traced shadow rays with them, 2 darker with the binomial.
fn resolve(t: &DualTables, path: ShadowPath, theta_i: f32, terms: Terms) -> (f32, Vec3, f32) {
    match path {
        ShadowPath::Count { n, coverage } => {
            let n = n.max(0.0);
            let Binomial { c, m, ln_clear } = Binomial::of(n, coverage);
            let s = -ln_clear.exp_m1();
            if s <= 0.0 {
                return (0.0, Vec3::splat(t.d_f), 0.0);
            }
            // (1 − c + c a)^m − (1 − c)^m = e^{B + d}(1 − e^{−d}), B = m ln(1 − c), d = m ln(1 + c a/(1 − c)) ≥ 0:
            // no cancellation when d is small, and no 0 × ∞ when wide fibres (c near 1) stack (B → −∞, d → ∞).
            let af = lerp_theta(&t.dims, t.path_forward(terms.all_orders), theta_i);
            let reaching = af.to_array().map(|a| {
                let d = m * (c * a / (1.0 - c)).ln_1p();
                (ln_clear + d).exp() * -(-d).exp_m1()
            });
            let tf = t.d_f * Vec3::from_array(reaching) / s;
            let beta_f2 = t.beta_f2_mean(theta_i);
            (s, tf, n * beta_f2 / s)
        }
        ShadowPath::Accumulated { n, neg_ln_af, sigma_f2 } => (
            n.clamp(0.0, 1.0),
            t.d_f * (-neg_ln_af.max(Vec3::ZERO)).exp(),
            sigma_f2.max(0.0),
        ),
    }
}

/// The light a fibre receives from the light per unit of the light's own, as dual answers it for the shadow path
/// `path` at inclination `theta_i` (T_f per `terms`): (1 − s) + s T_f (RGB), and s T̄_f σ_f² (the variance that
/// light carries, T̄_f the channel mean, radians²), so that a sum of such answers gives a light-weighted mean variance.
pub fn received(t: &DualTables, path: ShadowPath, theta_i: f32, terms: Terms) -> (Vec3, f32) {
    let (s, tf, sigma_f2) = resolve(t, path, theta_i, terms);
    ((1.0 - s) + s * tf, s * tf.element_sum() / 3.0 * sigma_f2)
}

/// The form of the local backscatter f_back.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BackscatterNorm {
    /// (1 + cos φ) A_b Q(M)/R_∞ g / (4π cos²θ_d E(θ_o)), whose integral over ω_i is A_b Q(M)/R_∞ (the module
    /// doc): the default, and the GPU's.
    Derived,
    /// As printed in the paper: 2A_b g/(π cos²θ_d), azimuthally uniform, with the extra π in F_scatter: 8× a
    /// uniform derived f_back where lit and 8π× behind hair; its d_b is the paper's 0.7 × the look's
    /// ([`PRINTED_FINITE_HAIR`]). For measuring the paper's published form.
    Printed,
}

/// f_back with extra variance `spread`, per channel (table look-ups at θ_d), in the given form, at a fibre with
/// `behind` fibres of hair behind it along the light (∞ where unknown). The derived form is divided by its own
/// energy at the view (`intercept::backscatter_form_energy`) and scaled by the share Q(M)/R_∞ of the hair's
/// backscatter such a fibre intercepts (`intercept::intercept`), so its energy is A_b Q(M)/R_∞.
fn backscatter(t: &DualTables, terms: Terms, a: FiberAngles, spread: f32, norm: BackscatterNorm, behind: f32) -> Vec3 {
    let theta_d = a.theta_d();
    let ab = lerp_theta(
        &t.dims,
        if terms.all_orders {
            &t.a_b_all_orders
        } else {
            &t.a_b_paper
        },
        theta_d,
    );
    let delta = lerp_theta(&t.dims, &t.delta_b, theta_d);
    let var = lerp_theta(&t.dims, &t.sigma_b2, theta_d);
    let th = a.theta_h();
    let variance = (var + Vec3::splat(spread)).max(Vec3::splat(MIN_VARIANCE));
    let g = Vec3::from_array(std::array::from_fn(|c| gaussian(th - delta[c], variance[c])));
    match norm {
        BackscatterNorm::Derived => {
            let energy = Vec3::from_array(std::array::from_fn(|c| {
                intercept::backscatter_form_energy(a.theta_o, delta[c], variance[c]).max(MIN_FORM_ENERGY)
            }));
            let share = intercept::intercept(&t.dims, &t.intercept, a.theta_i, behind);
            ab * share * g * (1.0 + a.phi.cos()) / (4.0 * PI * theta_d.cos().powi(2) * energy)
        }
        BackscatterNorm::Printed => PRINTED_FINITE_HAIR * ab * g * 2.0 / (PI * theta_d.cos().powi(2)),
    }
}

/// Σ_p M_p(θ_i, θ_o; β_p² + σ_f²) N_p(θ, φ) × cos factor (1/sr, RGB): the fibre's lobes with their longitudinal
/// variance widened by `sigma_f2` (radians²), N_p read from `azimuthal` (the fibre's own N_p, or N^G_p).
pub(super) fn widened_lobes(t: &DualTables, azimuthal: &[Vec<Vec3>; N_LOBES], a: FiberAngles, sigma_f2: f32) -> Vec3 {
    let fiber = &t.fiber;
    let theta_n = fiber.azimuthal_inclination(a);
    (0..N_LOBES)
        .map(|p| {
            fiber.longitudinal_widened(p, a.theta_i, a.theta_o, sigma_f2)
                * lerp_theta_phi(&t.dims, &azimuthal[p], theta_n, a.phi)
        })
        .sum::<Vec3>()
        * fiber.cos_factor(a)
}

/// The four parts of F, as the dual model splits the light (each RGB, 1/sr); [`shade`] is their sum.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ShadeTerms {
    /// (1 − s) f_s^dir: the fibre itself, lit directly.
    pub direct: Vec3,
    /// (1 − s) d_b f_back^dir: local multiple scattering around a lit point.
    pub lit_multiple: Vec3,
    /// s T_f f_s^sc: global forward scattering, read by the fibre itself.
    pub shadowed_forward: Vec3,
    /// s T_f d_b f_back^sc: global forward scattering, then local backscatter.
    pub shadowed_back: Vec3,
}

impl ShadeTerms {
    /// F = F_direct + F_scatter.
    pub fn total(&self) -> Vec3 {
        self.direct + self.lit_multiple + self.shadowed_forward + self.shadowed_back
    }

    /// These terms with the fibre's own response to the forward light along the cone added (`own`;
    /// [`crate::dual::neighbours`]) at a fibre a share `s` of whose direct light crossed hair: the lit share's
    /// part is local multiple scattering, the rest global.
    pub fn with_cone_light(mut self, s: f32, own: Vec3) -> Self {
        self.lit_multiple += (1.0 - s) * own;
        self.shadowed_forward += s * own;
        self
    }

    /// The terms as an array in the order of the fields.
    pub fn to_array(self) -> [Vec3; 4] {
        [
            self.direct,
            self.lit_multiple,
            self.shadowed_forward,
            self.shadowed_back,
        ]
    }
}

/// F = F_direct + F_scatter for light direction ω_i and view ω_o (angles around the fibre), RGB, 1/sr.
pub fn shade(t: &DualTables, a: FiberAngles, path: ShadowPath, terms: Terms) -> Vec3 {
    shade_terms(t, a, path, terms).total()
}

/// [`shade`], term by term.
pub fn shade_terms(t: &DualTables, a: FiberAngles, path: ShadowPath, terms: Terms) -> ShadeTerms {
    shade_terms_with(
        t,
        a,
        path,
        terms,
        BackscatterNorm::Derived,
        HairBehind::uniform(&f32::INFINITY),
    )
}

/// The depth of hair behind a fibre, in fibres (∞: semi-infinite hair), as the two shares of its light see it.
#[derive(Clone, Copy, Debug)]
pub struct HairBehind<'a> {
    /// Along the light, for the lit share's local backscatter d_b f_back^dir.
    pub lit: f32,
    /// Samples over the far half circle, for the shadowed share's s T_f d_b f_back^sc (their mean is taken).
    pub shadowed: &'a [f32],
}

impl<'a> HairBehind<'a> {
    /// One depth for both shares.
    pub fn uniform(depth: &'a f32) -> Self {
        Self {
            lit: *depth,
            shadowed: std::slice::from_ref(depth),
        }
    }
}

/// [`shade_terms`] with f_back in the given form, at a fibre with the given hair `behind` it.
pub fn shade_terms_with(
    t: &DualTables,
    a: FiberAngles,
    path: ShadowPath,
    terms: Terms,
    norm: BackscatterNorm,
    behind: HairBehind,
) -> ShadeTerms {
    let (s, tf, sigma_f2) = resolve(t, path, a.theta_i, terms);
    let direct = t.fiber_eval(a);
    let local = terms.local_backscatter;
    let mut out = ShadeTerms {
        direct: (1.0 - s) * direct,
        lit_multiple: if local {
            (1.0 - s) * t.d_b * backscatter(t, terms, a, 0.0, norm, behind.lit)
        } else {
            Vec3::ZERO
        },
        ..ShadeTerms::default()
    };
    if terms.global_forward && s > 0.0 {
        if !terms.along_cone() {
            out.shadowed_forward = s * tf * widened_lobes(t, &t.azimuthal_global, a, sigma_f2);
        }
        if local {
            // × π in the printed form (8π× behind hair; module doc).
            let pi = if norm == BackscatterNorm::Printed { PI } else { 1.0 };
            let depths = behind.shadowed;
            let mean = depths
                .iter()
                .map(|&m| backscatter(t, terms, a, sigma_f2, norm, m))
                .sum::<Vec3>()
                / depths.len() as f32;
            out.shadowed_back = s * tf * t.d_b * pi * mean;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dual::{TableDims, bake_tables};
    use crate::fiber::FiberParams;

    /// Binomial crossings: Poisson when fibres are far thinner than a texel, the exact count when each covers
    /// the whole texel, and the two-fibre case worked by hand between.
    #[test]
    fn count_resolves_binomial_crossings() {
        let dims = TableDims {
            theta: 16,
            phi: 8,
            h: 8,
        };
        let t = bake_tables(&FiberParams::default(), dims);
        let theta = 0.3;
        let a = lerp_theta(&t.dims, t.path_forward(true), theta);
        let close = |x: Vec3, y: Vec3, tol: f32| (x - y).abs().max_element() <= tol * y.max_element();

        let n = 1.7;
        let (s, tf, sigma) = resolve(&t, ShadowPath::poisson(n), theta, Terms::DUAL);
        let poisson = (1.0 - (-n).exp(), t.d_f * (-n).exp() * ((a * n).exp() - Vec3::ONE) / s);
        assert!(
            (s - poisson.0).abs() < 1e-5 && close(tf, poisson.1, 1e-4),
            "{s} {tf} vs {poisson:?}"
        );
        assert!(sigma > 0.0);

        let (s, tf, _) = resolve(&t, ShadowPath::Count { n: 2.0, coverage: 1.0 }, theta, Terms::DUAL);
        assert!((s - 1.0).abs() < 1e-5, "two whole-texel fibres always shadow: s = {s}");
        assert!(close(tf, t.d_f * a * a, 0.02), "{tf} vs {}", t.d_f * a * a);

        // Two fibres, each over half the texel: none with ¼, one with ½, both with ¼.
        let (s, tf, sigma) = resolve(&t, ShadowPath::Count { n: 1.0, coverage: 0.5 }, theta, Terms::DUAL);
        let expected = t.d_f * (0.5 * a + 0.25 * a * a) / 0.75;
        assert!(
            (s - 0.75).abs() < 1e-5 && close(tf, expected, 1e-4),
            "{s} {tf} vs {expected}"
        );
        let beta_f2 = t.beta_f2_mean(theta);
        assert!((sigma - beta_f2 / 0.75).abs() < 1e-5 * sigma);
    }

    /// Stacks of wide fibres (texel share near 1, as a strand level of detail draws) under many crossings:
    /// (1 − c)^m underflows while (1 + c a/(1 − c))^m overflows; their product must not become 0 × ∞.
    #[test]
    fn count_stays_finite_when_wide_fibres_stack() {
        let dims = TableDims {
            theta: 16,
            phi: 8,
            h: 8,
        };
        let t = bake_tables(&FiberParams::default(), dims);
        for coverage in [1e-7, 0.3, 0.9, 0.999, 1.0] {
            for n in [0.0, 0.5, 20.0, 200.0, 5000.0] {
                let (s, tf, sigma) = resolve(&t, ShadowPath::Count { n, coverage }, 0.4, Terms::DUAL);
                assert!(
                    (0.0..=1.0).contains(&s) && tf.is_finite() && sigma.is_finite(),
                    "n {n}, c {coverage}: s {s}, T_f {tf}, σ² {sigma}"
                );
                assert!(
                    tf.max_element() <= t.d_f * (1.0 + 1e-5),
                    "n {n}, c {coverage}: T_f {tf}"
                );
            }
        }
    }
}
