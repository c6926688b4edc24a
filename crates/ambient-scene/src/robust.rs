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
