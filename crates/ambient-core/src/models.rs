//! The ambient reflection models of DESIGN.md §2 as plain CPU functions (radiance towards the eye,
//! ambient light only), with the corrected diffuse constant.

use std::f64::consts::PI;

/// `∫_{H(N)} (N·L) dω = ∫_0^{2π} ∫_0^{π/2} cos α sin α dα dβ = π`.
///
/// **Erratum:** the paper's eq. (6) prints `2π i_a k_dL` for the convex Lambert term; the hemisphere
/// integral of the cosine is `π`, not `2π` (the `2π` is the solid angle `∫_{H} dω`, eq. (2)).
/// Consequently "traditional equals generalised" for convex objects holds with `k_a = k_d / 2`.
pub const LAMBERT_CONVEX_INTEGRAL: f64 = PI;

/// Solid angle of the hemisphere, `∫_{H(N)} dω = 2π` (eq. (2) for a convex point).
pub const HEMISPHERE_SOLID_ANGLE: f64 = 2.0 * PI;

/// Traditional ambient term with ambient occlusion: `k_a · 2π i_a · V_u` (eqs. (1), (2)).
pub fn traditional(k_a: f64, i_a: f64, v_u: f64) -> f64 {
    k_a * HEMISPHERE_SOLID_ANGLE * i_a * v_u
}

/// Generalised Lambert ambient term: `k_d · π i_a · V_c` (eq. (5), corrected eq. (6)), where
/// `V_c = (1/π) ∫_Π (N·L) dω` is the cosine-weighted visibility.
pub fn lambert(k_d: f64, i_a: f64, v_c: f64) -> f64 {
    k_d * LAMBERT_CONVEX_INTEGRAL * i_a * v_c
}

/// Generalised Phong ambient term of a convex surface (eqs. (9), (16)):
/// `k_d · π i_a · V_c + k_s · 2π i_a · η(θ, n)`, `θ` in radians.
pub fn phong(k_d: f64, k_s: f64, n: f64, i_a: f64, v_c: f64, theta: f64) -> f64 {
    lambert(k_d, i_a, v_c) + k_s * HEMISPHERE_SOLID_ANGLE * i_a * crate::eta::eta(theta, n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    /// Gauss–Legendre-free check: a midpoint rule in (α, β) over the hemisphere of the cosine.
    /// The integrand `cos α sin α` is smooth, so the midpoint rule's error is `O(h²)`:
    /// with 2000 steps in α it is ≈ (π/2)³/(24·2000²) ≈ 4e-8, hence the 1e-6 tolerance.
    #[test]
    fn convex_lambert_integral_is_pi_not_two_pi() {
        let steps = 2000;
        let h = FRAC_PI_2 / f64::from(steps);
        // The β integral of a β-independent integrand is exactly 2π.
        let integral: f64 = (0..steps)
            .map(|i| {
                let a = (f64::from(i) + 0.5) * h;
                a.cos() * a.sin() * h
            })
            .sum::<f64>()
            * 2.0
            * PI;
        assert!((integral - LAMBERT_CONVEX_INTEGRAL).abs() < 1e-6, "{integral}");
        assert!((integral - 2.0 * PI).abs() > 3.0, "the paper's 2π is wrong");
    }

    /// A second, independent route: by Archimedes' hat-box theorem `z = cos α` is uniform in
    /// `[0, 1]` for uniform directions on the hemisphere, so `∫ (N·L) dω = 2π · E[z]`. Stratified
    /// samples of `z` (midpoint rule of a linear function) make the estimate exact up to rounding:
    /// tolerance 1e-12.
    #[test]
    fn convex_lambert_integral_by_equal_area_sampling() {
        let k = 100_000u32;
        let mean_z = (0..k).map(|i| (f64::from(i) + 0.5) / f64::from(k)).sum::<f64>() / f64::from(k);
        let integral = HEMISPHERE_SOLID_ANGLE * mean_z;
        assert!((integral - PI).abs() < 1e-12, "{integral}");
    }

    /// With the corrected constants, traditional = generalised Lambert for a convex point when
    /// `k_a = k_d / 2` (and `V_u = V_c = 1`).
    #[test]
    fn traditional_matches_lambert_with_half_kd_when_convex() {
        let k_d = 0.8;
        assert!((traditional(k_d / 2.0, 1.3, 1.0) - lambert(k_d, 1.3, 1.0)).abs() < 1e-15);
    }

    /// The convex Phong term is the Lambert term plus `k_s 2π i_a η`; at θ = 0 that is
    /// `k_s 2π i_a / (n+1)`.
    #[test]
    fn phong_adds_eta() {
        let v = phong(0.5, 0.25, 3.0, 2.0, 1.0, 0.0);
        let expect = 0.5 * PI * 2.0 + 0.25 * 2.0 * PI * 2.0 / 4.0;
        assert!((v - expect).abs() < 1e-13);
    }
}
