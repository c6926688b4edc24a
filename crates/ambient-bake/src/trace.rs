//! Occlusion queries against one BVH over the whole scene.
//!
//! The geometry is moved into a normalised frame (centre at the origin, bounding diagonal 1) before the
//! BVH is built: obvhs's node test clamps entry distances at an absolute 1e-4, and floating-point error
//! scales with coordinate magnitude, so a normalised frame gives every scene the same precision.
//! Directions are unchanged by the similarity; distances scale by [`Tracer::scale`].
//!
//! Three queries give the same answers (tested against brute force on random rays, on and off
//! surfaces):
//! * [`Tracer::occluded_plain`]: obvhs's `ray_traverse_miss` on obvhs's medium build — the baseline a
//!   plain obvhs user gets (it can miss hits closer than 1e-4, which the bake must not);
//! * [`Tracer::occluded`]: obvhs's traversal on the bake's BVH (padded primitive boxes, the near-hit rule);
//! * [`Tracer::occluded_bundle`], the bake's: up to 64 rays that share an origin walk the BVH together
//!   (child boxes decoded to floats once, tested four rays at a time with glam's SSE `Vec4`), geometry
//!   behind the origin's tangent plane is skipped for the whole bundle, and subtrees that only a few rays
//!   reach are finished one ray at a time ([`Tracer::occluded_wide`]). Both walks prefetch the nodes
//!   they will visit and the triangles they will test.

use std::time::{Duration, Instant};

// `traverse!` expands to code that names `UVec2`.
use glam::{UVec2, Vec3, Vec3A, Vec4};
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
use obvhs::{BvhBuildParams, traverse};

/// obvhs's node test clamps the entry distance to this absolute value (`cwbvh::node::EPSILON`).
const OBVHS_NODE_EPSILON: f32 = 1e-4;
/// Padding of every primitive box in the bake's BVH (tracer frame): twice the clamp, so a ray that
/// meets a triangle at `t < 1e-4` (a ray leaving the surface it starts on, at the foot of a wall) is
/// still inside that triangle's box at `t = 1e-4` and reaches the triangle test.
const BOX_PADDING: f32 = 2.0 * OBVHS_NODE_EPSILON;
/// Front-face hits count from `t = −FP_BAND` (tracer frame): an origin on a front-facing surface can
/// sit a rounding error behind it, and a ray from there into the surface is blocked by it.
pub const FP_BAND: f32 = 1e-5;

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

/// A BVH over world-space triangles with occlusion queries.
pub struct Tracer {
    bvh: CwBvh,
    /// Triangles in the normalised frame, for the plain (baseline) query through `primitive_indices`.
    triangles: Vec<Triangle>,
    /// The same triangles in BVH order, precomputed for intersection: the fast path reads them contiguously.
    ordered: Vec<RtTriangle>,
    /// The BVH's nodes with their child boxes decoded to floats, for [`Tracer::occluded_wide`].
    wide: Vec<WideNode>,
    center: Vec3,
    scale: f32,
    build_time: Duration,
}

impl Tracer {
    /// Builds the BVH over `triangles` (indices into `positions`).
    pub fn new(positions: &[Vec3], triangles: &[[u32; 3]], quality: BuildQuality) -> Self {
        match quality {
            BuildQuality::Medium => Self::build(positions, triangles, None),
            BuildQuality::High => Self::build(positions, triangles, Some((BvhBuildParams::slow_build(), BOX_PADDING))),
        }
    }

    /// Builds with explicit obvhs parameters and box padding (`None`: obvhs's own medium build, unpadded).
    fn build(positions: &[Vec3], triangles: &[[u32; 3]], params: Option<(BvhBuildParams, f32)>) -> Self {
        let start = Instant::now();
        let bounds = crate::scene::Bounds::of(positions);
        let center = bounds.map_or(Vec3::ZERO, |b| b.center());
        let diag = bounds.map_or(0.0, |b| b.diagonal());
        let scale = if diag.is_finite() && diag > 0.0 { 1.0 / diag } else { 1.0 };
        let local = |p: Vec3| Vec3A::from((p - center) * scale);
        let tris: Vec<Triangle> = triangles
            .iter()
            .map(|t| Triangle {
                v0: local(positions[t[0] as usize]),
                v1: local(positions[t[1] as usize]),
                v2: local(positions[t[2] as usize]),
            })
            .collect();
        let bvh = match params {
            None => build_cwbvh_from_tris(&tris, BvhBuildParams::medium_build(), &mut Duration::default()),
            Some((params, pad)) => build_padded(&tris, params, pad),
        };
        let ordered = bvh.primitive_indices.iter().map(|&i| RtTriangle::from(&tris[i as usize])).collect();
        let wide = depth_first(bvh.nodes.iter().map(WideNode::decode).collect());
        Tracer { bvh, triangles: tris, ordered, wide, center, scale, build_time: start.elapsed() }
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

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// Baseline: obvhs's single-ray `ray_traverse_miss` with the plain triangle test through
    /// `primitive_indices`. `origin` is in the tracer's frame, `dir` a unit vector; hits count for
    /// `t` in `[0, tmax]` (tracer frame).
    pub fn occluded_plain(&self, origin: Vec3A, dir: Vec3A, tmax: f32) -> bool {
        let ray = Ray::new(origin, dir, 0.0, tmax);
        // `intersect` returns the distance of a hit in [tmin, tmax], else infinity.
        !self.bvh.ray_traverse_miss(ray, |r, id| self.triangles[self.bvh.primitive_indices[id] as usize].intersect(r))
    }

    /// The bake's query. A hit on the front of a triangle at `t ∈ [−FP_BAND, tmax]` blocks the ray; a
    /// hit on its back only at `t ∈ [near, tmax]`: a closer back-face hit is the ray leaving a surface it
    /// starts on (a vertex at the foot of a wall lies on the wall's plane, so every ray meets that plane
    /// at `t ≈ 0`; only the rays going into the wall's front are blocked by it). Away from surfaces
    /// the answer is [`Tracer::occluded_plain`]'s.
    ///
    /// This is obvhs's own traversal on the bake's padded BVH: the reference the faster queries
    /// ([`Tracer::occluded_bundle`], [`Tracer::occluded_wide`]) are tested against.
    ///
    /// Distances below 2·10⁻⁴ for `tmax` are traversed as 2·10⁻⁴ (obvhs's node clamp) and the hit
    /// distance checked against `tmax` exactly.
    pub fn occluded(&self, origin: Vec3A, dir: Vec3A, tmax: f32, near: f32) -> bool {
        let ray = Ray::new(origin, dir, -FP_BAND, tmax.max(BOX_PADDING));
        let mut state = self.bvh.new_traversal(ray.direction);
        let mut node;
        let mut blocked = false;
        'outer: {
            traverse!(self.bvh, node, state, node.intersect_ray(&ray, state.oct_inv4), {
                if blocks(&self.ordered[state.primitive_id as usize], &ray, tmax, near) {
                    blocked = true;
                    break 'outer;
                }
            });
        }
        blocked
    }
}

impl Tracer {
    /// The closest triangle a world-space ray meets at `t > 0` (either side): `(triangle index in
    /// the order given to [`Tracer::new`], world distance)`. For primary rays of the reference renderer.
    pub fn closest_hit(&self, origin: Vec3, dir: Vec3) -> Option<(u32, f32)> {
        let ray = Ray::new(self.to_local(origin), Vec3A::from(dir), 0.0, f32::INFINITY);
        let mut hit = obvhs::ray::RayHit::none();
        let found = self
            .bvh
            .ray_traverse(ray, &mut hit, |r, id| self.triangles[self.bvh.primitive_indices[id] as usize].intersect(r));
        (found && hit.t.is_finite())
            .then(|| (self.bvh.primitive_indices[hit.primitive_id as usize], hit.t / self.scale))
    }
}

/// Traversal stack entries: depth ≤ 32 (obvhs's limit) with at most 7 siblings pending per level.
const STACK: usize = 256;

/// One BVH node with its eight child boxes as floats, structure of arrays: children 0–3 and 4–7 in
/// two `Vec4`s per bound (SSE on x86). obvhs's compressed nodes spend most of a node visit turning
/// their 8-bit child planes into floats; decoding them once at build time removes that from every
/// visit. The boxes are obvhs's conservative quantised ones, so nothing is lost. Aligned to a cache
/// line, a node is exactly four (233 bytes padded to 256), which [`prefetch_node`] asks for.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct WideNode {
    lo: [[Vec4; 2]; 3],
    hi: [[Vec4; 2]; 3],
    /// Internal child: node index; leaf child: first primitive (BVH order).
    child: [u32; 8],
    /// Leaf child: number of primitives; internal child: 0.
    count: [u8; 8],
    /// Bit `c`: child `c` exists.
    valid: u8,
}

/// The nodes renumbered in depth-first order (the root stays 0): a ray's descent then reads memory
/// mostly forwards, which the hardware prefetcher follows.
fn depth_first(nodes: Vec<WideNode>) -> Vec<WideNode> {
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

impl WideNode {
    fn decode(n: &obvhs::cwbvh::node::CwBvhNode) -> Self {
        let ext = n.compute_extent();
        let p = Vec3A::from(n.p);
        let mut w =
            WideNode { lo: [[Vec4::ZERO; 2]; 3], hi: [[Vec4::ZERO; 2]; 3], child: [0; 8], count: [0; 8], valid: 0 };
        for c in 0..8 {
            if n.is_child_empty(c) {
                continue;
            }
            let lo = p + ext * Vec3A::new(n.child_min_x[c] as f32, n.child_min_y[c] as f32, n.child_min_z[c] as f32);
            let hi = p + ext * Vec3A::new(n.child_max_x[c] as f32, n.child_max_y[c] as f32, n.child_max_z[c] as f32);
            for k in 0..3 {
                w.lo[k][c / 4][c % 4] = lo[k];
                w.hi[k][c / 4][c % 4] = hi[k];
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

impl Tracer {
    /// [`Tracer::occluded`] on the decoded nodes: the same answers (the boxes are padded, so the node
    /// test needs no entry clamp and takes `t_far ≥ 0`), with tangent-plane culling of triangles when
    /// `normal` is given (`d · normal ≥ 0` promised by the caller).
    pub fn occluded_wide(&self, origin: Vec3A, dir: Vec3A, normal: Option<Vec3A>, tmax: f32, near: f32) -> bool {
        !self.wide.is_empty() && self.occluded_wide_from(0, origin, dir, normal, tmax, near, &mut [0; STACK])
    }

    /// [`Tracer::occluded_wide`] in the subtree of node `start`, with the caller's traversal stack
    /// (reused across calls: a bundle hands many rays to this, and zeroing 1 KiB each time showed).
    #[allow(clippy::too_many_arguments)]
    fn occluded_wide_from(
        &self,
        start: u32,
        origin: Vec3A,
        dir: Vec3A,
        normal: Option<Vec3A>,
        tmax: f32,
        near: f32,
        stack: &mut [u32; STACK],
    ) -> bool {
        let ray = Ray::new(origin, dir, -FP_BAND, tmax);
        let inv = ray.inv_direction;
        let (ix, iy, iz) = (Vec4::splat(inv.x), Vec4::splat(inv.y), Vec4::splat(inv.z));
        let oi = origin * inv;
        let (ox, oy, oz) = (Vec4::splat(oi.x), Vec4::splat(oi.y), Vec4::splat(oi.z));
        let tmax4 = Vec4::splat(tmax);
        stack[0] = start;
        let mut sp = 1usize;
        while sp > 0 {
            sp -= 1;
            let node = &self.wide[stack[sp] as usize];
            let mut hits = 0u32;
            for h in 0..2 {
                let (x0, x1) = (node.lo[0][h] * ix - ox, node.hi[0][h] * ix - ox);
                let (y0, y1) = (node.lo[1][h] * iy - oy, node.hi[1][h] * iy - oy);
                let (z0, z1) = (node.lo[2][h] * iz - oz, node.hi[2][h] * iz - oz);
                let t_near = x0.min(x1).max(y0.min(y1)).max(z0.min(z1));
                let t_far = x0.max(x1).min(y0.max(y1)).min(z0.max(z1));
                let hit = t_near.cmple(t_far.min(tmax4)) & t_far.cmpge(Vec4::ZERO);
                hits |= hit.bitmask() << (4 * h);
            }
            let hits = hits & u32::from(node.valid);
            // Internal children first: their nodes are prefetched and pushed, and arrive while the
            // leaves' triangles are tested (traversal is bound by cache misses on both).
            let mut leaves = 0u32;
            let mut h = hits;
            while h != 0 {
                let c = h.trailing_zeros() as usize;
                h &= h - 1;
                if node.count[c] == 0 {
                    if sp < stack.len() {
                        prefetch_node(&self.wide, node.child[c]);
                        stack[sp] = node.child[c];
                        sp += 1;
                    }
                } else {
                    prefetch_tris(&self.ordered, node.child[c], node.count[c]);
                    leaves |= 1 << c;
                }
            }
            while leaves != 0 {
                let c = leaves.trailing_zeros() as usize;
                leaves &= leaves - 1;
                let count = node.count[c];
                let start = node.child[c] as usize;
                for tri in &self.ordered[start..start + count as usize] {
                    if normal.is_some_and(|n| behind(tri, origin, n)) {
                        continue;
                    }
                    if blocks(tri, &ray, tmax, near) {
                        return true;
                    }
                }
            }
        }
        false
    }
}

/// Asks the cache for node `i` (a hint: nothing is read, nothing can fault).
#[inline(always)]
fn prefetch_node(nodes: &[WideNode], i: u32) {
    if let Some(n) = nodes.get(i as usize) {
        let p: *const u8 = (n as *const WideNode).cast();
        for line in 0..4 {
            prefetch(p.wrapping_add(64 * line));
        }
    }
}

/// Asks the cache for `count` triangles from `start` (BVH order).
#[inline(always)]
fn prefetch_tris(tris: &[RtTriangle], start: u32, count: u8) {
    if let Some(t) = tris.get(start as usize..start as usize + count as usize) {
        let p: *const u8 = t.as_ptr().cast();
        for line in 0..=count as usize {
            prefetch(p.wrapping_add(64 * line));
        }
    }
}

/// `PREFETCHT0` of the cache line at `p` (no-op off x86-64): the traversals are bound by cache misses on
/// nodes and triangles (`perf annotate`: 11% and 20% of the single-ray samples on their first loads).
#[inline(always)]
fn prefetch(p: *const u8) {
    #[cfg(target_arch = "x86_64")]
    #[allow(unsafe_code)]
    // SAFETY: PREFETCHT0 is a hint: it reads nothing into the program and never faults, whatever the address.
    unsafe {
        core::arch::x86_64::_mm_prefetch::<{ core::arch::x86_64::_MM_HINT_T0 }>(p.cast())
    };
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}

/// Most rays in one [`Bundle`].
pub const BUNDLE: usize = 64;

/// Up to [`BUNDLE`] rays that share one origin, in structure-of-arrays form for [`Tracer::occluded_bundle`].
#[derive(Clone)]
pub struct Bundle {
    origin: Vec3A,
    /// A unit vector `n` with `d · n ≥ 0` for every ray `d`, when known: geometry entirely more than
    /// `FP_BAND` behind the plane through the origin with normal `n` cannot block any ray, and is skipped.
    normal: Option<Vec3A>,
    len: usize,
    /// Directions and their reciprocals, x/y/z, four lanes per `Vec4` (SSE on x86).
    dir: [[Vec4; QUADS]; 3],
    inv: [[Vec4; QUADS]; 3],
}

/// Lanes of four in a bundle.
const QUADS: usize = BUNDLE / 4;

impl Bundle {
    /// An empty bundle from `origin` (tracer frame).
    pub fn new(origin: Vec3A) -> Self {
        Bundle { origin, normal: None, len: 0, dir: [[Vec4::ZERO; QUADS]; 3], inv: [[Vec4::ZERO; QUADS]; 3] }
    }

    /// An empty bundle of rays in the hemisphere around the unit `normal`: what lies wholly behind
    /// the origin's tangent plane is skipped (a ray pushed outside the hemisphere turns this off).
    pub fn hemisphere(origin: Vec3A, normal: Vec3A) -> Self {
        Bundle { normal: Some(normal), ..Bundle::new(origin) }
    }

    /// Empties the bundle and moves its origin (and hemisphere).
    pub fn reset(&mut self, origin: Vec3A, normal: Option<Vec3A>) {
        self.origin = origin;
        self.normal = normal;
        self.len = 0;
    }

    /// Adds a unit direction; returns false (and adds nothing) when the bundle is full.
    pub fn push(&mut self, d: Vec3A) -> bool {
        if self.len == BUNDLE {
            return false;
        }
        if self.normal.is_some_and(|n| n.dot(d) < 0.0) {
            self.normal = None;
        }
        let (i, a) = (self.len, d.to_array());
        for (k, &x) in a.iter().enumerate() {
            self.dir[k][i / 4][i % 4] = x;
            // The same reciprocal obvhs's `Ray::new` takes, so node tests agree with the single-ray path.
            self.inv[k][i / 4][i % 4] = obvhs::ray::safe_inverse(x);
        }
        self.len += 1;
        true
    }

    /// Number of rays.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the bundle has no rays.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    fn direction(&self, i: usize) -> Vec3A {
        let (q, l) = (i / 4, i % 4);
        Vec3A::new(self.dir[0][q][l], self.dir[1][q][l], self.dir[2][q][l])
    }
}

/// Below this many live rays a bundle's subtree is finished ray by ray: obvhs's single-ray node test
/// beats a bundle step that few lanes use (on the benchmark's 100k knot, 2 threads: 3 → 5.8, 5 → 6.5,
/// 12 → 6.4 Mrays/s; differences near the run-to-run noise).
const BUNDLE_MIN_RAYS: u32 = 5;

impl Tracer {
    /// [`Tracer::occluded`] for every ray of `bundle` at once; bit `i` of the result is set when ray `i`
    /// is blocked. Same answers as the single-ray query, faster for rays that share their origin: the
    /// bundle walks the BVH together while many of its rays are alive in a subtree, testing each
    /// child box against all of them in one vectorised pass with the origin's offset computed once,
    /// and hands subtrees that only a few rays reach to the single-ray traversal.
    pub fn occluded_bundle(&self, bundle: &Bundle, tmax: f32, near: f32) -> u64 {
        let n = bundle.len;
        if n == 0 || self.wide.is_empty() {
            return 0;
        }
        let tmax_nodes = tmax.max(BOX_PADDING);
        let all = if n == 64 { u64::MAX } else { (1u64 << n) - 1 };
        let mut alive = all;
        let mut stack: Vec<(u32, u64)> = Vec::with_capacity(64);
        let mut ray_stack = [0u32; STACK];
        stack.push((0, all));
        let o = bundle.origin;
        while let Some((ni, mask)) = stack.pop() {
            let mask = mask & alive;
            if mask == 0 {
                continue;
            }
            if mask.count_ones() < BUNDLE_MIN_RAYS {
                let mut m = mask;
                while m != 0 {
                    let r = m.trailing_zeros() as usize;
                    m &= m - 1;
                    if self.occluded_wide_from(ni, o, bundle.direction(r), bundle.normal, tmax, near, &mut ray_stack) {
                        alive &= !(1u64 << r);
                    }
                }
                continue;
            }
            let node = &self.wide[ni as usize];
            // Children to visit, nearest box last so that it is popped first.
            let mut kids: [(f32, u32, u64); 8] = [(0.0, 0, 0); 8];
            let mut nk = 0;
            let mut leaves: [(usize, u64); 8] = [(0, 0); 8];
            let mut nl = 0;
            let mut valid = node.valid;
            while valid != 0 {
                let c = valid.trailing_zeros() as usize;
                valid &= valid - 1;
                let (h, l) = (c / 4, c % 4);
                let lo = Vec3A::new(node.lo[0][h][l], node.lo[1][h][l], node.lo[2][h][l]);
                let hi = Vec3A::new(node.hi[0][h][l], node.hi[1][h][l], node.hi[2][h][l]);
                if let Some(n) = bundle.normal {
                    // The box corner farthest along n: behind the tangent plane, so is all of the box.
                    let far = Vec3A::select(n.cmpge(Vec3A::ZERO), hi, lo);
                    if (far - o).dot(n) < -FP_BAND {
                        continue;
                    }
                }
                let hits = slab_mask(bundle, lo - o, hi - o, tmax_nodes, mask);
                if hits == 0 {
                    continue;
                }
                if node.count[c] > 0 {
                    // Tested after the other children's boxes, so the prefetch has time to land.
                    prefetch_tris(&self.ordered, node.child[c], node.count[c]);
                    leaves[nl] = (c, hits);
                    nl += 1;
                } else {
                    prefetch_node(&self.wide, node.child[c]);
                    // Distance from the origin to the box (0 inside): a cheap near-first key.
                    let d = (lo - o).max(o - hi).max(Vec3A::ZERO).length_squared();
                    kids[nk] = (d, node.child[c], hits);
                    nk += 1;
                }
            }
            for &(c, hits) in &leaves[..nl] {
                let start = node.child[c] as usize;
                for tri in &self.ordered[start..start + node.count[c] as usize] {
                    if bundle.normal.is_some_and(|n| behind(tri, o, n)) {
                        continue;
                    }
                    alive &= !tri_mask(tri, bundle, hits & alive, tmax, near);
                }
            }
            let kids = &mut kids[..nk];
            kids.sort_unstable_by(|a, b| b.0.total_cmp(&a.0));
            stack.extend(kids.iter().map(|k| (k.1, k.2)));
        }
        all & !alive
    }
}

/// Whether all of `tri` lies more than `FP_BAND` behind the plane through `o` with normal `n`, where no
/// ray `o + t d` with `d · n ≥ 0` and `t ≥ −FP_BAND` can reach it.
#[inline(always)]
fn behind(tri: &RtTriangle, o: Vec3A, n: Vec3A) -> bool {
    let h0 = (tri.v0 - o).dot(n);
    // Vertices: v0, v1 = v0 − e1, v2 = v0 + e2.
    h0.max(h0 - tri.e1.dot(n)).max(h0 + tri.e2.dot(n)) < -FP_BAND
}

/// Which rays of `mask` meet the box `[lo, hi]` (given relative to the origin) within `[1e-4, tmax]`
/// — the interval obvhs's node test uses — four lanes at a time, skipping quads with no ray of `mask`.
#[inline(always)]
fn slab_mask(b: &Bundle, lo: Vec3A, hi: Vec3A, tmax: f32, mask: u64) -> u64 {
    let (lx, ly, lz) = (Vec4::splat(lo.x), Vec4::splat(lo.y), Vec4::splat(lo.z));
    let (hx, hy, hz) = (Vec4::splat(hi.x), Vec4::splat(hi.y), Vec4::splat(hi.z));
    let (eps, tmax) = (Vec4::splat(OBVHS_NODE_EPSILON), Vec4::splat(tmax));
    let mut out = 0u64;
    for q in 0..QUADS {
        if (mask >> (4 * q)) & 0xF == 0 {
            continue;
        }
        let (ix, iy, iz) = (b.inv[0][q], b.inv[1][q], b.inv[2][q]);
        let (x0, x1) = (lx * ix, hx * ix);
        let (y0, y1) = (ly * iy, hy * iy);
        let (z0, z1) = (lz * iz, hz * iz);
        let t_near = x0.min(x1).max(y0.min(y1)).max(z0.min(z1)).max(eps);
        let t_far = x0.max(x1).min(y0.max(y1)).min(z0.max(z1)).min(tmax);
        out |= u64::from(t_near.cmple(t_far).bitmask()) << (4 * q);
    }
    out & mask
}

/// Which rays of `mask` `tri` blocks, under the rule of [`Tracer::occluded`], four lanes at a time:
/// the shared-origin form of the test — the ray's line meets the triangle when `d` lies on the same
/// side of the three planes through the origin and each edge — then the distance
/// `t = N·(v0 − o) / N·d` for the range and near-hit rules.
#[inline(always)]
fn tri_mask(tri: &RtTriangle, b: &Bundle, mask: u64, tmax: f32, near: f32) -> u64 {
    let c = tri.v0 - b.origin;
    let v1 = c - tri.e1;
    let v2 = c + tri.e2;
    let planes = [c.cross(v1), v1.cross(v2), v2.cross(c)];
    let ng_c = Vec4::splat(tri.ng.dot(c));
    let splat3 = |v: Vec3A| (Vec4::splat(v.x), Vec4::splat(v.y), Vec4::splat(v.z));
    let p = planes.map(splat3);
    let ng = splat3(tri.ng);
    let (band, tmax, near) = (Vec4::splat(-FP_BAND), Vec4::splat(tmax), Vec4::splat(near));
    let mut out = 0u64;
    for q in 0..QUADS {
        if (mask >> (4 * q)) & 0xF == 0 {
            continue;
        }
        let (dx, dy, dz) = (b.dir[0][q], b.dir[1][q], b.dir[2][q]);
        let side = |p: &(Vec4, Vec4, Vec4)| dx * p.0 + dy * p.1 + dz * p.2;
        let (s0, s1, s2) = (side(&p[0]), side(&p[1]), side(&p[2]));
        let pos = s0.cmpge(Vec4::ZERO) & s1.cmpge(Vec4::ZERO) & s2.cmpge(Vec4::ZERO);
        let neg = s0.cmple(Vec4::ZERO) & s1.cmple(Vec4::ZERO) & s2.cmple(Vec4::ZERO);
        let det = side(&ng);
        let t = ng_c / det;
        // `det > 0`: the ray meets the front face (`ng` is minus the counter-clockwise normal).
        let in_range = t.cmpge(band) & t.cmple(tmax) & det.cmpne(Vec4::ZERO);
        let counts = t.cmpge(near) | det.cmpgt(Vec4::ZERO);
        out |= u64::from(((pos | neg) & in_range & counts).bitmask()) << (4 * q);
    }
    out & mask
}

/// obvhs's `build_cwbvh_from_tris`, with every primitive box (after the spatial pre-splits)
/// padded by `pad` on all sides.
fn build_padded(tris: &[Triangle], params: BvhBuildParams, pad: f32) -> CwBvh {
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

/// Whether `tri` blocks `ray` at `t ≤ tmax` under the near-hit rule of [`Tracer::occluded`]
/// (`ray.tmax` may exceed `tmax`: obvhs's node clamp needs at least 2·10⁻⁴).
#[inline(always)]
fn blocks(tri: &RtTriangle, ray: &Ray, tmax: f32, near: f32) -> bool {
    let t = tri.intersect(ray);
    // `intersect` returns infinity for a miss; `ng` is −(counter-clockwise normal): `ng · d > 0`
    // means the ray meets the front face.
    t < f32::INFINITY && t <= tmax && (t >= near || tri.ng.dot(ray.direction) > 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute force: any front-face hit in [−FP_BAND, tmax], any back-face hit in [near, tmax].
    fn brute(tr: &Tracer, o: Vec3A, d: Vec3A, tmax: f32, near: f32) -> bool {
        let ray = Ray::new(o, d, -FP_BAND, tmax);
        tr.triangles.iter().any(|t| {
            let hit = t.intersect(&ray);
            let front = (t.v1 - t.v0).cross(t.v2 - t.v0).dot(d) < 0.0;
            hit < f32::INFINITY && (hit >= near.max(0.0) || front)
        })
    }

    fn random_soup(n: usize, rng: &mut fastrand::Rng) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let mut p = Vec::new();
        let mut t = Vec::new();
        for i in 0..n as u32 {
            let c = Vec3::new(rng.f32(), rng.f32(), rng.f32()) * 10.0;
            for _ in 0..3 {
                p.push(c + Vec3::new(rng.f32() - 0.5, rng.f32() - 0.5, rng.f32() - 0.5) * 1.5);
            }
            t.push([3 * i, 3 * i + 1, 3 * i + 2]);
        }
        (p, t)
    }

    #[test]
    fn queries_agree_with_brute_force_on_random_rays() {
        let mut rng = fastrand::Rng::with_seed(7);
        let (p, t) = random_soup(2000, &mut rng);
        for quality in [BuildQuality::Medium, BuildQuality::High] {
            let tr = Tracer::new(&p, &t, quality);
            let mut hits = 0u32;
            for _ in 0..20_000 {
                // Half the origins lie on a triangle, where the near-hit rule decides (only the padded
                // BVH promises exact answers there; the plain one can lose hits closer than 1e-4).
                let on_surface = quality == BuildQuality::High && rng.bool();
                let o = if !on_surface {
                    tr.to_local(Vec3::new(rng.f32(), rng.f32(), rng.f32()) * 12.0 - 1.0)
                } else {
                    let tri = &tr.triangles[rng.usize(..tr.triangles.len())];
                    let (a, b) = (rng.f32(), rng.f32());
                    let (a, b) = if a + b > 1.0 { (1.0 - a, 1.0 - b) } else { (a, b) };
                    tri.v0 + a * (tri.v1 - tri.v0) + b * (tri.v2 - tri.v0)
                };
                let d = Vec3A::new(rng.f32() - 0.5, rng.f32() - 0.5, rng.f32() - 0.5).normalize();
                let tmax = match rng.u32(0..4) {
                    0 | 1 => f32::INFINITY,
                    2 => 1e-3 + rng.f32() * 0.3,
                    _ if on_surface => rng.f32() * 1e-3,
                    _ => 1e-3 + rng.f32() * 0.01,
                };
                let b = brute(&tr, o, d, tmax, 0.0);
                if !on_surface {
                    assert_eq!(tr.occluded_plain(o, d, tmax), b, "plain query, {quality:?}, o {o} d {d} tmax {tmax}");
                }
                assert_eq!(tr.occluded(o, d, tmax, 0.0), b, "bake query, {quality:?}, o {o} d {d}");
                let near = rng.f32() * 0.05;
                let b_near = brute(&tr, o, d, tmax, near);
                assert_eq!(tr.occluded(o, d, tmax, near), b_near, "bake query, near {near}, o {o} d {d}");
                if quality == BuildQuality::High {
                    assert_eq!(
                        tr.occluded_wide(o, d, None, tmax, near),
                        b_near,
                        "wide query, near {near}, o {o} d {d}"
                    );
                    // With a hemisphere normal (any n with d · n ≥ 0) the culling must not change the answer.
                    let n = (d + 0.9 * Vec3A::new(rng.f32() - 0.5, rng.f32() - 0.5, rng.f32() - 0.5)).normalize();
                    if n.dot(d) >= 0.0 {
                        assert_eq!(
                            tr.occluded_wide(o, d, Some(n), tmax, near),
                            b_near,
                            "wide culled, o {o} d {d} n {n}"
                        );
                    }
                }
                hits += b as u32;
            }
            // Bundles of rays sharing an origin (on and off surfaces) agree with the single-ray query on
            // the bake's BVH (on the plain one, hits that graze a tight box can go either way).
            for k in 0..if quality == BuildQuality::High { 300 } else { 0 } {
                let o = if k % 2 == 0 {
                    tr.to_local(Vec3::new(rng.f32(), rng.f32(), rng.f32()) * 12.0 - 1.0)
                } else {
                    let tri = &tr.triangles[rng.usize(..tr.triangles.len())];
                    let (a, b) = (rng.f32() * 0.5, rng.f32() * 0.5);
                    tri.v0 + a * (tri.v1 - tri.v0) + b * (tri.v2 - tri.v0)
                };
                let tmax = if rng.bool() { f32::INFINITY } else { rng.f32() * 0.2 };
                let near = if rng.bool() { 0.0 } else { rng.f32() * 0.02 };
                // Every third bundle is a hemisphere around a random normal (tangent-plane culling on).
                let normal =
                    (k % 3 == 0).then(|| Vec3A::new(rng.f32() - 0.5, rng.f32() - 0.5, rng.f32() - 0.5).normalize());
                let mut bundle = normal.map_or(Bundle::new(o), |n| Bundle::hemisphere(o, n));
                let count = rng.usize(1..=BUNDLE);
                let dirs: Vec<Vec3A> = (0..count)
                    .map(|_| {
                        let d = Vec3A::new(rng.f32() - 0.5, rng.f32() - 0.5, rng.f32() - 0.5).normalize();
                        match normal {
                            Some(n) if d.dot(n) < 0.0 => -d,
                            _ => d,
                        }
                    })
                    .collect();
                for d in &dirs {
                    assert!(bundle.push(*d));
                }
                let got = tr.occluded_bundle(&bundle, tmax, near);
                for (i, d) in dirs.iter().enumerate() {
                    let want = tr.occluded(o, *d, tmax, near);
                    assert_eq!(got >> i & 1 == 1, want, "bundle ray {i} of {count}, {quality:?}, o {o} d {d}");
                }
                assert_eq!(got.checked_shr(count as u32).unwrap_or(0), 0, "bits past the bundle");
            }
            // Both outcomes must be well represented for the comparison to mean anything.
            assert!((4000..16000).contains(&hits), "{hits} hits of 20000");
        }
    }
}
