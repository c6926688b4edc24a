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
//! so an ordinary scene bakes in the frame of its bounding box.

use glam::{DVec3, Vec3};

/// How many times farther than the 99th-percentile vertex an outlier lies from the median. A
/// ground plane a thousand times larger than the detailed object on it is not flagged.
pub const OUTLIER_FACTOR: f64 = 1000.0;

/// The extent of a scene without its outliers.
#[derive(Clone, Debug, PartialEq)]
pub struct Extent {
    /// The minimum corner of the box of the vertices that are not outliers.
    pub min: Vec3,
    /// Its maximum corner.
    pub max: Vec3,
    /// The outliers' indices, ascending.
    pub outliers: Vec<u32>,
}

/// The bounding box of `points`.
fn bounds(points: impl Iterator<Item = Vec3>) -> Option<(Vec3, Vec3)> {
    points.fold(None, |b, p| Some(b.map_or((p, p), |(lo, hi): (Vec3, Vec3)| (lo.min(p), hi.max(p)))))
}

impl Extent {
    /// The length of the box's diagonal (computed in f64 where its square would overflow f32).
    pub fn diagonal(&self) -> f32 {
        let d = (self.max - self.min).length();
        if d.is_finite() { d } else { (self.max.as_dvec3() - self.min.as_dvec3()).length() as f32 }
    }

    /// The box's centre.
    pub fn center(&self) -> Vec3 {
        0.5 * (self.min + self.max)
    }

    /// The extent of `positions` (all finite), `None` when there are none.
    pub fn of(positions: &[Vec3]) -> Option<Extent> {
        let all = bounds(positions.iter().copied())?;
        if positions.len() < 100 {
            // Too few vertices for a percentile to mean anything.
            return Some(Extent { min: all.0, max: all.1, outliers: Vec::new() });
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
        // A scene whose vertices nearly all coincide (99 % on one point) has no scale to compare
        // with: every other vertex would be an outlier, and the extent a point that no camera can
        // frame. Its extent is its bounding box.
        if r99 == 0.0 {
            return Some(Extent { min: all.0, max: all.1, outliers: Vec::new() });
        }
        let threshold = OUTLIER_FACTOR * r99;
        let outliers: Vec<u32> = (0..positions.len() as u32).filter(|&i| dist[i as usize] > threshold).collect();
        if outliers.is_empty() {
            return Some(Extent { min: all.0, max: all.1, outliers });
        }
        let mut flag = vec![false; positions.len()];
        for &i in &outliers {
            flag[i as usize] = true;
        }
        let core = bounds(positions.iter().zip(&flag).filter(|(_, f)| !**f).map(|(p, _)| *p)).unwrap_or(all);
        Some(Extent { min: core.0, max: core.1, outliers })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize) -> Vec<Vec3> {
        (0..n * n).map(|k| Vec3::new((k % n) as f32, 0.1 * (k as f32).sin(), (k / n) as f32)).collect()
    }

    /// Nearly all vertices on one point (a mostly degenerate mesh): no scale, so no outliers, and
    /// the extent is the bounding box of all of them, which a camera can frame.
    #[test]
    fn vertices_nearly_all_on_one_point_keep_the_bounding_box() {
        let mut p = vec![Vec3::ZERO; 30_000];
        p.extend([Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.0, 1.0, 0.0), Vec3::new(0.0, 0.0, 2.0)]);
        let e = Extent::of(&p).expect("extent");
        assert!(e.outliers.is_empty(), "{:?}", &e.outliers);
        assert_eq!((e.min, e.max), (Vec3::ZERO, Vec3::new(1.0, 1.0, 2.0)));
    }

    /// The diagonal and centre of a box; and of a box 2·10¹⁹ wide on each axis, whose squared
    /// diagonal (1.2·10³⁹) overflows f32, the diagonal taken in f64.
    #[test]
    fn diagonal_and_centre() {
        let e = Extent { min: Vec3::new(-1.0, 0.0, 2.0), max: Vec3::new(2.0, 4.0, 2.0), outliers: Vec::new() };
        assert_eq!((e.diagonal(), e.center()), (5.0, Vec3::new(0.5, 2.0, 2.0)));
        let huge = Extent { min: Vec3::splat(-1e19), max: Vec3::splat(1e19), outliers: Vec::new() };
        let expected = (3.0f64.sqrt() * 2e19) as f32;
        assert!((huge.diagonal() - expected).abs() <= expected * 1e-6, "{}", huge.diagonal());
    }

    #[test]
    fn an_ordinary_scene_keeps_its_bounding_box() {
        let p = grid(40);
        let e = Extent::of(&p).expect("extent");
        assert!(e.outliers.is_empty());
        assert_eq!((e.min, e.max), bounds(p.iter().copied()).expect("bounds"));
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
            assert!((e.max - e.min).length() < 60.0, "{stray}: core diagonal {}", (e.max - e.min).length());
        }
    }
}
