//! A scene's extent, robust to stray vertices.
//!
//! Scale-dependent defaults — the ray offset (10⁻⁴ of the bounding diagonal), the BVH's normalised
//! frame — are taken from the bounding box. One stray vertex far from the rest (a broken export, a
//! mutated file) blows that box up: the offset grows until every ray starts beyond its occluders
//! and the whole scene bakes as unoccluded, and the BVH's spatial sort puts all real geometry into
//! one cell, which made its build quadratic. Here such vertices are found and left out of the
//! extent: a vertex is an *outlier* when its distance from the per-axis median of all vertices is
//! more than [`OUTLIER_FACTOR`] times the 99th percentile of those distances. By construction at
//! most 1% of the vertices can be outliers, and a scene without any keeps exactly its bounding box,
//! so ordinary scenes bake exactly as before.

use glam::{DVec3, Vec3};

use crate::scene::{Bounds, Scene};

/// How many times farther than the 99th-percentile vertex an outlier lies from the median. A
/// ground plane a thousand times larger than the detailed object on it is not flagged.
pub const OUTLIER_FACTOR: f64 = 1000.0;

/// The extent of a scene without its outliers.
#[derive(Clone, Debug, PartialEq)]
pub struct Extent {
    /// The bounds of the vertices that are not outliers.
    pub core: Bounds,
    /// The outliers' indices, ascending.
    pub outliers: Vec<u32>,
}

impl Extent {
    /// The extent of `positions` (all finite), `None` when there are none.
    pub fn of(positions: &[Vec3]) -> Option<Extent> {
        let all = Bounds::of(positions)?;
        if positions.len() < 100 {
            // Too few vertices for a percentile to mean anything.
            return Some(Extent { core: all, outliers: Vec::new() });
        }
        let median = |axis: usize| {
            let mut v: Vec<f32> = positions.iter().map(|p| p[axis]).collect();
            let mid = v.len() / 2;
            *v.select_nth_unstable_by(mid, f32::total_cmp).1
        };
        let c = DVec3::new(f64::from(median(0)), f64::from(median(1)), f64::from(median(2)));
        let dist: Vec<f64> = positions.iter().map(|p| (p.as_dvec3() - c).length()).collect();
        let mut sorted = dist.clone();
        let k = (sorted.len() * 99) / 100;
        let r99 = *sorted.select_nth_unstable_by(k, f64::total_cmp).1;
        // A scene whose vertices nearly all coincide has no scale to compare with.
        let threshold = OUTLIER_FACTOR * r99.max(f64::MIN_POSITIVE);
        let outliers: Vec<u32> = (0..positions.len() as u32).filter(|&i| dist[i as usize] > threshold).collect();
        if outliers.is_empty() {
            return Some(Extent { core: all, outliers });
        }
        let mut flag = vec![false; positions.len()];
        for &i in &outliers {
            flag[i as usize] = true;
        }
        let kept: Vec<Vec3> = positions.iter().zip(&flag).filter(|(_, f)| !**f).map(|(p, _)| *p).collect();
        let core = Bounds::of(&kept).unwrap_or(all);
        Some(Extent { core, outliers })
    }
}

/// Names the vertices that lie far outside the rest of the scene ([`crate::robust`]): almost always
/// a broken file. They are kept (they still occlude), but scale-dependent defaults ignore them.
pub fn warn_about_strays(scene: &mut Scene) {
    let Some(extent) = Extent::of(&scene.positions) else { return };
    if extent.outliers.is_empty() {
        return;
    }
    let name = |v: u32| {
        let p = scene.positions[v as usize];
        match scene.instances.iter().find(|i| (i.first_vertex..i.first_vertex + i.vertex_count).contains(&v)) {
            Some(i) => format!(
                "vertex {} of mesh {} primitive {} (node {}) at {p}",
                v - i.first_vertex,
                i.mesh,
                i.primitive,
                i.node
            ),
            None => format!("vertex {v} at {p}"),
        }
    };
    let named: Vec<String> = extent.outliers.iter().take(3).map(|&v| name(v)).collect();
    let more = extent.outliers.len().saturating_sub(3);
    let message = format!(
        "{}{} lie{} far outside the rest of the scene (more than {}x the distance of 99% of the vertices \
         from its centre); kept as occluders, left out of the default ray offset and the BVH's frame",
        named.join("; "),
        if more > 0 { format!(" and {more} more") } else { String::new() },
        if extent.outliers.len() == 1 { "s" } else { "" },
        OUTLIER_FACTOR
    );
    scene.warn(message);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize) -> Vec<Vec3> {
        (0..n * n).map(|k| Vec3::new((k % n) as f32, 0.1 * (k as f32).sin(), (k / n) as f32)).collect()
    }

    #[test]
    fn an_ordinary_scene_keeps_its_bounding_box() {
        let p = grid(40);
        let e = Extent::of(&p).expect("extent");
        assert!(e.outliers.is_empty());
        assert_eq!(e.core, Bounds::of(&p).expect("bounds"));
        // A large ground plane of four vertices under a small dense object is not an outlier.
        let mut q: Vec<Vec3> = grid(40).iter().map(|v| *v * 0.01).collect();
        q.extend([Vec3::new(-100.0, 0.0, -100.0), Vec3::new(100.0, 0.0, -100.0), Vec3::new(100.0, 0.0, 100.0)]);
        assert!(Extent::of(&q).expect("extent").outliers.is_empty());
    }

    #[test]
    fn stray_vertices_are_found_and_left_out() {
        for stray in [3e11f32, -1e18, 1e33] {
            let mut p = grid(40);
            p[17] = Vec3::new(stray, 0.0, 0.0);
            p[900] = Vec3::new(0.0, stray, 1.0);
            let e = Extent::of(&p).expect("extent");
            assert_eq!(e.outliers, vec![17, 900], "{stray}");
            assert!(e.core.diagonal() < 60.0, "{stray}: core diagonal {}", e.core.diagonal());
        }
    }
}
