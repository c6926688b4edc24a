//! Pre-bake subdivision to a maximum edge length.
//!
//! A per-vertex bake can only resolve what the vertices sample: a ground plane of two triangles shows no
//! contact shadow. Each pass splits every edge longer than the limit at its midpoint (one decision per
//! edge, shared by both triangles that use it, so the mesh stays crack-free) and re-triangulates each
//! triangle by the pattern of its split edges (1 → 2, 2 → 3, 3 → 4 triangles). New vertices interpolate
//! position, normal and colour, and are appended after the instance's original vertices in the order the
//! passes create them, so the result is deterministic.

use std::collections::HashMap;

use glam::Vec3;

use crate::scene::{PrimitiveInstance, Scene};

/// Most vertices a subdivided scene may have.
pub const MAX_VERTICES: usize = 1 << 25;

/// Why a scene could not be subdivided.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SubdivideError {
    /// The edge limit is not a positive finite length.
    #[error("max edge must be a positive finite length, not {0}")]
    MaxEdge(f32),
    /// The result would pass [`MAX_VERTICES`].
    #[error("subdividing to edges of {0} would create more than {MAX_VERTICES} vertices; choose a longer max edge")]
    TooManyVertices(f32),
    /// The estimated result passes the memory budget.
    #[error(transparent)]
    Budget(#[from] ambient_core::budget::BudgetError),
    /// Splitting stopped with an edge still too long (degenerate input).
    #[error("subdivision did not converge (triangle {0:?})")]
    NoConvergence([u32; 3]),
}

/// Subdivides every instance of `scene` until no triangle edge is longer than `max_edge`.
pub fn subdivide(scene: &Scene, max_edge: f32) -> Result<Scene, SubdivideError> {
    if !(max_edge.is_finite() && max_edge > 0.0) {
        return Err(SubdivideError::MaxEdge(max_edge));
    }
    // Each final triangle has at most the area of an equilateral one with edge `max_edge`, and a mesh
    // has about half as many vertices as triangles: refuse before allocating what cannot fit.
    let area: f64 = scene
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| scene.positions[i as usize].as_dvec3());
            0.5 * (b - a).cross(c - a).length()
        })
        .sum();
    let max_edge64 = f64::from(max_edge);
    let estimate = area / (0.433 * max_edge64 * max_edge64) / 2.0;
    if estimate > MAX_VERTICES as f64 {
        return Err(SubdivideError::TooManyVertices(max_edge));
    }
    // The area bound counts too few: measured on a subdivided heightfield, the result has 2.3x as
    // many vertices, and through the bake each took 675 bytes (its arrays, two triangles' indices
    // and BVH share); 2.5x and 700 bytes are the estimate.
    let vertices = estimate * 2.5;
    let what = format!("subdividing to edges of {max_edge} (about {} vertices)", vertices as u64);
    ambient_core::budget::check(&what, (vertices * 700.0) as u64)?;
    let mut out = scene.without_geometry();
    for inst in &scene.instances {
        let mut m = InstanceMesh::take(scene, inst);
        let limit2 = max_edge * max_edge;
        for _pass in 0..64 {
            // The long edges, in the order the triangles name them (deterministic numbering).
            let mut seen = std::collections::HashSet::new();
            let mut order = Vec::new();
            for t in &m.triangles {
                for e in 0..3 {
                    let (a, b) = (t[e], t[(e + 1) % 3]);
                    let key = (a.min(b), a.max(b));
                    if m.positions[a as usize].distance_squared(m.positions[b as usize]) > limit2 && seen.insert(key) {
                        order.push(key);
                    }
                }
            }
            if order.is_empty() {
                break;
            }
            if out.positions.len() + m.positions.len() + order.len() > MAX_VERTICES {
                return Err(SubdivideError::TooManyVertices(max_edge));
            }
            m.split_edges(&order);
        }
        if let Some(t) = m.triangles.iter().find(|t| edge_max2(&m.positions, t) > limit2 * 1.0001) {
            return Err(SubdivideError::NoConvergence(*t));
        }
        m.put(&mut out, inst);
    }
    // Nothing split (a file written with its refined mesh, subdivided again to the same limit):
    // the scene as it was, with the bake the file stores.
    if out.vertex_count() == scene.vertex_count() {
        return Ok(scene.clone());
    }
    Ok(out)
}

/// One primitive instance's vertices and triangles (indices local to it), taken out of a scene to be
/// refined and put back: what subdivision and `ambient_bake::refine` share.
pub struct InstanceMesh {
    /// Positions.
    pub positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    colors: Vec<[f32; 4]>,
    uvs: Vec<[f32; 4]>,
    /// Triangles, local indices.
    pub triangles: Vec<[u32; 3]>,
    /// The ends of each added vertex's edge ([`PrimitiveInstance::midpoints`]).
    midpoints: Vec<[u32; 2]>,
}

impl InstanceMesh {
    /// A copy of `inst`'s part of `scene`.
    pub fn take(scene: &Scene, inst: &PrimitiveInstance) -> Self {
        let v0 = inst.first_vertex as usize;
        let range = v0..v0 + inst.vertex_count as usize;
        let t0 = inst.first_triangle as usize;
        InstanceMesh {
            positions: scene.positions[range.clone()].to_vec(),
            normals: scene.normals[range.clone()].to_vec(),
            colors: scene.colors[range.clone()].to_vec(),
            uvs: scene.uvs[range].to_vec(),
            triangles: scene.triangles[t0..t0 + inst.triangle_count as usize]
                .iter()
                .map(|t| t.map(|i| i - inst.first_vertex))
                .collect(),
            midpoints: inst.midpoints.clone(),
        }
    }

    /// Adds the midpoint of each edge `(a, b)` of `edges` (smaller index first, each once) —
    /// numbered in that order after the existing vertices, every attribute interpolated — and
    /// re-cuts the triangles around them, keeping the winding: no T-junction is left.
    pub fn split_edges(&mut self, edges: &[(u32, u32)]) {
        let mut mids: HashMap<(u32, u32), u32> = HashMap::with_capacity(edges.len());
        for &(a, b) in edges {
            mids.insert((a, b), self.positions.len() as u32);
            self.midpoints.push([a, b]);
            let (a, b) = (a as usize, b as usize);
            self.positions.push(0.5 * (self.positions[a] + self.positions[b]));
            let n = (self.normals[a] + self.normals[b]).try_normalize().unwrap_or(self.normals[a]);
            self.normals.push(n);
            let (ca, cb) = (self.colors[a], self.colors[b]);
            self.colors.push(std::array::from_fn(|k| 0.5 * (ca[k] + cb[k])));
            let (ua, ub) = (self.uvs[a], self.uvs[b]);
            self.uvs.push(std::array::from_fn(|k| 0.5 * (ua[k] + ub[k])));
        }
        let mid = |a: u32, b: u32| mids.get(&(a.min(b), a.max(b))).copied();
        let mut next = Vec::with_capacity(self.triangles.len() + 3 * edges.len());
        for &t in &self.triangles {
            split(t, |e| mid(t[e], t[(e + 1) % 3]), &mut next);
        }
        self.triangles = next;
    }

    /// Appends this mesh to `out` as `inst` (its ids, transform, material and source vertex count).
    pub fn put(self, out: &mut Scene, inst: &PrimitiveInstance) {
        let ids = (inst.node, inst.mesh, inst.primitive);
        let mut m = self;
        let midpoints = std::mem::take(&mut m.midpoints);
        out.push_instance_uv(
            ids,
            m.positions,
            Some(m.normals),
            Some(m.colors),
            Some(m.uvs),
            m.triangles,
            inst.base_color,
        );
        if let Some(last) = out.instances.last_mut() {
            last.source_vertex_count = inst.source_vertex_count;
            last.world = inst.world;
            last.material = inst.material;
            last.midpoints = midpoints;
        }
    }
}

fn edge_max2(pos: &[Vec3], t: &[u32; 3]) -> f32 {
    let [a, b, c] = t.map(|i| pos[i as usize]);
    a.distance_squared(b).max(b.distance_squared(c)).max(c.distance_squared(a))
}

/// Re-triangulates `t = [a, b, c]` given the midpoints of its edges (edge `e` runs from corner `e` to
/// corner `e + 1`), keeping the winding.
pub(crate) fn split(t: [u32; 3], mid: impl Fn(usize) -> Option<u32>, out: &mut Vec<[u32; 3]>) {
    let m = [mid(0), mid(1), mid(2)];
    match m {
        [None, None, None] => out.push(t),
        [Some(ab), Some(bc), Some(ca)] => {
            let [a, b, c] = t;
            out.extend([[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
        }
        _ => {
            // Rotate so that the pattern starts at edge 0: one split edge (0) or two (0 and 1).
            let r = (0..3)
                .find(|&r| {
                    let count = m.iter().filter(|x| x.is_some()).count();
                    m[r].is_some() && (count == 1 || m[(r + 1) % 3].is_some())
                })
                .unwrap_or(0);
            let [a, b, c] = [t[r], t[(r + 1) % 3], t[(r + 2) % 3]];
            let (m0, m1) = (m[r], m[(r + 1) % 3]);
            match (m0, m1) {
                (Some(ab), None) => out.extend([[a, ab, c], [ab, b, c]]),
                (Some(ab), Some(bc)) => out.extend([[ab, b, bc], [a, ab, bc], [a, bc, c]]),
                _ => out.push(t),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad() -> Scene {
        let mut s = Scene::default();
        let p = vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 0.0, -1.0), Vec3::new(0.0, 0.0, -1.0)];
        s.push_instance((0, 0, 0), p, None, None, vec![[0, 1, 2], [0, 2, 3]], [1.0; 4]);
        s
    }

    fn area(s: &Scene) -> f32 {
        s.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| s.positions[i as usize]);
                0.5 * (b - a).cross(c - a).length()
            })
            .sum()
    }

    #[test]
    fn subdivision_keeps_area_winding_and_original_vertices_and_is_conforming() {
        let s = quad();
        let d = subdivide(&s, 0.1).unwrap();
        assert!(d.validate().is_ok());
        assert_eq!(&d.positions[..4], &s.positions[..]);
        assert_eq!(d.instances[0].source_vertex_count, 4);
        // Each added vertex is the midpoint of the two earlier vertices it records.
        let inst = &d.instances[0];
        assert_eq!(inst.midpoints.len() as u32, inst.vertex_count - 4);
        for (k, [a, b]) in inst.midpoints.iter().enumerate() {
            assert!(*a < 4 + k as u32 && *b < 4 + k as u32);
            let mid = 0.5 * (d.positions[*a as usize] + d.positions[*b as usize]);
            assert_eq!(d.positions[4 + k], mid);
        }
        assert!((area(&d) - 1.0).abs() < 1e-5);
        for t in &d.triangles {
            assert!(edge_max2(&d.positions, t) <= 0.01 * 1.0001);
            let [a, b, c] = t.map(|i| d.positions[i as usize]);
            assert!((b - a).cross(c - a).y > 0.0, "winding flipped");
        }
        // Conforming (no T-junctions): every interior edge is shared by exactly two triangles,
        // boundary edges by one, and the boundary is the square's perimeter.
        let mut edges: HashMap<(u32, u32), u32> = HashMap::new();
        for t in &d.triangles {
            for e in 0..3 {
                let (a, b) = (t[e], t[(e + 1) % 3]);
                *edges.entry((a.min(b), a.max(b))).or_default() += 1;
            }
        }
        let boundary: f32 = edges
            .iter()
            .filter(|(_, c)| **c == 1)
            .map(|((a, b), _)| d.positions[*a as usize].distance(d.positions[*b as usize]))
            .sum();
        assert!(edges.values().all(|&c| c <= 2));
        assert!((boundary - 4.0).abs() < 1e-4, "boundary length {boundary}");
        assert_eq!(subdivide(&s, 0.1).unwrap(), d, "deterministic");
    }

    #[test]
    fn a_long_limit_changes_nothing_and_bad_limits_are_refused() {
        let mut s = quad();
        s.stored_bake = Some(crate::scene::StoredBake { vertices: vec![Default::default(); 4], settings: None });
        assert_eq!(subdivide(&s, 10.0).unwrap(), s, "the scene, its stored bake kept");
        assert!(subdivide(&s, 0.0).is_err());
        assert!(subdivide(&s, f32::NAN).is_err());
        assert!(subdivide(&s, 1e-4).is_err(), "would exceed the vertex cap");
    }
}
