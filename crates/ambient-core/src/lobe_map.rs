//! An environment prefiltered with the normalised Phong lobe (docs/design.md §8): for a mirror
//! direction `R`,
//!
//! ```text
//! P_n(R) = ∫_{S²} L(ω) max(R·ω, 0)^n dω / ∫_{S²} max(R·ω, 0)^n dω,
//! ```
//!
//! the lobe-weighted mean radiance around `R` (the denominator is `2π/(n+1)`). The Phong models
//! under an environment take their specular as `k_s (2π/(n+1)) P_n(R)` times the unblocked share
//! of the lobe they already compute (`(n+1)η` for `phong`, the caps' `(n+1)S` for the occluded
//! models): under a uniform sky `P_n = i_a` and each reduces to its uniform-sky form exactly.
//!
//! Computed on the CPU for the exponent drawn (real `n`, no interpolation between exponents) by
//! direct summation over a box-filtered copy of the map, at the resolution the lobe needs: its
//! angular width is about `1/√(n+1)`, and
//!
//! * the copy is [`source_height`] rows high, `3π√(n+1)` rounded up to a power of two (16 to 256):
//!   at least three texels across the lobe's width;
//! * the cube map is [`cube_size`] texels a side, `5√(n+1)` rounded up to a power of two (8 to
//!   128): a face's texel spacing near its centre, `(π/2)/size`, is under a third of the width,
//!   where bilinear interpolation of a lobe-smoothed signal errs by at most about `h²/(8σ²)` ≈ 1 %
//!   of a single bright texel's peak and far less on smooth maps (tested against quadrature).
//!
//! Each output sums only the source texels where the lobe is above `10⁻⁴` of its peak, found row
//! by row from the texel centres' polar angles (the lobe's support is a cap of half-angle
//! `acos(10^(−4/n))`); the sum is normalised by its own weights, so a constant map is returned
//! exactly and the cut tail is at most `10⁻⁴` of the lobe. The cost is about `1200 × 6·size²`
//! lobe evaluations whatever `n` (on two cores: 10 ms at `n = 8`, 0.24 s at `n = 128`, 0.9 s at
//! `n = 512`).

use glam::{DVec3, Vec3};
use rayon::prelude::*;

use crate::environment::{Environment, Rgb, cube_direction, row_solid_angle, texel_direction};

/// The lobe's cut: texels where `max(R·ω, 0)^n` is below this fraction of its peak are left out.
pub const CUT: f64 = 1e-4;

/// The largest cube size (the renderer's texture, whose mip levels hold the smaller sizes).
pub const MAX_CUBE_SIZE: u32 = 128;

/// The smallest cube size.
pub const MIN_CUBE_SIZE: u32 = 8;

/// The tallest copy of the map the lobe is summed over ([`source_height`]'s largest).
pub const MAX_SOURCE_HEIGHT: u32 = 256;

/// The cube map's size for exponent `n`: `5√(n+1)` up to a power of two, within
/// [`MIN_CUBE_SIZE`]…[`MAX_CUBE_SIZE`].
pub fn cube_size(n: f64) -> u32 {
    pow2_at_least(5.0 * (n.max(0.0) + 1.0).sqrt(), MIN_CUBE_SIZE, MAX_CUBE_SIZE)
}

/// The height of the copy of the map the lobe is summed over: `3π√(n+1)` up to a power of two,
/// within 16…256 (and at most the map's own height).
pub fn source_height(n: f64) -> u32 {
    pow2_at_least(3.0 * std::f64::consts::PI * (n.max(0.0) + 1.0).sqrt(), 16, MAX_SOURCE_HEIGHT)
}

fn pow2_at_least(x: f64, lo: u32, hi: u32) -> u32 {
    let mut s = lo;
    while f64::from(s) < x && s < hi {
        s *= 2;
    }
    s
}

/// The source texels as the sum reads them: per row its polar angle, per texel its direction and
/// solid angle × radiance.
struct Source {
    width: u32,
    height: u32,
    /// Direction, ω, ω·L per texel, row-major from the top.
    texels: Vec<(Vec3, f32, Vec3)>,
    /// The lobe's cut, `CUT^(1/n)`.
    cos_cut: f64,
    /// The lobe `c^n` above the cut.
    lobe: LobeTable,
}

impl Source {
    fn new(env: &Environment, n: f64) -> Source {
        let copy = env.downsampled(source_height(n));
        let (width, height) = (copy.width(), copy.height());
        let texels = copy
            .texels()
            .iter()
            .enumerate()
            .map(|(k, t)| {
                let (i, j) = (k as u32 % width, k as u32 / width);
                let omega = row_solid_angle(j, height) as f32;
                (texel_direction(i, j, width, height).as_vec3(), omega, Vec3::from_array(*t) * omega)
            })
            .collect();
        let cos_cut = CUT.powf(1.0 / n.max(1e-3)).clamp(0.0, 1.0);
        Source { width, height, texels, cos_cut, lobe: LobeTable::new(n, cos_cut) }
    }

    /// `P_n(r)` for a unit `r`.
    fn lobe_mean(&self, r: DVec3) -> Rgb {
        let (w, h) = (self.width as usize, self.height as usize);
        let pi = std::f64::consts::PI;
        // The texels searched: those within the cut, and at least within a texel and a half, so
        // that a lobe narrower than the copy's texels (a huge exponent) still finds its nearest.
        let theta_search = self.cos_cut.acos().max(1.5 * pi / h as f64).min(pi);
        let cos_search = theta_search.cos();
        let theta_r = r.y.clamp(-1.0, 1.0).acos();
        let (sin_r, cos_r) = theta_r.sin_cos();
        let phi_r = r.z.atan2(r.x);
        let rf = r.as_vec3();
        let cf = self.cos_cut as f32;
        let lobe = &self.lobe;
        let (mut sum, mut weight) = (Vec3::ZERO, 0.0f32);
        // The searched texel nearest to r: the value where no texel is within the cut.
        let mut nearest = (f32::NEG_INFINITY, 0.0f32, Vec3::ZERO);
        // Rows whose centres lie within the search's polar band (one row of margin for rounding).
        let row_of = |theta: f64| (theta / pi * h as f64 - 0.5).floor();
        let j0 = (row_of(theta_r - theta_search) - 1.0).max(0.0) as usize;
        let j1 = ((row_of(theta_r + theta_search) + 2.0).max(0.0) as usize).min(h);
        for j in j0..j1 {
            let theta_j = (j as f64 + 0.5) / h as f64 * pi;
            let (sin_j, cos_j) = theta_j.sin_cos();
            // cos γ = cos θ_j cos θ_r + sin θ_j sin θ_r cos Δφ ≥ cos_search ⇔ cos Δφ ≥ q.
            let denominator = sin_j * sin_r;
            let q = if denominator > 1e-9 { (cos_search - cos_j * cos_r) / denominator } else { -2.0 };
            if q > 1.0 + 1e-9 && denominator > 1e-9 {
                continue;
            }
            // The columns as at most two contiguous runs of the row.
            let (a, b) = if q <= -1.0 {
                ((0, w), (0, 0))
            } else {
                let dphi = q.clamp(-1.0, 1.0).acos();
                // Column i's centre is at φ = ((i + ½)/w − ½)·2π; a column of margin each side.
                let centre = (phi_r / (2.0 * pi) + 0.5) * w as f64 - 0.5;
                let half = dphi / (2.0 * pi) * w as f64 + 1.0;
                let (c0, c1) = ((centre - half).floor() as i64, (centre + half).ceil() as i64 + 1);
                let wi = w as i64;
                if c1 - c0 >= wi {
                    ((0, w), (0, 0))
                } else {
                    let start = c0.rem_euclid(wi);
                    let end = start + (c1 - c0);
                    if end <= wi {
                        ((start as usize, end as usize), (0, 0))
                    } else {
                        ((start as usize, w), (0, (end - wi) as usize))
                    }
                }
            };
            let row = &self.texels[j * w..(j + 1) * w];
            for &(d, omega, l) in row[a.0..a.1].iter().chain(&row[b.0..b.1]) {
                let c = rf.dot(d);
                if c > nearest.0 {
                    nearest = (c, omega, l);
                }
                if c > cf {
                    let k = lobe.at(c);
                    sum += l * k;
                    weight += omega * k;
                }
            }
        }
        if weight > 0.0 {
            (sum / weight).to_array()
        } else if nearest.1 > 0.0 {
            // A lobe narrower than the copy's texels between their centres: the nearest texel.
            (nearest.2 / nearest.1).to_array()
        } else {
            [0.0; 3]
        }
    }
}

/// `c^n` on `[cos_cut, 1]` by linear interpolation in a table of [`LobeTable::STEPS`] intervals: a
/// lookup in place of a `powf` per texel (the sums' cost). `c^n` is smooth there; the
/// interpolation's relative error is `(n Δc)²/8` with `Δc = (1 − cos_cut)/STEPS` and
/// `n (1 − cos_cut) ≤ ln(1/CUT) ≈ 9.2`: under 10⁻⁶.
struct LobeTable {
    lo: f32,
    scale: f32,
    values: Vec<f32>,
}

impl LobeTable {
    const STEPS: usize = 4096;

    fn new(n: f64, cos_cut: f64) -> LobeTable {
        let width = (1.0 - cos_cut).max(1e-12);
        let values = (0..=Self::STEPS + 1)
            .map(|k| (cos_cut + width * k as f64 / Self::STEPS as f64).min(1.0).powf(n) as f32)
            .collect();
        LobeTable { lo: cos_cut as f32, scale: (Self::STEPS as f64 / width) as f32, values }
    }

    fn at(&self, c: f32) -> f32 {
        let x = ((c - self.lo) * self.scale).clamp(0.0, Self::STEPS as f32);
        let k = x as usize;
        let f = x - k as f32;
        self.values[k] * (1.0 - f) + self.values[k + 1] * f
    }
}

/// `P_n` of the unrotated map at each unit direction of `dirs`.
pub fn prefiltered_at(env: &Environment, n: f64, dirs: &[DVec3]) -> Vec<Rgb> {
    let source = Source::new(env, n);
    dirs.par_iter().map(|&r| source.lobe_mean(r)).collect()
}

/// `P_n` of the unrotated map at the texel centres of a cube map [`cube_size`]`(n)` a side, face
/// after face (+X, −X, +Y, −Y, +Z, −Z), row-major from the top ([`cube_direction`]); returns the
/// size and the texels. The renderer reads it at `R` turned back by the rotation, as it reads the
/// irradiance map.
pub fn prefiltered_cube(env: &Environment, n: f64) -> (u32, Vec<Rgb>) {
    let size = cube_size(n);
    let per_face = size * size;
    let dirs: Vec<DVec3> = (0..6 * per_face)
        .map(|k| cube_direction(k / per_face, (k % per_face) % size, (k % per_face) / size, size))
        .collect();
    (size, prefiltered_at(env, n, &dirs))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A constant map is returned exactly (the sum is normalised by its own weights), up to the
    /// f32 sums of about 10³ terms (10⁻⁴ relative); at n = 10⁷, a lobe narrower than the copy's
    /// texels, by the nearest texel.
    #[test]
    fn a_constant_map_is_returned_as_it_is() {
        let env = Environment::from_fn("constant", 64, |_| [0.7, 1.3, 2.0]);
        for n in [0.0, 1.0, 8.0, 37.5, 512.0, 1e7] {
            let dirs = [DVec3::Y, DVec3::new(0.3, -0.2, 0.9).normalize(), DVec3::NEG_Y, DVec3::X];
            for p in prefiltered_at(&env, n, &dirs) {
                for (got, want) in p.iter().zip([0.7, 1.3, 2.0]) {
                    assert!((got - want).abs() < 1e-4 * want, "n = {n}: {p:?}");
                }
            }
        }
    }

    /// A uniform cap of half-angle β around `a`, read at `R = a`: the lobe's share inside the cap is
    /// `1 − cos^(n+1) β` in closed form (`(n+1)∫_{cos β}^1 μ^n dμ`); off the axis, against a 2-D
    /// quadrature of the lobe over the cap ([`crate::reference::lobe_fraction_where`]). Tolerance
    /// 0.006 absolute (of a peak of 1; 0.0025 measured): the copy's texels (64 rows at n = 8, 128 at
    /// n = 32) cut the cap's edge, a band of texels each partly inside, against a lobe 20° wide at
    /// n = 8 and 10° at n = 32; the cube's texels are not involved here.
    #[test]
    fn a_bright_cap_matches_the_closed_form_and_quadrature() {
        let axis = DVec3::new(0.4, 0.5, -0.6).normalize();
        let cos_beta = 0.9f64;
        let env = Environment::from_fn("cap", 256, |d| if d.dot(axis) > cos_beta { [1.0; 3] } else { [0.0; 3] });
        for n in [8.0, 32.0] {
            let closed = 1.0 - cos_beta.powf(n + 1.0);
            let on_axis = prefiltered_at(&env, n, &[axis])[0][0];
            assert!((f64::from(on_axis) - closed).abs() < 0.006, "n = {n}: {on_axis} against {closed}");
            for tilt in [0.2f64, 0.45, 0.8] {
                let r = (axis * tilt.cos() + axis.any_orthonormal_vector() * tilt.sin()).normalize();
                // In the cap's own frame (axis +z) the cap lies in the quadrature's hemisphere.
                let local = DVec3::new(tilt.sin(), 0.0, tilt.cos());
                let want = crate::reference::lobe_fraction_where(local, n, (400, 800), |d| d.z > cos_beta);
                let got = f64::from(prefiltered_at(&env, n, &[r])[0][1]);
                assert!((got - want).abs() < 0.006, "n = {n}, tilt {tilt}: {got} against {want}");
            }
        }
    }

    /// Turning the map turns the prefiltered map: `P_n` of the map turned by `D`, at `R`, is `P_n`
    /// of the map at `R` turned by `−D` (the renderer's lookup). Summed on two maps, one built
    /// turned; equal to within the copies' texel error (0.002 of a peak of 1; 3·10⁻⁵ measured; the
    /// opposite turn is 0.007 off).
    #[test]
    fn turning_the_map_turns_its_prefiltered_map() {
        let rotate = crate::environment::rotate_y;
        let patch = DVec3::new(1.0, 0.3, 0.2).normalize();
        let d = 70f64.to_radians();
        let f = |p: DVec3| move |x: DVec3| [(0.2 + (x.dot(p) - 0.8).max(0.0) * 5.0) as f32; 3];
        let env = Environment::from_fn("patch", 128, f(patch));
        let turned = Environment::from_fn("turned", 128, f(rotate(patch, d)));
        for r in [DVec3::new(0.9, 0.2, 0.3).normalize(), DVec3::new(0.2, 0.4, -0.9).normalize(), DVec3::Y] {
            let a = prefiltered_at(&turned, 16.0, &[r])[0][0];
            let b = prefiltered_at(&env, 16.0, &[rotate(r, -d)])[0][0];
            assert!((a - b).abs() < 0.002, "{r}: {a} against {b}");
        }
    }

    /// The sizes follow the lobe's width and stay within their bounds.
    #[test]
    fn the_sizes_follow_the_lobe() {
        assert_eq!(cube_size(0.0), 8);
        assert_eq!(cube_size(8.0), 16);
        assert_eq!(cube_size(32.0), 32);
        assert_eq!(cube_size(128.0), 64);
        assert_eq!(cube_size(1e6), MAX_CUBE_SIZE);
        assert_eq!(source_height(8.0), 32);
        assert_eq!(source_height(1e6), MAX_SOURCE_HEIGHT);
    }
}
