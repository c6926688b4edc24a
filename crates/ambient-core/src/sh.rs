//! Real spherical harmonics of bands 0–4 (25 coefficients), the basis the bake's
//! blocked-light transfer and an environment's projection share (docs/design.md §7).
//!
//! The basis is written in the scene's own axes (glTF: `y` up) with `z` as the polar axis of the
//! formulas (any choice spans the same functions band by band): band 0 `½√(1/π)`, band 1
//! `√(3/4π)·(y, z, x)`, band 2 `½√(15/π)·xy`, `½√(15/π)·yz`, `¼√(5/π)·(3z² − 1)`,
//! `½√(15/π)·xz`, `¼√(15/π)·(x² − y²)`, bands 3 and 4 likewise; coefficient `l(l+1) + m` is `Y_lm`, and
//! without the Condon–Shortley phase. They are computed by the associated Legendre recurrence in
//! `z` and the powers of `x + iy` (no trigonometry); the test checks orthonormality by quadrature
//! and the first bands against their closed forms. Twenty-five, not nine or sixteen:
//! the blocked light's bands 3 and 4 still carry a measured share of the error under real maps
//! (docs/design.md §7; docs/notebook/verification.md#bands-0-to-4-of-transfer).

use glam::DVec3;

/// The highest band.
pub const MAX_BAND: usize = 4;

/// Coefficients of bands `0..=MAX_BAND`.
pub const COEFFICIENTS: usize = (MAX_BAND + 1) * (MAX_BAND + 1);

/// The band `l` of coefficient `k` (`k = l(l+1) + m`).
pub const fn band(k: usize) -> usize {
    let mut l = 0;
    while (l + 1) * (l + 1) <= k {
        l += 1;
    }
    l
}

/// `A_l`: the clamped cosine's convolution weight of band `l` (Ramamoorthi & Hanrahan 2001:
/// `π`, `2π/3`, `π/4`, 0 for odd `l > 1`, `2π(−1)^{l/2−1} l! / ((l+2)(l−1) 2^l ((l/2)!)²)` for
/// even `l`), so that the irradiance of an environment with coefficients `L_lm` is
/// `E(N) = Σ A_l L_lm Y_lm(N)`.
pub fn cosine_band(l: usize) -> f64 {
    use std::f64::consts::PI;
    match l {
        0 => PI,
        1 => 2.0 * PI / 3.0,
        l if l % 2 == 1 => 0.0,
        l => {
            let fact = |n: usize| (1..=n).map(|k| k as f64).product::<f64>();
            let sign = if (l / 2) % 2 == 1 { 1.0 } else { -1.0 };
            2.0 * PI * sign * fact(l) / ((l + 2) as f64 * (l - 1) as f64 * 2f64.powi(l as i32) * fact(l / 2).powi(2))
        }
    }
}

/// The [`COEFFICIENTS`] basis functions at the unit direction `d`.
pub fn basis(d: DVec3) -> [f64; COEFFICIENTS] {
    let mut out = [0.0; COEFFICIENTS];
    let (x, y, z) = (d.x, d.y, d.z);
    let inv4pi = 1.0 / (4.0 * std::f64::consts::PI);
    // (x + iy)^m, the azimuthal factor with sin^m θ folded in.
    let (mut c, mut s) = (1.0, 0.0);
    // Q_m^m = (2m − 1)!!, Legendre's P_l^m / sin^m θ.
    let mut qmm = 1.0;
    for m in 0..=MAX_BAND {
        if m > 0 {
            (c, s) = (c * x - s * y, c * y + s * x);
            qmm *= (2 * m - 1) as f64;
        }
        let (mut q_prev, mut q) = (0.0, qmm);
        for l in m..=MAX_BAND {
            if l == m + 1 {
                (q_prev, q) = (q, z * (2 * m + 1) as f64 * qmm);
            } else if l > m + 1 {
                let next = ((2 * l - 1) as f64 * z * q - (l + m - 1) as f64 * q_prev) / (l - m) as f64;
                (q_prev, q) = (q, next);
            }
            // K_l^m = √((2l+1)/4π · (l−m)!/(l+m)!).
            let ratio: f64 = ((l - m + 1)..=(l + m)).map(|k| k as f64).product();
            let k = ((2 * l + 1) as f64 * inv4pi / ratio).sqrt();
            let centre = l * (l + 1);
            if m == 0 {
                out[centre] = k * q;
            } else {
                out[centre + m] = std::f64::consts::SQRT_2 * k * c * q;
                out[centre - m] = std::f64::consts::SQRT_2 * k * s * q;
            }
        }
    }
    out
}

/// `Σ A_l c_lm Y_lm(N)`: the irradiance at normal `n` of an environment with (one channel's)
/// coefficients `c`.
pub fn irradiance(c: &[f64; COEFFICIENTS], n: DVec3) -> f64 {
    let y = basis(n);
    (0..COEFFICIENTS).map(|k| cosine_band(band(k)) * c[k] * y[k]).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// A product quadrature over the sphere: Gauss–Legendre in cos θ, the trapezoid rule in φ
    /// (exact for the trigonometric polynomials of these degrees).
    fn sphere(mut f: impl FnMut(DVec3, f64)) {
        let rule = gauss_quad::GaussLegendre::new(24.try_into().unwrap());
        for (z, w) in rule.iter() {
            let r = (1.0 - z * z).sqrt();
            for k in 0..48 {
                let phi = 2.0 * PI * f64::from(k) / 48.0;
                f(DVec3::new(r * phi.cos(), r * phi.sin(), *z), w * 2.0 * PI / 48.0);
            }
        }
    }

    #[test]
    fn the_basis_is_orthonormal_over_the_sphere() {
        let mut gram = [[0.0; COEFFICIENTS]; COEFFICIENTS];
        sphere(|d, w| {
            let y = basis(d);
            for i in 0..COEFFICIENTS {
                for j in 0..COEFFICIENTS {
                    gram[i][j] += y[i] * y[j] * w;
                }
            }
        });
        for (i, row) in gram.iter().enumerate() {
            for (j, g) in row.iter().enumerate() {
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((g - want).abs() < 1e-12, "<Y{i}, Y{j}> = {g}");
            }
        }
    }

    /// The clamped cosine's coefficients by quadrature: `∫ max(N·ω, 0) Y_lm(ω) dω = A_l Y_lm(N)`
    /// (the Funk–Hecke theorem with Ramamoorthi–Hanrahan's `A_l`). The kink at the terminator
    /// limits a product rule to about 1e-5 here; 2e-4 leaves room without hiding a wrong weight
    /// (the nearest wrong value, a band's weight off by 1 %, is 5e-3 away).
    #[test]
    fn the_clamped_cosine_projects_to_ramamoorthi_hanrahans_weights() {
        for n in [DVec3::Y, DVec3::new(0.3, -0.5, 0.81).normalize(), DVec3::new(-1.0, 0.2, 0.1).normalize()] {
            let mut c = [0.0; COEFFICIENTS];
            // The kink at the terminator limits the product rule: a fine one.
            let rule = gauss_quad::GaussLegendre::new(200.try_into().unwrap());
            for (z, w) in rule.iter() {
                let r = (1.0 - z * z).sqrt();
                for k in 0..400 {
                    let phi = 2.0 * PI * f64::from(k) / 400.0;
                    let d = DVec3::new(r * phi.cos(), r * phi.sin(), *z);
                    let y = basis(d);
                    for (ck, yk) in c.iter_mut().zip(y) {
                        *ck += n.dot(d).max(0.0) * yk * w * 2.0 * PI / 400.0;
                    }
                }
            }
            let y = basis(n);
            for k in 0..COEFFICIENTS {
                let want = cosine_band(band(k)) * y[k];
                assert!((c[k] - want).abs() < 2e-4, "N {n}: coefficient {k} {} against {want}", c[k]);
            }
        }
        // The weights themselves: π, 2π/3, π/4, 0, −π/24.
        let want = [PI, 2.0 * PI / 3.0, PI / 4.0, 0.0, -PI / 24.0];
        for (l, w) in want.into_iter().enumerate() {
            assert!((cosine_band(l) - w).abs() < 1e-15, "A_{l} = {}", cosine_band(l));
        }
    }

    #[test]
    fn the_first_bands_are_their_closed_forms() {
        let d = DVec3::new(0.3, -0.5, 0.81).normalize();
        let (x, y, z) = (d.x, d.y, d.z);
        let want = [
            0.282_094_791_773_878_14,
            0.488_602_511_902_919_9 * y,
            0.488_602_511_902_919_9 * z,
            0.488_602_511_902_919_9 * x,
            1.092_548_430_592_079_2 * x * y,
            1.092_548_430_592_079_2 * y * z,
            0.315_391_565_252_520_04 * (3.0 * z * z - 1.0),
            1.092_548_430_592_079_2 * x * z,
            0.546_274_215_296_039_6 * (x * x - y * y),
            // Band 3 (Sloan 2008, without the Condon–Shortley phase).
            0.590_043_589_926_643_5 * y * (3.0 * x * x - y * y),
            2.890_611_442_640_554 * x * y * z,
            0.457_045_799_464_465_8 * y * (5.0 * z * z - 1.0),
            0.373_176_332_590_115_4 * z * (5.0 * z * z - 3.0),
            0.457_045_799_464_465_8 * x * (5.0 * z * z - 1.0),
            1.445_305_721_320_277 * z * (x * x - y * y),
            0.590_043_589_926_643_5 * x * (x * x - 3.0 * y * y),
        ];
        for (k, (a, b)) in basis(d).iter().zip(want).enumerate() {
            assert!((a - b).abs() < 1e-12, "Y{k}: {a} against {b}");
        }
    }

    #[test]
    fn a_constant_and_a_linear_environment_give_their_closed_form_irradiance() {
        // L(ω) = a + b·ω_y: projected, then E(N) = π a + (2π/3) b N_y exactly (bands 0 and 1).
        let (a, b) = (0.7, 0.4);
        let mut c = [0.0; COEFFICIENTS];
        sphere(|d, w| {
            for (ck, yk) in c.iter_mut().zip(basis(d)) {
                *ck += (a + b * d.y) * yk * w;
            }
        });
        for n in [DVec3::Y, DVec3::NEG_Y, DVec3::X, DVec3::new(0.2, 0.6, -0.77).normalize()] {
            let want = PI * a + 2.0 * PI / 3.0 * b * n.y;
            assert!((irradiance(&c, n) - want).abs() < 1e-12, "{n}");
        }
    }
}
