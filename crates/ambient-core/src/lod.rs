//! Level of detail over the same vertices: the contract between the LOD build
//! (`ambient_scene::lod`) and the renderer, and the per-frame choice.
//!
//! A [`LodMesh`] is a hierarchy of small [`Cluster`]s of one surface each (a DAG in the manner of
//! Nanite, built by meshoptimizer's `clusterlod`): the original triangles are clustered, clusters are
//! grouped, each group simplified with its outer border locked and split into new clusters, and so on
//! up. Every cluster indexes the *same* vertices (so the per-vertex bake is reused as it is). Each
//! group records [`ErrorBounds`]: a sphere and the world-space error of its simplification (of the
//! surface and, weighed, of its baked attributes).
//!
//! Per frame, [`LodMesh::select`] draws a cluster when the simplification it came from projects to
//! at most a threshold in pixels at its sphere's nearest point and the one made from its group does
//! not ([`LodMesh::chosen`]; monotone bounds make the cut consistent: every part of the surface is
//! drawn once, and clusters of different levels meet without cracks), drops clusters outside the frustum
//! and, for single-sided surfaces, clusters whose every triangle faces away from the eye (a bounding
//! cone of face normals against the bounding sphere: an exact test of the bounds, so nothing visible
//! is dropped), and merges what is left into runs of consecutive indices.

use glam::{Mat4, Vec3, Vec4};

/// A sphere with an error: the bounds of a group of clusters and the error of its simplification,
/// in world units. The error of a group contains the errors of every group it was simplified from,
/// and its sphere theirs (monotone along the hierarchy), so one view chooses consistently.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorBounds {
    /// Centre.
    pub center: Vec3,
    /// Radius.
    pub radius: f32,
    /// World-space error (infinite: never simplified further).
    pub error: f32,
}

/// A small cluster of triangles of one surface, a node of the level-of-detail hierarchy.
#[derive(Clone, Debug, PartialEq)]
pub struct Cluster {
    /// The surface (material) its triangles have.
    pub surface: u32,
    /// First index (of the [`LodMesh::indices`]).
    pub first: u32,
    /// Number of indices (three per triangle).
    pub count: u32,
    /// Centre of a sphere bounding its vertices (for culling).
    pub center: Vec3,
    /// Its radius.
    pub radius: f32,
    /// Axis of a cone bounding its face normals.
    pub cone_axis: Vec3,
    /// Cosine of that cone's half-angle; below 0 (wider than a hemisphere): no cone culling.
    pub cone_cos: f32,
    /// The simplification of the group this cluster is in: when it is fine enough for the view, the
    /// coarser clusters made from it are drawn instead.
    pub parent: ErrorBounds,
    /// The simplification this cluster came from (`None`: original triangles): the cluster is
    /// coarse enough for the view only if this is fine enough.
    pub own: Option<ErrorBounds>,
}

/// A mesh's cluster hierarchy and one index buffer holding every cluster.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LodMesh {
    /// Triangle indices into the mesh's vertices, every cluster of every level.
    pub indices: Vec<u32>,
    /// The clusters, ordered by surface.
    pub clusters: Vec<Cluster>,
}

/// What the per-frame choice needs to know about the view.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LodView {
    /// Centre of projection.
    pub eye: Vec3,
    /// The clip-space transform (wgpu's depth range 0..1); its frustum culls clusters.
    pub view_proj: Mat4,
    /// Pixels per unit of `tan` angle vertically: `height / (2 tan(fov_y / 2))` of the full image.
    pub focal_px: f32,
    /// Largest projected error allowed, in pixels.
    pub threshold_px: f32,
}

/// The default projected-error threshold of `--lod auto`: one pixel.
pub const DEFAULT_THRESHOLD_PX: f32 = 1.0;

/// How far [`LodView::orthographic`]'s stand-in eye is, in the scene's radii: far enough that the
/// distance it sees varies by 2·10⁻⁴ across the scene, near enough for `f32`.
pub const ORTHO_EYE_DISTANCE: f32 = 1.0e4;

/// One draw of the chosen triangles: `(surface, first index, index count)`.
pub type Run = (u32, u32, u32);

impl LodView {
    /// The view of a pinhole camera with vertical field of view `fov_y_deg` rendering `height` pixels.
    pub fn new(eye: Vec3, view_proj: Mat4, fov_y_deg: f32, height: u32, threshold_px: f32) -> LodView {
        let focal_px = height as f32 / (2.0 * (0.5 * fov_y_deg.to_radians()).tan());
        LodView { eye, view_proj, focal_px, threshold_px }
    }

    /// The view of an orthographic projection `view_proj` (a sun's shadow map) of a scene within
    /// `radius` of `centre`, seen from `towards` (unit, from the scene to the eye), `units_per_px`
    /// world units to a pixel: a pinhole eye [`ORTHO_EYE_DISTANCE`] radii away, whose focal length
    /// is that of the farthest point of the scene, so every chosen error is at most `threshold_px`
    /// pixels of the orthographic map (a bound `r` away from the centre gets at most
    /// `1 + (r − radius) / (10⁴ radius)` of it).
    pub fn orthographic(
        centre: Vec3,
        radius: f32,
        towards: Vec3,
        view_proj: Mat4,
        units_per_px: f32,
        threshold_px: f32,
    ) -> LodView {
        let distance = ORTHO_EYE_DISTANCE * radius;
        let eye = centre + towards * distance;
        LodView { eye, view_proj, focal_px: (distance + radius) / units_per_px, threshold_px }
    }

    /// The six frustum planes `(n, d)`, inside where `n·p + d ≥ 0` (Gribb–Hartmann, depth 0..1).
    fn planes(&self) -> [Vec4; 6] {
        let m = self.view_proj.transpose(); // rows of view_proj as columns
        let (r0, r1, r2, r3) = (m.x_axis, m.y_axis, m.z_axis, m.w_axis);
        [r3 + r0, r3 - r0, r3 + r1, r3 - r1, r2, r3 - r2]
    }
}

/// Whether a sphere lies wholly outside one of `planes`.
pub fn sphere_outside(planes: &[Vec4; 6], center: Vec3, radius: f32) -> bool {
    planes.iter().any(|p| p.truncate().dot(center) + p.w < -radius * p.truncate().length())
}

/// Whether every triangle whose vertices lie in the sphere `(center, radius)` and whose face normal
/// lies within the cone `(axis, cos θ)` faces away from `eye`: `n·(p − eye) > 0` for every such
/// normal and point. With `d = center − eye` at angle `φ` from the axis, the least `n·d` over the cone
/// is `|d| cos(φ + θ)` and the least `n·(p − center)` is `−radius`, so the test is
/// `cos(φ + θ) > radius / |d|` (never true when `φ + θ ≥ 90°`).
pub fn cone_backfacing(center: Vec3, radius: f32, axis: Vec3, cos_theta: f32, eye: Vec3) -> bool {
    if cos_theta < 0.0 {
        return false;
    }
    let d = center - eye;
    let dist = d.length();
    if dist <= radius || dist == 0.0 {
        return false;
    }
    let cos_phi = (axis.dot(d) / dist).clamp(-1.0, 1.0);
    let sin_phi = (1.0 - cos_phi * cos_phi).max(0.0).sqrt();
    let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    cos_phi * cos_theta - sin_phi * sin_theta > radius / dist
}

impl LodView {
    /// Whether `b`'s error, at the distance of the sphere's nearest point, projects to at most the
    /// threshold (never when the eye is inside the sphere).
    pub fn fine_enough(&self, b: &ErrorBounds) -> bool {
        let dist = (b.center - self.eye).length() - b.radius;
        dist > 0.0 && b.error * self.focal_px <= self.threshold_px * dist
    }
}

impl LodMesh {
    /// Number of original triangles.
    pub fn full_triangles(&self) -> usize {
        self.clusters.iter().filter(|c| c.own.is_none()).map(|c| c.count as usize / 3).sum()
    }

    /// The original triangles, unculled (what `--lod off` draws), merged.
    pub fn full_runs(&self) -> Vec<Run> {
        merge(self.clusters.iter().filter(|c| c.own.is_none()).map(|c| (c.surface, c.first, c.count)).collect())
    }

    /// Whether `view` draws `cluster` at all (before culling): its group is too coarse for the view
    /// and the cluster itself fine enough.
    pub fn chosen(cluster: &Cluster, view: &LodView) -> bool {
        !view.fine_enough(&cluster.parent) && cluster.own.is_none_or(|b| view.fine_enough(&b))
    }

    /// The runs to draw for `view`: each chosen cluster that is in the frustum and, on a surface
    /// with `culled(surface)` (single-sided), not wholly facing away; merged where consecutive.
    pub fn select(&self, view: &LodView, culled: impl Fn(u32) -> bool) -> Vec<Run> {
        let planes = view.planes();
        let mut runs = Vec::with_capacity(self.clusters.len() / 4);
        for c in &self.clusters {
            if !Self::chosen(c, view) || sphere_outside(&planes, c.center, c.radius) {
                continue;
            }
            if culled(c.surface) && cone_backfacing(c.center, c.radius, c.cone_axis, c.cone_cos, view.eye) {
                continue;
            }
            runs.push((c.surface, c.first, c.count));
        }
        merge(runs)
    }

    /// Triangles the runs hold.
    pub fn triangles_in(runs: &[Run]) -> usize {
        runs.iter().map(|r| r.2 as usize / 3).sum()
    }
}

/// Sorts runs by first index and joins those of one surface that touch.
fn merge(mut runs: Vec<Run>) -> Vec<Run> {
    runs.sort_unstable_by_key(|r| r.1);
    let mut out: Vec<Run> = Vec::with_capacity(runs.len());
    for r in runs {
        match out.last_mut() {
            Some(last) if last.0 == r.0 && last.1 + last.2 == r.1 => last.2 += r.2,
            _ => out.push(r),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Camera;

    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f32 {
            self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (self.0 >> 40) as f32 / (1u64 << 24) as f32
        }
        fn unit(&mut self) -> Vec3 {
            loop {
                let v = Vec3::new(self.next(), self.next(), self.next()) * 2.0 - 1.0;
                if v.length_squared() > 1e-4 && v.length_squared() <= 1.0 {
                    return v.normalize();
                }
            }
        }
    }

    /// The orthographic view's test is the orthographic criterion, an error of at most the
    /// threshold in the map's pixels (`error / units_per_px`), wherever the bound lies in the
    /// scene and whichever way the map looks: never finer than it allows, and coarser only within
    /// the stand-in eye's 3·10⁻⁴ of relative slack.
    #[test]
    fn the_orthographic_view_bounds_the_error_in_the_maps_pixels() {
        let mut r = Lcg(11);
        let (centre, radius) = (Vec3::new(3.0, -1.0, 2.0), 40.0);
        let (mut coarse, mut fine) = (0, 0);
        for _ in 0..20000 {
            let towards = r.unit();
            let (upp, threshold) = (0.01 + r.next() * 0.1, 0.5 + r.next() * 2.0);
            let view = LodView::orthographic(centre, radius, towards, Mat4::IDENTITY, upp, threshold);
            let b = ErrorBounds {
                center: centre + r.unit() * radius * r.next(),
                radius: r.next() * 5.0,
                error: r.next() * 4.0 * threshold * upp,
            };
            let texels = b.error / upp;
            if view.fine_enough(&b) {
                fine += 1;
                assert!(texels <= threshold, "{texels} texels chosen at a threshold of {threshold}");
            } else {
                coarse += 1;
                assert!(texels > threshold * (1.0 - 3.0e-4), "{texels} texels refused at a threshold of {threshold}");
            }
        }
        assert!(coarse > 1000 && fine > 1000, "{coarse} refused, {fine} chosen");
    }

    /// The cone test never culls a triangle that faces the eye: random clusters of random
    /// triangles, each test checked against every triangle's own orientation.
    #[test]
    fn cone_culling_never_drops_a_front_face() {
        let mut r = Lcg(7);
        let (mut culled, mut total) = (0, 0);
        for _ in 0..4000 {
            let center = Vec3::new(r.next(), r.next(), r.next()) * 4.0 - 2.0;
            let radius = 0.05 + r.next() * 0.5;
            let axis = r.unit();
            let spread = r.next() * 0.8;
            let eye = r.unit() * (0.5 + r.next() * 6.0);
            // Triangles inside the sphere with normals near the axis.
            let tris: Vec<[Vec3; 3]> = (0..20)
                .map(|_| {
                    let a = center + r.unit() * radius * r.next();
                    let n = (axis + r.unit() * spread).normalize();
                    let t = n.any_orthonormal_vector();
                    let b = a + t * 0.1 * radius;
                    let c = a + n.cross(t) * 0.1 * radius;
                    [a, b, c]
                })
                .filter(|[a, b, c]| {
                    (*a - center).length() <= radius
                        && (*b - center).length() <= radius
                        && (*c - center).length() <= radius
                })
                .collect();
            if tris.is_empty() {
                continue;
            }
            let normals: Vec<Vec3> = tris.iter().map(|[a, b, c]| (*b - *a).cross(*c - *a).normalize()).collect();
            let cos_theta = normals.iter().map(|n| n.dot(axis)).fold(1.0f32, f32::min) - 1e-5;
            total += 1;
            if cone_backfacing(center, radius, axis, cos_theta, eye) {
                culled += 1;
                for ([a, _, _], n) in tris.iter().zip(&normals) {
                    assert!(n.dot(*a - eye) > 0.0, "a culled cluster holds a front face");
                }
            }
        }
        // The test must also cull: a check that never culls would pass the assertion above.
        assert!(culled * 10 > total, "culled {culled} of {total}");
    }

    /// A sphere is outside the frustum only when no point of it projects inside the clip volume.
    #[test]
    fn frustum_culling_matches_the_clip_volume() {
        let cam = Camera { eye: Vec3::new(0.0, 0.0, 5.0), target: Vec3::ZERO, up: Vec3::Y, fov_y_deg: 40.0 };
        let vp = cam.view_proj(1.5, 0.1, 20.0);
        let view = LodView::new(cam.eye, vp, cam.fov_y_deg, 100, 1.0);
        let planes = view.planes();
        let inside = |p: Vec3| {
            let c = vp * p.extend(1.0);
            c.w > 0.0 && c.x.abs() <= c.w && c.y.abs() <= c.w && c.z >= 0.0 && c.z <= c.w
        };
        let mut r = Lcg(11);
        let (mut out, mut n) = (0, 0);
        for _ in 0..3000 {
            let center = Vec3::new(r.next() * 16.0 - 8.0, r.next() * 12.0 - 6.0, r.next() * 30.0 - 20.0);
            let radius = r.next() * 1.5;
            n += 1;
            let samples: Vec<Vec3> = (0..200).map(|_| center + r.unit() * radius * r.next().cbrt()).collect();
            if sphere_outside(&planes, center, radius) {
                out += 1;
                assert!(!samples.iter().any(|&p| inside(p)), "culled a sphere with a visible point at {center}");
            }
        }
        assert!(!sphere_outside(&planes, Vec3::ZERO, 0.01), "the target is in view");
        assert!(out * 4 > n, "culled {out} of {n}");
    }

    /// A cluster is drawn when its own simplification projects within the threshold and its
    /// group's does not, measured at the nearest point of each sphere.
    #[test]
    fn a_cluster_is_chosen_between_its_own_error_and_its_groups() {
        let b = |error: f32| ErrorBounds { center: Vec3::new(0.0, 0.0, -11.0), radius: 1.0, error };
        let c = Cluster {
            surface: 0,
            first: 0,
            count: 3,
            center: Vec3::new(0.0, 0.0, -11.0),
            radius: 1.0,
            cone_axis: Vec3::Z,
            cone_cos: -1.0,
            parent: b(0.02),
            own: Some(b(0.005)),
        };
        let view = |eye: Vec3| LodView { eye, view_proj: Mat4::IDENTITY, focal_px: 1000.0, threshold_px: 1.0 };
        // Nearest point 10 away: one pixel is 0.01 world units there: own 0.005 fits, the group's
        // 0.02 does not.
        assert!(LodMesh::chosen(&c, &view(Vec3::ZERO)));
        // 1000 away: the group's simplification fits, so the coarser clusters are drawn instead.
        assert!(!LodMesh::chosen(&c, &view(Vec3::new(0.0, 0.0, 1000.0))));
        // 1 away (0.001 per pixel): too coarse; finer clusters are drawn.
        assert!(!LodMesh::chosen(&c, &view(Vec3::new(0.0, 0.0, -9.0))));
        // Inside the sphere: only original triangles are fine enough.
        assert!(!LodMesh::chosen(&c, &view(Vec3::new(0.0, 0.0, -11.0))));
        assert!(LodMesh::chosen(&Cluster { own: None, ..c.clone() }, &view(Vec3::new(0.0, 0.0, -11.0))));
    }

    /// Merging joins touching runs of one surface only.
    #[test]
    fn runs_merge_where_they_touch() {
        assert_eq!(merge(vec![(0, 6, 3), (0, 0, 6), (1, 9, 3), (1, 15, 3), (1, 12, 3)]), vec![(0, 0, 9), (1, 9, 9)]);
    }
}
