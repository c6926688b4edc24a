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
//!   (child boxes decoded to floats once, tested four rays at a time with glam's SSE `Vec4`). The rays
//!   are regrouped so that each quad of four points one way, and a box is slab-tested only against the
//!   quads whose bounding cones can reach it; a box the origin lies deep inside is met by every ray
//!   without a test; geometry behind the origin's tangent plane is skipped for the whole bundle; and
//!   subtrees that fewer than 24 rays reach are finished one ray at a time ([`Tracer::occluded_wide`]).
//!   Child boxes are shrunk to the boxes of their geometry (inside obvhs's quantised ones), and the
//!   bundle walk is also compiled for AVX-512, with 8- and 64-lane box tests, chosen at run time.
//!   Both walks prefetch the nodes they will visit and the triangles they will test.
//!
//! What the work costs was measured with cachegrind (instructions, simulated branch mispredictions,
//! misses of a 2 MiB L2; the portable build only, since valgrind hides AVX-512) on a sample of the
//! benchmark's knot, and in time by A/B runs paired in one process, because whole runs on the shared
//! 2-core machines vary by ±30%: README's bake Speed section has the numbers.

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
        let mut wide = depth_first(bvh.nodes.iter().map(WideNode::decode).collect());
        let pad = params.map_or(0.0, |p| p.1);
        tighten(&mut wide, |i| {
            let b = tris[bvh.primitive_indices[i as usize] as usize].aabb();
            Aabb::new(b.min - pad, b.max + pad)
        });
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

/// One BVH node with its eight child boxes as floats, structure of arrays: children 0–3 and 4–7
/// load as two `Vec4`s per bound (SSE on x86). obvhs's compressed nodes spend most of a node visit turning
/// their 8-bit child planes into floats; decoding them once at build time removes that from every
/// visit. The boxes start as obvhs's conservative quantised ones and are then shrunk to their
/// geometry ([`tighten`]), so nothing is lost. Aligned to a cache
/// line, a node is exactly four (233 bytes padded to 256), which [`prefetch_node`] asks for.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct WideNode {
    lo: [[f32; 8]; 3],
    hi: [[f32; 8]; 3],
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

/// Shrinks every child box to the box of what lies under it: for a leaf, its triangles' boxes
/// (`prim_box`, padded as in the build); for an internal child, its own children's shrunk boxes,
/// intersected with the decoded box. obvhs quantises child boxes outwards to 8 bits of the parent's
/// extent (a power of two); shrinking took the single-ray walks from 554 to 540 instructions per ray
/// on the `--sample` run. The shrunk boxes still contain every triangle (and every spatial-split fragment) with its padding,
/// since both boxes they are cut from do, so no hit is lost. `nodes` must be in depth-first order
/// (children after their parent).
fn tighten(nodes: &mut [WideNode], prim_box: impl Fn(u32) -> Aabb) {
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
    fn decode(n: &obvhs::cwbvh::node::CwBvhNode) -> Self {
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

impl Tracer {
    /// [`Tracer::occluded`] on the decoded nodes: the same answers (the boxes are padded, so the node
    /// test needs no entry clamp and takes `t_far ≥ 0`).
    pub fn occluded_wide(&self, origin: Vec3A, dir: Vec3A, tmax: f32, near: f32) -> bool {
        // The reciprocal `Ray::new` takes.
        let inv = dir.map(obvhs::ray::safe_inverse);
        !self.wide.is_empty() && self.occluded_wide_from::<false>(0, origin, dir, inv, tmax, near, &mut [0; STACK])
    }

    /// [`Tracer::occluded_wide`] in the subtree of node `start`, with the caller's traversal stack
    /// (reused across calls: a bundle hands many rays to this, and zeroing 1 KiB each time showed).
    /// `W8`: the node test as one 8-lane test ([`node_hits8`]), for the AVX-512 build.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn occluded_wide_from<const W8: bool>(
        &self,
        start: u32,
        origin: Vec3A,
        dir: Vec3A,
        inv: Vec3A,
        tmax: f32,
        near: f32,
        stack: &mut [u32; STACK],
    ) -> bool {
        let ray = Ray { origin, direction: dir, inv_direction: inv, tmin: -FP_BAND, tmax };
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
            if W8 {
                hits = node_hits8(node, inv, oi, tmax);
            } else {
                for h in 0..2 {
                    let (x0, x1) = (lanes(&node.lo[0], h) * ix - ox, lanes(&node.hi[0], h) * ix - ox);
                    let (y0, y1) = (lanes(&node.lo[1], h) * iy - oy, lanes(&node.hi[1], h) * iy - oy);
                    let (z0, z1) = (lanes(&node.lo[2], h) * iz - oz, lanes(&node.hi[2], h) * iz - oz);
                    let t_near = x0.min(x1).max(y0.min(y1)).max(z0.min(z1));
                    let t_far = x0.max(x1).min(y0.max(y1)).min(z0.max(z1));
                    let hit = t_near.cmple(t_far.min(tmax4)) & t_far.cmpge(Vec4::ZERO);
                    hits |= hit.bitmask() << (4 * h);
                }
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
                    if blocks(tri, &ray, tmax, near) {
                        return true;
                    }
                }
            }
        }
        false
    }
}

/// The single-ray node test of [`Tracer::occluded_wide_from`] on all eight children as plain lanes,
/// for the AVX-512 build, where the compiler makes it one 8-wide test. `min`/`max` are SSE's (the
/// second operand unless the first is strictly smaller/larger), so every lane computes exactly what the
/// two `Vec4` halves do.
#[inline(always)]
fn node_hits8(node: &WideNode, inv: Vec3A, oi: Vec3A, tmax: f32) -> u32 {
    let mn = |a: f32, b: f32| if a < b { a } else { b };
    let mx = |a: f32, b: f32| if a > b { a } else { b };
    let mut hits = 0u32;
    for c in 0..8 {
        let slab = |k: usize| (node.lo[k][c] * inv[k] - oi[k], node.hi[k][c] * inv[k] - oi[k]);
        let ((x0, x1), (y0, y1), (z0, z1)) = (slab(0), slab(1), slab(2));
        let t_near = mx(mx(mn(x0, x1), mn(y0, y1)), mn(z0, z1));
        let t_far = mn(mn(mx(x0, x1), mx(y0, y1)), mx(z0, z1));
        hits |= u32::from(t_near <= mn(t_far, tmax) && t_far >= 0.0) << c;
    }
    hits
}

/// Lanes `4q..4q + 4` of `a` as a `Vec4` (one load). Lanes are kept as plain `f32` arrays: indexing a
/// `Vec4` by a variable lane compiles to a jump table.
#[inline(always)]
fn lanes(a: &[f32], q: usize) -> Vec4 {
    Vec4::from_slice(&a[4 * q..4 * q + 4])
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
    /// Directions, x/y/z; quad `q` (rays `4q..4q + 4`) loads as one `Vec4`.
    dir: [[f32; BUNDLE]; 3],
}

/// A bundle's rays as the traversal reads them: regrouped (see [`Grouped`]), with reciprocals.
struct Quads {
    origin: Vec3A,
    normal: Option<Vec3A>,
    len: usize,
    /// Directions and their reciprocals, x/y/z; quad `q` (rays `4q..4q + 4`) loads as one `Vec4`.
    dir: [[f32; BUNDLE]; 3],
    inv: [[f32; BUNDLE]; 3],
}

impl Quads {
    /// Ray `i`'s reciprocal direction (obvhs's `safe_inverse`, as `Ray::new` computes it).
    fn inverse(&self, i: usize) -> Vec3A {
        Vec3A::new(self.inv[0][i], self.inv[1][i], self.inv[2][i])
    }

    fn direction(&self, i: usize) -> Vec3A {
        Vec3A::new(self.dir[0][i], self.dir[1][i], self.dir[2][i])
    }
}

/// obvhs's `safe_inverse` on four lanes, bit for bit: `1/x`, or `±1/ε` where `|x| ≤ ε`.
#[inline(always)]
fn safe_inverse4(x: Vec4) -> Vec4 {
    let small = x.abs().cmple(Vec4::splat(f32::EPSILON));
    Vec4::select(small, x.signum() / f32::EPSILON, Vec4::ONE / x)
}

/// Lanes of four in a bundle.
const QUADS: usize = BUNDLE / 4;

impl Bundle {
    /// An empty bundle from `origin` (tracer frame).
    pub fn new(origin: Vec3A) -> Self {
        Bundle { origin, normal: None, len: 0, dir: [[0.0; BUNDLE]; 3] }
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
            self.dir[k][i] = x;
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
}

/// An origin this far inside a box (every side) is at least this far from leaving it along any
/// direction: twice obvhs's entry clamp, so every ray meets the box under the slab test's rules.
const INSIDE_MARGIN: f32 = 2.0 * OBVHS_NODE_EPSILON;

/// Bit `q` set when quad `q` (rays `4q..4q+4`) has a ray in `mask`.
#[inline(always)]
fn quads_of(mask: u64) -> u32 {
    // Fold each nibble onto its lowest bit, then gather those bits, doubling the run each step.
    let m = mask | (mask >> 1);
    let m = (m | (m >> 2)) & 0x1111_1111_1111_1111;
    let m = (m | (m >> 3)) & 0x0303_0303_0303_0303;
    let m = (m | (m >> 6)) & 0x000F_000F_000F_000F;
    let m = (m | (m >> 12)) & 0x0000_00FF_0000_00FF;
    ((m | (m >> 24)) & 0xFFFF) as u32
}

/// A bundle's rays reordered so that the four rays of each quad point close together, with a cone
/// around each quad's directions: a box outside a quad's cone widened by the box's angular radius is
/// missed by all four rays, so their slab tests are skipped. Grouped ray `k` is the caller's `perm[k]`.
struct Grouped {
    rays: Quads,
    perm: [u8; BUNDLE],
    /// Quad `q`'s cone axis (unit), component `k`: `axis[k][q]`.
    axis: [[f32; QUADS]; 3],
    /// Cosine and sine of each quad's cone half-angle `φ`, with margin; a quad whose cone is 90° or
    /// wider has sine `∞` (every box passes), so `φ < 90°` wherever the test applies.
    cos: [f32; QUADS],
    sin: [f32; QUADS],
}

impl Grouped {
    // Out of line: inlined into the bundle walk it measured 1125 instead of 1116 instructions per ray
    // on the `--sample` run.
    #[inline(never)]
    fn new(b: &Bundle) -> Self {
        let n = b.len;
        // Sort key: the Morton code of the direction's octahedral map, in the frame of the bundle's
        // hemisphere when it has one (its rays then fill the map's inner diamond, without seams).
        let (t, bt, nz) = match b.normal {
            Some(nrm) => {
                let (t, bt) = crate::bake::basis(Vec3::from(nrm));
                (Vec3A::from(t), Vec3A::from(bt), nrm)
            }
            None => (Vec3A::X, Vec3A::Y, Vec3A::Z),
        };
        // Counting sort by the Morton index of an 8 × 8 grid over the map: no data-dependent branches
        // (a comparison sort's mispredictions cost more than the cone test saves).
        let mut cell = [0u8; BUNDLE];
        let mut start = [0u8; 65];
        let splat3 = |v: Vec3A| (Vec4::splat(v.x), Vec4::splat(v.y), Vec4::splat(v.z));
        let (t, bt, nz) = (splat3(t), splat3(bt), splat3(nz));
        for q in 0..n.div_ceil(4) {
            let (dx, dy, dz) = (lanes(&b.dir[0], q), lanes(&b.dir[1], q), lanes(&b.dir[2], q));
            let x = dx * t.0 + dy * t.1 + dz * t.2;
            let y = dx * bt.0 + dy * bt.1 + dz * bt.2;
            let z = dx * nz.0 + dy * nz.1 + dz * nz.2;
            let s = (x.abs() + y.abs() + z.abs()).max(Vec4::splat(1e-30)).recip();
            let (u, v) = (x * s, y * s);
            // The lower half folded over the diamond's edges (octahedral map).
            let lower = z.cmplt(Vec4::ZERO);
            let u2 = Vec4::select(lower, (Vec4::ONE - v.abs()).copysign(u), u);
            let v2 = Vec4::select(lower, (Vec4::ONE - u.abs()).copysign(v), v);
            let grid = |w: Vec4| ((w + Vec4::ONE) * 4.0).clamp(Vec4::ZERO, Vec4::splat(7.0)).floor();
            let index = (grid(u2) + grid(v2) * 8.0).to_array();
            for (l, &i) in index.iter().enumerate().take(n - 4 * q) {
                let c = MORTON_8X8[i as usize];
                cell[4 * q + l] = c;
                start[usize::from(c) + 1] += 1;
            }
        }
        for c in 1..start.len() {
            start[c] += start[c - 1];
        }
        let mut g = Grouped {
            rays: Quads {
                origin: b.origin,
                normal: b.normal,
                len: n,
                dir: [[0.0; BUNDLE]; 3],
                inv: [[0.0; BUNDLE]; 3],
            },
            perm: [0; BUNDLE],
            axis: [[0.0; QUADS]; 3],
            cos: [0.0; QUADS],
            sin: [f32::INFINITY; QUADS],
        };
        for (i, &c) in cell.iter().enumerate().take(n) {
            let k = usize::from(start[usize::from(c)]);
            start[usize::from(c)] += 1;
            g.perm[k] = i as u8;
            for c in 0..3 {
                g.rays.dir[c][k] = b.dir[c][i];
            }
        }
        // The same reciprocals obvhs's `Ray::new` takes, so node tests agree with the single-ray path.
        for q in 0..n.div_ceil(4) {
            for c in 0..3 {
                let inv = safe_inverse4(lanes(&g.rays.dir[c], q)).to_array();
                g.rays.inv[c][4 * q..4 * q + 4].copy_from_slice(&inv);
            }
        }
        for q in 0..n.div_ceil(4) {
            let dirs = (4 * q..(4 * q + 4).min(n)).map(|k| g.rays.direction(k));
            let sum: Vec3A = dirs.clone().sum();
            let axis = sum.normalize_or_zero();
            // Margin: the cone must contain every direction despite rounding in this test and in the slab test.
            let cos = dirs.map(|d| axis.dot(d)).fold(1.0f32, f32::min) - 1e-4;
            for c in 0..3 {
                g.axis[c][q] = axis[c];
            }
            if axis != Vec3A::ZERO && cos > 0.0 {
                g.cos[q] = cos;
                g.sin[q] = (1.0 - cos * cos).max(0.0).sqrt();
            }
        }
        g
    }

    /// Which quads' cones can reach the box `[lo, hi]` (given relative to the origin): bit `q` for quad `q`.
    /// The box lies in a ball of radius `r` around its centre `c`, which the origin sees under the
    /// half-angle `β` (`sin β = r/|c|`); a ray within `φ` of the axis `a` can only meet the ball when the
    /// angle between `a` and `c` is at most `φ + β`, i.e. `a · c ≥ |c| cos(φ + β) = cos φ √(|c|² − r²) − sin φ r`
    /// (`cos` falls monotonically there: `φ < 90°`, and `β < 90°` with the origin outside the ball).
    #[inline(always)]
    fn cone_quads(&self, lo: Vec3A, hi: Vec3A) -> u32 {
        let c = (lo + hi) * 0.5;
        // Padded against rounding (tracer frame: coordinates of order 1).
        let r = (hi - lo).length() * 0.5 * (1.0 + 1e-4) + 1e-6;
        let d2 = c.length_squared();
        if d2 <= r * r {
            return u32::MAX;
        }
        let l = Vec4::splat((d2 - r * r).sqrt());
        let rr = Vec4::splat(r);
        let (cx, cy, cz) = (Vec4::splat(c.x), Vec4::splat(c.y), Vec4::splat(c.z));
        let mut out = 0u32;
        for h in 0..4 {
            let dot = lanes(&self.axis[0], h) * cx + lanes(&self.axis[1], h) * cy + lanes(&self.axis[2], h) * cz;
            let rhs = lanes(&self.cos, h) * l - lanes(&self.sin, h) * rr;
            out |= dot.cmpge(rhs).bitmask() << (4 * h);
        }
        out
    }
}

/// Whether the processor has the features of [`Tracer::occluded_grouped_avx512`] (the standard
/// library caches the answer).
#[cfg(target_arch = "x86_64")]
fn has_avx512() -> bool {
    std::arch::is_x86_feature_detected!("avx512f")
        && std::arch::is_x86_feature_detected!("avx512vl")
        && std::arch::is_x86_feature_detected!("avx512bw")
        && std::arch::is_x86_feature_detected!("avx512dq")
        && std::arch::is_x86_feature_detected!("bmi1")
        && std::arch::is_x86_feature_detected!("bmi2")
        && std::arch::is_x86_feature_detected!("lzcnt")
        && std::arch::is_x86_feature_detected!("popcnt")
}

/// Cell `u + 8v` of an 8 × 8 grid → its Morton index (the bits of `u` and `v` interleaved).
const MORTON_8X8: [u8; 64] = {
    let mut table = [0u8; 64];
    let mut i = 0;
    while i < 64 {
        let (u, v) = (i % 8, i / 8);
        let mut m = 0;
        let mut bit = 0;
        while bit < 3 {
            m |= ((u >> bit) & 1) << (2 * bit) | ((v >> bit) & 1) << (2 * bit + 1);
            bit += 1;
        }
        table[i] = m as u8;
        i += 1;
    }
    table
};

/// Below this many live rays a bundle's subtree is finished ray by ray: the single-ray node test
/// beats a bundle step that few lanes use. Paired in-process timing on the whole 100k knot: 24 is
/// 4% faster than 16, and 20 and 32 are like 24 (README). Instructions per ray on the knot sample
/// (cachegrind) barely move: 8 → 1142, 16 → 1087, 24 → 1092 at an earlier stage of the code.
const BUNDLE_MIN_RAYS: u32 = 24;

impl Tracer {
    /// [`Tracer::occluded`] for every ray of `bundle` at once; bit `i` of the result is set when ray `i`
    /// is blocked. Same answers as the single-ray query, faster for rays that share their origin: the
    /// bundle walks the BVH together while many of its rays are alive in a subtree, testing each
    /// child box against the quads of rays whose cones reach it, with the origin's offset computed
    /// once, and hands subtrees that only a few rays reach to the single-ray traversal.
    pub fn occluded_bundle(&self, bundle: &Bundle, tmax: f32, near: f32) -> u64 {
        let n = bundle.len;
        if n == 0 || self.wide.is_empty() {
            return 0;
        }
        let grouped = Grouped::new(bundle);
        let blocked = self.occluded_grouped_dispatch(&grouped, tmax, near);
        let mut out = 0u64;
        let mut m = blocked;
        while m != 0 {
            let k = m.trailing_zeros() as usize;
            m &= m - 1;
            out |= 1u64 << grouped.perm[k];
        }
        out
    }

    /// [`Tracer::occluded_grouped`], compiled for AVX-512 (and BMI, POPCNT) where the processor has it,
    /// with its wide forms: the single-ray node test on all eight children at once ([`node_hits8`]) and
    /// the bundle's box test on all 64 rays at once ([`slab_mask64`], no cones needed). Every lane
    /// computes what the portable form computes (Rust never fuses a multiply and an add on its own), so
    /// the answers are the same (tested bit for bit). README gives the paired gains.
    fn occluded_grouped_dispatch(&self, g: &Grouped, tmax: f32, near: f32) -> u64 {
        #[cfg(target_arch = "x86_64")]
        if has_avx512() {
            #[allow(unsafe_code)]
            // SAFETY: the processor has every feature the function is compiled for (checked just above).
            return unsafe { self.occluded_grouped_avx512(g, tmax, near) };
        }
        self.occluded_grouped::<false>(g, tmax, near)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512vl,avx512bw,avx512dq,bmi1,bmi2,lzcnt,popcnt")]
    fn occluded_grouped_avx512(&self, g: &Grouped, tmax: f32, near: f32) -> u64 {
        self.occluded_grouped::<true>(g, tmax, near)
    }

    /// [`Tracer::occluded_bundle`] on the regrouped rays (bit `k`: grouped ray `k`). `W8`: the wide
    /// forms of the box tests, for the AVX-512 build.
    #[inline(always)]
    fn occluded_grouped<const W8: bool>(&self, g: &Grouped, tmax: f32, near: f32) -> u64 {
        let bundle = &g.rays;
        let n = bundle.len;
        let tmax_nodes = tmax.max(BOX_PADDING);
        let all = if n == 64 { u64::MAX } else { (1u64 << n) - 1 };
        let mut alive = all;
        // Node and the rays that go on into it; at most 7 pending siblings per level (STACK).
        let mut stack = [(0u32, 0u64); STACK];
        let mut ray_stack = [0u32; STACK];
        stack[0] = (0, all);
        let mut sp = 1;
        let o = bundle.origin;
        while sp > 0 {
            sp -= 1;
            let (ni, mask) = stack[sp];
            let mask = mask & alive;
            if mask == 0 {
                continue;
            }
            if mask.count_ones() < BUNDLE_MIN_RAYS {
                let mut m = mask;
                while m != 0 {
                    let r = m.trailing_zeros() as usize;
                    m &= m - 1;
                    if self.occluded_wide_from::<W8>(
                        ni,
                        o,
                        bundle.direction(r),
                        bundle.inverse(r),
                        tmax,
                        near,
                        &mut ray_stack,
                    ) {
                        alive &= !(1u64 << r);
                    }
                }
                continue;
            }
            let node = &self.wide[ni as usize];
            let live_quads = quads_of(mask);
            // Children to visit, nearest box last so that it is popped first.
            let mut kids: [(f32, u32, u64); 8] = [(0.0, 0, 0); 8];
            let mut nk = 0;
            let mut leaves: [(usize, u64); 8] = [(0, 0); 8];
            let mut nl = 0;
            let mut valid = node.valid;
            while valid != 0 {
                let c = valid.trailing_zeros() as usize;
                valid &= valid - 1;
                let lo = Vec3A::new(node.lo[0][c], node.lo[1][c], node.lo[2][c]);
                let hi = Vec3A::new(node.hi[0][c], node.hi[1][c], node.hi[2][c]);
                if let Some(n) = bundle.normal {
                    // The box corner farthest along n: behind the tangent plane, so is all of the box.
                    let far = Vec3A::select(n.cmpge(Vec3A::ZERO), hi, lo);
                    if (far - o).dot(n) < -FP_BAND {
                        continue;
                    }
                }
                let hits = if (o - lo).min(hi - o).min_element() > INSIDE_MARGIN {
                    // Deep inside the box, every ray meets it (leaves it past obvhs's 1e-4 entry clamp).
                    mask
                } else if W8 {
                    slab_mask64(bundle, lo - o, hi - o, tmax_nodes, mask)
                } else {
                    let quads = g.cone_quads(lo - o, hi - o) & live_quads;
                    slab_mask(bundle, lo - o, hi - o, tmax_nodes, mask, quads)
                };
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
            for k in kids.iter() {
                stack[sp] = (k.1, k.2);
                sp += 1;
            }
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
fn slab_mask(b: &Quads, lo: Vec3A, hi: Vec3A, tmax: f32, mask: u64, quads: u32) -> u64 {
    let (lx, ly, lz) = (Vec4::splat(lo.x), Vec4::splat(lo.y), Vec4::splat(lo.z));
    let (hx, hy, hz) = (Vec4::splat(hi.x), Vec4::splat(hi.y), Vec4::splat(hi.z));
    let (eps, tmax) = (Vec4::splat(OBVHS_NODE_EPSILON), Vec4::splat(tmax));
    let mut out = 0u64;
    let mut live = quads;
    while live != 0 {
        let q = live.trailing_zeros() as usize;
        live &= live - 1;
        let (ix, iy, iz) = (lanes(&b.inv[0], q), lanes(&b.inv[1], q), lanes(&b.inv[2], q));
        let (x0, x1) = (lx * ix, hx * ix);
        let (y0, y1) = (ly * iy, hy * iy);
        let (z0, z1) = (lz * iz, hz * iz);
        let t_near = x0.min(x1).max(y0.min(y1)).max(z0.min(z1)).max(eps);
        let t_far = x0.max(x1).min(y0.max(y1)).min(z0.max(z1)).min(tmax);
        out |= u64::from(t_near.cmple(t_far).bitmask()) << (4 * q);
    }
    out & mask
}

/// [`slab_mask`] on all 64 lanes without the quads' cones, for the AVX-512 build, where the compiler
/// makes it four 16-wide tests (cheaper than the cone test and the loop over the quads it passes).
/// `min`/`max` are SSE's, as in [`node_hits8`], so every lane computes what `slab_mask` does.
#[inline(always)]
fn slab_mask64(b: &Quads, lo: Vec3A, hi: Vec3A, tmax: f32, mask: u64) -> u64 {
    let mn = |a: f32, b: f32| if a < b { a } else { b };
    let mx = |a: f32, b: f32| if a > b { a } else { b };
    let mut out = 0u64;
    for part in 0..BUNDLE / 16 {
        let mut bits = 0u16;
        for j in 0..16 {
            let i = 16 * part + j;
            let slab = |k: usize| (lo[k] * b.inv[k][i], hi[k] * b.inv[k][i]);
            let ((x0, x1), (y0, y1), (z0, z1)) = (slab(0), slab(1), slab(2));
            let t_near = mx(mx(mx(mn(x0, x1), mn(y0, y1)), mn(z0, z1)), OBVHS_NODE_EPSILON);
            let t_far = mn(mn(mn(mx(x0, x1), mx(y0, y1)), mx(z0, z1)), tmax);
            bits |= u16::from(t_near <= t_far) << j;
        }
        out |= u64::from(bits) << (16 * part);
    }
    out & mask
}

/// Which rays of `mask` `tri` blocks, under the rule of [`Tracer::occluded`], four lanes at a time:
/// the shared-origin form of the test — the ray's line meets the triangle when `d` lies on the same
/// side of the three planes through the origin and each edge — then the distance
/// `t = N·(v0 − o) / N·d` for the range and near-hit rules.
#[inline(always)]
fn tri_mask(tri: &RtTriangle, b: &Quads, mask: u64, tmax: f32, near: f32) -> u64 {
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
        let (dx, dy, dz) = (lanes(&b.dir[0], q), lanes(&b.dir[1], q), lanes(&b.dir[2], q));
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
                    assert_eq!(tr.occluded_wide(o, d, tmax, near), b_near, "wide query, near {near}, o {o} d {d}");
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

    #[test]
    fn safe_inverse4_is_obvhs_safe_inverse_bit_for_bit() {
        let mut rng = fastrand::Rng::with_seed(3);
        let special = [0.0, -0.0, f32::EPSILON, -f32::EPSILON, f32::EPSILON * 1.0000001, 1e-30, -1e-30, 1.0, -1.0];
        let mut xs: Vec<f32> = special.to_vec();
        xs.extend((0..100_000).map(|k| (rng.f32() * 2.0 - 1.0) * [1.0, 1e-3, 1e-6, 1e-8][k % 4]));
        for x4 in xs.chunks_exact(4) {
            let got = safe_inverse4(Vec4::from_slice(x4)).to_array();
            for (x, g) in x4.iter().zip(got) {
                assert_eq!(g.to_bits(), obvhs::ray::safe_inverse(*x).to_bits(), "x = {x:e}");
            }
        }
    }

    /// Bundles as the bake casts them (origins lifted off a closed mesh's vertices, cosine-distributed
    /// lattice directions around the normal, where the cone and inside-box shortcuts apply most), and
    /// full-sphere bundles from the same origins: every bit equals the single-ray query's answer.
    #[test]
    fn bundles_agree_with_single_rays_on_a_mesh() {
        use crate::bake::{basis, cosine_dir, lattice};
        let mesh = crate::shapes::torus_knot(2, 3, 1.0, 0.12, 200, 16);
        let tr = Tracer::new(&mesh.positions, &mesh.triangles, BuildQuality::High);
        let mut rng = fastrand::Rng::with_seed(11);
        let (mut rays, mut blocked) = (0u32, 0u32);
        for k in 0..600 {
            let i = rng.usize(..mesh.positions.len());
            let n = mesh.normals[i];
            // Offsets as the bake uses them (never 0: an origin on the vertex itself meets the
            // neighbouring triangles at t = 0, where the two triangle tests' roundings may differ).
            let offset = [1e-4, 1e-3, 3e-5][k % 3];
            let o = tr.to_local(mesh.positions[i]) + Vec3A::from(n) * offset;
            let (t, b) = basis(n);
            let count = if k % 4 == 0 { rng.usize(1..=BUNDLE) } else { BUNDLE };
            let s = (rng.f64(), rng.f64());
            let sphere = k % 5 == 4;
            let dirs: Vec<Vec3A> = (0..count as u32)
                .map(|j| {
                    let l = cosine_dir(lattice(j, count as u32, s)).as_vec3();
                    let z = if sphere && j % 2 == 1 { -l.z } else { l.z };
                    Vec3A::from((t * l.x + b * l.y + n * z).normalize())
                })
                .collect();
            let mut bundle = if sphere { Bundle::new(o) } else { Bundle::hemisphere(o, Vec3A::from(n)) };
            for d in &dirs {
                assert!(bundle.push(*d));
            }
            let near = 2.0 * offset;
            let got = tr.occluded_bundle(&bundle, f32::INFINITY, near);
            // The portable walk against its wide forms, both compiled portably here (so the wide
            // forms are checked on any processor), and against the build the processor chose above.
            let grouped = Grouped::new(&bundle);
            let portable = tr.occluded_grouped::<false>(&grouped, f32::INFINITY, near);
            assert_eq!(tr.occluded_grouped::<true>(&grouped, f32::INFINITY, near), portable, "bundle {k}: wide forms");
            assert_eq!(tr.occluded_grouped_dispatch(&grouped, f32::INFINITY, near), portable, "bundle {k}: builds");
            for (j, d) in dirs.iter().enumerate() {
                let want = tr.occluded(o, *d, f32::INFINITY, near);
                assert_eq!(got >> j & 1 == 1, want, "bundle {k} ray {j} of {count}, o {o} d {d}");
                blocked += want as u32;
            }
            rays += count as u32;
        }
        // The knot blocks a fifth of the hemisphere rays and the full-sphere ones into the surface.
        assert!(blocked > rays / 10 && blocked < rays * 6 / 10, "{blocked} of {rays} blocked");
    }
}
