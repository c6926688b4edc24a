//! The per-vertex unblocked-cone bake (docs/design.md §1; the command and its rules in docs/bake.md).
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
//! * the two-cap specular model's caps and mix are fitted to the same unblocked directions
//!   ([`crate::specular_fit`]);
//! * the blocked light's transfer `B_lm = (1/π) ∫_{H∖Π} (N·ω) Y_lm(ω) dω` (docs/design.md §7) uses
//!   all `K` rays with the same balance-heuristic weights, summed over the blocked ones: exactly
//!   zero where nothing is blocked, so an environment lights an open surface by its irradiance
//!   map alone.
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

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use glam::{DVec3, Vec3, Vec3A};
use rayon::prelude::*;

use crate::sampling::{Density, LatticeWalk, basis, mix, shift};
use crate::specular_fit::Evidence;
use crate::trace::{BUNDLE, BuildQuality, Bundle, Tracer, first_rays};
use ambient_scene::Scene;

pub use ambient_scene::settings::{BakeSettings, DEFAULT_OFFSET_FRACTION, MAX_RAYS, SettingsError, ValidSettings};

pub use ambient_core::baked::BakedVertex;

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
    /// Time taken to tabulate the two-cap fit's lobe functions (once per process, alongside the BVH
    /// build; zero when an earlier bake of the process did it).
    pub fit_tables: Duration,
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
    /// The scene breaks an invariant.
    #[error("invalid scene {source_name}: {problem}")]
    Scene {
        /// The scene's source (file name).
        source_name: String,
        /// What is wrong.
        problem: ambient_scene::scene::SceneInvariant,
    },
}

/// Vertices per unit of work: the granularity of progress reports and cancellation.
const CHUNK: usize = 256;

/// What occludes in a scene: the BVH of its opaque triangles and, when some are alpha-tested, their
/// own BVH ([`crate::alpha`]); with the ray offset the scene resolves to. Built once, it serves every
/// vertex later refinement adds on the same surfaces ([`bake_vertices`]).
pub struct Occluders<'a> {
    tracer: Tracer,
    cutouts: Option<crate::alpha::Cutouts<'a>>,
    offset: f32,
    fit_tables: Duration,
}

impl<'a> Occluders<'a> {
    /// Builds the BVHs of `scene` (with the bake's `High` quality), and meanwhile the fit's tables
    /// ([`crate::specular_fit::prepare`]): scene-independent set-up, like the BVH not part of the
    /// trace time.
    pub fn new(scene: &'a Scene, settings: &ValidSettings) -> Self {
        let ((tracer, cutouts), fit_tables) = rayon::join(
            || {
                let (opaque, cutouts) = crate::alpha::Cutouts::split(scene);
                (Tracer::new(&scene.positions, &opaque, BuildQuality::High), cutouts)
            },
            crate::specular_fit::prepare,
        );
        Occluders { tracer, cutouts, offset: settings.resolved_offset(scene), fit_tables }
    }
}

/// Bakes every vertex of `scene` (already subdivided if wanted: see [`ambient_scene::subdivide`]).
///
/// `progress(done, total)` is called from worker threads after each chunk of vertices; returning
/// `false` cancels the bake, which then ends with [`BakeError::Cancelled`] within one chunk per thread.
pub fn bake(
    scene: &Scene,
    settings: &ValidSettings,
    progress: &(dyn Fn(usize, usize) -> bool + Sync),
) -> Result<Bake, BakeError> {
    scene.validate().map_err(|problem| BakeError::Scene { source_name: scene.source.clone(), problem })?;
    let occluders = Occluders::new(scene, settings);
    let all: Vec<u32> = (0..scene.vertex_count() as u32).collect();
    let start = Instant::now();
    let o = &occluders;
    let (mut vertices, evidence) =
        trace_vertices(scene, settings, (&o.tracer, o.cutouts.as_ref(), o.offset), &all, progress)?;
    crate::specular_pool::mesh_passes(&scene.triangles, &scene.normals, &mut vertices, evidence);
    Ok(Bake { vertices, stats: stats(scene, settings, (&occluders.tracer, occluders.fit_tables), start) })
}

fn stats(
    scene: &Scene,
    settings: &ValidSettings,
    (tracer, fit_tables): (&Tracer, Duration),
    start: Instant,
) -> BakeStats {
    let n = scene.vertex_count();
    BakeStats {
        vertices: n,
        triangles: scene.triangles.len(),
        rays: n as u64 * u64::from(settings.rays),
        bvh_build: tracer.build_time(),
        fit_tables,
        trace: start.elapsed(),
    }
}

/// [`bake`] against a BVH the caller built (the benchmark compares BVHs): everything in `tracer`
/// occludes as it is (no alpha test).
pub fn bake_with(
    scene: &Scene,
    settings: &ValidSettings,
    tracer: &Tracer,
    progress: &(dyn Fn(usize, usize) -> bool + Sync),
) -> Result<Bake, BakeError> {
    let fit_tables = crate::specular_fit::prepare();
    let start = Instant::now();
    let offset = settings.resolved_offset(scene);
    let all: Vec<u32> = (0..scene.vertex_count() as u32).collect();
    let (mut vertices, evidence) = trace_vertices(scene, settings, (tracer, None, offset), &all, progress)?;
    crate::specular_pool::mesh_passes(&scene.triangles, &scene.normals, &mut vertices, evidence);
    Ok(Bake { vertices, stats: stats(scene, settings, (tracer, fit_tables), start) })
}

/// Bakes the vertices `which` of `scene` against `occluders` (built from this scene or one with the
/// same surfaces), in the order given. Each vertex's rays depend only on its position, normal and
/// index, so the result does not depend on the thread count.
pub fn bake_vertices(
    scene: &Scene,
    settings: &ValidSettings,
    occluders: &Occluders<'_>,
    which: &[u32],
    progress: &(dyn Fn(usize, usize) -> bool + Sync),
) -> Result<Vec<BakedVertex>, BakeError> {
    let o = occluders;
    Ok(trace_vertices(scene, settings, (&o.tracer, o.cutouts.as_ref(), o.offset), which, progress)?.0)
}

type Occlusion<'t, 'a> = (&'t Tracer, Option<&'t crate::alpha::Cutouts<'a>>, f32);

fn trace_vertices(
    scene: &Scene,
    settings: &ValidSettings,
    (tracer, cutouts, offset_world): Occlusion<'_, '_>,
    which: &[u32],
    progress: &(dyn Fn(usize, usize) -> bool + Sync),
) -> Result<(Vec<BakedVertex>, Vec<Option<Evidence>>), BakeError> {
    let n = which.len();
    let offset = offset_world * tracer.scale();
    let tmax = settings.max_distance.map_or(f32::INFINITY, |d| d * tracer.scale());
    let (kc, ku) = settings.split();
    let done = AtomicUsize::new(0);
    let cancelled = AtomicBool::new(false);
    // Vertices in the order of a curve through space, so that those a thread bakes one after
    // another cast their rays through the same nodes and triangles, which then stay in its cache;
    // each vertex's result does not depend on the order (see `bake_vertices`).
    let mut order = spatial_order(&scene.positions, which);
    let ordered: Vec<u32> = order.iter().map(|&k| which[k as usize]).collect();
    let mut vertices = vec![BakedVertex::default(); n];
    let mut evidence = vec![None; n];
    let chunks = vertices.par_chunks_mut(CHUNK).zip(evidence.par_chunks_mut(CHUNK));
    chunks.zip(ordered.par_chunks(CHUNK)).for_each(|((out, found), ids)| {
        if cancelled.load(Ordering::Relaxed) {
            return;
        }
        // The unblocked directions of one vertex, for the two-cap fit (reused across the chunk).
        let mut free = Vec::with_capacity((kc + ku) as usize);
        // And the blocked ones, for the transfer.
        let mut shut = Vec::with_capacity((kc + ku) as usize);
        for ((v, e), &i) in out.iter_mut().zip(found.iter_mut()).zip(ids) {
            let at = (scene.positions[i as usize], scene.normals[i as usize]);
            (*v, *e) = bake_vertex(tracer, cutouts, at, u64::from(i), offset, tmax, (kc, ku), (&mut free, &mut shut));
        }
        let d = done.fetch_add(out.len(), Ordering::Relaxed) + out.len();
        if !progress(d, n) {
            cancelled.store(true, Ordering::Relaxed);
        }
    });
    if cancelled.load(Ordering::Relaxed) {
        return Err(BakeError::Cancelled);
    }
    // Back to the order of `which`, in place (no second copy of a million vertices' results):
    // each swap puts one result where it belongs.
    for i in 0..n {
        while order[i] as usize != i {
            let j = order[i] as usize;
            vertices.swap(i, j);
            evidence.swap(i, j);
            order.swap(i, j);
        }
    }
    Ok((vertices, evidence))
}

/// The positions in `which` (indices into `which`) ordered along a Morton curve over their bounding
/// box, 10 bits an axis: consecutive entries are near each other in space, so consecutive vertices'
/// rays reuse each other's nodes and triangles in cache. Scanned meshes store their vertices in no
/// such order (docs/notebook/big-scenes.md#the-bake-in-space-order).
fn spatial_order(positions: &[Vec3], which: &[u32]) -> Vec<u32> {
    let at = |i: u32| positions[i as usize];
    let (lo, hi) = which
        .iter()
        .fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(lo, hi), &i| (lo.min(at(i)), hi.max(at(i))));
    let scale = 1023.0 / (hi - lo).max_element().max(f32::MIN_POSITIVE);
    // Spreads the low 10 bits of x to every third bit.
    let spread = |x: u32| {
        let x = (x | (x << 16)) & 0x0300_00FF;
        let x = (x | (x << 8)) & 0x0300_F00F;
        let x = (x | (x << 4)) & 0x030C_30C3;
        (x | (x << 2)) & 0x0924_9249
    };
    let key = |i: u32| {
        // NaN positions (rejected by `Scene::validate`) would map to 0.
        let q = ((at(i) - lo) * scale).clamp(Vec3::ZERO, Vec3::splat(1023.0)).as_uvec3();
        spread(q.x) | spread(q.y) << 1 | spread(q.z) << 2
    };
    let mut order: Vec<u32> = (0..which.len() as u32).collect();
    order.sort_by_key(|&k| key(which[k as usize]));
    order
}

#[allow(clippy::too_many_arguments)]
fn bake_vertex(
    tracer: &Tracer,
    cutouts: Option<&crate::alpha::Cutouts<'_>>,
    (p, n): (Vec3, Vec3),
    index: u64,
    offset: f32,
    tmax: f32,
    (kc, ku): (u32, u32),
    (free, shut): (&mut Vec<(Vec3, f32)>, &mut Vec<[f32; 4]>),
) -> (BakedVertex, Option<Evidence>) {
    let (t, b) = basis(n);
    let normal = Vec3A::from(n);
    let (tw, bw) = (Vec3A::from(t), Vec3A::from(b));
    let origin = tracer.to_local(p) + normal * offset;
    // Back-face hits this close are the ray leaving a surface through the origin (see `Tracer::occluded`).
    let near = 2.0 * offset;
    // Filled (origin, rays, hemisphere) before each cast.
    let mut bundle = Bundle::new(origin);
    let mut batch = [[0.0f32; 3]; BUNDLE];
    let mut bent = DVec3::ZERO;
    free.clear();
    shut.clear();
    // Balance-heuristic weight of an unblocked direction at cos θ = z for the bent-normal sum.
    let (wz, w1) = (kc as f32 / std::f32::consts::PI, ku as f32 / std::f32::consts::TAU);
    let weight = |z: f32| 1.0 / (wz * z + w1);
    // The blocked direction `d` (world) at cos θ = z adds c z Y(d) / π to the transfer: kept with
    // its weight, and projected four at a time at the end ([`project_blocked`]).
    let mut block = |d: Vec3A, z: f32| shut.push([d.x, d.y, d.z, weight(z) * z / std::f32::consts::PI]);
    // The rays of both halves in one sequence, the cosine-distributed ones first, cast up to 128
    // at a time: at 128 rays a vertex or fewer, both halves walk the BVH as one bundle (two bundles
    // of 32 at 64 rays fall below the hand-off's 24 live rays sooner and finish ray by ray). Each
    // half's blocked and unblocked rays are taken in their order whatever the bundles, so the bake is
    // the one a bundle per half made, but for a ray the bundle walk and the single-ray walk decide
    // apart (one in 2.3 million on a scan, docs/performance.md).
    let densities = [Density::Cosine, Density::Uniform];
    let seed = |salt: u64| shift(mix(index.wrapping_mul(2).wrapping_add(salt)));
    let mut walks = [LatticeWalk::new(kc, seed(0)), LatticeWalk::new(ku, seed(1))];
    let mut counts = [0u32; 2];
    let (total, mut cast) = (kc + ku, 0u32);
    while cast < total {
        let m = (total - cast).min(BUNDLE as u32) as usize;
        for (s, slot) in batch.iter_mut().take(m).enumerate() {
            let h = usize::from(cast + s as u32 >= kc);
            *slot = walks[h].next(densities[h]).as_vec3().to_array();
        }
        bundle.fill(origin, [tw, bw, normal], &batch[..m]);
        let blocked = tracer.occluded_bundle(&bundle, tmax, near);
        // Rays below `split` are cosine-distributed, the rest uniform.
        let split = kc.saturating_sub(cast).min(m as u32) as usize;
        for (h, rays) in [(0, first_rays(split)), (1, first_rays(m) & !first_rays(split))] {
            let mut shut = rays & blocked;
            while shut != 0 {
                let i = shut.trailing_zeros() as usize;
                shut &= shut - 1;
                block(bundle.direction(i), batch[i][2]);
            }
            let mut open = rays & !blocked;
            while open != 0 {
                let i = open.trailing_zeros() as usize;
                open &= open - 1;
                let d = bundle.direction(i);
                let cut = |c: &crate::alpha::Cutouts<'_>| {
                    let s = tracer.scale();
                    c.blocks(p + n * (offset / s), Vec3::from(d), tmax / s, near / s)
                };
                if cutouts.is_some_and(cut) {
                    block(d, batch[i][2]);
                } else {
                    counts[h] += 1;
                    let local = Vec3::from_array(batch[i]);
                    let c = weight(local.z);
                    bent += Vec3::from(d).as_dvec3() * f64::from(c);
                    free.push((local, c));
                }
            }
        }
        cast += m as u32;
    }
    let v_c = f64::from(counts[0]) / f64::from(kc);
    let v_u = f64::from(counts[1]) / f64::from(ku);
    // `bent` is the estimate of ∫_Π ω dω; the fit wants it in the vertex's frame, unnormalised.
    let (td, bd, nd) = (t.as_dvec3(), b.as_dvec3(), n.as_dvec3());
    let integral = DVec3::new(bent.dot(td), bent.dot(bd), bent.dot(nd)).as_vec3();
    let (fitted, evidence) = crate::specular_fit::fit(free, integral, v_u as f32);
    let bent = bent.try_normalize().map_or(n, |b| b.as_vec3());
    let world = |(a, cos_a): (Vec3, f32)| ((t * a.x + b * a.y + n * a.z).normalize_or(n), cos_a);
    let caps = fitted.caps.map(|c| {
        let (axis, cos_a) = world(c);
        [axis.x, axis.y, axis.z, cos_a]
    });
    let vertex = BakedVertex {
        v_u: v_u as f32,
        v_c: v_c as f32,
        bent: bent.to_array(),
        cos_alpha: (1.0 - v_u) as f32,
        caps,
        mix: fitted.mix,
        blocked_sh: project_blocked(shut),
    };
    (vertex, evidence.map(|e| e.map_caps(world)))
}

/// `Σ_i c_i Y(d_i)` over the blocked rays `(d_i, c_i)`, four rays a lane group: the 25 basis
/// functions of [`ambient_core::sh`] in closed form and f32 on `Vec4`s (the core's recurrence in
/// f64 is what the test compares with), in a fixed order: deterministic.
fn project_blocked(shut: &[[f32; 4]]) -> [f32; ambient_core::sh::COEFFICIENTS] {
    use glam::Vec4;
    let mut acc = [Vec4::ZERO; ambient_core::sh::COEFFICIENTS];
    for quad in shut.chunks(4) {
        let lane = |k: usize| Vec4::from_array(std::array::from_fn(|j| quad.get(j).map_or(0.0, |r| r[k])));
        let (x, y, z, c) = (lane(0), lane(1), lane(2), lane(3));
        let (zz, xx, yy) = (z * z, x * x, y * y);
        let values = [
            Vec4::splat(0.282_094_8),
            0.488_602_5 * y,
            0.488_602_5 * z,
            0.488_602_5 * x,
            1.092_548_4 * x * y,
            1.092_548_4 * y * z,
            0.315_391_57 * (3.0 * zz - 1.0),
            1.092_548_4 * x * z,
            0.546_274_2 * (xx - yy),
            0.590_043_6 * y * (3.0 * xx - yy),
            2.890_611_4 * x * y * z,
            0.457_045_8 * y * (5.0 * zz - 1.0),
            0.373_176_33 * z * (5.0 * zz - 3.0),
            0.457_045_8 * x * (5.0 * zz - 1.0),
            1.445_305_7 * z * (xx - yy),
            0.590_043_6 * x * (xx - 3.0 * yy),
            2.503_343 * x * y * (xx - yy),
            1.770_130_8 * y * z * (3.0 * xx - yy),
            0.946_174_7 * x * y * (7.0 * zz - 1.0),
            0.669_046_5 * y * z * (7.0 * zz - 3.0),
            0.105_785_55 * (35.0 * zz * zz - 30.0 * zz + 3.0),
            0.669_046_5 * x * z * (7.0 * zz - 3.0),
            0.473_087_35 * (xx - yy) * (7.0 * zz - 1.0),
            1.770_130_8 * x * z * (xx - 3.0 * yy),
            0.625_835_7 * (xx * (xx - 3.0 * yy) - yy * (3.0 * xx - yy)),
        ];
        for (a, v) in acc.iter_mut().zip(values) {
            *a += v * c;
        }
    }
    acc.map(|a| (a.x + a.y) + (a.z + a.w))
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
    fn the_spatial_order_is_a_permutation_that_keeps_neighbours_together() {
        let mut rng = fastrand::Rng::with_seed(11);
        let positions: Vec<Vec3> = (0..20_000).map(|_| Vec3::new(rng.f32(), rng.f32(), rng.f32()) * 5.0).collect();
        // Every other vertex, shuffled: `which` need not be sorted or complete.
        let mut which: Vec<u32> = (0..20_000).step_by(2).collect();
        rng.shuffle(&mut which);
        let order = spatial_order(&positions, &which);
        let mut seen = vec![false; which.len()];
        for &k in &order {
            assert!(!std::mem::replace(&mut seen[k as usize], true), "{k} twice");
        }
        assert!(seen.iter().all(|&s| s));
        let step = |ids: &mut dyn Iterator<Item = u32>| {
            let p: Vec<Vec3> = ids.map(|i| positions[i as usize]).collect();
            p.windows(2).map(|w| w[0].distance(w[1])).sum::<f32>() / (p.len() - 1) as f32
        };
        let along = step(&mut order.iter().map(|&k| which[k as usize]));
        let given = step(&mut which.iter().copied());
        // Random pairs in a cube of side 5 are 2.6 apart on average; 10 000 points along a Morton
        // curve, about 5 / 10 000^(1/3) ≈ 0.23 (a few times that where the curve jumps).
        assert!(along < given / 4.0, "mean step {along} along the curve against {given}");
    }

    /// Against the core's recurrence in f64: 37 rays (a partial last quad), weights in [0, 1).
    #[test]
    fn the_lane_projection_is_the_scalar_sum() {
        let mut rng = fastrand::Rng::with_seed(9);
        let rays: Vec<[f32; 4]> = (0..37)
            .map(|_| {
                let d = Vec3::new(rng.f32() - 0.5, rng.f32() - 0.5, rng.f32() - 0.5).normalize();
                [d.x, d.y, d.z, rng.f32()]
            })
            .collect();
        let lanes = project_blocked(&rays);
        let mut scalar = [0.0f64; ambient_core::sh::COEFFICIENTS];
        for r in &rays {
            let y = ambient_core::sh::basis(DVec3::new(f64::from(r[0]), f64::from(r[1]), f64::from(r[2])));
            for (s, v) in scalar.iter_mut().zip(y) {
                *s += f64::from(r[3]) * v;
            }
        }
        for (a, b) in lanes.iter().zip(scalar) {
            assert!((f64::from(*a) - b).abs() < 1e-5, "{a} against {b}");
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
