//! The first link of the trace chain: what the walks share — the distances of the near-hit rule,
//! the ray bundle and its regrouped quads ([`Bundle`], [`Quads`], [`Grouped`]), and the triangle
//! rules every walk applies ([`blocks`], [`behind`]). It uses no other file of `trace/`.

use glam::{Vec3, Vec3A, Vec4};
use obvhs::ray::Ray;
use obvhs::rt_triangle::RtTriangle;

/// obvhs's node test clamps the entry distance to this absolute value (`cwbvh::node::EPSILON`).
pub(super) const OBVHS_NODE_EPSILON: f32 = 1e-4;
/// Padding of every primitive box in the bake's BVH (tracer frame): twice the clamp, so a ray that
/// meets a triangle at `t < 1e-4` (a ray leaving the surface it starts on, at the foot of a wall) is
/// still inside that triangle's box at `t = 1e-4` and reaches the triangle test.
pub(super) const BOX_PADDING: f32 = 2.0 * OBVHS_NODE_EPSILON;
/// Front-face hits count from `t = −FP_BAND` (tracer frame): an origin on a front-facing surface can
/// sit a rounding error behind it, and a ray from there into the surface is blocked by it.
pub const FP_BAND: f32 = 1e-5;

/// Traversal stack entries: depth ≤ 32 (obvhs's limit) with at most 7 siblings pending per level.
pub(super) const STACK: usize = 256;

/// Most rays in one [`Bundle`]: a vertex's 128 cosine-distributed rays (or its 128 uniform ones) at
/// the default 256 walk the BVH as one bundle: a node's boxes are tested against every live ray of
/// the half per visit (docs/notebook/big-scenes.md#bundles-of-128).
pub const BUNDLE: usize = 128;

/// A set of a bundle's rays, bit `i` for ray `i`.
pub type Mask = u128;

/// The set of rays `0..n` (`n ≤ BUNDLE`).
#[inline(always)]
pub fn first_rays(n: usize) -> Mask {
    if n >= BUNDLE { Mask::MAX } else { (1 << n) - 1 }
}

/// Lanes `4q..4q + 4` of `a` as a `Vec4` (one load). Lanes are kept as plain `f32` arrays: indexing a
/// `Vec4` by a variable lane compiles to a jump table.
#[inline(always)]
pub(super) fn lanes(a: &[f32], q: usize) -> Vec4 {
    Vec4::from_slice(&a[4 * q..4 * q + 4])
}

/// Up to [`BUNDLE`] rays that share one origin, in structure-of-arrays form for [`super::Tracer::occluded_bundle`].
#[derive(Clone)]
pub struct Bundle {
    origin: Vec3A,
    /// A unit vector `n` with `d · n ≥ 0` for every ray `d`, when known: geometry entirely more than
    /// `FP_BAND` behind the plane through the origin with normal `n` cannot block any ray, and is skipped.
    pub(super) normal: Option<Vec3A>,
    pub(super) len: usize,
    /// Directions, x/y/z; quad `q` (rays `4q..4q + 4`) loads as one `Vec4`.
    dir: [[f32; BUNDLE]; 3],
}

/// A bundle's rays as the traversal reads them: regrouped (see [`Grouped`]), with reciprocals.
pub(super) struct Quads {
    pub(super) origin: Vec3A,
    pub(super) normal: Option<Vec3A>,
    pub(super) len: usize,
    /// Directions and their reciprocals, x/y/z; quad `q` (rays `4q..4q + 4`) loads as one `Vec4`.
    pub(super) dir: [[f32; BUNDLE]; 3],
    pub(super) inv: [[f32; BUNDLE]; 3],
}

impl Quads {
    /// Ray `i`'s reciprocal direction (obvhs's `safe_inverse`, as `Ray::new` computes it).
    pub(super) fn inverse(&self, i: usize) -> Vec3A {
        Vec3A::new(self.inv[0][i], self.inv[1][i], self.inv[2][i])
    }

    pub(super) fn direction(&self, i: usize) -> Vec3A {
        Vec3A::new(self.dir[0][i], self.dir[1][i], self.dir[2][i])
    }

    /// Fills `inv` from `dir`: the reciprocals obvhs's `Ray::new` takes, so that the node tests agree
    /// with the single-ray path.
    fn invert(&mut self) {
        for q in 0..self.len.div_ceil(4) {
            for c in 0..3 {
                let inv = safe_inverse4(lanes(&self.dir[c], q)).to_array();
                self.inv[c][4 * q..4 * q + 4].copy_from_slice(&inv);
            }
        }
    }
}

/// obvhs's `safe_inverse` on four lanes, bit for bit: `1/x`, or `±1/ε` where `|x| ≤ ε`.
#[inline(always)]
pub(super) fn safe_inverse4(x: Vec4) -> Vec4 {
    let small = x.abs().cmple(Vec4::splat(f32::EPSILON));
    Vec4::select(small, x.signum() / f32::EPSILON, Vec4::ONE / x)
}

/// Lanes of four in a bundle.
pub(super) const QUADS: usize = BUNDLE / 4;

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

    /// Empties the bundle and fills it with `local.len()` (at most [`BUNDLE`]) directions given in the
    /// frame `(t, b, n)` (`local[i] = (x, y, z)`: the direction `x t + y b + z n`, normalised), four
    /// at a time; the hemisphere is `n`'s, as in [`Bundle::hemisphere`]. What [`Bundle::reset`] and
    /// [`Bundle::push`] of each world direction do, without the per-ray work.
    pub fn fill(&mut self, origin: Vec3A, frame: [Vec3A; 3], local: &[[f32; 3]]) {
        let m = local.len().min(BUNDLE);
        let splat = |v: Vec3A| [Vec4::splat(v.x), Vec4::splat(v.y), Vec4::splat(v.z)];
        let [t, b, n] = frame.map(splat);
        let mut below = Vec4::ZERO.cmplt(Vec4::ZERO);
        for q in 0..m.div_ceil(4) {
            let at = |i: usize, k: usize| local.get(4 * q + i).map_or(0.0, |l| l[k]);
            let (x, y, z) = [0, 1, 2].map(|k| Vec4::new(at(0, k), at(1, k), at(2, k), at(3, k))).into();
            let world = [0, 1, 2].map(|k| t[k] * x + b[k] * y + n[k] * z);
            let scale = (world[0] * world[0] + world[1] * world[1] + world[2] * world[2]).sqrt().recip();
            let world = world.map(|w| w * scale);
            let dot = world[0] * n[0] + world[1] * n[1] + world[2] * n[2];
            // Lanes past `m` hold 0/0: NaN compares false, so they never turn the hemisphere off.
            below |= dot.cmplt(Vec4::ZERO);
            for (k, w) in world.iter().enumerate() {
                w.write_to_slice(&mut self.dir[k][4 * q..4 * q + 4]);
            }
        }
        self.origin = origin;
        self.normal = (!below.any()).then_some(frame[2]);
        self.len = m;
    }

    /// Ray `i`'s direction.
    pub fn direction(&self, i: usize) -> Vec3A {
        Vec3A::new(self.dir[0][i], self.dir[1][i], self.dir[2][i])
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
pub(super) const INSIDE_MARGIN: f32 = 2.0 * OBVHS_NODE_EPSILON;

/// Bit `q` set when quad `q` (rays `4q..4q+4`) has a ray in `mask`.
#[inline(always)]
pub(super) fn quads_of(mask: Mask) -> u32 {
    quads_of64(mask as u64) | quads_of64((mask >> 64) as u64) << 16
}

fn quads_of64(mask: u64) -> u32 {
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
pub(super) struct Grouped {
    pub(super) rays: Quads,
    pub(super) perm: [u8; BUNDLE],
    /// Quad `q`'s cone axis (unit), component `k`: `axis[k][q]`.
    pub(super) axis: [[f32; QUADS]; 3],
    /// Cosine and sine of each quad's cone half-angle `φ`, with margin; a quad whose cone is 90° or
    /// wider has sine `∞` (every box passes), so `φ < 90°` wherever the test applies.
    pub(super) cos: [f32; QUADS],
    pub(super) sin: [f32; QUADS],
}

impl Grouped {
    // Out of line: inlined into the bundle walk it measured 1125 instead of 1116 instructions per ray
    // on the `--sample` run.
    #[inline(never)]
    pub(super) fn new(b: &Bundle) -> Self {
        let n = b.len;
        // Sort key: the Morton code of the direction's octahedral map, in the frame of the bundle's
        // hemisphere when it has one (its rays then fill the map's inner diamond, without seams).
        let (t, bt, nz) = match b.normal {
            Some(nrm) => {
                let (t, bt) = crate::sampling::basis(Vec3::from(nrm));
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
        g.rays.invert();
        for q in 0..n.div_ceil(4) {
            // The lanes past `n` hold zeros (they add nothing to the sum) and are left out of the minimum.
            let valid = Vec4::new(0.0, 1.0, 2.0, 3.0).cmplt(Vec4::splat((n - 4 * q) as f32));
            let (x, y, z) = (lanes(&g.rays.dir[0], q), lanes(&g.rays.dir[1], q), lanes(&g.rays.dir[2], q));
            let axis = Vec3A::new(x.element_sum(), y.element_sum(), z.element_sum()).normalize_or_zero();
            let dot = x * axis.x + y * axis.y + z * axis.z;
            // Margin: the cone must contain every direction despite rounding in this test and in the slab test.
            let cos = Vec4::select(valid, dot, Vec4::ONE).min_element().min(1.0) - 1e-4;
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

    /// The bundle's rays in the caller's order (`perm` the identity), with their reciprocals and no
    /// cones (every quad's cone is the whole sphere): for the walks whose box test has no cones.
    pub(super) fn in_order(b: &Bundle) -> Self {
        let mut g = Grouped {
            rays: Quads { origin: b.origin, normal: b.normal, len: b.len, dir: b.dir, inv: [[0.0; BUNDLE]; 3] },
            perm: std::array::from_fn(|k| k as u8),
            axis: [[0.0; QUADS]; 3],
            cos: [0.0; QUADS],
            sin: [f32::INFINITY; QUADS],
        };
        g.rays.invert();
        g
    }

    /// Which quads' cones can reach the box `[lo, hi]` (given relative to the origin): bit `q` for quad `q`.
    /// The box lies in a ball of radius `r` around its centre `c`, which the origin sees under the
    /// half-angle `β` (`sin β = r/|c|`); a ray within `φ` of the axis `a` can only meet the ball when the
    /// angle between `a` and `c` is at most `φ + β`, i.e. `a · c ≥ |c| cos(φ + β) = cos φ √(|c|² − r²) − sin φ r`
    /// (`cos` falls monotonically there: `φ < 90°`, and `β < 90°` with the origin outside the ball).
    #[inline(always)]
    pub(super) fn cone_quads(&self, lo: Vec3A, hi: Vec3A) -> u32 {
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
        for h in 0..QUADS / 4 {
            let dot = lanes(&self.axis[0], h) * cx + lanes(&self.axis[1], h) * cy + lanes(&self.axis[2], h) * cz;
            let rhs = lanes(&self.cos, h) * l - lanes(&self.sin, h) * rr;
            out |= dot.cmpge(rhs).bitmask() << (4 * h);
        }
        out
    }
}

/// Cell `u + 8v` of an 8 × 8 grid → its Morton index (the bits of `u` and `v` interleaved).
pub(super) const MORTON_8X8: [u8; 64] = {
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

/// Whether `tri` blocks `ray` at `t ≤ tmax` under the near-hit rule of [`super::Tracer::occluded`]
/// (`ray.tmax` may exceed `tmax`: obvhs's node clamp needs at least 2·10⁻⁴).
#[inline(always)]
pub(super) fn blocks(tri: &RtTriangle, ray: &Ray, tmax: f32, near: f32) -> bool {
    blocking_hit(tri, ray, tmax, near).is_some()
}

/// [`blocks`], with the hit's distance.
#[inline(always)]
pub(super) fn blocking_hit(tri: &RtTriangle, ray: &Ray, tmax: f32, near: f32) -> Option<f32> {
    let t = tri.intersect(ray);
    // `intersect` returns infinity for a miss; `ng` is −(counter-clockwise normal): `ng · d > 0`
    // means the ray meets the front face.
    (t < f32::INFINITY && t <= tmax && (t >= near || tri.ng.dot(ray.direction) > 0.0)).then_some(t)
}

/// Whether all of `tri` lies more than `FP_BAND` behind the plane through `o` with normal `n`, where no
/// ray `o + t d` with `d · n ≥ 0` and `t ≥ −FP_BAND` can reach it.
#[inline(always)]
pub(super) fn behind(tri: &RtTriangle, o: Vec3A, n: Vec3A) -> bool {
    let h0 = (tri.v0 - o).dot(n);
    // Vertices: v0, v1 = v0 − e1, v2 = v0 + e2.
    h0.max(h0 - tri.e1.dot(n)).max(h0 + tri.e2.dot(n)) < -FP_BAND
}
