//! Slow, independent reference evaluations for tests: the defining integrals computed directly in
//! two dimensions, with none of the reductions used by [`crate::eta`].

use std::f64::consts::{FRAC_PI_2, PI};
use std::num::NonZeroUsize;
use std::sync::OnceLock;

use gauss_quad::legendre::GaussLegendre;

/// Gauss–Legendre points per panel.
const DEGREE: usize = 16;
/// Geometric grading levels towards each end of an interval (smallest panel 2⁻²⁴ of it).
const LEVELS: i32 = 24;

fn rule() -> &'static GaussLegendre {
    static RULE: OnceLock<GaussLegendre> = OnceLock::new();
    RULE.get_or_init(|| GaussLegendre::new(NonZeroUsize::new(DEGREE).unwrap_or(NonZeroUsize::MIN)))
}

/// `∫_a^b f` by composite Gauss–Legendre on panels graded geometrically (ratio ½) towards both
/// ends, which is robust to the algebraic endpoint singularities (`(x − a)^ν`, `√(x − a)`) that the
/// clamp and the horizon produce: the error of such a rule falls geometrically with the number of
/// levels for any `ν > −1` (Schwab, "p- and hp-FEM", §4.2).
pub fn graded_integral(f: impl Fn(f64) -> f64, a: f64, b: f64) -> f64 {
    if b <= a {
        return 0.0;
    }
    let mid = 0.5 * (a + b);
    let half = 0.5 * (b - a);
    let mut cuts = vec![a, mid, b];
    for k in 1..=LEVELS {
        let d = half * 0.5_f64.powi(k);
        cuts.push(a + d);
        cuts.push(b - d);
    }
    cuts.sort_by(f64::total_cmp);
    cuts.windows(2).map(|w| rule().integrate(w[0], w[1], &f)).sum()
}

/// η(θ, n) straight from eq. (8) with the clamp of eq. (9), in the paper's own coordinates about
/// the normal `N = y`: `L = (sin α cos β, cos α, sin α sin β)`, `R_a = 2N(N·L) − L`,
/// `V = (sin θ, cos θ, 0)`, so `R_a·V = cos α cos θ − sin α sin θ cos β` and
///
/// ```text
/// η = (1/2π) ∫_0^{π/2} sin α ∫_0^{2π} max(R_a·V, 0)^n dβ dα.
/// ```
///
/// The clamp is respected by integrating `β` only where `R_a·V > 0` (`β ∈ [β₀, 2π − β₀]`,
/// `cos β₀ = cot α cot θ`), and `α` is split at the kink `α = π/2 − θ` and at the peak `α = θ`.
/// About 10⁶ integrand calls per value. `θ` in radians.
pub fn eta_defining_integral(theta: f64, n: f64) -> f64 {
    let (st, ct) = theta.sin_cos();
    let inner = |alpha: f64| -> f64 {
        let (sa, ca) = alpha.sin_cos();
        let rv = |beta: f64| (ca * ct - sa * st * beta.cos()).max(0.0).powf(n);
        // R·V increases with β on [0, π]; it is positive for cos β < cot α cot θ.
        let k = if sa * st == 0.0 { f64::INFINITY } else { (ca * ct) / (sa * st) };
        let beta0 = if k >= 1.0 { 0.0 } else { k.acos() };
        // Symmetry β ↔ 2π − β doubles the [β₀, π] part.
        2.0 * sa * graded_integral(rv, beta0, PI)
    };
    let mut cuts = [0.0, FRAC_PI_2 - theta, theta, FRAC_PI_2];
    cuts.sort_by(f64::total_cmp);
    let total: f64 = cuts.windows(2).map(|w| graded_integral(inner, w[0], w[1])).sum();
    total / (2.0 * PI)
}

/// `S(δ, α, n)`, the cone model's specular integral, straight from its definition, in coordinates about the cap's
/// axis `A` (not about `V`, as the production code): `L` at polar angle `ρ ∈ [0, α]` from `A` and
/// azimuth `ψ`, so `R·V = cos ρ cos δ + sin ρ sin δ cos ψ` and
///
/// ```text
/// S = (1/2π) ∫_0^α sin ρ ∫_0^{2π} max(R·V, 0)^n dψ dρ.
/// ```
///
/// `R·V` falls with `ψ` on `[0, π]` and is positive for `cos ψ > −cot ρ cot δ`; `ρ` is split where
/// that bound leaves `[−1, 1]` (`ρ = |π/2 − δ|`) and at the lobe's peak `ρ = δ`. Angles in radians.
pub fn cone_specular_2d(delta: f64, alpha: f64, n: f64) -> f64 {
    let (sd, cd) = delta.sin_cos();
    let inner = |rho: f64| -> f64 {
        let (sr, cr) = rho.sin_cos();
        let rv = |psi: f64| (cr * cd + sr * sd * psi.cos()).max(0.0).powf(n);
        let psi0 = if sr * sd == 0.0 {
            if cr * cd > 0.0 { PI } else { 0.0 }
        } else {
            (-(cr * cd) / (sr * sd)).clamp(-1.0, 1.0).acos()
        };
        2.0 * sr * graded_integral(rv, 0.0, psi0)
    };
    let mut cuts: Vec<f64> =
        [0.0, (FRAC_PI_2 - delta).abs(), delta, alpha].into_iter().filter(|&c| c <= alpha).collect();
    cuts.sort_by(f64::total_cmp);
    cuts.dedup();
    let total: f64 = cuts.windows(2).map(|w| graded_integral(inner, w[0], w[1])).sum();
    total / (2.0 * PI)
}

/// `(n+1)/(2π) ∫ max(ω·R, 0)^n dω` over the directions `ω` of the hemisphere `z > 0` that `inside`
/// accepts — the lobe fraction `g` of an arbitrary unblocked set — by the midpoint rule on a
/// `steps.0 × steps.1` equal-area grid (`z = cos θ` and `φ` uniform). Membership is exact, so the
/// error is at the set's edges, `O(1/steps)` of their length.
pub fn lobe_fraction_where(r: glam::DVec3, n: f64, steps: (u32, u32), inside: impl Fn(glam::DVec3) -> bool) -> f64 {
    let (nz, nphi) = steps;
    let mut sum = 0.0;
    for i in 0..nz {
        let z = (f64::from(i) + 0.5) / f64::from(nz);
        let s = (1.0 - z * z).sqrt();
        for j in 0..nphi {
            let phi = 2.0 * PI * (f64::from(j) + 0.5) / f64::from(nphi);
            let w = glam::DVec3::new(s * phi.cos(), s * phi.sin(), z);
            if inside(w) {
                sum += w.dot(r).max(0.0).powf(n);
            }
        }
    }
    // Each cell has solid angle 2π / (nz · nphi); g = (n+1)/(2π) · the integral.
    (n + 1.0) * sum / f64::from(nz * nphi)
}

/// Point `k` of the R2 low-discrepancy sequence in `[0, 1)²` (Roberts 2018: additive recurrence
/// with the inverse powers of the plastic number), for test points aligned with no grid.
pub fn r2(k: u32) -> (f64, f64) {
    const A1: f64 = 0.754_877_666_246_692_7;
    const A2: f64 = 0.569_840_290_998_053_2;
    let frac = |x: f64| x - x.floor();
    let k = f64::from(k);
    (frac(0.5 + k * A1), frac(0.5 + k * A2))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Sanity of the reference itself on the paper's analytic cases, including the n = 0 case
    /// where the clamp leaves a discontinuous integrand. Tolerance 1e-10 relative: 16-point
    /// Gauss–Legendre on 24-level graded panels is exact to ~1e-13 on these smooth pieces.
    #[test]
    fn reference_reproduces_analytic_cases() {
        for i in (0..=90).step_by(15) {
            let t = f64::from(i).to_radians();
            let e0 = eta_defining_integral(t, 0.0);
            let e1 = eta_defining_integral(t, 1.0);
            assert!(((e0 - (1.0 - t / PI)) / e0).abs() < 1e-10, "n=0 θ={i}: {e0}");
            assert!(((e1 - (1.0 + t.cos()) / 4.0) / e1).abs() < 1e-10, "n=1 θ={i}: {e1}");
        }
    }
}
