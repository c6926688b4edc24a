//! The cone model beyond the paper (docs/design.md §5): the ambient integrals evaluated over the baked
//! *unblocked cone* `C(B, α)` instead of the whole hemisphere, and one industry heuristic to
//! compare it with.
//!
//! # The specular cone integral
//!
//! The paper's specular term integrates the Phong lobe over the mirror images `R_a` of the unblocked
//! directions. The bake approximates the unblocked set by the cap `C(B, α)` (`cos α = 1 − V_u`, so
//! its solid angle equals `|Π|`); mirrored about `N` it is the cap `C(B′, α)`, `B′ = 2N(N·B) − B`,
//! and the specular term becomes
//!
//! ```text
//! S(δ, α, n) = (1/2π) ∫_{C(B′,α)} max(R·V, 0)^n dω,    δ = angle(V, B′) ∈ [0, π],  α ∈ [0, π/2]
//! ```
//!
//! a function of three numbers only (the cap is not clipped to the hemisphere: that would need the
//! azimuth of `V` about `B′` as a fourth one). For an unoccluded point (`B = N`, `α = π/2`) the cap
//! is the hemisphere `H(N)` and `δ = θ`, so `S(θ, π/2, n) = η(θ, n)` exactly.
//!
//! **The one-dimensional reduction used here.** In polar coordinates about `V` (polar angle `φ`,
//! `R·V = cos φ`, azimuth `ψ`), a point of the circle `φ` lies in the cap where
//! `cos φ cos δ + sin φ sin δ cos ψ ≥ cos α`, so the fraction of that circle inside the cap is
//! `f(φ) = acos(clamp(c, −1, 1))/π`, `c = (cos α − cos φ cos δ)/(sin φ sin δ)`, and
//! `S = ∫_0^{π/2} cosⁿφ sin φ f(φ) dφ`. With `m = n + 1` and `w = cos^m φ` the weight disappears:
//!
//! ```text
//! g_c(δ, α, n) = (n+1)·S = ∫_0^1 f(acos(w^{1/m})) dw ∈ [0, 1].
//! ```
//!
//! `f` is 1 for `φ < α − δ`, 0 for `φ < δ − α` and for `φ > δ + α`; in between it is smooth with
//! square-root ends. The constant part is exact (`1 − cos^m(α − δ)` when `δ < α`); the transition
//! `φ ∈ [|δ − α|, min(δ + α, π/2)]` is integrated in `w` by Gauss–Legendre on panels graded towards
//! both ends, which converges geometrically for algebraic end singularities.
//! The tests (`tests/cone_values.rs`) check it against the two-dimensional definition integrated
//! in coordinates about the cap's axis instead.
//!
//! # The diffuse cone integral
//!
//! `(1/π) ∫_{C(B,α) ∩ H(N)} (N·L) dω` with `β = angle(N, B)` is the same integral with `n = 1` and
//! the roles of `N` and `V` swapped: it equals `g_c(β, α, 1)` and has a closed form
//! ([`lambert_cone`]), the illuminance of a spherical cap clipped by the horizon.

use std::f64::consts::{FRAC_PI_2, PI};
use std::num::NonZeroUsize;
use std::sync::OnceLock;

use gauss_quad::legendre::GaussLegendre;

/// Gauss–Legendre points per panel of the transition integral.
const DEGREE: usize = 12;
/// Grading levels towards each end of the transition interval (smallest panel 2⁻²¹ of it).
const LEVELS: i32 = 20;

fn rule() -> &'static GaussLegendre {
    static RULE: OnceLock<GaussLegendre> = OnceLock::new();
    RULE.get_or_init(|| GaussLegendre::new(NonZeroUsize::new(DEGREE).unwrap_or(NonZeroUsize::MIN)))
}

/// `g_c(δ, α, n) = (n+1)·S(δ, α, n) ∈ [0, 1]`: the bounded quantity the cone LUT stores.
/// Angles in radians; NaN outside `δ ∈ [0, π]`, `α ∈ [0, π/2]`, finite `n ≥ 0`.
pub fn cone_g(delta: f64, alpha: f64, n: f64) -> f64 {
    if !((0.0..=PI).contains(&delta) && (0.0..=FRAC_PI_2).contains(&alpha) && n.is_finite() && n >= 0.0) {
        return f64::NAN;
    }
    let m = n + 1.0;
    // cos^m φ, with cos φ clamped at 0 beyond π/2 (and 0^m = 0 for m ≥ 1).
    let w_of = |phi: f64| phi.min(FRAC_PI_2).cos().max(0.0).powf(m);
    let (sd, cd) = delta.sin_cos();
    let ca = alpha.cos();
    let lo = (delta - alpha).abs();
    let hi = (delta + alpha).min(FRAC_PI_2);
    let inside = if delta < alpha { 1.0 - w_of(alpha - delta) } else { 0.0 };
    if lo >= hi || sd == 0.0 {
        // No transition: a cap centred on ±V (δ = 0 or π), or a cap entirely beyond the lobe.
        return inside.clamp(0.0, 1.0);
    }
    // The fraction of the circle φ = acos(w^{1/m}) inside the cap.
    let f = |w: f64| {
        let cos_phi = w.powf(1.0 / m).min(1.0);
        let sin_phi = (1.0 - cos_phi * cos_phi).max(0.0).sqrt();
        if sin_phi == 0.0 {
            return if delta < alpha { 1.0 } else { 0.0 };
        }
        let c = (ca - cos_phi * cd) / (sin_phi * sd);
        c.clamp(-1.0, 1.0).acos() / PI
    };
    // φ ↦ w is decreasing: the transition runs over w ∈ [w(hi), w(lo)].
    let transition = graded(f, w_of(hi), w_of(lo));
    (inside + transition).clamp(0.0, 1.0)
}

/// `S(δ, α, n) = g_c / (n + 1)`: the specular cone integral of the module docs.
pub fn cone_specular(delta: f64, alpha: f64, n: f64) -> f64 {
    cone_g(delta, alpha, n) / (n + 1.0)
}

/// `∫_a^b f` by Gauss–Legendre panels graded geometrically (ratio ½) towards both ends.
fn graded(f: impl Fn(f64) -> f64, a: f64, b: f64) -> f64 {
    if b <= a {
        return 0.0;
    }
    let half = 0.5 * (b - a);
    let mut cuts = Vec::with_capacity(2 * LEVELS as usize + 3);
    cuts.push(a);
    for k in (1..=LEVELS).rev() {
        cuts.push(a + half * 0.5_f64.powi(k));
    }
    cuts.push(a + half);
    for k in 1..=LEVELS {
        cuts.push(b - half * 0.5_f64.powi(k));
    }
    cuts.push(b);
    cuts.windows(2).map(|w| rule().integrate(w[0], w[1], &f)).sum()
}

/// The generalised Lambert term from the cone alone: `(1/π) ∫_{C(B,α) ∩ H(N)} (N·L) dω`, with
/// `β = angle(N, B)` and `α` the aperture (radians). It is `V_c` when the unblocked set is exactly
/// the cap; comparing it with the baked `V_c` measures the cone approximation.
///
/// Closed form (the illuminance of a spherical cap clipped by the horizon; Snyder 1996, in the form
/// of Lagarde & de Rousiers, "Moving Frostbite to PBR", 2014, §4.7.2):
/// * cap above the horizon (`β + α ≤ π/2`): `sin²α cos β`;
/// * cap below it (`β ≥ π/2 + α`): 0;
/// * otherwise, with `x = cot α`, `y = −x cot β`, `z = sin β √(1 − y²)`:
///   `(1/π) [(cos β acos y − x z) sin²α + atan(z / x)]`.
///
/// Tested against the one-dimensional [`cone_g`] at `n = 1` and a two-dimensional quadrature.
pub fn lambert_cone(beta: f64, alpha: f64) -> f64 {
    let (sb, cb) = beta.sin_cos();
    let (sa, ca) = alpha.sin_cos();
    if cb >= sa {
        return sa * sa * cb;
    }
    if -cb >= sa {
        return 0.0;
    }
    // Here π/2 − α < β < π/2 + α, so sin β > 0 and |y| < 1.
    let x = ca / sa;
    let y = (-x * cb / sb).clamp(-1.0, 1.0);
    let z = sb * (1.0 - y * y).sqrt();
    (((cb * y.acos() - x * z) * sa * sa + z.atan2(x)) / PI).clamp(0.0, 1.0)
}

/// The GGX roughness `r` (the α of the GGX distribution) that [`lagarde_specular_occlusion`] is
/// given for a Phong exponent `n`: the Phong lobe `(R·V)^n` is close to a Blinn–Phong lobe of
/// exponent `4n` about the half vector, and Blinn–Phong `n_b` matches Beckmann (and, for the width
/// of the lobe, GGX) roughness `√(2/(n_b + 2))` (Walter et al., EGSR 2007, §5.2), so
/// `r = √(2/(4n + 2)) = 1/√(2n + 1)`.
pub fn phong_roughness(n: f64) -> f64 {
    1.0 / (2.0 * n + 1.0).sqrt()
}

/// Lagarde's specular occlusion (Lagarde & de Rousiers, "Moving Frostbite to PBR", 2014, listing
/// 26): `clamp((N·V + ao)^{2^{−16 r − 1}} − 1 + ao, 0, 1)`, the factor engines multiply the
/// pre-integrated specular term by. `ao` is the diffuse visibility (here the baked `V_c`), `r` the
/// GGX roughness ([`phong_roughness`]).
pub fn lagarde_specular_occlusion(n_dot_v: f64, ao: f64, roughness: f64) -> f64 {
    let e = (-16.0 * roughness - 1.0).exp2();
    ((n_dot_v.max(0.0) + ao).powf(e) - 1.0 + ao).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eta;

    /// α = π/2 and δ = θ: the cap is the hemisphere and S is η (closed form, different code).
    #[test]
    fn reduces_to_eta_for_an_unoccluded_point() {
        let mut worst = 0.0_f64;
        for n in [0.0, 0.5, 1.0, 2.0, 7.0, 10.0, 33.3, 100.0, 1000.0] {
            for k in 0..=90 {
                let t = f64::from(k).to_radians().min(FRAC_PI_2);
                let d = (cone_specular(t, FRAC_PI_2, n) - eta::eta(t, n)).abs() * (n + 1.0);
                worst = worst.max(d);
                assert!(d < 1e-9, "θ={k}° n={n}: g_c {} vs (n+1)η {}", cone_g(t, FRAC_PI_2, n), eta::g(t, n));
            }
        }
        eprintln!("max |g_c(θ, 90°, n) − (n+1)η(θ, n)| = {worst:.2e}");
    }

    /// Analytic special cases: a cap centred on V (`g = 1 − cos^{n+1} α`), and `n = 0` with the cap
    /// inside the hemisphere about V (`S = |C| / 2π = 1 − cos α`), and caps beyond the lobe (0).
    #[test]
    fn analytic_special_cases() {
        for n in [0.0, 1.0, 3.5, 50.0, 1024.0] {
            for a in [0.0, 0.01, 0.2, 0.7, 1.2, FRAC_PI_2] {
                let exact = 1.0 - a.cos().powf(n + 1.0);
                assert!((cone_g(0.0, a, n) - exact).abs() < 1e-12, "n={n} α={a}");
                // Nearly centred: continuity at δ → 0 through the transition branch.
                assert!((cone_g(1e-7, a, n) - exact).abs() < 1e-5, "n={n} α={a} δ=1e-7");
                assert_eq!(cone_g(a + FRAC_PI_2 + 1e-9, a, n).min(cone_g(PI, a, n)), 0.0);
            }
        }
        for (d, a) in [(0.1, 0.3), (0.4, 0.5), (0.2, 1.3), (0.7, 0.85)] {
            assert!(d + a <= FRAC_PI_2);
            assert!((cone_g(d, a, 0.0) - (1.0 - f64::cos(a))).abs() < 1e-10, "δ={d} α={a}");
        }
        assert!(cone_g(-0.1, 0.5, 1.0).is_nan() && cone_g(0.1, 1.6, 1.0).is_nan() && cone_g(0.1, 0.5, -1.0).is_nan());
    }

    /// The closed form of the clipped cap against the 1-D reduction at n = 1 (independent code
    /// paths: one is Snyder's formula, the other a quadrature of the circle fractions).
    #[test]
    fn lambert_cone_closed_form_matches_the_reduction() {
        let mut worst = 0.0_f64;
        for i in 0..=36 {
            for j in 0..=18 {
                let beta = f64::from(i) * PI / 36.0;
                let alpha = f64::from(j) * FRAC_PI_2 / 18.0;
                let d = (lambert_cone(beta, alpha) - cone_g(beta, alpha, 1.0)).abs();
                worst = worst.max(d);
                assert!(d < 1e-9, "β={beta} α={alpha}: {} vs {}", lambert_cone(beta, alpha), cone_g(beta, alpha, 1.0));
            }
        }
        // The hemisphere: V_c = 1 for B = N; a quarter sphere (B on the horizon, α = 90°): ½.
        assert!((lambert_cone(0.0, FRAC_PI_2) - 1.0).abs() < 1e-15);
        assert!((lambert_cone(FRAC_PI_2, FRAC_PI_2) - 0.5).abs() < 1e-12);
        eprintln!("max |closed form − reduction| = {worst:.2e}");
    }

    #[test]
    fn lagarde_limits() {
        // Unoccluded (ao = 1): no occlusion at any angle or roughness.
        for r in [0.02, 0.2, 1.0] {
            for nv in [0.0, 0.3, 1.0] {
                assert_eq!(lagarde_specular_occlusion(nv, 1.0, r), 1.0);
            }
        }
        // Fully occluded: 0.
        assert_eq!(lagarde_specular_occlusion(0.5, 0.0, 0.2), 0.0);
        assert!((phong_roughness(0.5) - 0.5_f64.sqrt()).abs() < 1e-15);
    }
}
