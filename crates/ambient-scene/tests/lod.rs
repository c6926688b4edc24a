//! The level-of-detail build (`ambient_scene::lod`): every level indexes the same vertices, level 0
//! is the mesh, clusters at any mix of levels meet without cracks, the simplifier keeps the vertices
//! that carry the bake's variation, and the cache refuses what it should.

use std::collections::HashMap;

use ambient_core::baked::BakedVertex;
use ambient_core::lod::{LodMesh, LodView};
use ambient_scene::lod::{self, LodInput};
use ambient_scene::shapes;
use glam::Vec3;

fn baked(n: usize, f: impl Fn(usize) -> f32) -> Vec<BakedVertex> {
    (0..n).map(|i| BakedVertex { v_u: f(i), v_c: f(i), ..Default::default() }).collect()
}

/// A position's key: the knot's seams duplicate vertices (equal to rounding), which must count as
/// one point; distinct vertices are much farther apart than the rounding.
fn key(p: Vec3) -> [i32; 3] {
    p.to_array().map(|x| (x * 1e4).round() as i32)
}

/// Directed edges (by position) used an unequal number of times in the two directions: the cracks
/// and borders of a triangle set.
fn open_edges(positions: &[Vec3], triangles: impl Iterator<Item = [u32; 3]>) -> Vec<([i32; 3], [i32; 3])> {
    let mut count: HashMap<([i32; 3], [i32; 3]), i32> = HashMap::new();
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (key(positions[t[k] as usize]), key(positions[t[(k + 1) % 3] as usize]));
            if a == b {
                continue;
            }
            let (e, s) = if a < b { ((a, b), 1) } else { ((b, a), -1) };
            *count.entry(e).or_default() += s;
        }
    }
    let mut open: Vec<_> = count.into_iter().filter(|(_, c)| *c != 0).map(|(e, _)| e).collect();
    open.sort_unstable();
    open
}

/// A closed torus (shared vertices all round, no seam), bumpy so that simplification has error.
fn torus(nu: u32, nv: u32) -> shapes::Mesh {
    let mut m = shapes::Mesh::default();
    for i in 0..nu {
        for j in 0..nv {
            let (u, v) = (std::f32::consts::TAU * i as f32 / nu as f32, std::f32::consts::TAU * j as f32 / nv as f32);
            let r = 0.3 + 0.02 * (7.0 * u).sin() * (3.0 * v).cos();
            m.positions.push(Vec3::new((1.0 + r * v.cos()) * u.cos(), r * v.sin(), (1.0 + r * v.cos()) * u.sin()));
        }
    }
    let id = |i: u32, j: u32| (i % nu) * nv + j % nv;
    for i in 0..nu {
        for j in 0..nv {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            m.triangles.extend([[a, c, b], [a, d, c]]);
        }
    }
    m.normals = ambient_scene::scene::vertex_normals(&m.positions, &m.triangles);
    m
}

/// The triangles `view` chooses (no culling).
fn chosen(lod: &LodMesh, view: &LodView) -> Vec<[u32; 3]> {
    let mut out = Vec::new();
    for c in lod.clusters.iter().filter(|c| LodMesh::chosen(c, view)) {
        let ix = &lod.indices[c.first as usize..(c.first + c.count) as usize];
        out.extend(ix.chunks_exact(3).map(|t| [t[0], t[1], t[2]]));
    }
    out
}

fn view(eye: Vec3, threshold_px: f32) -> LodView {
    LodView { eye, view_proj: glam::Mat4::IDENTITY, focal_px: 1000.0, threshold_px }
}

fn input<'a>(m: &'a shapes::Mesh, b: &'a [BakedVertex], surface_of: &'a [u32]) -> LodInput<'a> {
    LodInput { positions: &m.positions, normals: &m.normals, uvs: &[], baked: b, triangles: &m.triangles, surface_of }
}

/// The original clusters hold the mesh's own triangles, each once; a far view draws far fewer;
/// and every view's cut through the hierarchy (near, far, and in between, with the eye among the
/// triangles) leaves the closed torus closed: no crack where levels meet, nothing drawn twice.
#[test]
fn every_cut_is_crack_free_and_the_originals_are_the_mesh() {
    let torus = torus(512, 48);
    let b = baked(torus.positions.len(), |_| 0.5);
    let surface_of = vec![0; torus.triangles.len()];
    let lod = lod::build(&input(&torus, &b, &surface_of));
    let original: Vec<[u32; 3]> = lod
        .clusters
        .iter()
        .filter(|c| c.own.is_none())
        .flat_map(|c| {
            lod.indices[c.first as usize..(c.first + c.count) as usize].chunks_exact(3).map(|t| [t[0], t[1], t[2]])
        })
        .collect();
    // Clusters may rotate a triangle's indices (keeping its winding): compare rotated to the least.
    let canonical = |t: &[u32; 3]| {
        let k = (0..3).min_by_key(|&k| t[k]).unwrap_or(0);
        [t[k], t[(k + 1) % 3], t[(k + 2) % 3]]
    };
    let mut original: Vec<[u32; 3]> = original.iter().map(canonical).collect();
    let mut mesh: Vec<[u32; 3]> = torus.triangles.iter().map(canonical).collect();
    original.sort_unstable();
    mesh.sort_unstable();
    assert!(
        original == mesh,
        "the original clusters are not the mesh ({} and {} triangles)",
        original.len(),
        mesh.len()
    );
    assert_eq!(lod.full_runs().len(), 1, "one run of original triangles");
    assert!(open_edges(&torus.positions, torus.triangles.iter().copied()).is_empty(), "the torus is closed");
    let far = chosen(&lod, &view(Vec3::new(0.0, 0.0, 200.0), 1.0)).len();
    assert!(far * 20 < torus.triangles.len(), "a far view draws {far} of {}", torus.triangles.len());
    let near = chosen(&lod, &view(Vec3::new(1.3, 0.0, 0.0), 1.0)).len();
    assert!(near > far, "a view among the triangles draws more ({near}) than a far one ({far})");
    let mut rng = 99u64;
    let mut next = || {
        rng = rng.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (rng >> 40) as f32 / (1u64 << 24) as f32
    };
    for round in 0..24 {
        let eye = Vec3::new(next() * 6.0 - 3.0, next() * 2.0 - 1.0, next() * 6.0 - 3.0) * (1.0 + 10.0 * next());
        let v = view(eye, 0.2 + 4.0 * next());
        let open = open_edges(&torus.positions, chosen(&lod, &v).into_iter());
        assert!(open.is_empty(), "round {round}: {} open edges seen from {eye}", open.len());
    }
    for c in &lod.clusters {
        if let Some(own) = c.own {
            assert!(own.error <= c.parent.error, "errors grow up the hierarchy");
        }
        for &i in &lod.indices[c.first as usize..(c.first + c.count) as usize] {
            assert!((torus.positions[i as usize] - c.center).length() <= c.radius, "a vertex outside its sphere");
        }
    }
    assert_eq!(lod::build(&input(&torus, &b, &surface_of)), lod, "deterministic");
}

/// On a flat floor the geometry alone would collapse to a few triangles; a dark blob in the bake
/// must survive: a far view's triangles, with `V_c` interpolated on them at each original vertex,
/// stay close to the vertex's own value, and the floor with the blob keeps more triangles than the
/// same floor without it.
#[test]
fn the_bake_steers_the_simplifier() {
    let floor = shapes::plane(Vec3::ZERO, 2.0, 128);
    // A dark blob (occlusion under something small hovering above the floor).
    let blob = |p: Vec3| 0.8 - 0.6 * (-(p.x * p.x + p.z * p.z) / 0.05).exp();
    let b = baked(floor.positions.len(), |i| blob(floor.positions[i]));
    let flat = baked(floor.positions.len(), |_| 0.5);
    let surface_of = vec![0; floor.triangles.len()];
    let stepped = lod::build(&input(&floor, &b, &surface_of));
    let plain = lod::build(&input(&floor, &flat, &surface_of));
    // Seen from 5 above (the floor some 400 pixels wide): one pixel is 0.005 there.
    let v = view(Vec3::new(0.0, 5.0, 0.0), 1.0);
    let (with_step, without) = (chosen(&stepped, &v), chosen(&plain, &v));
    assert!(
        2 * with_step.len() > 3 * without.len(),
        "{} triangles without the blob, {} with it",
        without.len(),
        with_step.len()
    );
    let mut worst = 0.0f32;
    for (v, p) in floor.positions.iter().enumerate() {
        let q = glam::Vec2::new(p.x, p.z);
        for t in &with_step {
            let [a, bb, cc] = t.map(|i| glam::Vec2::new(floor.positions[i as usize].x, floor.positions[i as usize].z));
            let area = (bb - a).perp_dot(cc - a);
            let (w1, w2) = ((q - a).perp_dot(cc - a) / area, (bb - a).perp_dot(q - a) / area);
            let w0 = 1.0 - w1 - w2;
            if w0 >= -1e-5 && w1 >= -1e-5 && w2 >= -1e-5 {
                let vc = w0 * b[t[0] as usize].v_c + w1 * b[t[1] as usize].v_c + w2 * b[t[2] as usize].v_c;
                worst = worst.max((vc - b[v].v_c).abs());
                break;
            }
        }
    }
    // The blob is 0.6 deep: the floor's few triangles without it would miss it by about that.
    assert!(worst < 0.05, "V_c departs by {worst} on the simplified floor");
}

/// The cache round-trips, and refuses a damaged file, another key and indices past the vertices.
#[test]
fn the_cache_refuses_what_it_cannot_trust() {
    let knot = shapes::torus_knot(2, 3, 1.0, 0.25, 128, 16);
    let b = baked(knot.positions.len(), |i| (i % 7) as f32 / 7.0);
    let surface_of: Vec<u32> = (0..knot.triangles.len() as u32).map(|t| t % 2).collect();
    let input = input(&knot, &b, &surface_of);
    let lod = lod::build(&input);
    assert!(lod.clusters.iter().any(|c| c.surface == 1) && lod.clusters.iter().any(|c| c.surface == 0));
    let key = input.key();
    let path = std::path::Path::new("test.lod");
    let bytes = lod::encode(key, &lod);
    assert_eq!(lod::decode(path, &bytes, key, knot.positions.len()).expect("round trip"), lod);
    let mut flipped = bytes.clone();
    flipped[100] ^= 1;
    let err = lod::decode(path, &flipped, key, knot.positions.len()).expect_err("flipped byte");
    assert!(err.to_string().contains("test.lod") && err.to_string().contains("checksum"), "{err}");
    assert!(lod::decode(path, &bytes, key ^ 1, knot.positions.len()).is_err());
    assert!(lod::decode(path, &bytes, key, 10).is_err(), "indices past 10 vertices");
    assert!(lod::decode(path, &bytes[..bytes.len() / 2], key, knot.positions.len()).is_err());
    // Through the cache directory: stored, read back, a damaged file rebuilt with the same result.
    let dir = tempfile::tempdir().expect("temp dir");
    assert_eq!(lod::build_cached(&input, Some(dir.path())), lod);
    let stored = lod::cache_path(dir.path(), key);
    assert!(stored.is_file());
    assert_eq!(lod::build_cached(&input, Some(dir.path())), lod);
    std::fs::write(&stored, b"garbage").expect("write");
    assert_eq!(lod::build_cached(&input, Some(dir.path())), lod);
    // A change of the bake changes the key.
    let other = baked(knot.positions.len(), |_| 0.25);
    assert_ne!(LodInput { baked: &other, ..input }.key(), key);
}
