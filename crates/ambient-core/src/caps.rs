//! The two-cap specular model beyond the paper (docs/design.md §5): the Phong lobe integrated over a
//! per-vertex combination of two spherical caps, chosen and weighted at bake time, instead of the
//! single unblocked cone of [`crate::cone`]. With `g = (n+1)·S` as in the cone table, `R` the view
//! mirrored about `N` (the shader equivalently mirrors the caps' axes), `θ = angle(N, V)`,
//! `g_k = g_c(angle(R, A_k), α_k, n)` the lobe over cap `k` and `g_h = (n+1)·η(θ, n)` the lobe over
//! the hemisphere:
//!
//! ```text
//! g = clamp(w_1 g_1 + w_2 g_2 + w_h g_h, 0, g_h),   (w_1, w_2, w_h) = weights(s)
//! ```
//!
//! One number `s ∈ [0, 2]` per vertex sets the weights, and two families of configurations are
//! represented by it:
//!
//! * `s ∈ [0, 1]`, **unblocked cap and occluder cap**: cap 1 is the cone `C(B, α_u)`,
//!   `cos α_u = 1 − V_u`; cap 2 the *occluder cap* `C(O, α_o)` around the mean blocked direction
//!   `O = normalize(πN − ∫_Π ω dω)` (`∫_{H(N)} ω dω = πN`) with `cos α_o = V_u`, the blocked set's
//!   solid angle; `g = s·g_1 + (1 − s)(g_h − g_2)`. At `s = 1` the cone model (exact in a well), at
//!   `s = 0` the hemisphere minus the occluder (exact under one compact hovering object).
//! * `s ∈ [1, 2]`, **two unblocked caps**: the unblocked directions in two clusters, each a cap of
//!   its cluster's solid angle around its mean direction; `g = g_1 + (s − 1)·g_2` (exact for two
//!   openings, skylights, a gap on each side).
//!
//! `weights(s) = (min(s, 1), s − 1, 1 − min(s, 1))` covers both, and is continuous at `s = 1`
//! (where `w_2 = 0`): interpolated across a triangle whose vertices chose different families, the
//! weights pass through the single cone. The bake (`ambient_bake::specular_fit`) fits `s` in each
//! family by least squares against the lobe integrals of the vertex's own rays and keeps the family
//! that fits better. The outer clamp keeps the result a lobe fraction of the hemisphere; the caps
//! are not clipped to the hemisphere (the table has three parameters).
//!
//! [`FixedExponent`] tabulates `g_c` and `(n+1)·η` at one exponent for the bake's fit (thousands of
//! evaluations per vertex); [`HorizonFit`] gives the shader `g_h` without a texture fetch. Both
//! are measured against the exact functions by tests.

use std::f64::consts::{FRAC_PI_2, PI};

use crate::cone::cone_g;

/// The caps' weights `(w_1, w_2, w_h)` of the mix `s` (clamped to `[0, 2]`).
pub fn weights(s: f64) -> (f64, f64, f64) {
    let s = s.clamp(0.0, 2.0);
    let w1 = s.min(1.0);
    (w1, s - 1.0, 1.0 - w1)
}

/// The model in `g` units from the two caps' lobe fractions and the hemisphere's:
/// `clamp(w_1 g_1 + w_2 g_2 + w_h g_h, 0, g_h)`.
pub fn combine(s: f64, g1: f64, g2: f64, gh: f64) -> f64 {
    let (w1, w2, wh) = weights(s);
    (w1 * g1 + w2 * g2 + wh * gh).clamp(0.0, gh.max(0.0))
}

/// The two-cap model in `g` units, exactly: each cap `(δ_k, α_k)` is its axis's angle from `R`
/// and its aperture (radians), `θ` the view angle.
pub fn caps_g(s: f64, theta: f64, cap1: (f64, f64), cap2: (f64, f64), n: f64) -> f64 {
    combine(s, cone_g(cap1.0, cap1.1, n), cone_g(cap2.0, cap2.1, n), crate::eta::g(theta, n))
}

/// The aperture of the occluder cap from `V_u`: `cos α_o = V_u` (its solid angle is `2π(1 − V_u)`).
pub fn occluder_cos_alpha(v_u: f64) -> f64 {
    v_u.clamp(0.0, 1.0)
}

/// The cosine of the aperture of a cap of solid angle `omega`: `1 − Ω/2π`.
pub fn cap_cos_alpha(omega: f64) -> f64 {
    (1.0 - omega / (2.0 * PI)).clamp(0.0, 1.0)
}

/// Coefficients of [`HorizonFit`]: a polynomial of degree 11.
pub const HORIZON_TERMS: usize = 12;

/// Chebyshev nodes the fit interpolates `g` at before it is truncated to [`HORIZON_TERMS`] terms.
const HORIZON_NODES: usize = 32;

/// `(n+1)·η(θ, n)` — the part of the lobe about `R` above the horizon — as a function of
/// `x = N·V = cos θ` at one exponent, as a polynomial for the shader (rebuilt when `n` changes:
/// no lookup at all). The vertex stage evaluates it with its first two derivatives and hands each
/// fragment the quadratic [`HorizonFit::expansion`]: on llvmpipe the 13 coefficients read per
/// fragment are uniform loads, each with a bounds check (docs/notebook/renderer.md#the-horizon-term-per-vertex).
///
/// The fit covers `x ∈ [0, X]`, `X = min(1, 4/√(n+1))`: beyond, less than 10⁻⁴ of the lobe is
/// below the horizon (the lobe is close to a Gaussian of width `1/√n` in angle, and 4 widths leave
/// `Φ(−4) ≈ 3·10⁻⁵`). Its variable is `q = 1 − √(1 − x/X)`, which removes the square-root
/// behaviour at `x = 1` of small exponents (for `n = 0`, `g = 1 − θ/π` and `θ ≈ √(2(1 − x))`), so
/// that `g(q)` is smooth, and of nearly one shape for every large `n` (a clipped Gaussian spread
/// over `[0, X]`). `g` is interpolated at 32 Chebyshev nodes of `q`, the series truncated to
/// degree 11 (near-best in the maximum norm, as the coefficients fall off), and rewritten in
/// powers of `t = 2q − 1` for Horner's rule in `f32`. The error is measured against the exact
/// function by a test.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HorizonFit {
    /// Coefficients of `t⁰ … t¹¹`.
    pub coeffs: [f32; HORIZON_TERMS],
    /// `1 / X`.
    pub inv_x: f32,
}

impl HorizonFit {
    /// The fit of exponent `n` (finite, ≥ 0).
    pub fn new(n: f64) -> Self {
        let x_max = (4.0 / (n + 1.0).sqrt()).min(1.0);
        let g_of_t = |t: f64| {
            let q = 0.5 * (t + 1.0);
            let x = x_max * (1.0 - (1.0 - q) * (1.0 - q));
            crate::eta::g(x.clamp(0.0, 1.0).acos(), n)
        };
        // Chebyshev interpolation: c_k = (2/N) Σ_j g(t_j) T_k(t_j), t_j = cos(π(j + ½)/N).
        let nodes: Vec<(f64, f64)> = (0..HORIZON_NODES)
            .map(|j| {
                let a = PI * (j as f64 + 0.5) / HORIZON_NODES as f64;
                (a, g_of_t(a.cos()))
            })
            .collect();
        let cheb: Vec<f64> = (0..HORIZON_TERMS)
            .map(|k| {
                let sum: f64 = nodes.iter().map(|&(a, g)| g * (k as f64 * a).cos()).sum();
                sum * 2.0 / HORIZON_NODES as f64 * if k == 0 { 0.5 } else { 1.0 }
            })
            .collect();
        // Σ c_k T_k(t) in powers of t, with T_0 = 1, T_1 = t and T_{k+1} = 2t T_k − T_{k−1}.
        let mut power = [0.0f64; HORIZON_TERMS];
        let (mut prev, mut cur) = ([0.0f64; HORIZON_TERMS], [0.0f64; HORIZON_TERMS]);
        (prev[0], cur[1]) = (1.0, 1.0);
        power[0] = cheb[0];
        for (k, &c) in cheb.iter().enumerate().skip(1) {
            if k > 1 {
                let mut next = [0.0f64; HORIZON_TERMS];
                for i in 0..HORIZON_TERMS {
                    next[i] = if i > 0 { 2.0 * cur[i - 1] } else { 0.0 } - prev[i];
                }
                (prev, cur) = (cur, next);
            }
            for (p, t) in power.iter_mut().zip(cur) {
                *p += c * t;
            }
        }
        HorizonFit { coeffs: power.map(|c| c as f32), inv_x: (1.0 / x_max) as f32 }
    }

    /// The fit's variable `t = 2q − 1 = 1 − 2√(1 − N·V/X)` (`horizon_t` in `shaders/ambient.wgsl`).
    pub fn t(&self, n_dot_v: f32) -> f32 {
        1.0 - 2.0 * (1.0 - n_dot_v.clamp(0.0, 1.0) * self.inv_x).max(0.0).sqrt()
    }

    /// The polynomial at `N·V`, by Horner's rule in `f32`.
    pub fn sample(&self, n_dot_v: f32) -> f32 {
        let t = self.t(n_dot_v);
        self.coeffs.iter().rev().fold(0.0, |acc, &c| acc * t + c)
    }

    /// The polynomial's Taylor expansion to second order about the `t` of `n_dot_v`, rewritten in
    /// powers of `t`: `[a₀, a₁, a₂]`, `g ≈ a₀ + a₁ t + a₂ t²`. This is what the renderer does: each
    /// vertex expands the fit at its own `N·V` (`horizon_expansion` in `shaders/ambient.wgsl`, same
    /// arithmetic), the three coefficients are interpolated, and each fragment evaluates the
    /// quadratic at its own `t` ([`HorizonFit::sample_expansion`]). Interpolated expansions are
    /// again an expansion of each vertex's, so a fragment's error is the Taylor remainder
    /// `|P'''| Δt³ / 6` at its distance `Δt` from the vertices, not the interpolation error of `g`.
    pub fn expansion(&self, n_dot_v: f32) -> [f32; 3] {
        let t0 = self.t(n_dot_v);
        let (mut p, mut d, mut dd) = (0.0f32, 0.0f32, 0.0f32);
        for &c in self.coeffs.iter().rev() {
            dd = dd * t0 + d;
            d = d * t0 + p;
            p = p * t0 + c;
        }
        // p = P(t₀), d = P'(t₀), dd = P''(t₀)/2.
        [p - d * t0 + dd * t0 * t0, d - 2.0 * dd * t0, dd]
    }

    /// An [`HorizonFit::expansion`] (or a blend of several) at `N·V`: what a fragment computes.
    pub fn sample_expansion(&self, a: [f32; 3], n_dot_v: f32) -> f32 {
        let t = self.t(n_dot_v);
        (a[2] * t + a[1]) * t + a[0]
    }

    /// The fit as the uniform block lays it out: the coefficients four to a `vec4`, then `inv_x`.
    pub fn packed(&self) -> [[f32; 4]; HORIZON_VEC4S] {
        let mut out = [[0.0; 4]; HORIZON_VEC4S];
        for (i, v) in self.coeffs.iter().chain(std::iter::once(&self.inv_x)).enumerate() {
            out[i / 4][i % 4] = *v;
        }
        out
    }
}

/// `vec4`s of the packed [`HorizonFit`] (`HORIZON_TERMS + 1` floats).
pub const HORIZON_VEC4S: usize = (HORIZON_TERMS + 1).div_ceil(4);

/// `g_c(δ, α, n)` and `(n+1)·η(θ, n)` at one exponent, tabulated for fast bilinear lookups from
/// cosines without an `acos`: the axes are `sin(δ/2) = √((1 − cos δ)/2)` over `[0, 1]`,
/// `sin(α/2)` over `[0, sin 45°]`, and `√(1 − cos θ)` over `[0, 1]` — uniform in the half-angle's
/// sine, so as fine near 0 as in the angle itself.
#[derive(Clone, Debug)]
pub struct FixedExponent {
    /// The exponent.
    pub n: f64,
    /// `g_c` on `DELTA_STEPS + 1` × `ALPHA_STEPS + 1` points, `δ` fastest.
    cone: Vec<f32>,
    /// `(n+1)·η` on `THETA_STEPS + 1` points.
    eta: Vec<f32>,
}

const DELTA_STEPS: usize = 128;
const ALPHA_STEPS: usize = 64;
const THETA_STEPS: usize = 128;
/// `sin(α/2)` at `α = 90°`.
const HALF_RIGHT: f64 = std::f64::consts::FRAC_1_SQRT_2;

impl FixedExponent {
    /// Tabulates both functions at `n`: 8 385 evaluations of [`cone_g`], about 0.3 s
    /// of one core, shared among the machine's cores on scoped threads of their own. Not on rayon's
    /// pool: a pool worker waiting for its own parallel loop steals other jobs, and a job that needs
    /// the same table (one held behind a `OnceLock` that this very call is filling) would wait for
    /// itself.
    pub fn new(n: f64) -> Self {
        let count = (DELTA_STEPS + 1) * (ALPHA_STEPS + 1);
        let value = |k: usize| {
            let (i, j) = (k % (DELTA_STEPS + 1), k / (DELTA_STEPS + 1));
            let delta = 2.0 * (i as f64 / DELTA_STEPS as f64).asin();
            let alpha = (2.0 * (HALF_RIGHT * j as f64 / ALPHA_STEPS as f64).asin()).min(FRAC_PI_2);
            cone_g(delta.min(PI), alpha, n) as f32
        };
        let threads = std::thread::available_parallelism().map_or(1, |t| t.get()).clamp(1, 16);
        let part = count.div_ceil(threads);
        let cone: Vec<f32> = std::thread::scope(|scope| {
            let range = |p: usize| p * part..((p + 1) * part).min(count);
            // A part whose thread cannot be started is computed here, when its turn comes.
            let parts: Vec<_> = (0..threads)
                .map(|p| {
                    std::thread::Builder::new().spawn_scoped(scope, move || range(p).map(value).collect::<Vec<_>>())
                })
                .collect();
            parts
                .into_iter()
                .enumerate()
                .flat_map(|(p, h)| match h.map(|h| h.join()) {
                    Ok(Ok(v)) => v,
                    _ => range(p).map(value).collect(),
                })
                .collect()
        });
        let eta = (0..=THETA_STEPS)
            .map(|i| {
                let u = i as f64 / THETA_STEPS as f64;
                crate::eta::g((1.0 - u * u).clamp(0.0, 1.0).acos(), n) as f32
            })
            .collect();
        FixedExponent { n, cone, eta }
    }

    /// `g_c(δ, α, n)` by bilinear interpolation, from `cos δ` and `cos α` (clamped to their domains).
    pub fn cone(&self, cos_delta: f32, cos_alpha: f32) -> f32 {
        self.cone_at(ConeCell::of(cos_delta, cos_alpha))
    }

    /// [`FixedExponent::cone`] at a cell already located (the location does not depend on `n`:
    /// tables of several exponents share it).
    pub fn cone_at(&self, c: ConeCell) -> f32 {
        let ConeCell { i, j, fx, fy } = c;
        let at = |i: usize, j: usize| self.cone[j * (DELTA_STEPS + 1) + i];
        let lo = at(i, j) + (at(i + 1, j) - at(i, j)) * fx;
        let hi = at(i, j + 1) + (at(i + 1, j + 1) - at(i, j + 1)) * fx;
        lo + (hi - lo) * fy
    }

    /// `(n+1)·η(θ, n)` by linear interpolation, from `cos θ` (clamped to `[0, 1]`).
    pub fn eta_g(&self, cos_theta: f32) -> f32 {
        let x = (1.0 - cos_theta.clamp(0.0, 1.0)).sqrt() * THETA_STEPS as f32;
        let (i, f) = split(x, THETA_STEPS);
        self.eta[i] + (self.eta[i + 1] - self.eta[i]) * f
    }
}

/// Where `(cos δ, cos α)` falls in the tables of [`FixedExponent`]: the cell and the fractions
/// within it, the same for every exponent.
#[derive(Clone, Copy, Debug)]
pub struct ConeCell {
    i: usize,
    j: usize,
    fx: f32,
    fy: f32,
}

impl ConeCell {
    /// The cell of `cos δ` and `cos α` (clamped to their domains).
    pub fn of(cos_delta: f32, cos_alpha: f32) -> Self {
        let x = (0.5 * (1.0 - cos_delta.clamp(-1.0, 1.0))).sqrt() * DELTA_STEPS as f32;
        let y = (0.5 * (1.0 - cos_alpha.clamp(0.0, 1.0))).sqrt() * (ALPHA_STEPS as f64 / HALF_RIGHT) as f32;
        let (i, fx) = split(x, DELTA_STEPS);
        let (j, fy) = split(y, ALPHA_STEPS);
        ConeCell { i, j, fx, fy }
    }
}

/// Cell index and fraction of `x ∈ [0, steps]`.
fn split(x: f32, steps: usize) -> (usize, f32) {
    let i = (x.max(0.0) as usize).min(steps - 1);
    (i, (x - i as f32).clamp(0.0, 1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The tables against the exact functions at points off the grid. The bilinear error of a
    /// function with bounded second derivatives is `h²/8 · |f''|`; `g_c` has kinks where the cap
    /// meets the lobe's edge, so the bound is taken from the measurement (1.5·10⁻³ and 2.2·10⁻⁴ at
    /// n = 32, where the features are sharpest among the fitted exponents) with a margin: 2·10⁻³
    /// and 5·10⁻⁴ in `g`, well below the model's own error.
    #[test]
    fn tables_match_the_exact_functions() {
        for n in [4.0, 32.0] {
            let t = FixedExponent::new(n);
            let mut worst = (0.0f64, 0.0f64);
            for i in 0..97 {
                for j in 0..41 {
                    let delta = PI * (f64::from(i) + 0.37) / 97.0;
                    let alpha = FRAC_PI_2 * (f64::from(j) + 0.61) / 41.0;
                    let exact = cone_g(delta, alpha, n);
                    let got = f64::from(t.cone(delta.cos() as f32, alpha.cos() as f32));
                    worst.0 = worst.0.max((got - exact).abs());
                }
                let theta = FRAC_PI_2 * (f64::from(i) + 0.37) / 97.0;
                worst.1 = worst.1.max((f64::from(t.eta_g(theta.cos() as f32)) - crate::eta::g(theta, n)).abs());
            }
            eprintln!("n={n}: worst table error g_c {:.2e}, (n+1)η {:.2e}", worst.0, worst.1);
            assert!(worst.0 < 2e-3 && worst.1 < 5e-4, "n={n}: {worst:?}");
        }
    }

    /// The horizon fit against the exact `(n+1)η` on a fine grid of `N·V`, over the exponents the
    /// renderer accepts (0 to 10⁴). A Chebyshev series truncated at degree 11 of a smooth function
    /// of `q`: its error is about the first dropped coefficient; measured 9.9·10⁻⁵ at worst over
    /// these exponents (`f32` Horner in `t` included). The tolerance 2·10⁻⁴ leaves a factor of two;
    /// the 65-entry table it replaces was held to 10⁻³.
    #[test]
    fn horizon_fit_matches_eta() {
        let mut worst = 0.0f64;
        for n in [0.0, 0.3, 1.0, 2.5, 8.0, 20.0, 32.0, 50.0, 100.0, 300.0, 1000.0, 10_000.0] {
            let f = HorizonFit::new(n);
            for k in 0..=2000 {
                let x = f64::from(k) / 2000.0;
                let exact = crate::eta::g(x.acos(), n);
                worst = worst.max((f64::from(f.sample(x as f32)) - exact).abs());
            }
            let packed = f.packed();
            assert_eq!(packed[HORIZON_TERMS / 4][HORIZON_TERMS % 4], f.inv_x);
            assert_eq!(packed[1][2], f.coeffs[6]);
        }
        eprintln!("worst horizon fit error {worst:.2e}");
        assert!(worst < 2e-4, "{worst}");
    }

    /// The expansion the renderer interpolates, against the exact `(n+1)η`: for every vertex `N·V`
    /// and every fragment `N·V` whose `t` is within `Δt` of it, the error is at most the fit's
    /// (2·10⁻⁴, above) plus the Taylor remainder `max|P'''| Δt³ / 6`, `P'''` bounded on a fine grid
    /// of `t` from the power series' coefficients (exact, where finite differences would be noisy),
    /// with 10⁻⁵ for `f32` rounding. `Δt = 0.25` is an eighth of the fit's range (a coarse
    /// triangle's spread); measured 5.6·10⁻² at worst (`n` = 1000) against a bound of 8.7·10⁻².
    #[test]
    fn horizon_expansion_is_within_its_taylor_remainder() {
        let dt = 0.25f64;
        for n in [0.0, 0.3, 1.0, 2.5, 8.0, 32.0, 100.0, 1000.0] {
            let f = HorizonFit::new(n);
            let third = |t: f64| -> f64 {
                let c = f.coeffs.map(f64::from);
                (3..HORIZON_TERMS).map(|k| c[k] * (k * (k - 1) * (k - 2)) as f64 * t.powi(k as i32 - 3)).sum()
            };
            let p3 = (0..=400).map(|i| third(-1.0 + f64::from(i) / 200.0).abs()).fold(0.0, f64::max);
            let bound = 2e-4 + p3 * dt.powi(3) / 6.0 + 1e-5;
            let x_of_t = |t: f64| {
                let q = 0.5 * (t.clamp(-1.0, 1.0) + 1.0);
                (1.0 - (1.0 - q) * (1.0 - q)) / f64::from(f.inv_x)
            };
            let mut worst = 0.0f64;
            for i in 0..=80 {
                let t0 = -1.0 + f64::from(i) / 40.0;
                let a = f.expansion(x_of_t(t0) as f32);
                for j in -10..=10 {
                    let x = x_of_t(t0 + dt * f64::from(j) / 10.0).min(1.0);
                    let exact = crate::eta::g(x.acos(), n);
                    worst = worst.max((f64::from(f.sample_expansion(a, x as f32)) - exact).abs());
                }
            }
            eprintln!("n={n}: expansion error {worst:.2e}, bound {bound:.2e} (max |P'''| {p3:.1})");
            assert!(worst <= bound, "n={n}: {worst} > {bound}");
        }
    }

    /// Limits: `s = 1` is the cone model; `s = 0` with nothing blocked (`V_u = 1`: the occluder
    /// cap is a point) is the hemisphere, `(n+1)η`; with everything blocked (`α_o = 90°` around
    /// `O = N`) it is 0; `s = 2` adds the caps; the weights are continuous at `s = 1`.
    #[test]
    fn the_mix_reduces_to_the_cone_the_hemisphere_and_nothing_at_its_limits() {
        for n in [1.0, 8.0, 32.0] {
            for theta in [0.0, 0.4, 1.2] {
                let u = (0.3, 1.0);
                let gh = crate::eta::g(theta, n);
                assert_eq!(caps_g(1.0, theta, u, (0.2, 0.5), n), cone_g(0.3, 1.0, n).min(gh));
                let open = caps_g(0.0, theta, u, (0.9, occluder_cos_alpha(1.0).acos()), n);
                assert!((open - gh).abs() < 1e-12);
                let closed = caps_g(0.0, theta, u, (theta, occluder_cos_alpha(0.0).acos()), n);
                assert!(closed < 1e-9, "{closed}");
                let two = caps_g(2.0, theta, (0.3, 0.2), (1.1, 0.3), n);
                assert!((two - (cone_g(0.3, 0.2, n) + cone_g(1.1, 0.3, n)).min(gh)).abs() < 1e-12);
            }
        }
        let (a, b) = (weights(1.0 - 1e-9), weights(1.0 + 1e-9));
        assert!((a.0 - b.0).abs() + (a.1 - b.1).abs() + (a.2 - b.2).abs() < 1e-8);
        assert!((cap_cos_alpha(2.0 * PI) - 0.0).abs() < 1e-15 && cap_cos_alpha(0.0) == 1.0);
    }

    /// Both families are exact where they should be, against the lobe integral over the true
    /// unblocked set by a stratified grid over the sphere with exact membership:
    /// * under a hovering disc (`s = 0`): the hemisphere minus the disc's cap;
    /// * under two skylights (`s = 2`): the union of two disjoint caps above the horizon.
    #[test]
    fn both_families_are_exact_on_their_configurations() {
        let n = 8.0;
        let dir = |t: f64, p: f64| glam::DVec3::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos());
        let r = dir(0.5, 0.0); // the mirrored view, 0.5 rad from N = z
        let integral =
            |inside: &dyn Fn(glam::DVec3) -> bool| crate::reference::lobe_fraction_where(r, n, (1500, 3000), inside);
        // The disc: cos α_o = 0.8 around O tilted 0.3 rad, wholly above the horizon.
        let o = dir(0.3, 0.0);
        let truth = integral(&|w| w.dot(o) < 0.8);
        let model = caps_g(0.0, 0.5, (0.0, 0.0), (o.dot(r).acos(), 0.8f64.acos()), n);
        // The midpoint grid's error at the cap's and the horizon's edges: O(1/1500) of their length.
        assert!((truth - model).abs() < 2e-3, "disc: truth {truth} model {model}");
        // Two skylights: caps of 0.25 rad around axes 0.6 rad either side of N.
        let (a1, a2) = (dir(0.6, 0.0), dir(0.6, PI));
        let ca = 0.25f64.cos();
        let truth = integral(&|w| w.dot(a1) > ca || w.dot(a2) > ca);
        let model = caps_g(2.0, 0.5, (a1.dot(r).acos(), 0.25), (a2.dot(r).acos(), 0.25), n);
        assert!((truth - model).abs() < 2e-3, "skylights: truth {truth} model {model}");
    }
}
