//! The second link of the trace chain: the [`Tracer`] and its build — obvhs's build with padded
//! primitive boxes, its compressed nodes decoded to float boxes ([`WideNode`]), renumbered
//! depth-first and shrunk to their geometry, and the far triangles kept out of it. It uses only
//! `rays`.

use std::time::{Duration, Instant};

use glam::{Vec3, Vec3A};
use obvhs::BvhBuildParams;
use obvhs::aabb::Aabb;
use obvhs::bvh2::reinsertion::ReinsertionOptimizer;
use obvhs::cwbvh::CwBvh;
use obvhs::cwbvh::builder::build_cwbvh_from_tris;
use obvhs::cwbvh::bvh2_to_cwbvh::bvh2_to_cwbvh;
use obvhs::ploc::PlocBuilder;
use obvhs::ray::Ray;
use obvhs::rt_triangle::RtTriangle;
use obvhs::splits::split_aabbs_preset;
use obvhs::triangle::Triangle;

use super::rays::{BOX_PADDING, blocks};

/// One BVH node with its eight child boxes as floats, structure of arrays: children 0–3 and 4–7
/// load as two `Vec4`s per bound (SSE on x86). obvhs's compressed nodes spend most of a node visit turning
/// their 8-bit child planes into floats; decoding them once at build time removes that from every
/// visit. The boxes start as obvhs's conservative quantised ones and are then shrunk to their
/// geometry ([`tighten`]), so nothing is lost. Aligned to a cache
/// line, a node is exactly four (233 bytes padded to 256), which `prefetch::prefetch_node` asks for.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
pub(super) struct WideNode {
    pub(super) lo: [[f32; 8]; 3],
    pub(super) hi: [[f32; 8]; 3],
    /// Internal child: node index; leaf child: first primitive (BVH order).
    pub(super) child: [u32; 8],
    /// Leaf child: number of primitives; internal child: 0.
    pub(super) count: [u8; 8],
    /// Bit `c`: child `c` exists.
    pub(super) valid: u8,
}

/// The nodes renumbered in depth-first order (the root stays 0): a ray's descent then reads memory
/// mostly forwards, which the hardware prefetcher follows.
pub(super) fn depth_first(nodes: Vec<WideNode>) -> Vec<WideNode> {
    if nodes.is_empty() {
        return nodes;
    }
    let mut order = Vec::with_capacity(nodes.len());
    let mut stack = vec![0u32];
    while let Some(i) = stack.pop() {
        order.push(i);
        let n = &nodes[i as usize];
        for c in (0..8).rev() {
            if n.valid & (1 << c) != 0 && n.count[c] == 0 {
                stack.push(n.child[c]);
            }
        }
    }
    let mut new_index = vec![0u32; nodes.len()];
    for (new, &old) in order.iter().enumerate() {
        new_index[old as usize] = new as u32;
    }
    order
        .iter()
        .map(|&old| {
            let mut n = nodes[old as usize];
            for c in 0..8 {
                if n.valid & (1 << c) != 0 && n.count[c] == 0 {
                    n.child[c] = new_index[n.child[c] as usize];
                }
            }
            n
        })
        .collect()
}

/// Shrinks every child box to the box of what lies under it: for a leaf, its triangles' boxes
/// (`prim_box`, padded as in the build); for an internal child, its own children's shrunk boxes,
/// intersected with the decoded box. obvhs quantises child boxes outwards to 8 bits of the parent's
/// extent (a power of two); shrinking took the single-ray walks from 554 to 540 instructions per ray
/// on the `--sample` run. The shrunk boxes still contain every triangle (and every spatial-split fragment) with its padding,
/// since both boxes they are cut from do, so no hit is lost. `nodes` must be in depth-first order
/// (children after their parent).
pub(super) fn tighten(nodes: &mut [WideNode], prim_box: impl Fn(u32) -> Aabb) {
    let mut own = vec![Aabb::empty(); nodes.len()];
    for k in (0..nodes.len()).rev() {
        let mut n = nodes[k];
        let mut union = Aabb::empty();
        for c in 0..8 {
            if n.valid & (1 << c) == 0 {
                continue;
            }
            let inner = if n.count[c] == 0 {
                own[n.child[c] as usize]
            } else {
                (n.child[c]..n.child[c] + u32::from(n.count[c])).fold(Aabb::empty(), |b, i| b.union(&prim_box(i)))
            };
            let lo = Vec3A::new(n.lo[0][c], n.lo[1][c], n.lo[2][c]).max(inner.min);
            let hi = Vec3A::new(n.hi[0][c], n.hi[1][c], n.hi[2][c]).min(inner.max);
            for a in 0..3 {
                n.lo[a][c] = lo[a];
                n.hi[a][c] = hi[a];
            }
            union = union.union(&Aabb::new(lo, hi));
        }
        own[k] = union;
        nodes[k] = n;
    }
}

impl WideNode {
    pub(super) fn decode(n: &obvhs::cwbvh::node::CwBvhNode) -> Self {
        let ext = n.compute_extent();
        let p = Vec3A::from(n.p);
        let mut w = WideNode { lo: [[0.0; 8]; 3], hi: [[0.0; 8]; 3], child: [0; 8], count: [0; 8], valid: 0 };
        for c in 0..8 {
            if n.is_child_empty(c) {
                continue;
            }
            let lo = p + ext * Vec3A::new(n.child_min_x[c] as f32, n.child_min_y[c] as f32, n.child_min_z[c] as f32);
            let hi = p + ext * Vec3A::new(n.child_max_x[c] as f32, n.child_max_y[c] as f32, n.child_max_z[c] as f32);
            for k in 0..3 {
                w.lo[k][c] = lo[k];
                w.hi[k][c] = hi[k];
            }
            if n.is_leaf(c) {
                let (start, count) = n.child_primitives(c);
                w.child[c] = start;
                w.count[c] = count as u8;
            } else {
                w.child[c] = n.child_node_index(c);
            }
            w.valid |= 1 << c;
        }
        w
    }
}

/// obvhs's `build_cwbvh_from_tris`, with every primitive box (after the spatial pre-splits)
/// padded by `pad` on all sides.
pub(super) fn build_padded(tris: &[Triangle], params: BvhBuildParams, pad: f32) -> CwBvh {
    let mut aabbs: Vec<Aabb> = tris.iter().map(Triangle::aabb).collect();
    let mut indices: Vec<u32> = (0..tris.len() as u32).collect();
    if params.pre_split && !tris.is_empty() {
        let largest = aabbs.iter().map(Aabb::half_area).fold(0.0f32, f32::max);
        let average = aabbs.iter().map(Aabb::half_area).sum::<f32>() / aabbs.len() as f32;
        split_aabbs_preset(&mut aabbs, &mut indices, tris, average, largest);
    }
    for a in &mut aabbs {
        *a = Aabb::new(a.min - pad, a.max + pad);
    }
    let mut bvh2 = PlocBuilder::with_capacity(aabbs.len()).build(
        params.ploc_search_distance,
        &aabbs,
        indices,
        params.sort_precision,
        params.search_depth_threshold,
    );
    bvh2.uses_spatial_splits = params.pre_split;
    ReinsertionOptimizer::default().run(&mut bvh2, params.reinsertion_batch_ratio, None);
    bvh2_to_cwbvh(&bvh2, params.max_prims_per_leaf.clamp(1, 3), true, false)
}

/// Which BVH build to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BuildQuality {
    /// obvhs's `build_cwbvh_from_tris` with `medium_build`: what a plain obvhs user gets (the
    /// benchmark's baseline). Hits closer than 1e-4 (tracer frame) can be missed.
    Medium,
    /// The bake's BVH: `slow_build`'s spatial pre-splits and reinsertion, primitive boxes padded by
    /// [`BOX_PADDING`] so that no hit is lost to obvhs's entry clamp.
    High,
}

/// Which triangles can block a ray, each once: not those whose normal in the tracer's frame is
/// exactly zero (no area: the triangle test's distance is then `0 · ∞`, never a hit), and not a
/// repeat of an earlier triangle with the same corners in the same order and the same `key`: it
/// blocks exactly the rays its first copy blocks, so any-hit queries answer the same and the
/// closest hit is at the same distance (a tie between the copies, reported as the first).
pub(super) fn occluders<K: std::hash::Hash + Eq>(
    triangles: &[[u32; 3]],
    local: impl Fn(&[u32; 3]) -> Triangle,
    key: impl Fn(usize) -> K,
) -> Vec<bool> {
    let corners = |i: usize| {
        let t = local(&triangles[i]);
        ([t.v0, t.v1, t.v2].map(|p| p.to_array().map(f32::to_bits)), key(i))
    };
    let first = ambient_core::repeats::first_copies(triangles.len(), |i| Some(corners(i)));
    (0..triangles.len()).map(|i| first[i] && RtTriangle::from(&local(&triangles[i])).ng != Vec3A::ZERO).collect()
}

/// Most triangles kept out of the BVH as far triangles ([`Tracer`]); a scene with more is built
/// into one BVH as it is.
const MAX_FAR: usize = 4096;

/// A BVH over world-space triangles with occlusion queries.
///
/// The normalised frame is that of the scene's robust extent ([`ambient_core::extent::Extent`]), and the
/// triangles that touch a stray vertex far outside it (*far* triangles, at most [`MAX_FAR`]) are
/// kept out of the BVH and tested against every ray by brute force: one such vertex would
/// otherwise crush all real geometry into one cell of the BVH's spatial sort (a build hundreds of
/// times slower) and into a sliver of the f32 frame. An ordinary scene has none, and its frame is
/// its bounding box, as it always was.
pub struct Tracer {
    pub(super) bvh: CwBvh,
    /// The BVH's triangles in the normalised frame, for the plain (baseline) query through `primitive_indices`.
    pub(super) triangles: Vec<Triangle>,
    /// Index in the caller's order of each of `triangles` (`None`: the identity, no far triangles).
    pub(super) core_ids: Option<Vec<u32>>,
    /// The far triangles: index in the caller's order, plain and precomputed forms.
    pub(super) far: Vec<(u32, Triangle, RtTriangle)>,
    /// The same triangles in BVH order, precomputed for intersection: the fast path reads them contiguously.
    pub(super) ordered: Vec<RtTriangle>,
    /// The BVH's nodes with their child boxes decoded to floats, for [`Tracer::occluded_wide`].
    pub(super) wide: Vec<WideNode>,
    pub(super) center: Vec3,
    pub(super) scale: f32,
    pub(super) build_time: Duration,
}

impl Tracer {
    /// Builds the BVH over `triangles` (indices into `positions`).
    pub fn new(positions: &[Vec3], triangles: &[[u32; 3]], quality: BuildQuality) -> Self {
        match quality {
            BuildQuality::Medium => Self::build(positions, triangles, None),
            BuildQuality::High => Self::build(positions, triangles, Some((BvhBuildParams::slow_build(), BOX_PADDING))),
        }
    }

    /// [`Tracer::new`] for triangles that differ in more than their corners: two triangles with
    /// the same corners are one occluder only when `key` gives them the same value too (the alpha
    /// test's texture coordinates and material).
    pub fn new_keyed<K: std::hash::Hash + Eq>(
        positions: &[Vec3],
        triangles: &[[u32; 3]],
        key: impl Fn(usize) -> K,
    ) -> Self {
        Self::build_keyed(positions, triangles, Some((BvhBuildParams::slow_build(), BOX_PADDING)), key)
    }

    /// Builds with explicit obvhs parameters and box padding (`None`: obvhs's own medium build, unpadded).
    fn build(positions: &[Vec3], triangles: &[[u32; 3]], params: Option<(BvhBuildParams, f32)>) -> Self {
        Self::build_keyed(positions, triangles, params, |_| ())
    }

    /// The build. Triangles that cannot block a ray or that repeat one already kept
    /// ([`occluders`]) stay out of the BVH: obvhs's PLOC build merges only mutually nearest pairs,
    /// and among identical boxes every cost ties, so it merged one pair per pass — 10⁴ copies of one
    /// triangle took 8 s to build, 10⁵ did not finish.
    fn build_keyed<K: std::hash::Hash + Eq>(
        positions: &[Vec3],
        triangles: &[[u32; 3]],
        params: Option<(BvhBuildParams, f32)>,
        key: impl Fn(usize) -> K,
    ) -> Self {
        let start = Instant::now();
        let extent = ambient_core::extent::Extent::of(positions);
        let center = extent.as_ref().map_or(Vec3::ZERO, |e| e.center());
        let diag = extent.as_ref().map_or(0.0, |e| e.diagonal());
        let scale = if diag.is_finite() && diag > 0.0 { 1.0 / diag } else { 1.0 };
        let local = |p: Vec3| Vec3A::from((p - center) * scale);
        let tri = |t: &[u32; 3]| Triangle {
            v0: local(positions[t[0] as usize]),
            v1: local(positions[t[1] as usize]),
            v2: local(positions[t[2] as usize]),
        };
        let mut stray = vec![false; positions.len()];
        for &i in extent.as_ref().map_or(&[][..], |e| &e.outliers[..]) {
            stray[i as usize] = true;
        }
        let is_far = |t: &[u32; 3]| t.iter().any(|&i| stray[i as usize]);
        let far_count = triangles.iter().filter(|t| is_far(t)).count();
        let keep_far = far_count > 0 && far_count <= MAX_FAR;
        let occluder = occluders(triangles, tri, key);
        let (tris, core_ids, far) = if !keep_far && occluder.iter().all(|&o| o) {
            (triangles.iter().map(tri).collect::<Vec<_>>(), None, Vec::new())
        } else {
            let mut core = Vec::with_capacity(triangles.len());
            let mut ids = Vec::with_capacity(triangles.len());
            let mut far = Vec::with_capacity(if keep_far { far_count } else { 0 });
            for (i, t) in triangles.iter().enumerate() {
                if !occluder[i] {
                    continue;
                }
                let plain = tri(t);
                if keep_far && is_far(t) {
                    far.push((i as u32, plain, RtTriangle::from(&plain)));
                } else {
                    core.push(plain);
                    ids.push(i as u32);
                }
            }
            (core, Some(ids), far)
        };
        let bvh = match params {
            None => build_cwbvh_from_tris(&tris, BvhBuildParams::medium_build(), &mut Duration::default()),
            Some((params, pad)) => build_padded(&tris, params, pad),
        };
        let ordered = bvh.primitive_indices.iter().map(|&i| RtTriangle::from(&tris[i as usize])).collect();
        let mut wide = depth_first(bvh.nodes.iter().map(WideNode::decode).collect());
        let pad = params.map_or(0.0, |p| p.1);
        tighten(&mut wide, |i| {
            let b = tris[bvh.primitive_indices[i as usize] as usize].aabb();
            Aabb::new(b.min - pad, b.max + pad)
        });
        Tracer { bvh, triangles: tris, core_ids, far, ordered, wide, center, scale, build_time: start.elapsed() }
    }

    /// Time the build took (frame change, BVH, triangle reordering).
    pub fn build_time(&self) -> Duration {
        self.build_time
    }

    /// World distance × `scale` = distance in the tracer's frame.
    pub fn scale(&self) -> f32 {
        self.scale
    }

    /// A world-space point in the tracer's frame.
    pub fn to_local(&self, p: Vec3) -> Vec3A {
        Vec3A::from((p - self.center) * self.scale)
    }

    /// Number of triangles the queries test (in the BVH or as far triangles): those given, less
    /// the ones that cannot block a ray (no area) and the repeats ([`occluders`]).
    pub fn triangle_count(&self) -> usize {
        self.triangles.len() + self.far.len()
    }

    /// Number of far triangles (kept out of the BVH, tested by brute force).
    pub fn far_count(&self) -> usize {
        self.far.len()
    }

    /// Whether a far triangle blocks `ray` under the rule of [`Tracer::occluded`].
    #[inline(always)]
    pub(super) fn far_blocks(&self, ray: &Ray, tmax: f32, near: f32) -> bool {
        self.far.iter().any(|(_, _, t)| blocks(t, ray, tmax, near))
    }
}
