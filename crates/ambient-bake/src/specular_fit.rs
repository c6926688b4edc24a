//! The bake's fit of the two-cap specular model (`ambient_core::caps`, docs/design.md §5).
//!
//! From the rays a vertex already traced, the bake knows its unblocked directions `ω_i` with their
//! solid-angle weights `c_i` (the balance-heuristic weights of the bent-normal sum, so that
//! `Σ c_i f(ω_i)` estimates `∫_Π f dω`). The targets are the vertex's own lobe integrals
//! `T_j = (n+1)/(2π) Σ_i c_i max(ω_i·R_j, 0)^n` (from at most 128 of the rays, evenly strided) at 16
//! mirrored view directions `R_j` (a uniform lattice over the hemisphere: surfaces are seen from
//! every side) and the exponents
//! [`FIT_EXPONENTS`], in `g` units so that each exponent counts alike. Two candidates are fitted:
//!
//! * **unblocked cap and occluder cap** (`s ∈ [0, 1]`): cap 1 the cone `(B, 1 − V_u)`, cap 2 the
//!   occluder cap around `O = normalize(πN − Σ c_i ω_i)` with `cos α_o = V_u`; the model
//!   `s U_j + (1 − s)(H_j − C_j)` is linear in `s`, so the least-squares `s` is closed-form, with a
//!   small ridge `λ` towards `s = 1` (the cone) where the two predict nearly the same and the data
//!   cannot tell them apart: `s = (Σ (T−D)(U−D) + λ) / (Σ (U−D)² + λ)`, `D = H − C`;
//! * **two unblocked caps** (`s ∈ [1, 2]`): the unblocked directions split in two by a weighted
//!   2-means on the sphere (seeded with the direction farthest from `B` and the one farthest from
//!   that; a fixed number of iterations), each cluster a cap of its solid angle `Σ c_i` around its
//!   mean direction; `g_1 + g_2` (`s = 2`). The two caps enter alike, so their order is free: cap 2
//!   is the one farther from the bent normal, on every vertex, so that neighbouring vertices, whose
//!   clusters are the same openings, interpolate cap with cap.
//!
//! Each candidate's residual is taken with the shader's clamp to `[0, H]`; the two-cap candidate is
//! kept only where it fits clearly better (residual under [`PREFER`] of the other's), so that noise
//! does not flip neighbouring vertices between families, and [`settle`] turns what is left of such
//! flips into the cone, which interpolates with either family. The minimiser of a quadratic in one
//! variable clamped to an interval stays the minimiser over it. Everything reads only the vertex's
//! own rays and fixed tables in a fixed order, so the fit is as deterministic as the rest of the bake.
//! A whole bake then fits each vertex again from its own and its like neighbours' [`Evidence`]
//! ([`crate::specular_pool`]): the caps above become their means over the vertices that see
//! alike, which takes out most of one vertex's noise.

use std::sync::OnceLock;

use ambient_core::caps::{ConeCell, FixedExponent, cap_cos_alpha, combine, occluder_cos_alpha};
use glam::{Vec3, Vec4};

/// The exponents the weights are fitted at (the two the specular-occlusion goal is measured at;
/// one fit serves every exponent, measured in docs/verification.md).
pub const FIT_EXPONENTS: [u32; 2] = [8, 32];

/// Squarings from `x` to `x^n₁` and from there to `x^n₂`, `n₁, n₂` the [`FIT_EXPONENTS`] (powers of
/// two: tested).
const SQUARINGS: [u32; 2] =
    [FIT_EXPONENTS[0].trailing_zeros(), FIT_EXPONENTS[1].trailing_zeros() - FIT_EXPONENTS[0].trailing_zeros()];

/// The ridge of the first family, in `g²` summed over the fit's 32 terms: caps whose predictions
/// differ by less than about `√(0.05/32) ≈ 0.04` RMS (4 % of the lobe) keep `s` near 1.
const RIDGE: f64 = 0.05;

/// The two-unblocked-caps family is kept where its residual is below this fraction of the other's.
pub const PREFER: f64 = 0.7;

/// Mirrored view directions per fit.
const DIRECTIONS: u32 = 16;

/// Most rays the lobe-integral targets are computed from.
const TARGET_RAYS: usize = 128;

/// Iterations of the 2-means.
const ITERATIONS: usize = 6;

static TABLES: OnceLock<[FixedExponent; 2]> = OnceLock::new();

fn tables() -> &'static [FixedExponent; 2] {
    TABLES.get_or_init(|| FIT_EXPONENTS.map(|n| FixedExponent::new(f64::from(n))))
}

fn directions() -> &'static [Vec3] {
    static D: OnceLock<Vec<Vec3>> = OnceLock::new();
    D.get_or_init(|| {
        (0..DIRECTIONS)
            .map(|j| crate::sampling::uniform_dir(crate::sampling::lattice(j, DIRECTIONS, (0.0, 0.0))).as_vec3())
            .collect()
    })
}

/// The two-cap model's share of the lobe (`(n+1)S`, in `g` units) at the first of the
/// [`FIT_EXPONENTS`] for the mirror direction `r` (unit) at a vertex of unit normal `normal`:
/// what the shader computes from the vertex's caps, here from the vertex's own (not interpolated)
/// values. Refinement compares it between the ends of an edge.
pub fn share_at(v: &ambient_core::baked::BakedVertex, normal: Vec3, r: Vec3) -> f32 {
    let t = &tables()[0];
    let g = |k: usize| t.cone(r.dot(Vec3::from_slice(&v.caps[k][..3])), v.caps[k][3]);
    combine(f64::from(v.mix), f64::from(g(0)), f64::from(g(1)), f64::from(t.eta_g(normal.dot(r)))) as f32
}

/// Tabulates what the fit reads (the lobe tables of [`FIT_EXPONENTS`], in parallel, and the view
/// directions) if no earlier call did, and returns the time that took (zero when nothing was left
/// to do). The first [`fit`] would otherwise do it, and every other thread would wait for it.
pub fn prepare() -> std::time::Duration {
    if TABLES.get().is_some() {
        let _ = directions();
        return std::time::Duration::ZERO;
    }
    let start = std::time::Instant::now();
    let _ = (tables(), directions());
    start.elapsed()
}

/// The fitted two-cap parameters of one vertex, in the vertex's local frame (`z` along `N`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoCaps {
    /// The caps: unit axis and `cos α`.
    pub caps: [(Vec3, f32); 2],
    /// The mix `s ∈ [0, 2]` (`ambient_core::caps::weights`).
    pub mix: f32,
}

/// The vertex's lobe integrals at every fit direction and exponent, with the hemisphere's.
struct Targets {
    /// `(T, H)` per (direction, exponent), direction-major.
    values: Vec<(f64, f64)>,
}

fn targets(free: &[(Vec3, f32)]) -> Targets {
    let tables = tables();
    // At most TARGET_RAYS of the rays, evenly strided (each standing for `stride` of them): the
    // targets of a 1-parameter fit need no more, and the cost is rays × directions.
    let rays = Rays::of(free, free.len().div_ceil(TARGET_RAYS));
    let mut values = Vec::with_capacity(directions().len() * FIT_EXPONENTS.len());
    for &r in directions() {
        let (rx, ry, rz) = (Vec4::splat(r.x), Vec4::splat(r.y), Vec4::splat(r.z));
        // Per exponent, `Σ c max(ω·R, 0)^n` in four partial sums (a fixed order: deterministic), in
        // one pass: each quad's powers are raised from one fitted exponent to the next by squaring,
        // and the sums stay in registers.
        let (mut low, mut high) = (Vec4::ZERO, Vec4::ZERO);
        for (((x, y), z), c) in quads(&rays.x).zip(quads(&rays.y)).zip(quads(&rays.z)).zip(quads(&rays.c)) {
            let mut p = (x * rx + y * ry + z * rz).max(Vec4::ZERO);
            for _ in 0..SQUARINGS[0] {
                p *= p;
            }
            low += p * c;
            for _ in 0..SQUARINGS[1] {
                p *= p;
            }
            high += p * c;
        }
        for ((t, &n), sum) in tables.iter().zip(&FIT_EXPONENTS).zip([low, high]) {
            let lobe = (sum.x + sum.y) + (sum.z + sum.w);
            let target = f64::from(lobe) * f64::from(n + 1) / (2.0 * std::f64::consts::PI);
            values.push((target, f64::from(t.eta_g(r.z))));
        }
    }
    Targets { values }
}

/// A column's lanes four at a time.
fn quads(v: &[f32]) -> impl Iterator<Item = Vec4> + '_ {
    v.chunks_exact(4).map(Vec4::from_slice)
}

/// The two caps' lobe fractions at every fit direction and exponent, in the order of [`Targets`].
fn predictions(caps: [(Vec3, f32); 2]) -> Vec<(f64, f64)> {
    let tables = tables();
    let mut out = Vec::with_capacity(directions().len() * FIT_EXPONENTS.len());
    for &r in directions() {
        // Each cap's cell in the tables, located once for both exponents.
        let cells = caps.map(|(axis, cos_a)| ConeCell::of(r.dot(axis), cos_a));
        for t in tables {
            let g = |c: ConeCell| f64::from(t.cone_at(c));
            out.push((g(cells[0]), g(cells[1])));
        }
    }
    out
}

/// `Σ (model − T)²` of the mix `s`, with the shader's clamp.
fn residual(s: f64, targets: &Targets, caps: &[(f64, f64)]) -> f64 {
    targets.values.iter().zip(caps).map(|(&(t, h), &(g1, g2))| (combine(s, g1, g2, h) - t).powi(2)).sum()
}

/// What a vertex's fit found before it chose a family: both families' caps, the first family's
/// normal equations and each family's residual. [`crate::specular_pool`] chooses again from the vertex's and its
/// like neighbours' evidence together.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Evidence {
    /// The first family's `Σ (T−D)(U−D)`, without the ridge.
    pub num: f32,
    /// The first family's `Σ (U−D)²`, without the ridge.
    pub den: f32,
    /// The first family's residual at its own mix.
    pub r1: f32,
    /// The second family's residual (`+∞` where it has none).
    pub r2: f32,
    /// The first family's caps: the cone and the occluder cap.
    pub caps1: [(Vec3, f32); 2],
    /// The second family's two unblocked caps (the cone and `(Z, 1)` where it has none).
    pub caps2: [(Vec3, f32); 2],
}

impl Evidence {
    /// The caps and mix these sums choose: the second family where its residual is under
    /// [`PREFER`] of the first's, else the first family's least-squares mix `s`, the cone alone
    /// (cap 2 the second cluster's cap) where that is 1.
    pub(crate) fn choose(&self, (num, den): (f64, f64), (r1, r2): (f64, f64)) -> TwoCaps {
        let s = ((num + RIDGE) / (den + RIDGE)).clamp(0.0, 1.0);
        if r2 < PREFER * r1 {
            return TwoCaps { caps: self.caps2, mix: 2.0 };
        }
        if self.r2.is_finite() && s >= 1.0 {
            // The cone alone (cap 2 has weight 0): cap 2 is then free, and the second cluster's cap
            // is what a neighbour of the two-cap family has there, so that a triangle between the
            // two families fades that cap in instead of sweeping an axis from the occluder to the sky.
            return TwoCaps { caps: [self.caps1[0], self.caps2[1]], mix: 1.0 };
        }
        TwoCaps { caps: self.caps1, mix: s as f32 }
    }

    /// The vertex's own choice.
    pub fn own(&self) -> TwoCaps {
        self.choose((f64::from(self.num), f64::from(self.den)), (f64::from(self.r1), f64::from(self.r2)))
    }

    /// The same evidence with the caps mapped by `f` (to world space).
    pub fn map_caps(self, f: impl Fn((Vec3, f32)) -> (Vec3, f32)) -> Self {
        Evidence { caps1: self.caps1.map(&f), caps2: self.caps2.map(&f), ..self }
    }
}

/// Fits the two-cap model to one vertex's unblocked rays: `free` holds `(ω_i, c_i)` in the local
/// frame, `integral` their estimate of `∫_Π ω dω` in the same frame (`Σ c_i ω_i`, the bent normal
/// before normalisation), `v_u` the unoccluded fraction. Returns the vertex's own choice and the
/// evidence it came from (`None` where nothing was left to fit).
pub fn fit(free: &[(Vec3, f32)], integral: Vec3, v_u: f32) -> (TwoCaps, Option<Evidence>) {
    let bent = integral.try_normalize().unwrap_or(Vec3::Z);
    let cone = (bent, 1.0 - v_u);
    if v_u >= 1.0 || free.is_empty() {
        // Nothing blocked (the cone is the hemisphere, exact) or nothing unblocked (every model 0).
        return (TwoCaps { caps: [cone, (Vec3::Z, 1.0)], mix: 1.0 }, None);
    }
    let targets = targets(free);

    // Family 1: the cone and the occluder cap.
    let occluder = (Vec3::Z * std::f32::consts::PI - integral).try_normalize().unwrap_or(Vec3::Z);
    let caps1 = [cone, (occluder, occluder_cos_alpha(f64::from(v_u)) as f32)];
    let g1 = predictions(caps1);
    let (mut num, mut den) = (0.0, 0.0);
    for (&(t, h), &(u, c)) in targets.values.iter().zip(&g1) {
        let d = h - c;
        num += (t - d) * (u - d);
        den += (u - d) * (u - d);
    }
    let s1 = ((num + RIDGE) / (den + RIDGE)).clamp(0.0, 1.0);
    let r1 = residual(s1, &targets, &g1);
    let mut e = Evidence {
        num: num as f32,
        den: den as f32,
        r1: r1 as f32,
        r2: f32::INFINITY,
        caps1,
        caps2: [cone, (Vec3::Z, 1.0)],
    };

    // Family 2: two unblocked caps.
    if let Some(mut caps2) = two_clusters(&Rays::of(free, 1), bent) {
        // Cap 2 is the cluster farther from the bent normal (the smaller opening, or the one the
        // cone covers less): the same rule on every vertex, and the one a cone vertex keeps.
        if caps2[0].0.dot(bent) < caps2[1].0.dot(bent) {
            caps2.swap(0, 1);
        }
        e.r2 = residual(2.0, &targets, &predictions(caps2)) as f32;
        e.caps2 = caps2;
    }
    (e.own(), Some(e))
}

/// Whether the pair of axes `b` matches the pair `a` better swapped: `a₁·b₂ + a₂·b₁` against
/// `a₁·b₁ + a₂·b₂` (the two unblocked caps enter alike, so only their pairing says which is which).
pub(crate) fn pairs_crossed(a: [Vec3; 2], b: [Vec3; 2]) -> bool {
    a[0].dot(b[1]) + a[1].dot(b[0]) > a[0].dot(b[0]) + a[1].dot(b[1])
}

/// Where a vertex of the two-unblocked-caps family (`s = 2`) shares an edge with one of the occluder
/// family (`s < 1`), it becomes the cone (`s = 1`, cap 1 the cone, cap 2 kept): interpolated across
/// such an edge, cap 2's axis would sweep from a sky cluster to the occluder axis with a weight that
/// changes sign, lighting the triangle from nowhere. The cone is compatible with both families (cap
/// 2 has weight 0 there), so after this pass no triangle mixes them. Deterministic: one pass over
/// the triangles, decisions from the values before the pass.
pub fn settle(triangles: &[[u32; 3]], vertices: &mut [ambient_core::baked::BakedVertex]) {
    let family = |v: &ambient_core::baked::BakedVertex| if v.mix >= 1.5 { 2u8 } else { u8::from(v.mix >= 1.0) };
    let mut demote = vec![false; vertices.len()];
    for t in triangles {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            let (a, b) = (a as usize, b as usize);
            let (Some(va), Some(vb)) = (vertices.get(a), vertices.get(b)) else { continue };
            match (family(va), family(vb)) {
                (2, 0) => demote[a] = true,
                (0, 2) => demote[b] = true,
                _ => {}
            }
        }
    }
    for (v, _) in vertices.iter_mut().zip(&demote).filter(|(_, d)| **d) {
        v.caps[0] = [v.bent[0], v.bent[1], v.bent[2], v.cos_alpha];
        v.mix = 1.0;
    }
    align_pairs(triangles, vertices);
}

/// The two caps of the two-unblocked-caps family enter alike, and the per-vertex rule that orders
/// them (cap 2 the farther from the bent normal) is ambiguous where the openings are alike (a floor
/// midway between two equal skylights): neighbours there can list them in opposite orders, and
/// each interpolated axis would then point between the openings. This pass walks every connected
/// region of such vertices breadth-first, in index order, and swaps a vertex's caps where that
/// pairs them better with the neighbour it was reached from (`a₁·b₁ + a₂·b₂` against
/// `a₁·b₂ + a₂·b₁`).
fn align_pairs(triangles: &[[u32; 3]], vertices: &mut [ambient_core::baked::BakedVertex]) {
    let pair = |v: &ambient_core::baked::BakedVertex| v.mix >= 2.0;
    // The edges between two such vertices, both ways, sorted: each vertex's neighbours in
    // increasing order, one run per vertex.
    let mut edges: Vec<(u32, u32)> = Vec::new();
    for t in triangles {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            let ok = |i: u32| vertices.get(i as usize).is_some_and(pair);
            if ok(a) && ok(b) {
                edges.extend([(a, b), (b, a)]);
            }
        }
    }
    edges.sort_unstable();
    edges.dedup();
    let neighbours = |i: u32| {
        let start = edges.partition_point(|e| e.0 < i);
        let end = edges.partition_point(|e| e.0 <= i);
        &edges[start..end]
    };
    let axis = |c: &[f32; 4]| Vec3::new(c[0], c[1], c[2]);
    let mut seen = vec![false; vertices.len()];
    let mut queue = std::collections::VecDeque::new();
    let mut k = 0;
    while k < edges.len() {
        let root = edges[k].0;
        k += neighbours(root).len();
        if std::mem::replace(&mut seen[root as usize], true) {
            continue;
        }
        queue.push_back(root);
        while let Some(i) = queue.pop_front() {
            for &(_, j) in neighbours(i) {
                if std::mem::replace(&mut seen[j as usize], true) {
                    continue;
                }
                let (a, b) = (vertices[i as usize].caps, vertices[j as usize].caps);
                if pairs_crossed(a.map(|c| axis(&c)), b.map(|c| axis(&c))) {
                    vertices[j as usize].caps.swap(0, 1);
                }
                queue.push_back(j);
            }
        }
    }
}

/// The unblocked directions and their weights as four arrays (structure of arrays), padded with
/// zero-weight lanes to a whole number of quads, so that the loops over them run four lanes at a time.
struct Rays {
    /// Rays held (the arrays hold this many, then zero lanes up to a multiple of 4).
    len: usize,
    x: Vec<f32>,
    y: Vec<f32>,
    z: Vec<f32>,
    c: Vec<f32>,
}

impl Rays {
    /// Every `stride`-th of `free` (`stride` at least 1), each weight scaled by `stride` (each ray
    /// then stands for `stride` of them).
    fn of(free: &[(Vec3, f32)], stride: usize) -> Self {
        let stride = stride.max(1);
        let len = free.len().div_ceil(stride);
        let padded = len.div_ceil(4) * 4;
        let scale = stride as f32;
        // One pass over the rays into the four zeroed columns (four passes of an iterator adapter,
        // one per column, took 4 % of a bake's samples on a 235k-triangle scan).
        let mut rays =
            Rays { len, x: vec![0.0; padded], y: vec![0.0; padded], z: vec![0.0; padded], c: vec![0.0; padded] };
        let columns = rays.x.iter_mut().zip(&mut rays.y).zip(&mut rays.z).zip(&mut rays.c);
        for ((((x, y), z), c), &(w, weight)) in columns.zip(free.chunks(stride).map(|chunk| &chunk[0])) {
            (*x, *y, *z, *c) = (w.x, w.y, w.z, weight * scale);
        }
        rays
    }

    fn at(&self, i: usize) -> Vec3 {
        Vec3::new(self.x[i], self.y[i], self.z[i])
    }

    /// The first direction least aligned with `from` (`from` itself where there is none).
    fn farthest(&self, from: Vec3) -> Vec3 {
        let mut best = (f32::INFINITY, None);
        let (x, y, z) = (&self.x[..self.len], &self.y[..self.len], &self.z[..self.len]);
        for (i, ((x, y), z)) in x.iter().zip(y).zip(z).enumerate() {
            let d = x * from.x + y * from.y + z * from.z;
            if d < best.0 {
                best = (d, Some(i));
            }
        }
        best.1.map_or(from, |i| self.at(i))
    }

    /// One 2-means step: the weighted sums `(Σ c ω, Σ c)` of the directions nearer `centres[0]` and of
    /// those nearer `centres[1]` (a tie goes to the first), four lanes at a time without branches, in
    /// four partial sums per quantity (a fixed order: deterministic).
    fn split(&self, centres: [Vec3; 2]) -> [(Vec3, f32); 2] {
        let splat = |v: Vec3| (Vec4::splat(v.x), Vec4::splat(v.y), Vec4::splat(v.z));
        let (a, b) = (splat(centres[0]), splat(centres[1]));
        // Per cluster: Σ c x, Σ c y, Σ c z, Σ c.
        let (mut s0, mut s1) = ([Vec4::ZERO; 4], [Vec4::ZERO; 4]);
        for (((x, y), z), c) in quads(&self.x).zip(quads(&self.y)).zip(quads(&self.z)).zip(quads(&self.c)) {
            let second = (x * b.0 + y * b.1 + z * b.2).cmpgt(x * a.0 + y * a.1 + z * a.2);
            let c1 = Vec4::select(second, c, Vec4::ZERO);
            let c0 = c - c1;
            for (k, v) in [x, y, z, Vec4::ONE].into_iter().enumerate() {
                s0[k] += v * c0;
                s1[k] += v * c1;
            }
        }
        let total = |s: [Vec4; 4]| {
            let t = s.map(|l| (l.x + l.y) + (l.z + l.w));
            (Vec3::new(t[0], t[1], t[2]), t[3])
        };
        [total(s0), total(s1)]
    }
}

/// The unblocked directions in two clusters (weighted 2-means), each as a cap of its solid angle;
/// `None` where one cluster ends up empty. At most [`ITERATIONS`] steps; a step that leaves both
/// centres as they were is a fixed point, so the loop stops there with the same answer.
fn two_clusters(rays: &Rays, bent: Vec3) -> Option<[(Vec3, f32); 2]> {
    let first = rays.farthest(bent);
    let mut centres = [first, rays.farthest(first)];
    let mut sums = [(Vec3::ZERO, 0.0f32); 2];
    for _ in 0..ITERATIONS {
        sums = rays.split(centres);
        let next = [0, 1].map(|k| sums[k].0.try_normalize().unwrap_or(centres[k]));
        let settled = next == centres;
        centres = next;
        if settled {
            break;
        }
    }
    if sums.iter().any(|&(_, w)| w <= 0.0) {
        return None;
    }
    Some([0, 1].map(|k| (centres[k], cap_cos_alpha(f64::from(sums[k].1)) as f32)))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fitted exponents are reached by squaring: `x` squared `SQUARINGS[0]` times is `x^n₁`,
    /// and squared `SQUARINGS[1]` times more, `x^n₂`.
    #[test]
    fn exponents_are_reached_by_squaring() {
        let [n1, n2] = FIT_EXPONENTS;
        assert_eq!(1u32 << SQUARINGS[0], n1);
        assert_eq!(1u32 << (SQUARINGS[0] + SQUARINGS[1]), n2);
        let x = 0.9f64;
        let square = |mut p: f64, k: u32| {
            for _ in 0..k {
                p *= p;
            }
            p
        };
        assert!((square(x, SQUARINGS[0]) - x.powi(n1 as i32)).abs() < 1e-12);
        assert!((square(square(x, SQUARINGS[0]), SQUARINGS[1]) - x.powi(n2 as i32)).abs() < 1e-12);
    }
}
