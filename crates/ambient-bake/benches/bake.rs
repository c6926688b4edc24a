//! Bake throughput: BVH build time and occlusion Mrays/s for procedural meshes, 64 cosine-distributed
//! rays per vertex (the bake's rotated lattice), obvhs's plain single-ray `ray_traverse_miss` on
//! obvhs's medium build (the baseline) against the bake's query (64-ray bundles on the padded BVH),
//! on the same rays in the same run (generated before any timing: only the casting is timed). The
//! queries take turns, one pass over all vertices each, three passes, so that slow spells of the
//! shared machine fall on all of them. A third column shows the bundle's single-ray fallback on its
//! own. `cargo bench -p ambient-bake` prints the table;
//! `-- --quick` skips the ~1M-triangle mesh.
//!
//! `-- --sample` casts only the bake's bundles, on one thread, from a 2750-vertex sample of the 100k
//! knot (blocks of 250 vertices every 5000): a short run to measure under cachegrind, which counts
//! instructions and simulates branch prediction and caches deterministically (docs/performance.md, method):
//! `valgrind --tool=cachegrind --cache-sim=yes --branch-sim=yes --LL=2097152,16,64 BENCH --sample`.
//! `-- --alone` casts the bake's bundles alone over all the 100k knot's vertices, one thread, after
//! an untimed pass: whole runs of two builds, alternated, compare them in time.

use std::time::Instant;

use ambient_bake::sampling::{basis, cosine_dir, lattice};
use ambient_bake::trace::{BuildQuality, Bundle, Tracer};
use ambient_scene::shapes;
use glam::Vec3A;
use rayon::prelude::*;

const RAYS: u32 = 64;
/// Passes over all vertices per query and thread count.
const PASSES: u64 = 3;

#[derive(Clone, Copy, PartialEq)]
enum Query {
    /// obvhs's `ray_traverse_miss`, one ray at a time.
    Plain,
    /// The bake's query: 64-ray bundles with tangent-plane culling.
    Bundle,
    /// Single rays over the decoded nodes (the bundle's fallback).
    Wide,
}

/// Every vertex's rays, generated before any timing: `RAYS` cosine-distributed directions per vertex
/// (the bake's directions: the rotated lattice), with the origin (tracer frame, lifted by the offset)
/// and the normal. All queries cast exactly these rays, and only the casting is timed: generation
/// (a `sincos` per ray) is the same work for every query, not occlusion.
struct Rays {
    origins: Vec<Vec3A>,
    normals: Vec<Vec3A>,
    /// `RAYS` directions per vertex, vertex after vertex.
    dirs: Vec<[f32; 3]>,
}

/// Ray origins are lifted off the surface by this (tracer frame); back-face hits count beyond twice it.
const OFFSET: f32 = 1e-4;

fn rays(tracer: &Tracer, mesh: &shapes::Mesh) -> Rays {
    let (origins, normals) = mesh
        .positions
        .iter()
        .zip(&mesh.normals)
        .map(|(&p, &n)| (tracer.to_local(p) + Vec3A::from(n) * OFFSET, Vec3A::from(n)))
        .unzip();
    let dirs = (0..mesh.positions.len())
        .into_par_iter()
        .flat_map_iter(|i| {
            let n = mesh.normals[i];
            let (t, b) = basis(n);
            let s = ((i as f64 * 0.754_877_666).fract(), (i as f64 * 0.569_840_291).fract());
            (0..RAYS).map(move |j| {
                let l = cosine_dir(lattice(j, RAYS, s)).as_vec3();
                (t * l.x + b * l.y + n * l.z).normalize().to_array()
            })
        })
        .collect();
    Rays { origins, normals, dirs }
}

/// Casts every vertex's rays with `query` on `pool` and returns (blocked rays, seconds).
fn cast_on(tracer: &Tracer, rays: &Rays, query: Query, pool: &rayon::ThreadPool) -> (u64, f64) {
    let near = 2.0 * OFFSET;
    pool.install(|| {
        let start = Instant::now();
        let blocked: u64 = (0..rays.origins.len())
            .into_par_iter()
            .with_min_len(64)
            .map(|i| {
                let (origin, n) = (rays.origins[i], rays.normals[i]);
                let dirs = rays.dirs[i * RAYS as usize..(i + 1) * RAYS as usize].iter().map(|&d| Vec3A::from(d));
                match query {
                    Query::Bundle => {
                        let mut bundle = Bundle::hemisphere(origin, n);
                        for d in dirs {
                            bundle.push(d);
                        }
                        u64::from(tracer.occluded_bundle(&bundle, f32::INFINITY, near).count_ones())
                    }
                    Query::Wide => dirs.map(|d| u64::from(tracer.occluded_wide(origin, d, f32::INFINITY, near))).sum(),
                    Query::Plain => dirs.map(|d| u64::from(tracer.occluded_plain(origin, d, f32::INFINITY))).sum(),
                }
            })
            .sum();
        (blocked, start.elapsed().as_secs_f64())
    })
}

/// Casts every vertex's rays with `query` on `threads` threads: (blocked rays, seconds).
fn cast(tracer: &Tracer, rays: &Rays, query: Query, threads: usize) -> (u64, f64) {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("thread pool");
    cast_on(tracer, rays, query, &pool)
}

/// The `--sample` run: the bake's bundles only, one thread, a sample of the 100k knot's vertices.
/// With `all`, the `--alone` run: every vertex, after one untimed pass.
fn sample(all: bool) {
    let mut mesh = shapes::torus_knot(2, 3, 1.0, 0.12, 1000, 50);
    let tracer = Tracer::new(&mesh.positions, &mesh.triangles, BuildQuality::High);
    let keep = |i: usize| all || (i / 250).is_multiple_of(20);
    let pick = |v: &[glam::Vec3]| v.iter().enumerate().filter(|(i, _)| keep(*i)).map(|(_, p)| *p).collect();
    (mesh.positions, mesh.normals) = (pick(&mesh.positions), pick(&mesh.normals));
    let sample = rays(&tracer, &mesh);
    if all {
        cast(&tracer, &sample, Query::Bundle, 1);
    }
    let (blocked, seconds) = cast(&tracer, &sample, Query::Bundle, 1);
    println!(
        "sample: {} vertices, {} rays, {blocked} blocked, {:.2} Mrays/s",
        sample.origins.len(),
        sample.dirs.len(),
        sample.dirs.len() as f64 / seconds / 1e6
    );
}

fn main() {
    let (sampled, alone) = (std::env::args().any(|a| a == "--sample"), std::env::args().any(|a| a == "--alone"));
    if sampled || alone {
        sample(alone);
        return;
    }
    let quick = std::env::args().any(|a| a == "--quick");
    let mut meshes = vec![("torus knot 100k", shapes::torus_knot(2, 3, 1.0, 0.12, 1000, 50))];
    if !quick {
        meshes.push(("torus knot 1M", shapes::torus_knot(2, 3, 1.0, 0.12, 3200, 160)));
    }
    println!(
        "| mesh | triangles | rays | BVH build: plain / bake | threads | plain Mrays/s | single-ray, decoded nodes | bake (bundles) Mrays/s | bake / plain |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for (name, mesh) in &meshes {
        let plain = Tracer::new(&mesh.positions, &mesh.triangles, BuildQuality::Medium);
        let fast = Tracer::new(&mesh.positions, &mesh.triangles, BuildQuality::High);
        // Both tracers share the normalised frame (same bounds), so these rays serve both.
        let cast_rays = rays(&fast, mesh);
        let rays = cast_rays.dirs.len() as u64;
        assert_eq!(plain.to_local(mesh.positions[0]), fast.to_local(mesh.positions[0]));
        for threads in [1, 2] {
            // The queries take turns over all vertices, one whole pass each, in an order rotated per
            // pass, and the times are summed: a query runs as the bake runs it, alone with its data in
            // the caches. (Turns on short chunks, tried before, evicted each query's data every few tens
            // of milliseconds and cost the bundles up to 25% with the 100k mesh.)
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("thread pool");
            let queries = [(&plain, Query::Plain), (&fast, Query::Bundle), (&fast, Query::Wide)];
            let (mut blocked, mut time) = ([0u64; 3], [0.0f64; 3]);
            for pass in 0..PASSES {
                for j in 0..3 {
                    let q = (j + pass as usize) % 3;
                    let (tracer, query) = queries[q];
                    let (b, t) = cast_on(tracer, &cast_rays, query, &pool);
                    blocked[q] += b;
                    time[q] += t;
                }
            }
            let ([b0, b1, b2], [t0, t1, t2]) = (blocked.map(|b| b / PASSES), time.map(|t| t / PASSES as f64));
            assert_eq!(b2, b1, "single-ray and bundle queries disagree");
            let (m0, m1, m2) = (rays as f64 / t0 / 1e6, rays as f64 / t1 / 1e6, rays as f64 / t2 / 1e6);
            println!(
                "| {name} | {} | {rays} | {:.2} s / {:.2} s | {threads} | {m0:.2} | {m2:.2} | {m1:.2} | {:.2}× |",
                mesh.triangles.len(),
                plain.build_time().as_secs_f64(),
                fast.build_time().as_secs_f64(),
                m1 / m0
            );
            // Same rays, same geometry: the answers must agree but for the rare hits closer than obvhs's
            // 1e-4 node clamp that only the bake's padded BVH finds.
            let diff = b0.abs_diff(b1) as f64 / rays as f64;
            assert!(diff < 1e-3, "blocked counts differ: plain {b0}, bake {b1}");
            eprintln!("  ({name}, {threads} threads: blocked plain {b0}, bake {b1} of {rays})");
        }
    }
}
