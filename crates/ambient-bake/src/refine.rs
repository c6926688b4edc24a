//! Adaptive refinement of the bake: where the visibility changes faster than the mesh's vertices
//! can show — a long CAD face whose few vertices cannot hold the darkening at its edges, a floor
//! cell under a wheel — the edges whose end vertices' `V_c` or `V_u` differ by more than
//! [`Refine::threshold`] (and that are longer than [`Refine::min_edge`] of the scene's diagonal) are
//! split at their midpoints, only the new vertices are baked, and this repeats until no edge
//! qualifies, [`Refine::passes`] passes have run, or the vertex budget is spent.
//!
//! The two-cap specular model's share of the lobe is compared too, at five mirror directions around
//! the first end's normal ([`share_probes`]): its caps can part between two vertices whose `V_c`
//! agree (a vertex under an occluder near the horizon against one in the open), and the shader
//! interpolates the caps, not the share, so where they part the share drawn between them is not
//! the mean of the ends' (an edge is split where the caps halfway give a share that far from that
//! mean, and a probe kept where its own share is that far from the one the caps halfway give).
//!
//! End vertices that agree prove nothing on a long edge: the four corners of a large floor face all
//! see the sky while a box stands in its middle. So edges longer than [`Refine::probe_edge`] are
//! probed: their midpoint is baked, and kept (the edge split) where its value is more than the
//! threshold from the mean of the ends — the interpolation error the split removes. Probes not kept
//! cost their rays and nothing else.
//!
//! Midpoints lie on the original triangles, so the geometry (and the BVH of the first pass) is
//! unchanged: the refined mesh draws the same surfaces with more vertices. A split edge is split in
//! every triangle that has it — keyed by the exact positions of its ends, so also where two faces
//! meet at a hard edge or a texture seam with vertices of their own, or two primitives touch — and
//! the triangles are re-cut by [`ambient_scene::subdivide`]'s rule, so no T-junction opens a crack. New
//! vertices interpolate every attribute (normal, colour, texture coordinates). Each pass's result is
//! cached under its own key, so a second run reads every pass back.

use std::collections::{HashMap, HashSet};

use crate::bake::{Bake, BakeError, BakedVertex, Occluders, ValidSettings, bake_vertices};
use crate::cache::{self, CacheOutcome};
use ambient_scene::scene::Scene;

/// How far refinement goes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Refine {
    /// Split an edge whose end vertices' `V_c` or `V_u` differ by more than this, or whose midpoint's
    /// value differs by more than this from the mean of its ends (a probe) — and by more than three
    /// standard deviations of the estimates' noise (`V(1 − V)/k` for `k` rays), so that a bake with
    /// few rays does not refine its own noise.
    pub threshold: f32,
    /// Split an edge where the two-cap share of the lobe (in `g` units, 0 to 1) at one of the
    /// probe directions differs by more than this between its ends, or between the mean of the
    /// ends' and what the caps the shader interpolates halfway give; keep a probe whose own share
    /// differs that much from the latter.
    pub share_threshold: f32,
    /// Only edges longer than this fraction of the scene's bounding diagonal are split.
    pub min_edge: f32,
    /// Edges longer than this fraction of the diagonal whose ends agree are probed at the midpoint:
    /// a long face can hide its occlusion between vertices that all see the same.
    pub probe_edge: f32,
    /// At most this many passes.
    pub passes: u32,
    /// Stop adding vertices once the scene has this many times its original count…
    pub max_growth: f32,
    /// …or this many more, whichever is larger (a coarse CAD model of a few hundred vertices may
    /// need a hundred times as many where its faces meet).
    pub min_budget: usize,
}

impl Default for Refine {
    /// 0.1 in `V_c` or `V_u` (a step a display shows as about 25 levels at mid grey), 0.2 of the
    /// lobe in the two-cap share (docs/notebook/verification.md#refining-by-the-two-cap-share: 0.15
    /// refined the committed scenes further for the same error, 0.25 left a knot over a floor of
    /// two triangles at 0.39× Lagarde's error instead of 0.25×), splits down to
    /// 0.5 % of the diagonal, probes on edges over 2 %, 10 passes (an edge can be halved ten times:
    /// from the whole diagonal to 0.1 % of it), at most 3× the vertices or 100 000 more.
    fn default() -> Self {
        Refine {
            threshold: 0.1,
            share_threshold: 0.2,
            min_edge: 0.005,
            probe_edge: 0.02,
            passes: 10,
            max_growth: 3.0,
            min_budget: 100_000,
        }
    }
}

/// What refinement did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RefineStats {
    /// Vertices before.
    pub vertices_before: usize,
    /// Vertices after.
    pub vertices_after: usize,
    /// Passes that added vertices.
    pub passes: u32,
    /// Vertices baked by the passes (not read from the cache), probes that were not kept included.
    pub baked: usize,
}

/// An edge of a primitive (its two vertex indices within the instance, the smaller first) chosen
/// in a pass: `true` when it is split for sure, `false` when it is a probe.
type Candidates = Vec<Vec<((u32, u32), bool)>>;

/// An edge by the exact positions of its ends (ordered): the edges of two faces that meet at a
/// hard edge or a seam (each with its own vertices), or of two primitives that touch, have the same
/// key, so they are split together and no T-junction opens a crack between them.
type PositionKey = [u32; 6];

fn position_key(scene: &Scene, a: usize, b: usize) -> PositionKey {
    let (pa, pb) = (scene.positions[a].to_array().map(f32::to_bits), scene.positions[b].to_array().map(f32::to_bits));
    let (lo, hi) = if pa <= pb { (pa, pb) } else { (pb, pa) };
    [lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]]
}

/// Every instance's edges once each, in a deterministic order: `(local pair, position key)`.
fn edges(scene: &Scene) -> Vec<Vec<((u32, u32), PositionKey)>> {
    scene
        .instances
        .iter()
        .map(|inst| {
            let (v0, t0) = (inst.first_vertex, inst.first_triangle as usize);
            let mut seen = std::collections::HashSet::new();
            let mut out = Vec::new();
            for t in &scene.triangles[t0..t0 + inst.triangle_count as usize] {
                for e in 0..3 {
                    let (a, b) = (t[e] - v0, t[(e + 1) % 3] - v0);
                    let key = (a.min(b), a.max(b));
                    if seen.insert(key) {
                        out.push((key, position_key(scene, (v0 + key.0) as usize, (v0 + key.1) as usize)));
                    }
                }
            }
            out
        })
        .collect()
}

/// The variance of a visibility estimated from `k` rays: `V(1 − V)/k` (an upper bound for the
/// bake's lattice, whose error is lower than independent sampling's).
fn variance(v: f32, k: u32) -> f32 {
    v * (1.0 - v) / k.max(1) as f32
}

/// Whether `d` (a difference of estimates with variance `var`) is a real step: beyond the threshold
/// and beyond three standard deviations of the estimates' noise, so that few rays do not make noise
/// look like occlusion.
fn significant(d: f32, var: f32, threshold: f32) -> bool {
    d.abs() > threshold.max(3.0 * var.sqrt())
}

/// The variance of a vertex's two-cap share times its ray count, at most: the share is a fraction of
/// the lobe fitted to the vertex's rays, whose variance is at most that of a fraction estimated
/// from them, `¼/k` (so that a bake with few rays does not refine its caps' noise either).
const SHARE_VARIANCE: f32 = 0.25;

/// A vertex's bake with its unit normal.
type End<'a> = (&'a BakedVertex, glam::Vec3);

/// The mirror directions the two-cap share is compared at for an edge whose first end has normal
/// `n`: the normal, and the normal tilted by 50° towards each side of the tangent plane.
fn share_probes(n: glam::Vec3) -> [glam::Vec3; 5] {
    let (t, b) = crate::sampling::basis(n);
    let (s, c) = 50f32.to_radians().sin_cos();
    [n, n * c + t * s, n * c - t * s, n * c + b * s, n * c - b * s]
}

/// The two-cap shares of `v` at `probes`.
fn shares((v, n): End, probes: &[glam::Vec3; 5]) -> [f32; 5] {
    probes.map(|r| crate::specular_fit::share_at(v, n, r))
}

/// The caps halfway between the ends as the shader interpolates them: the axes (their mirror
/// images are linear in them) and the mix linearly, the apertures as angles.
fn halfway(a: &BakedVertex, b: &BakedVertex) -> BakedVertex {
    let mut m = *a;
    for k in 0..2 {
        let axis = glam::Vec3::from_slice(&a.caps[k][..3]) + glam::Vec3::from_slice(&b.caps[k][..3]);
        let axis = axis.try_normalize().unwrap_or(glam::Vec3::from_slice(&a.caps[k][..3]));
        let angle = 0.5 * (a.caps[k][3].clamp(0.0, 1.0).acos() + b.caps[k][3].clamp(0.0, 1.0).acos());
        m.caps[k] = [axis.x, axis.y, axis.z, angle.cos()];
    }
    m.mix = 0.5 * (a.mix + b.mix);
    m
}

/// Whether the ends `a`, `b` of an edge differ (`V_c` or `V_u`, with `(kc, ku)` rays each, or the
/// two-cap share at any of [`share_probes`], or the share of the caps the shader interpolates
/// halfway from the mean of the ends' shares).
fn ends_differ(a: End, b: End, (kc, ku): (u32, u32), (t, ts): (f32, f32)) -> bool {
    let ((va, _), (vb, _)) = (a, b);
    // The shares (five probes at three points, each two table lookups) only where V_c and V_u agree.
    let shares_differ = || {
        let probes = share_probes(a.1);
        let (sa, sb) = (shares(a, &probes), shares(b, &probes));
        let sh = shares((&halfway(va, vb), unit(a.1 + b.1)), &probes);
        (0..5).any(|k| {
            significant(sa[k] - sb[k], 2.0 * SHARE_VARIANCE / kc as f32, ts)
                || significant(sh[k] - 0.5 * (sa[k] + sb[k]), SHARE_VARIANCE / kc as f32, ts)
        })
    };
    significant(va.v_c - vb.v_c, variance(va.v_c, kc) + variance(vb.v_c, kc), t)
        || significant(va.v_u - vb.v_u, variance(va.v_u, ku) + variance(vb.v_u, ku), t)
        || shares_differ()
}

/// Whether a midpoint `m` differs from the mean of the ends `a`, `b`.
fn midpoint_differs(m: End, a: End, b: End, (kc, ku): (u32, u32), (t, ts): (f32, f32)) -> bool {
    let ((vm, _), (va, _), (vb, _)) = (m, a, b);
    let var = |m: f32, a: f32, b: f32, k: u32| variance(m, k) + 0.25 * (variance(a, k) + variance(b, k));
    // The midpoint's own share against the share the shader draws there, from the caps halfway.
    let shares_differ = || {
        let probes = share_probes(a.1);
        let (sm, sh) = (shares(m, &probes), shares((&halfway(va, vb), m.1), &probes));
        (0..5).any(|k| significant(sm[k] - sh[k], 1.5 * SHARE_VARIANCE / kc as f32, ts))
    };
    significant(vm.v_c - 0.5 * (va.v_c + vb.v_c), var(vm.v_c, va.v_c, vb.v_c, kc), t)
        || significant(vm.v_u - 0.5 * (va.v_u + vb.v_u), var(vm.v_u, va.v_u, vb.v_u, ku), t)
        || shares_differ()
}

/// `v` normalised (the normal itself where it has no direction: its shares are then those of a
/// vertex facing nowhere, compared alike at both ends).
fn unit(v: glam::Vec3) -> glam::Vec3 {
    v.try_normalize().unwrap_or(glam::Vec3::Y)
}

/// The edges a pass looks at, per instance, in a deterministic order; at most `budget` positions.
fn candidates(
    scene: &Scene,
    bake: &[BakedVertex],
    r: &Refine,
    rays: (u32, u32),
    probed_before: &HashSet<PositionKey>,
    mut budget: usize,
) -> Candidates {
    // The robust extent: a stray vertex far away must not make every edge too short to split, and
    // the edges that reach it are not refined (their midpoints would be strays too).
    let extent = ambient_core::extent::Extent::of(&scene.positions);
    let diagonal = extent.as_ref().map_or(0.0, |e| e.diagonal());
    let mut stray = vec![false; scene.vertex_count()];
    for &i in extent.as_ref().map_or(&[][..], |e| &e.outliers[..]) {
        stray[i as usize] = true;
    }
    let (split2, probe2) = ((r.min_edge * diagonal).powi(2), (r.probe_edge * diagonal).powi(2));
    let all = edges(scene);
    // The decision per position: sure if any copy of the edge is sure.
    let mut chosen: HashMap<PositionKey, bool> = HashMap::new();
    for (inst, es) in scene.instances.iter().zip(&all) {
        let v0 = inst.first_vertex as usize;
        for &((a, b), pk) in es {
            if stray[v0 + a as usize] || stray[v0 + b as usize] {
                continue;
            }
            let (ia, ib) = (v0 + a as usize, v0 + b as usize);
            let len2 = scene.positions[ia].distance_squared(scene.positions[ib]);
            let (ea, eb) = ((&bake[ia], unit(scene.normals[ia])), (&bake[ib], unit(scene.normals[ib])));
            // An edge probed in an earlier pass and not split is not probed again.
            let probe = len2 > probe2 && !probed_before.contains(&pk);
            // Whether the ends differ matters only for an edge long enough to split or probed (on a
            // scan, most edges are neither).
            let differs = (len2 > split2 || probe) && ends_differ(ea, eb, rays, (r.threshold, r.share_threshold));
            if !((differs && len2 > split2) || probe) {
                continue;
            }
            match chosen.get_mut(&pk) {
                Some(sure) => *sure |= differs,
                None if budget > 0 => {
                    chosen.insert(pk, differs);
                    budget -= 1;
                }
                None => {}
            }
        }
    }
    all.iter().map(|es| es.iter().filter_map(|&(e, pk)| chosen.get(&pk).map(|&sure| (e, sure))).collect()).collect()
}

/// `scene` with the midpoints of `edges` (per instance) added, and per vertex the bake it keeps
/// (`None` for the new ones, in order).
fn split_edges(scene: &Scene, bake: &[BakedVertex], edges: &[Vec<(u32, u32)>]) -> (Scene, Vec<Option<BakedVertex>>) {
    let mut out = scene.without_geometry();
    let mut carried = Vec::with_capacity(scene.vertex_count());
    for (inst, order) in scene.instances.iter().zip(edges) {
        let v0 = inst.first_vertex as usize;
        carried.extend(bake[v0..v0 + inst.vertex_count as usize].iter().map(|b| Some(*b)));
        carried.extend(order.iter().map(|_| None));
        let mut m = ambient_scene::subdivide::InstanceMesh::take(scene, inst);
        m.split_edges(order);
        m.put(&mut out, inst);
    }
    (out, carried)
}

/// One pass given the bake of every candidate midpoint (`probed`: the bake of `split_edges` of all
/// candidates): the refined scene keeps the sure splits and the probes whose value differs from
/// the mean of their ends by more than the threshold, and its bake. `None` when nothing is kept.
fn keep(
    scene: &Scene,
    bake: &[BakedVertex],
    cands: &Candidates,
    probed: &[BakedVertex],
    r: &Refine,
    rays: (u32, u32),
    probed_before: &mut HashSet<PositionKey>,
) -> Option<(Scene, Vec<BakedVertex>)> {
    // Whether each position is kept: if any copy of the edge qualifies.
    let mut kept_at: HashMap<PositionKey, bool> = HashMap::new();
    let mut next_new = 0usize;
    let mut located = Vec::with_capacity(cands.len());
    for (inst, es) in scene.instances.iter().zip(cands) {
        let v0 = inst.first_vertex as usize;
        // In the candidate scene, instance i's new vertices follow its old ones.
        let base = next_new + v0 + inst.vertex_count as usize;
        let mut here = Vec::with_capacity(es.len());
        for (j, &((a, b), sure)) in es.iter().enumerate() {
            let m = probed[base + j];
            let (ia, ib) = (v0 + a as usize, v0 + b as usize);
            let (na, nb) = (unit(scene.normals[ia]), unit(scene.normals[ib]));
            let (ea, eb, em) = ((&bake[ia], na), (&bake[ib], nb), (&m, unit(na + nb)));
            let pk = position_key(scene, ia, ib);
            // A position already kept (another copy of the edge qualified) needs no test.
            let kept = kept_at.entry(pk).or_default();
            if !*kept {
                *kept = sure || midpoint_differs(em, ea, eb, rays, (r.threshold, r.share_threshold));
            }
            here.push(((a, b), pk, m));
        }
        next_new += es.len();
        located.push(here);
    }
    probed_before.extend(kept_at.iter().filter(|(_, kept)| !**kept).map(|(pk, _)| *pk));
    let mut kept: Vec<Vec<(u32, u32)>> = Vec::with_capacity(cands.len());
    let mut values = Vec::new();
    for here in located {
        let mut k = Vec::new();
        for (e, pk, m) in here {
            if kept_at[&pk] {
                k.push(e);
                values.push(m);
            }
        }
        kept.push(k);
    }
    if values.is_empty() {
        return None;
    }
    let (next, carried) = split_edges(scene, bake, &kept);
    let mut fresh = values.into_iter();
    let v = carried.into_iter().map(|c| c.or_else(|| fresh.next()).unwrap_or_default()).collect();
    Some((next, v))
}

/// The cache key of a refinement pass's scene: its own key, marked as refined (its vertices were
/// baked pass by pass, not all at once).
fn pass_key(scene: &Scene, settings: &ValidSettings, r: &Refine) -> u128 {
    let mut bytes = cache::key(scene, settings).to_le_bytes().to_vec();
    bytes.extend(b"refined");
    for v in [r.threshold, r.share_threshold, r.min_edge, r.probe_edge, r.max_growth] {
        bytes.extend(v.to_le_bytes());
    }
    bytes.extend(r.passes.to_le_bytes());
    bytes.extend((r.min_budget as u64).to_le_bytes());
    xxhash_rust::xxh3::xxh3_128(&bytes)
}

/// [`cache::bake_cached`], then refinement passes, each cached under the key of its candidate scene
/// (every candidate midpoint added), from which the kept ones follow deterministically. Returns the refined scene (`scene`
/// itself where no edge qualifies) and its bake, the first bake's cache outcome and what refinement did.
pub fn bake_refined(
    scene: Scene,
    settings: &ValidSettings,
    r: &Refine,
    dir: Option<&std::path::Path>,
    reuse: bool,
    progress: &(dyn Fn(usize, usize) -> bool + Sync),
) -> Result<(Scene, Bake, CacheOutcome, RefineStats), BakeError> {
    let (mut bake, outcome) = cache::bake_cached(&scene, settings, dir, reuse, progress)?;
    let n0 = scene.vertex_count();
    let mut stats = RefineStats { vertices_before: n0, vertices_after: n0, ..Default::default() };
    let max_vertices = (((n0 as f64) * f64::from(r.max_growth)) as usize).max(n0 + r.min_budget);
    let mut current: Option<Scene> = None;
    {
        let mut occluders: Option<Occluders<'_>> = None;
        let mut probed_before = HashSet::new();
        for _ in 0..r.passes {
            let cur = current.as_ref().unwrap_or(&scene);
            let budget = max_vertices.saturating_sub(cur.vertex_count());
            let cands = candidates(cur, &bake.vertices, r, settings.split(), &probed_before, budget);
            if cands.iter().all(Vec::is_empty) {
                break;
            }
            let all: Vec<Vec<(u32, u32)>> = cands.iter().map(|e| e.iter().map(|x| x.0).collect()).collect();
            let (probe_scene, carried) = split_edges(cur, &bake.vertices, &all);
            let k = pass_key(&probe_scene, settings, r);
            let path = dir.map(|d| cache::cache_path(d, k));
            let cached =
                path.as_ref().filter(|_| reuse).and_then(|p| cache::read(p, k, probe_scene.vertex_count()).ok());
            let probed = match cached {
                Some(v) => v,
                None => {
                    let new: Vec<u32> = (0..carried.len() as u32).filter(|&i| carried[i as usize].is_none()).collect();
                    let occ = occluders.get_or_insert_with(|| Occluders::new(&scene, settings));
                    let fresh = bake_vertices(&probe_scene, settings, occ, &new, progress)?;
                    stats.baked += fresh.len();
                    let mut fresh = fresh.into_iter();
                    let v: Vec<BakedVertex> =
                        carried.into_iter().map(|c| c.or_else(|| fresh.next()).unwrap_or_default()).collect();
                    if let Some(p) = &path
                        && let Err(e) = cache::write(p, k, settings.rays, &v)
                    {
                        log::warn!("could not cache the refined bake: {e}");
                    }
                    v
                }
            };
            let Some((next, values)) =
                keep(cur, &bake.vertices, &cands, &probed, r, settings.split(), &mut probed_before)
            else {
                break;
            };
            stats.passes += 1;
            current = Some(next);
            bake.vertices = values;
        }
    }
    let out = current.unwrap_or(scene);
    crate::specular_fit::settle(&out.triangles, &mut bake.vertices);
    // `bake.stats` stays that of the first pass (its rays and time); `stats` tells the rest.
    stats.vertices_after = out.vertex_count();
    Ok((out, bake, outcome, stats))
}
