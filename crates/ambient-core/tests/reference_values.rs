//! η against independent multiple-precision reference values (`tests/data/eta_reference.csv`,
//! made by `tests/data/eta_reference.py` with mpmath from the defining integral, 30 digits).

use ambient_core::eta::{eta, eta_closed_form, eta_quadrature};

fn reference() -> Vec<(f64, f64, f64)> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/data/eta_reference.csv");
    let text = std::fs::read_to_string(path).expect("tests/data/eta_reference.csv is committed");
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("theta_deg,n,eta"));
    lines
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().expect("number")).collect();
            (v[0], v[1], v[2])
        })
        .collect()
}

/// The closed form of eq. (16) at every integer n of the reference (0 … 10 000), θ every 5°.
/// Tolerance 1e-12 relative (the foundation issue's requirement): a positive, compensated sum of
/// at most 5 000 terms, each carrying ≤ ~2·r ulps from the recurrence, stays far inside it.
#[test]
fn closed_form_matches_multiprecision_reference() {
    let mut worst = 0.0_f64;
    let mut count = 0;
    for (t, n, e) in reference() {
        if n.fract() != 0.0 {
            continue;
        }
        let got = eta_closed_form(t.to_radians(), n as u32);
        let rel = ((got - e) / e).abs();
        worst = worst.max(rel);
        count += 1;
        assert!(rel <= 1e-12, "theta={t} n={n}: {got} vs {e} (rel {rel:.2e})");
    }
    assert!(count >= 200);
    eprintln!("closed form: {count} points, worst relative error {worst:.2e}");
}

/// The real-n quadrature at every reference point, integer or not (n up to 10 000).
/// Same 1e-12 tolerance: its trapezoidal error bound is ~1e-17 and rounding adds a few ulps.
#[test]
fn quadrature_matches_multiprecision_reference() {
    let mut worst = 0.0_f64;
    for (t, n, e) in reference() {
        for got in [eta_quadrature(t.to_radians(), n), eta(t.to_radians(), n)] {
            let rel = ((got - e) / e).abs();
            worst = worst.max(rel);
            assert!(rel <= 1e-12, "theta={t} n={n}: {got} vs {e} (rel {rel:.2e})");
        }
    }
    eprintln!("quadrature: worst relative error {worst:.2e}");
}

/// η against an independent Rust quadrature of the two-dimensional defining integral
/// (`reference::eta_defining_integral`), θ every 5° and integer and non-integer n up to 256.
/// Tolerance 1e-12 relative: the graded Gauss–Legendre reference agrees with the mpmath values to
/// ~6e-15 (checked below) and η itself is good to ~5e-15, so 1e-12 is a wide margin that still
/// catches any error in a formula or constant.
#[test]
fn eta_matches_two_dimensional_defining_integral() {
    let mut worst = 0.0_f64;
    for n in [0.0, 0.3, 1.0, 2.5, 7.0, 16.5, 64.0, 100.7, 256.0] {
        for t in (0..=90).step_by(5) {
            let theta = f64::from(t).to_radians();
            let r = ambient_core::reference::eta_defining_integral(theta, n);
            let got = eta(theta, n);
            let rel = ((got - r) / r).abs();
            worst = worst.max(rel);
            assert!(rel <= 1e-12, "theta={t} n={n}: {got} vs 2D {r} (rel {rel:.2e})");
        }
    }
    eprintln!("2D defining integral: worst relative difference {worst:.2e}");
}

/// The 2D reference itself against the multiple-precision values: tolerance 1e-11, two orders
/// above the ~6e-15 it reaches, since it is the yardstick of the test above.
#[test]
fn two_dimensional_reference_matches_multiprecision() {
    let mut worst = 0.0_f64;
    for (t, n, e) in reference().into_iter().filter(|&(t, n, _)| n <= 256.0 && t % 15.0 == 0.0) {
        let r = ambient_core::reference::eta_defining_integral(t.to_radians(), n);
        let rel = ((r - e) / e).abs();
        worst = worst.max(rel);
        assert!(rel <= 1e-11, "theta={t} n={n}: 2D {r} vs mpmath {e} (rel {rel:.2e})");
    }
    eprintln!("2D reference vs mpmath: worst relative difference {worst:.2e}");
}
