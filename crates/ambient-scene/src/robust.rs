//! The warning that names a scene's stray vertices: those its robust extent
//! ([`ambient_core::extent::Extent`], the one extent type) leaves out.

pub use ambient_core::extent::OUTLIER_FACTOR;

use ambient_core::extent::Extent;

use crate::scene::Scene;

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

/// The bake's ray offsets and its BVH's frame are relative to the scene's extent, in `f32`: a part
/// that lies this many times its own size (or the rest's, whichever is larger) away from the rest
/// shrinks both below their precision. Measured on a scan beside a copy of itself (64 rays, mean
/// `V_c` 0.944 alone): 0.950 at a gap of 70 sizes (with a warning, [`FAR_PART_WARN`]), 0.971 at 700
/// with rays 5× slower, and every vertex 1.000 at 7000 with rays 40× slower. A part past this ratio
/// is refused, naming its node.
pub const FAR_PART_REFUSE: f64 = 300.0;

/// A part this many times its size away from the rest is baked, with a warning that its shading
/// loses precision ([`FAR_PART_REFUSE`]).
pub const FAR_PART_WARN: f64 = 30.0;

/// Instances that lie far apart from the rest of the scene, along one axis ([`far_parts`]).
#[derive(Clone, Debug, PartialEq)]
pub struct FarPart {
    /// The instance (index into [`Scene::instances`]) of the smaller side nearest the gap.
    pub instance: usize,
    /// Instances on the smaller side.
    pub instances: usize,
    /// The empty gap between the two sides, in scene units.
    pub gap: f64,
    /// The gap over the larger of the two sides' bounding-box diagonals.
    pub ratio: f64,
}

/// The widest empty gap between two groups of instances, over the larger group's size: found
/// along each axis by sorting the instances' boxes, so `O(n log n)` in the instances. `None` when
/// no gap is as wide as the two sides (an ordinary scene) or the scene has one instance.
pub fn far_parts(scene: &Scene) -> Option<FarPart> {
    let boxes: Vec<(usize, glam::DVec3, glam::DVec3, u32)> = scene
        .instances
        .iter()
        .enumerate()
        .filter(|(_, i)| i.vertex_count > 0)
        .map(|(k, i)| {
            let range = i.first_vertex as usize..(i.first_vertex + i.vertex_count) as usize;
            let (lo, hi) = scene.positions[range]
                .iter()
                .fold((glam::DVec3::splat(f64::INFINITY), glam::DVec3::splat(f64::NEG_INFINITY)), |(lo, hi), p| {
                    (lo.min(p.as_dvec3()), hi.max(p.as_dvec3()))
                });
            (k, lo, hi, i.vertex_count)
        })
        .collect();
    if boxes.len() < 2 {
        return None;
    }
    let mut best: Option<FarPart> = None;
    let mut order: Vec<usize> = (0..boxes.len()).collect();
    for axis in 0..3 {
        order.sort_by(|&a, &b| boxes[a].1[axis].total_cmp(&boxes[b].1[axis]));
        // Union boxes (and vertex counts) of the first k and of the last n − k.
        let union = |acc: &(glam::DVec3, glam::DVec3, u64), &i: &usize| {
            (acc.0.min(boxes[i].1), acc.1.max(boxes[i].2), acc.2 + u64::from(boxes[i].3))
        };
        let empty = (glam::DVec3::splat(f64::INFINITY), glam::DVec3::splat(f64::NEG_INFINITY), 0u64);
        let prefix: Vec<_> = order
            .iter()
            .scan(empty, |acc, i| {
                *acc = union(acc, i);
                Some(*acc)
            })
            .collect();
        let mut suffix: Vec<_> = order
            .iter()
            .rev()
            .scan(empty, |acc, i| {
                *acc = union(acc, i);
                Some(*acc)
            })
            .collect();
        suffix.reverse();
        for k in 1..order.len() {
            let (left, right) = (prefix[k - 1], suffix[k]);
            let gap = right.0[axis] - left.1[axis];
            let size = (left.1 - left.0).length().max((right.1 - right.0).length());
            if !(gap > 0.0 && size > 0.0) {
                continue;
            }
            let ratio = gap / size;
            if ratio > 1.0 && best.as_ref().is_none_or(|b| ratio > b.ratio) {
                // The smaller side (fewer vertices) is the part named; its instance nearest the gap.
                let (instance, instances) =
                    if left.2 < right.2 { (boxes[order[k - 1]].0, k) } else { (boxes[order[k]].0, order.len() - k) };
                best = Some(FarPart { instance, instances, gap, ratio });
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use super::*;

    fn scene_of(boxes: &[(Vec3, f32)]) -> Scene {
        let mut s = Scene::default();
        for (k, &(c, half)) in boxes.iter().enumerate() {
            let m = crate::shapes::cuboid(c, Vec3::splat(half));
            s.push_instance((k, 0, 0), m.positions, None, None, m.triangles, [1.0; 4]);
        }
        s
    }

    /// Two unit cubes side by side and a third 1000 away: the gap is measured from the nearer
    /// cubes' face, over the larger side's diagonal, and the part named is the lone cube. An
    /// ordinary layout (a floor with objects on it, objects a few sizes apart) has no far part.
    #[test]
    fn a_part_far_from_the_rest_is_found_on_the_smaller_side() {
        let far = far_parts(&scene_of(&[(Vec3::ZERO, 0.5), (Vec3::X * 2.0, 0.5), (Vec3::X * 1000.0, 0.5)])).unwrap();
        let rest_diagonal = 11f64.sqrt(); // 3 × 1 × 1
        assert_eq!((far.instance, far.instances), (2, 1));
        assert!((far.gap - 997.0).abs() < 1e-9, "{far:?}");
        assert!((far.ratio - 997.0 / rest_diagonal).abs() < 1e-9 * far.ratio, "{far:?}");
        let ordinary =
            scene_of(&[(Vec3::new(0.0, -0.05, 0.0), 5.0), (Vec3::new(1.0, 5.5, 0.0), 0.5), (Vec3::X * 9.0, 1.0)]);
        assert!(far_parts(&ordinary).is_none_or(|f| f.ratio < FAR_PART_WARN), "{:?}", far_parts(&ordinary));
    }
}
