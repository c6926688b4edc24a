//! Direction samplers shared by the bake, the BVH's ray regrouping and the CPU reference: an
//! orthonormal basis around a normal, the per-vertex shifted Fibonacci lattice, and the maps from
//! `[0, 1)²` to cosine-distributed, uniform and Phong-lobe directions. A module of their own so that
//! [`crate::bake`], [`crate::trace`] and [`crate::reference`] depend on it and not on each other.

use std::f64::consts::PI;

use glam::{DVec3, Vec3};

/// An orthonormal basis `(t, b)` with `t × b = n` (Duff et al. 2017, branchless).
pub fn basis(n: Vec3) -> (Vec3, Vec3) {
    let sign = 1.0f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x), Vec3::new(b, sign + n.y * n.y * a, -n.y))
}

/// SplitMix64: a well-mixed 64-bit hash of the vertex index (and the estimator).
pub(crate) fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A shift in `[0, 1)²` from a hash.
pub(crate) fn shift(h: u64) -> (f64, f64) {
    ((h >> 40) as f64 / (1u64 << 24) as f64, ((h >> 16) & 0xFF_FFFF) as f64 / (1u64 << 24) as f64)
}

/// Point `j` of the `n`-point Fibonacci lattice, shifted by `s` modulo 1.
pub fn lattice(j: u32, n: u32, s: (f64, f64)) -> (f64, f64) {
    /// 1/φ, the golden ratio's inverse.
    const G: f64 = 0.618_033_988_749_894_8;
    let frac = |x: f64| x - x.floor();
    (frac((f64::from(j) + 0.5) / f64::from(n) + s.0), frac(f64::from(j) * G + s.1))
}

/// The points of [`lattice`]`(j, n, s)` for `j = 0, 1, …` in order, each mapped to a direction
/// by [`cosine_dir`] or [`uniform_dir`] — what the bake walks, 256 points per vertex. The second
/// coordinate only ever enters as the azimuth `φ = 2π u₁`, and `u₁` advances by the golden ratio's
/// inverse `G` from point to point, so `(cos φ, sin φ)` is turned by the fixed rotation `2πG` per
/// step instead of evaluated (a sine and a cosine were a third of the directions' cost). The
/// rotation's rounding adds up to about `j · 2⁻⁵²`: within 1e-10 of the mapped points for every
/// `j` below 2^16 ([`crate::bake::MAX_RAYS`]; tested).
#[derive(Clone, Copy, Debug)]
pub struct LatticeWalk {
    n: f64,
    j: u32,
    s0: f64,
    cos: f64,
    sin: f64,
    step: (f64, f64),
}

/// Which map of [`LatticeWalk`] (the two estimators' densities).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Density {
    /// [`cosine_dir`].
    Cosine,
    /// [`uniform_dir`].
    Uniform,
}

impl LatticeWalk {
    /// The walk over the `n`-point lattice shifted by `s`, from its point 0.
    pub fn new(n: u32, s: (f64, f64)) -> Self {
        /// 1/φ, as in [`lattice`].
        const G: f64 = 0.618_033_988_749_894_8;
        let (sin, cos) = (2.0 * PI * s.1).sin_cos();
        let (sg, cg) = (2.0 * PI * G).sin_cos();
        LatticeWalk { n: f64::from(n), j: 0, s0: s.0, cos, sin, step: (cg, sg) }
    }

    /// The next point's direction in the local frame (z along the normal) under `density`.
    #[inline]
    pub fn next(&mut self, density: Density) -> DVec3 {
        let u = (f64::from(self.j) + 0.5) / self.n + self.s0;
        let u = u - u.floor();
        let (c, s) = (self.cos, self.sin);
        let (cg, sg) = self.step;
        (self.cos, self.sin) = (c * cg - s * sg, s * cg + c * sg);
        self.j += 1;
        match density {
            Density::Cosine => {
                let r = u.sqrt();
                DVec3::new(r * c, r * s, (1.0 - u).max(0.0).sqrt())
            }
            Density::Uniform => {
                let r = (1.0 - u * u).max(0.0).sqrt();
                DVec3::new(r * c, r * s, u)
            }
        }
    }
}

/// Cosine-distributed direction in the local frame (z along the normal), density `cos θ / π`.
pub fn cosine_dir(u: (f64, f64)) -> DVec3 {
    let r = u.0.sqrt();
    let phi = 2.0 * PI * u.1;
    DVec3::new(r * phi.cos(), r * phi.sin(), (1.0 - u.0).max(0.0).sqrt())
}

/// Uniformly distributed direction over the hemisphere (z along the normal), density `1 / 2π`.
pub fn uniform_dir(u: (f64, f64)) -> DVec3 {
    let z = u.0;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u.1;
    DVec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// A direction with density `(n+1)/(2π) · (L·axis)^n` on the hemisphere around `axis`.
pub fn lobe_dir(axis: DVec3, n: f64, u: (f64, f64)) -> DVec3 {
    // P(cos ≤ z) = z^(n+1) on [0, 1].
    let z = u.0.powf(1.0 / (n + 1.0));
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u.1;
    let (t, b) = basis(axis.as_vec3());
    (t.as_dvec3() * (r * phi.cos()) + b.as_dvec3() * (r * phi.sin()) + axis * z).normalize()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn basis_is_orthonormal_and_right_handed() {
        let mut rng = fastrand::Rng::with_seed(3);
        for _ in 0..1000 {
            let n = Vec3::new(rng.f32() - 0.5, rng.f32() - 0.5, rng.f32() - 0.5).normalize();
            let (t, b) = basis(n);
            assert!((t.length() - 1.0).abs() < 1e-5 && (b.length() - 1.0).abs() < 1e-5);
            assert!(t.dot(b).abs() < 1e-5 && t.dot(n).abs() < 1e-5);
            assert!((t.cross(b) - n).length() < 1e-5);
        }
    }

    /// The two direction maps have the densities the estimators assume: checked by the moments
    /// E[z] (cosine: 2/3, uniform: 1/2) and E[z²] (1/2, 1/3) over a fine lattice.
    #[test]
    fn direction_maps_have_their_densities() {
        let n = 1 << 16;
        let mean = |f: fn((f64, f64)) -> DVec3, p: i32| {
            (0..n).map(|j| f(lattice(j, n, (0.1, 0.2))).z.powi(p)).sum::<f64>() / f64::from(n)
        };
        assert!((mean(cosine_dir, 1) - 2.0 / 3.0).abs() < 1e-4);
        assert!((mean(cosine_dir, 2) - 0.5).abs() < 1e-4);
        assert!((mean(uniform_dir, 1) - 0.5).abs() < 1e-4);
        assert!((mean(uniform_dir, 2) - 1.0 / 3.0).abs() < 1e-4);
        for f in [cosine_dir as fn((f64, f64)) -> DVec3, uniform_dir] {
            for j in 0..1000 {
                let d = f(lattice(j, 1000, (0.3, 0.7)));
                assert!((d.length() - 1.0).abs() < 1e-12 && d.z >= 0.0);
            }
        }
    }

    /// The walk gives the mapped lattice points themselves: every point of a 2^16-point lattice
    /// (the most rays a bake takes) within 1e-10 of `cosine_dir(lattice(j, n, s))` and
    /// `uniform_dir(…)` (the rotation's rounding grows by about 2⁻⁵² per step: 1.5e-11 after 2^16
    /// steps), and the short walks a bake takes too.
    #[test]
    fn lattice_walk_is_the_lattice() {
        for (n, s) in [(1u32 << 16, (0.37, 0.81)), (128, (0.0, 0.0)), (3, (0.999_999, 0.5))] {
            for density in [Density::Cosine, Density::Uniform] {
                let map = if density == Density::Cosine { cosine_dir } else { uniform_dir };
                let mut walk = LatticeWalk::new(n, s);
                let worst = (0..n).map(|j| (walk.next(density) - map(lattice(j, n, s))).length()).fold(0.0, f64::max);
                assert!(worst < 1e-10, "n = {n}, {density:?}: {worst}");
            }
        }
    }

    /// The lobe sampler has the density it claims: the mean of `cos^k` under density
    /// `(n+1)/(2π) cos^n` is `(n+1)/(n+k+1)`. 200 000 samples: standard error < 1e-3; 5e-3 asserted.
    #[test]
    fn lobe_sampler_density() {
        let axis = DVec3::new(0.3, -0.5, 0.8).normalize();
        let mut rng = fastrand::Rng::with_seed(7);
        for &n in &[0.0, 1.0, 7.5, 40.0] {
            let k = 3.0;
            let samples = 200_000;
            let mean: f64 =
                (0..samples).map(|_| lobe_dir(axis, n, (rng.f64(), rng.f64())).dot(axis).max(0.0).powf(k)).sum::<f64>()
                    / f64::from(samples);
            let expect = (n + 1.0) / (n + k + 1.0);
            assert!((mean - expect).abs() < 5e-3, "n={n}: {mean} vs {expect}");
        }
    }
}
