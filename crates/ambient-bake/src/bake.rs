//! The per-vertex unblocked-cone bake (DESIGN.md §1 and §4).
//!
//! For every vertex `P` with normal `N`, rays leave `P + ε N` over the hemisphere `H(N)`:
//!
//! * `⌈K/2⌉` **cosine-distributed** directions estimate `V_c = (1/π) ∫_Π (N·L) dω` as the unblocked
//!   fraction (the cosine is the sampling density, so each ray weighs 1: exact 1 on an open plane);
//! * `⌊K/2⌋` **uniformly distributed** directions estimate `V_u = |Π| / 2π` the same way;
//! * the bent normal `B = normalize(∫_Π L dω)` uses all `K` rays, each unblocked direction weighted by
//!   `1 / (K_c p_c + K_u p_u)` (the balance heuristic over the two densities, bounded weights);
//! * `cos α = 1 − V_u`, so that the cap `C(B, α)` has the solid angle of `Π`. (Other tools use
//!   `√(1 − V_c)`; this one does not.)
//!
//! A vertex whose directions are all blocked has no mean unblocked direction; its `B` is `N`.
//!
//! Self-intersection: the origin is lifted by the offset `ε` along `N`, and a hit closer than `2ε` counts
//! only on the front of a triangle (a vertex on a wall's bottom edge sees the wall block exactly the
//! directions that go into it, not every direction through the plane it lies on).
//!
//! Directions come from a Fibonacci lattice (a rank-1 lattice in `[0,1)²`) shifted per vertex by a hash
//! of the vertex index (Cranley–Patterson rotation): each estimate is unbiased, the rotation decorrelates
//! neighbouring vertices, and nothing depends on the thread that computes it, so bakes are
//! byte-identical for any thread count.

use std::f64::consts::PI;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use glam::{DVec3, Vec3, Vec3A};
use rayon::prelude::*;

use crate::scene::Scene;
use crate::trace::{BUNDLE, BuildQuality, Bundle, Tracer};

/// Default self-intersection offset, as a fraction of the scene's bounding diagonal.
pub const DEFAULT_OFFSET_FRACTION: f32 = 1e-4;

/// What the bake does; `None` fields take scene-relative defaults.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BakeSettings {
    /// Rays per vertex, split between the two estimators (at least 2).
    pub rays: u32,
    /// Occluders farther than this (world units) are ignored; `None`: unlimited.
    pub max_distance: Option<f32>,
    /// Ray origins are lifted by this along the normal (world units); `None`: [`DEFAULT_OFFSET_FRACTION`]
    /// of the scene's bounding diagonal.
    pub offset: Option<f32>,
    /// Subdivide triangles before the bake until no edge is longer than this (world units).
    pub max_edge: Option<f32>,
}

impl Default for BakeSettings {
    fn default() -> Self {
        BakeSettings { rays: 256, max_distance: None, offset: None, max_edge: None }
    }
}

impl BakeSettings {
    /// Checks the values; the message names the bad option.
    pub fn validate(&self) -> Result<(), String> {
        if self.rays < 2 {
            return Err(format!("rays must be at least 2 (one of each kind), not {}", self.rays));
        }
        let positive = |name: &str, v: Option<f32>| match v {
            Some(x) if !(x.is_finite() && x > 0.0) => Err(format!("{name} must be a positive finite number, not {x}")),
            _ => Ok(()),
        };
        positive("max distance", self.max_distance)?;
        positive("max edge", self.max_edge)?;
        match self.offset {
            Some(x) if !(x.is_finite() && x >= 0.0) => Err(format!("offset must be a finite number ≥ 0, not {x}")),
            _ => Ok(()),
        }
    }

    /// The offset this scene gets.
    pub fn resolved_offset(&self, scene: &Scene) -> f32 {
        self.offset.unwrap_or_else(|| scene.bounds().map_or(0.0, |b| b.diagonal()) * DEFAULT_OFFSET_FRACTION)
    }

    /// Rays of the cosine (`V_c`) and uniform (`V_u`) estimators.
    pub fn split(&self) -> (u32, u32) {
        (self.rays.div_ceil(2), self.rays / 2)
    }
}

/// The baked data of one vertex. `#[repr(C)]` and plain `f32`s: uploaded to the GPU as is.
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct BakedVertex {
    /// Unoccluded solid-angle fraction `|Π| / 2π`.
    pub v_u: f32,
    /// Cosine-weighted visibility `(1/π) ∫_Π (N·L) dω`.
    pub v_c: f32,
    /// Bent normal (unit, world space).
    pub bent: [f32; 3],
    /// Aperture of the unblocked cone, `cos α = 1 − V_u`.
    pub cos_alpha: f32,
}

/// The result of a bake: one [`BakedVertex`] per scene vertex, in scene order.
#[derive(Clone, Debug, PartialEq)]
pub struct Bake {
    /// Per-vertex data.
    pub vertices: Vec<BakedVertex>,
    /// How the bake went (not part of the result's identity).
    pub stats: BakeStats,
}

/// Counts and timings of one bake.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BakeStats {
    /// Vertices baked.
    pub vertices: usize,
    /// Triangles in the BVH.
    pub triangles: usize,
    /// Rays cast.
    pub rays: u64,
    /// BVH build time.
    pub bvh_build: Duration,
    /// Ray casting time (wall clock, all threads).
    pub trace: Duration,
}

impl BakeStats {
    /// Millions of rays per second of wall-clock trace time.
    pub fn mrays_per_s(&self) -> f64 {
        self.rays as f64 / self.trace.as_secs_f64().max(1e-9) / 1e6
    }
}

/// Why a bake did not finish.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum BakeError {
    /// The progress callback asked to stop.
    #[error("the bake was cancelled")]
    Cancelled,
    /// A setting is out of range.
    #[error("invalid bake settings: {0}")]
    Settings(String),
    /// The scene breaks an invariant.
    #[error("invalid scene {0}")]
    Scene(String),
}

/// Vertices per unit of work: the granularity of progress reports and cancellation.
const CHUNK: usize = 256;

/// Bakes every vertex of `scene` (already subdivided if wanted: see [`crate::subdivide`]).
///
/// `progress(done, total)` is called from worker threads after each chunk of vertices; returning
/// `false` cancels the bake, which then ends with [`BakeError::Cancelled`] within one chunk per thread.
pub fn bake(
    scene: &Scene,
    settings: &BakeSettings,
    progress: &(dyn Fn(usize, usize) -> bool + Sync),
) -> Result<Bake, BakeError> {
    settings.validate().map_err(BakeError::Settings)?;
    scene.validate().map_err(|e| BakeError::Scene(format!("{}: {e}", scene.source)))?;
    let tracer = Tracer::new(&scene.positions, &scene.triangles, BuildQuality::High);
    bake_with(scene, settings, &tracer, progress)
}

/// [`bake`] against a BVH the caller built (the benchmark compares BVHs).
pub fn bake_with(
    scene: &Scene,
    settings: &BakeSettings,
    tracer: &Tracer,
    progress: &(dyn Fn(usize, usize) -> bool + Sync),
) -> Result<Bake, BakeError> {
    settings.validate().map_err(BakeError::Settings)?;
    let n = scene.vertex_count();
    let offset = settings.resolved_offset(scene) * tracer.scale();
    let tmax = settings.max_distance.map_or(f32::INFINITY, |d| d * tracer.scale());
    let (kc, ku) = settings.split();
    let done = AtomicUsize::new(0);
    let cancelled = AtomicBool::new(false);
    let start = Instant::now();
    let mut vertices = vec![BakedVertex::default(); n];
    vertices.par_chunks_mut(CHUNK).enumerate().for_each(|(c, out)| {
        if cancelled.load(Ordering::Relaxed) {
            return;
        }
        for (k, v) in out.iter_mut().enumerate() {
            let i = c * CHUNK + k;
            *v = bake_vertex(tracer, scene.positions[i], scene.normals[i], i as u64, offset, tmax, kc, ku);
        }
        let d = done.fetch_add(out.len(), Ordering::Relaxed) + out.len();
        if !progress(d, n) {
            cancelled.store(true, Ordering::Relaxed);
        }
    });
    if cancelled.load(Ordering::Relaxed) {
        return Err(BakeError::Cancelled);
    }
    let stats = BakeStats {
        vertices: n,
        triangles: tracer.triangle_count(),
        rays: n as u64 * u64::from(settings.rays),
        bvh_build: tracer.build_time(),
        trace: start.elapsed(),
    };
    Ok(Bake { vertices, stats })
}

/// An orthonormal basis `(t, b)` with `t × b = n` (Duff et al. 2017, branchless).
pub fn basis(n: Vec3) -> (Vec3, Vec3) {
    let sign = 1.0f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x), Vec3::new(b, sign + n.y * n.y * a, -n.y))
}

/// SplitMix64: a well-mixed 64-bit hash of the vertex index (and the estimator).
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A shift in `[0, 1)²` from a hash.
fn shift(h: u64) -> (f64, f64) {
    ((h >> 40) as f64 / (1u64 << 24) as f64, ((h >> 16) & 0xFF_FFFF) as f64 / (1u64 << 24) as f64)
}

/// Point `j` of the `n`-point Fibonacci lattice, shifted by `s` modulo 1.
pub fn lattice(j: u32, n: u32, s: (f64, f64)) -> (f64, f64) {
    /// 1/φ, the golden ratio's inverse.
    const G: f64 = 0.618_033_988_749_894_8;
    let frac = |x: f64| x - x.floor();
    (frac((f64::from(j) + 0.5) / f64::from(n) + s.0), frac(f64::from(j) * G + s.1))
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

#[allow(clippy::too_many_arguments)]
fn bake_vertex(tracer: &Tracer, p: Vec3, n: Vec3, index: u64, offset: f32, tmax: f32, kc: u32, ku: u32) -> BakedVertex {
    let (t, b) = basis(n);
    let to_world = |d: DVec3| (t.as_dvec3() * d.x + b.as_dvec3() * d.y + n.as_dvec3() * d.z).normalize();
    let normal = Vec3A::from(n);
    let origin = tracer.to_local(p) + normal * offset;
    // Back-face hits this close are the ray leaving a surface through the origin (see `Tracer::occluded`).
    let near = 2.0 * offset;
    let mut bundle = Bundle::hemisphere(origin, normal);
    let mut batch = [(DVec3::ZERO, 0.0f64); BUNDLE];
    let mut bent = DVec3::ZERO;
    // Balance-heuristic weight of an unblocked direction at cos θ = z for the bent-normal sum.
    let weight = |z: f64| 1.0 / (f64::from(kc) * z / PI + f64::from(ku) / (2.0 * PI));
    let mut estimate = |k: u32, salt: u64, dir: fn((f64, f64)) -> DVec3, bent: &mut DVec3| {
        let s = shift(mix(index.wrapping_mul(2).wrapping_add(salt)));
        let mut free = 0u32;
        let mut j = 0;
        while j < k {
            // Up to 64 rays at a time share one traversal of the BVH.
            let m = (k - j).min(BUNDLE as u32) as usize;
            bundle.reset(origin, Some(normal));
            for (i, slot) in batch.iter_mut().take(m).enumerate() {
                let local = dir(lattice(j + i as u32, k, s));
                let d = to_world(local);
                *slot = (d, local.z);
                bundle.push(Vec3A::from(d.as_vec3()));
            }
            let blocked = tracer.occluded_bundle(&bundle, tmax, near);
            for (i, (d, z)) in batch.iter().take(m).enumerate() {
                if blocked >> i & 1 == 0 {
                    free += 1;
                    *bent += *d * weight(*z);
                }
            }
            j += m as u32;
        }
        f64::from(free) / f64::from(k)
    };
    let v_c = estimate(kc, 0, cosine_dir, &mut bent);
    let v_u = estimate(ku, 1, uniform_dir, &mut bent);
    let bent = bent.try_normalize().map_or(n, |b| b.as_vec3());
    BakedVertex { v_u: v_u as f32, v_c: v_c as f32, bent: bent.to_array(), cos_alpha: (1.0 - v_u) as f32 }
}

/// Counts of `values` in `bins` equal bins over `[0, 1]` (1 falls in the last bin).
pub fn histogram(values: impl Iterator<Item = f32>, bins: usize) -> Vec<usize> {
    let mut h = vec![0; bins];
    for v in values {
        let b = ((v.clamp(0.0, 1.0) * bins as f32) as usize).min(bins - 1);
        h[b] += 1;
    }
    h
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

    #[test]
    fn settings_are_checked() {
        assert!(BakeSettings { rays: 1, ..Default::default() }.validate().is_err());
        assert!(BakeSettings { max_distance: Some(f32::NAN), ..Default::default() }.validate().is_err());
        assert!(BakeSettings { max_edge: Some(0.0), ..Default::default() }.validate().is_err());
        assert!(BakeSettings { offset: Some(-1.0), ..Default::default() }.validate().is_err());
        assert!(BakeSettings::default().validate().is_ok());
        assert_eq!(BakeSettings { rays: 7, ..Default::default() }.split(), (4, 3));
    }
}
