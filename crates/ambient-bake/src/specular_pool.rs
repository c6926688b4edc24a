//! The mesh passes after a whole bake's rays (docs/design.md §5, "Pooled with like neighbours"):
//! each vertex's two-cap fit chosen again from its own [`Evidence`] and that of the neighbours that
//! see alike ([`pool`]), then [`settle`]. Apart from `specular_fit` because it reads the mesh, not
//! one vertex's rays.

use glam::{Vec3, Vec4};
use rayon::prelude::*;

use crate::specular_fit::{Evidence, pairs_crossed, settle};

/// Smallest cosine between the normals, and between the bent normals, of two vertices whose fits
/// [`pool`] pools (18°).
const POOL_COS: f32 = 0.95;

/// Largest difference of the `V_u` of two vertices whose fits [`pool`] pools (2.5 times the
/// estimate's standard deviation at 0.5 with 128 uniform rays).
const POOL_V_U: f32 = 0.1;

/// Fits each vertex again from its own evidence and that of the neighbours it shares an edge with
/// that see alike (normals and bent normals within [`POOL_COS`], `V_u` within [`POOL_V_U`]): the
/// caps are the weighted means of theirs (axes normalised; a neighbour's two unblocked caps taken
/// in the order nearer the vertex's own), the first family's mix solves the summed normal
/// equations, and the family is chosen by the summed residuals. One vertex's caps come from 128
/// uniform rays (`V_u` within about 0.04) and its targets from at most 128, of which only a few
/// fall in the lobe at n = 32: neighbours that see alike would differ by that noise and flip
/// between families (blotches in the image; docs/design.md §5). An interior edge is met from both
/// its triangles, so a neighbour across one counts twice, and so does the vertex. `evidence` is in
/// world space, indexed as `vertices`; `None` keeps a vertex as it is and out of the sums.
pub fn pool(
    triangles: &[[u32; 3]],
    normals: &[Vec3],
    vertices: &mut [ambient_core::baked::BakedVertex],
    evidence: &[Option<Evidence>],
) {
    let n = vertices.len().min(evidence.len()).min(normals.len());
    // What the like test reads per vertex, packed (neighbours lie anywhere in memory): the normal,
    // the bent normal and V_u.
    let key = |i: usize| {
        let (m, v) = (normals[i], &vertices[i]);
        [m.x, m.y, m.z, v.bent[0], v.bent[1], v.bent[2], v.v_u, 0.0]
    };
    let keys: Vec<[f32; 8]> = (0..n).into_par_iter().map(key).collect();
    let like = |i: usize, j: usize| {
        let (a, b) = (&keys[i], &keys[j]);
        a[0] * b[0] + a[1] * b[1] + a[2] * b[2] >= POOL_COS
            && a[3] * b[3] + a[4] * b[4] + a[5] * b[5] >= POOL_COS
            && (a[6] - b[6]).abs() <= POOL_V_U
    };
    // Each vertex's neighbours, in the order the triangles meet them (both ends of every edge, so
    // an interior edge twice): the sums below run over them in that order whatever the threads.
    let mut start = vec![0usize; n + 1];
    let edges = |t: &[u32; 3]| {
        [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])]
            .map(|(a, b)| (a as usize, b as usize))
            .into_iter()
            .filter(|&(a, b)| a < n && b < n && a != b)
    };
    for (a, b) in triangles.iter().flat_map(edges) {
        start[a + 1] += 1;
        start[b + 1] += 1;
    }
    for k in 0..n {
        start[k + 1] += start[k];
    }
    let mut next = start.clone();
    let mut around = vec![0u32; start[n]];
    for (a, b) in triangles.iter().flat_map(edges) {
        around[next[a]] = b as u32;
        around[next[b]] = a as u32;
        next[a] += 1;
        next[b] += 1;
    }
    drop(next);
    // Per vertex: Σ num, Σ den, Σ weight, and Σ w·axis, Σ w·cos α of the first family's two
    // caps; Σ r1, Σ r2, Σ weight and the second family's caps over those with both families.
    let pooled = |i: usize| {
        let a = evidence[i].as_ref()?;
        let mut s = Sums::default();
        let members =
            std::iter::once((i, 2.0)).chain(around[start[i]..start[i + 1]].iter().map(|&j| (j as usize, 1.0)));
        for (j, w) in members {
            let Some(b) = &evidence[j] else { continue };
            if i != j && !like(i, j) {
                continue;
            }
            s.first[0] += w * b.num;
            s.first[1] += w * b.den;
            s.first[2] += w;
            add_caps(&mut s.caps1, b.caps1, w);
            if a.r2.is_finite() && b.r2.is_finite() {
                s.second[0] += w * b.r1;
                s.second[1] += w * b.r2;
                s.second[2] += w;
                // The two caps enter alike: each neighbour's pair in the order nearer this vertex's.
                let q = b.caps2;
                let crossed = pairs_crossed(a.caps2.map(|c| c.0), q.map(|c| c.0));
                add_caps(&mut s.caps2, if crossed { [q[1], q[0]] } else { q }, w);
            }
        }
        let mean = |caps: &[Vec4; 2], w: f32, own: [(Vec3, f32); 2]| {
            [0, 1].map(|k| {
                let c = caps[k];
                (c.truncate().try_normalize().unwrap_or(own[k].0), c.w / w)
            })
        };
        let mut e = Evidence { caps1: mean(&s.caps1, s.first[2], a.caps1), ..*a };
        let mut r = (f64::from(s.second[0]), f64::INFINITY);
        if a.r2.is_finite() {
            e.caps2 = mean(&s.caps2, s.second[2], a.caps2);
            r.1 = f64::from(s.second[1]);
        }
        let w = s.first[2];
        Some(e.choose((f64::from(s.first[0] / w), f64::from(s.first[1] / w)), r))
    };
    vertices[..n].par_iter_mut().enumerate().for_each(|(i, v)| {
        if let Some(chosen) = pooled(i) {
            v.caps = chosen.caps.map(|(a, c)| [a.x, a.y, a.z, c]);
            v.mix = chosen.mix;
        }
    });
}

/// One vertex's sums in [`pool`].
#[derive(Clone, Copy, Default)]
struct Sums {
    /// `Σ w num, Σ w den, Σ w` over the like neighbours with evidence.
    first: [f32; 3],
    /// `Σ w (axis, cos α)` of the first family's caps over them.
    caps1: [Vec4; 2],
    /// `Σ w r1, Σ w r2, Σ w` over those of them with both families.
    second: [f32; 3],
    /// `Σ w (axis, cos α)` of the second family's caps over those.
    caps2: [Vec4; 2],
}

fn add_caps(sum: &mut [Vec4; 2], caps: [(Vec3, f32); 2], w: f32) {
    for (s, (axis, cos_a)) in sum.iter_mut().zip(caps) {
        *s += w * axis.extend(cos_a);
    }
}

/// The mesh passes after a whole bake's rays: [`pool`], then [`settle`].
pub fn mesh_passes(
    triangles: &[[u32; 3]],
    normals: &[Vec3],
    vertices: &mut [ambient_core::baked::BakedVertex],
    evidence: Vec<Option<Evidence>>,
) {
    pool(triangles, normals, vertices, &evidence);
    drop(evidence);
    settle(triangles, vertices);
}
