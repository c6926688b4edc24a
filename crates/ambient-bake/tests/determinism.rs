//! The bake is byte-identical for any thread count and any run, gives each vertex its own result
//! whatever the order it is asked for them in, reports progress and can be cancelled.

#![allow(clippy::unwrap_used)] // Test helpers, like the tests, fail loudly on unexpected errors.

use std::sync::atomic::{AtomicUsize, Ordering};

use ambient_bake::bake::{BakeError, BakeSettings, Occluders, bake, bake_vertices};
use ambient_scene::scene::Scene;
use ambient_scene::{shapes, subdivide};
use glam::Vec3;

fn scene() -> Scene {
    let mut s = Scene::default();
    shapes::plane(Vec3::ZERO, 4.0, 1).add_to(&mut s, (0, 0, 0));
    shapes::sphere(Vec3::new(0.0, 0.6, 0.0), 0.5, 24, 12).add_to(&mut s, (1, 1, 0));
    shapes::torus_knot(2, 3, 1.0, 0.15, 96, 12).add_to(&mut s, (2, 2, 0));
    // The two-triangle plane gets contact shadows only once it is subdivided.
    subdivide(&s, 0.25).unwrap()
}

fn bytes_with_threads(s: &Scene, settings: &ambient_bake::ValidSettings, threads: usize) -> Vec<u8> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    let b = pool.install(|| bake(s, settings, &|_, _| true)).unwrap();
    bytemuck::cast_slice(&b.vertices).to_vec()
}

#[test]
fn byte_identical_for_any_thread_count_and_run() {
    let s = scene();
    assert!(s.vertex_count() > 1000, "{} vertices", s.vertex_count());
    let settings = BakeSettings { rays: 64, max_distance: Some(2.0), ..Default::default() }.validate().unwrap();
    let one = bytes_with_threads(&s, &settings, 1);
    for threads in [2, 3, 8] {
        assert!(one == bytes_with_threads(&s, &settings, threads), "{threads} threads differ from 1");
    }
    assert!(one == bytes_with_threads(&s, &settings, 2), "a second run differs");
    // And the bake is not trivially constant: the subdivided plane shows the sphere's contact shadow.
    let b = bake(&s, &settings, &|_, _| true).unwrap();
    let min_vc = b.vertices.iter().map(|v| v.v_c).fold(1.0, f32::min);
    assert!(min_vc < 0.5, "no occlusion anywhere: min V_c {min_vc}");
}

/// The bake casts vertices along a curve through space and hands the results back in the order
/// asked: a shuffled subset gets, at each place, exactly what the whole bake gives that vertex.
#[test]
fn any_subset_in_any_order_gets_each_vertex_its_own_result() {
    let s = scene();
    let settings = BakeSettings { rays: 32, max_distance: Some(2.0), ..Default::default() }.validate().unwrap();
    let occluders = Occluders::new(&s, &settings);
    let all: Vec<u32> = (0..s.vertex_count() as u32).collect();
    let full = bake_vertices(&s, &settings, &occluders, &all, &|_, _| true).unwrap();
    let mut rng = fastrand::Rng::with_seed(3);
    let mut which: Vec<u32> = all.iter().copied().filter(|_| rng.bool()).collect();
    rng.shuffle(&mut which);
    let part = bake_vertices(&s, &settings, &occluders, &which, &|_, _| true).unwrap();
    assert_eq!(part.len(), which.len());
    for (&i, v) in which.iter().zip(&part) {
        assert!(bytemuck::bytes_of(v) == bytemuck::bytes_of(&full[i as usize]), "vertex {i} got another's result");
    }
    // Results differ from vertex to vertex (bent normals above all), so a misplaced one shows.
    let mut bents: Vec<[u32; 3]> = full.iter().map(|v| v.bent.map(f32::to_bits)).collect();
    bents.sort_unstable();
    bents.dedup();
    assert!(bents.len() > full.len() / 2, "{} distinct bent normals of {}", bents.len(), full.len());
}

#[test]
fn progress_is_reported_and_cancel_stops_the_bake() {
    let s = scene();
    let settings = BakeSettings { rays: 16, ..Default::default() }.validate().unwrap();
    let last = AtomicUsize::new(0);
    bake(&s, &settings, &|done, total| {
        assert!(done <= total && total == s.vertex_count());
        last.fetch_max(done, Ordering::Relaxed);
        true
    })
    .unwrap();
    assert_eq!(last.load(Ordering::Relaxed), s.vertex_count());
    let calls = AtomicUsize::new(0);
    let r = bake(&s, &settings, &|_, _| calls.fetch_add(1, Ordering::Relaxed) < 1);
    assert_eq!(r.unwrap_err(), BakeError::Cancelled);
    // Cancellation takes effect within one chunk per worker thread, not at the end.
    let chunks = s.vertex_count().div_ceil(256);
    assert!(
        calls.load(Ordering::Relaxed) < chunks,
        "{} progress calls of {chunks} chunks",
        calls.load(Ordering::Relaxed)
    );
}
