//! The cone integrals of `ambient_core::cone` against independent computations: the
//! two-dimensional definition integrated in coordinates about the cap's axis
//! (`reference::cone_specular_2d`), and a Monte Carlo estimate over the sphere.

use std::f64::consts::{FRAC_PI_2, PI};

use ambient_core::cone::{cone_g, lambert_cone};
use ambient_core::reference::cone_specular_2d;

/// Point `k` of a 3-D additive recurrence (Roberts' R3, inverse powers of the root of x⁴ = x + 1),
/// so the test points align with no grid and hit every part of the domain.
fn r3(k: u32) -> [f64; 3] {
    const G: f64 = 1.220_744_084_605_759_5;
    let a = [1.0 / G, 1.0 / (G * G), 1.0 / (G * G * G)];
    let k = f64::from(k);
    a.map(|ai| (0.5 + k * ai).fract())
}

/// 1-D reduction (production) vs 2-D definition (reference): both are Gauss–Legendre on graded
/// panels, exact to ~1e-11 on these integrands; 1e-8 absolute on g ∈ [0, 1] leaves room for the
/// 2-D rule's error on the narrowest lobes (n = 1024, lobe width 0.03 rad).
#[test]
fn one_dimensional_reduction_matches_the_definition() {
    let mut worst = (0.0_f64, [0.0; 3]);
    for k in 0..120 {
        let [u, v, w] = r3(k);
        let delta = u * PI;
        let alpha = v * FRAC_PI_2;
        let n = (w * 1025f64.ln()).exp() - 1.0;
        let fast = cone_g(delta, alpha, n);
        let slow = (n + 1.0) * cone_specular_2d(delta, alpha, n);
        let d = (fast - slow).abs();
        if d > worst.0 {
            worst = (d, [delta.to_degrees(), alpha.to_degrees(), n]);
        }
        assert!(d < 1e-8, "δ={delta} α={alpha} n={n}: 1-D {fast} vs 2-D {slow}");
    }
    // Points on the rim (δ = α), where the integrand is least smooth, and the cases the LUT's
    // edges hold.
    for (delta, alpha, n) in [(0.5, 0.5, 100.0), (1.2, 1.2, 3.0), (FRAC_PI_2, FRAC_PI_2, 1024.0), (0.01, 0.01, 1024.0)]
    {
        let d = (cone_g(delta, alpha, n) - (n + 1.0) * cone_specular_2d(delta, alpha, n)).abs();
        assert!(d < 1e-8, "rim δ=α={alpha} n={n}: {d:e}");
    }
    eprintln!("max |1-D − 2-D| of g_c over 124 points: {:.2e} at (δ°, α°, n) = {:?}", worst.0, worst.1);
}

/// Monte Carlo over the unit sphere, uniform directions, fixed seed: a check that owes nothing to
/// either quadrature. 400 000 samples per value (standard errors 1e-3 to 4e-3 here); each value
/// must lie within 5 standard errors estimated from the samples themselves (a false alarm has
/// probability ~6e-7 per value).
#[test]
fn monte_carlo_agrees() {
    let mut rng = fastrand_like(7);
    // V = z, B′ in the xz-plane at angle δ from z; ∫ f dω / 2π = 4π E[f] / 2π = 2 E[f].
    for (delta, alpha, n) in [(0.3_f64, 1.0_f64, 2.0), (1.1, 0.6, 5.0), (0.9, 1.5, 10.0), (1.6, 0.8, 1.0)] {
        let (mean, se) = cap_mean(&mut rng, delta, alpha, |z| 2.0 * (n + 1.0) * z.max(0.0).powf(n));
        let exact = cone_g(delta, alpha, n);
        assert!((mean - exact).abs() < 5.0 * se, "δ={delta} α={alpha} n={n}: MC {mean} ± {se} vs {exact}");
    }
    // The clipped cap's cosine integral by the same sampler: N = z, B at angle β;
    // (1/π) ∫ max(z, 0) dω = 4 E[…].
    for (beta, alpha) in [(0.2, 0.5), (1.0, 1.0), (1.5, 0.4), (2.0, 0.7), (0.8, FRAC_PI_2)] {
        let (mean, se) = cap_mean(&mut rng, beta, alpha, |z| 4.0 * z.max(0.0));
        let exact = lambert_cone(beta, alpha);
        assert!((mean - exact).abs() < 5.0 * se, "β={beta} α={alpha}: MC {mean} ± {se} vs {exact}");
    }
}

/// Mean and standard error of `[L ∈ cap] · f(L_z)` over 400 000 uniform directions `L` on the
/// sphere, the cap of aperture `alpha` around the axis at angle `tilt` from z in the xz-plane.
fn cap_mean(rng: &mut impl FnMut() -> f64, tilt: f64, alpha: f64, f: impl Fn(f64) -> f64) -> (f64, f64) {
    let (axis_x, axis_z) = (tilt.sin(), tilt.cos());
    let samples = 400_000;
    let (mut sum, mut sum_sq) = (0.0, 0.0);
    for _ in 0..samples {
        let z = 2.0 * rng() - 1.0;
        let phi = 2.0 * PI * rng();
        let r = (1.0 - z * z).max(0.0).sqrt();
        let in_cap = r * phi.cos() * axis_x + z * axis_z >= alpha.cos();
        let x = if in_cap { f(z) } else { 0.0 };
        sum += x;
        sum_sq += x * x;
    }
    let mean = sum / f64::from(samples);
    (mean, ((sum_sq / f64::from(samples) - mean * mean) / f64::from(samples)).sqrt())
}

/// A small deterministic generator (SplitMix64), so this test needs no dependency.
fn fastrand_like(seed: u64) -> impl FnMut() -> f64 {
    let mut state = seed;
    move || {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}
