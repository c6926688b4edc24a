//! The world-space scene the bake and the renderer consume: glTF flattened to triangles.
//!
//! Every mesh primitive instance (a node that references a mesh, times each of the mesh's primitives)
//! owns a contiguous range of vertices, in glTF accessor order, followed by any vertices that
//! pre-bake subdivision added. Triangles index the scene-wide vertex arrays.

use ambient_core::surface::{AlphaMode, Image, SurfaceMaterial};
use glam::{DVec3, Vec3};

/// One mesh primitive placed in the world by one node.
#[derive(Clone, Debug, PartialEq)]
pub struct PrimitiveInstance {
    /// Index of the glTF node that places the mesh.
    pub node: usize,
    /// Index of the glTF mesh.
    pub mesh: usize,
    /// Index of the primitive inside the mesh.
    pub primitive: usize,
    /// First vertex of this instance in [`Scene::positions`].
    pub first_vertex: u32,
    /// Number of vertices of this instance, including those added by subdivision.
    pub vertex_count: u32,
    /// Number of vertices the glTF accessor holds (the first ones of the range).
    pub source_vertex_count: u32,
    /// First triangle of this instance in [`Scene::triangles`].
    pub first_triangle: u32,
    /// Number of triangles of this instance.
    pub triangle_count: u32,
    /// The material's linear base-colour factor (RGBA), white when the primitive has no material.
    pub base_color: [f32; 4],
    /// The node's world transform (mesh space → world), column-major; identity for generated meshes.
    pub world: [f32; 16],
    /// Index into [`Scene::materials`]; `None`: the glTF default material (white, opaque, single-sided).
    pub material: Option<u32>,
    /// Of each vertex past the source's ([`PrimitiveInstance::source_vertex_count`]), in order, the
    /// two vertices (indices in this instance) it is the midpoint of: what lets a writer
    /// interpolate attributes the scene does not hold (tangents, morph targets) for it.
    pub midpoints: Vec<[u32; 2]>,
}

/// A scene flattened to world space.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Scene {
    /// Where the scene came from (a file path or a name), for messages.
    pub source: String,
    /// World-space vertex positions.
    pub positions: Vec<Vec3>,
    /// World-space unit vertex normals.
    pub normals: Vec<Vec3>,
    /// Linear RGBA vertex colours: `COLOR_0` (white when absent); the base-colour factor is kept per instance.
    pub colors: Vec<[f32; 4]>,
    /// `(TEXCOORD_0, TEXCOORD_1)` per vertex, zero where a primitive has none.
    pub uvs: Vec<[f32; 4]>,
    /// Triangles as indices into the vertex arrays, counter-clockwise seen from the front.
    pub triangles: Vec<[u32; 3]>,
    /// The materials the instances use ([`PrimitiveInstance::material`]).
    pub materials: Vec<SurfaceMaterial>,
    /// The decoded base-colour images the materials' textures index.
    pub images: Vec<Image>,
    /// The primitive instances, in the order the scene's node hierarchy visits them.
    pub instances: Vec<PrimitiveInstance>,
    /// Problems that were safe to skip (each also logged as a warning).
    pub warnings: Vec<String>,
    /// The bake the file itself carries (written by `ambient bake --gltf-out`), one per vertex.
    pub stored_bake: Option<StoredBake>,
    /// The view the file asks to be shown from (`asset.extras.ambient_view`: `eye`, `target`, `up`),
    /// the default camera where no `--eye` / `--target` is given; the field of view stays `--fov`'s.
    pub view: Option<ambient_core::camera::Camera>,
}

/// A bake read back from a file's `_AMBIENT_*` attributes.
#[derive(Clone, Debug, PartialEq)]
pub struct StoredBake {
    /// Per vertex, in scene order; bent normals in world space.
    pub vertices: Vec<ambient_core::baked::BakedVertex>,
    /// The settings it was made with (`asset.extras.ambient_bake`), when recorded.
    pub settings: Option<crate::stored::RecordedSettings>,
}

/// An axis-aligned bounding box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    /// Minimum corner.
    pub min: Vec3,
    /// Maximum corner.
    pub max: Vec3,
}

impl Bounds {
    /// The bounds of `points`, `None` when there are none.
    pub fn of(points: &[Vec3]) -> Option<Bounds> {
        let first = *points.first()?;
        let (min, max) = points.iter().fold((first, first), |(lo, hi), &p| (lo.min(p), hi.max(p)));
        Some(Bounds { min, max })
    }

    /// The length of the diagonal (computed in f64 where its square would overflow f32).
    pub fn diagonal(&self) -> f32 {
        let d = (self.max - self.min).length();
        if d.is_finite() { d } else { (self.max.as_dvec3() - self.min.as_dvec3()).length() as f32 }
    }

    /// The centre.
    pub fn center(&self) -> Vec3 {
        0.5 * (self.min + self.max)
    }
}

/// An invariant of [`Scene`] that does not hold.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SceneInvariant {
    /// The per-vertex arrays differ in length.
    #[error("{positions} positions but {normals} normals and {colors} colours")]
    Lengths {
        /// Positions.
        positions: usize,
        /// Normals.
        normals: usize,
        /// Colours.
        colors: usize,
    },
    /// Nothing to bake or draw.
    #[error("the scene contains no triangles")]
    NoTriangles,
    /// A triangle refers to a vertex that does not exist.
    #[error("triangle {triangle:?} indexes past the {vertices} vertices")]
    IndexPastEnd {
        /// The triangle's indices.
        triangle: [u32; 3],
        /// The vertex count.
        vertices: usize,
    },
    /// A position is NaN or infinite.
    #[error("vertex {vertex} has a non-finite position {position}")]
    NonFinitePosition {
        /// The vertex.
        vertex: usize,
        /// Its position.
        position: Vec3,
    },
    /// The texture coordinates do not have one entry per vertex.
    #[error("{uvs} texture coordinates for {positions} vertices")]
    UvLength {
        /// Positions.
        positions: usize,
        /// Texture coordinates.
        uvs: usize,
    },
    /// An instance names a material, or a material an image, that does not exist.
    #[error("instance {instance} refers to a material or image that does not exist")]
    MaterialIndex {
        /// The instance.
        instance: usize,
    },
    /// A normal is not of unit length.
    #[error("vertex {vertex} has a non-unit normal {normal}")]
    NonUnitNormal {
        /// The vertex.
        vertex: usize,
        /// Its normal.
        normal: Vec3,
    },
}

impl Scene {
    /// Per-vertex albedo for rendering with colours: `COLOR_0` × the instance's base-colour factor.
    pub fn albedo(&self) -> Vec<[f32; 4]> {
        let mut out = self.colors.clone();
        for inst in &self.instances {
            let range = inst.first_vertex as usize..(inst.first_vertex + inst.vertex_count) as usize;
            for c in out.get_mut(range).into_iter().flatten() {
                for (v, f) in c.iter_mut().zip(inst.base_color) {
                    *v *= f;
                }
            }
        }
        out
    }

    /// The material of `instance` (the glTF default material where it has none). Borrowed: the alpha
    /// test and the ground truth look it up for every hit.
    pub fn material_of(&self, instance: &PrimitiveInstance) -> &SurfaceMaterial {
        static DEFAULT: std::sync::LazyLock<SurfaceMaterial> = std::sync::LazyLock::new(SurfaceMaterial::default);
        instance.material.and_then(|m| self.materials.get(m as usize)).unwrap_or(&DEFAULT)
    }

    /// Whether the scene has anything that colours it: a material, a texture or a vertex colour not
    /// white. `--albedo material` is the default then; a scene without any renders white either way.
    pub fn has_albedo(&self) -> bool {
        !self.materials.is_empty() || self.colors.iter().any(|c| *c != [1.0; 4])
    }

    /// Whether any material cuts texels away (`MASK`) with a texture whose alpha can do so.
    pub fn has_masks(&self) -> bool {
        self.instances.iter().any(|i| {
            let m = self.material_of(i);
            m.alpha_mode == AlphaMode::Mask && (m.texture.is_some() || m.base_color[3] < m.alpha_cutoff)
        })
    }

    /// Which triangles a rasteriser must draw: all but the repeats of an earlier triangle with
    /// the same corners (in the same order) and the same material, opaque or alpha-tested with the
    /// same texture coordinates at its corners. A repeat lies at exactly the depth of its first
    /// copy, which is drawn before it and wins the depth test, so leaving it out changes no pixel;
    /// drawn, 10⁵ copies of one triangle took a render 20 s. Blended triangles are all drawn.
    pub fn drawn_triangles(&self) -> Vec<bool> {
        let instance_of = self.triangle_instances();
        // The material, then per corner its position and (alpha-tested only) texture coordinates.
        let content = |t: usize| -> Option<[u32; 22]> {
            let inst = &self.instances[instance_of[t] as usize];
            let material = self.material_of(inst);
            if material.alpha_mode == AlphaMode::Blend {
                return None;
            }
            let mut words = [0u32; 22];
            words[0] = inst.material.unwrap_or(u32::MAX);
            for (k, &v) in self.triangles[t].iter().enumerate() {
                let corner = &mut words[1 + 7 * k..8 + 7 * k];
                corner[..3].copy_from_slice(&self.positions[v as usize].to_array().map(f32::to_bits));
                if material.alpha_mode == AlphaMode::Mask {
                    corner[3..].copy_from_slice(&self.uvs[v as usize].map(f32::to_bits));
                }
            }
            Some(words)
        };
        ambient_core::repeats::first_copies(self.triangles.len(), content)
    }

    /// The instance each triangle belongs to.
    pub fn triangle_instances(&self) -> Vec<u32> {
        let mut out = vec![0u32; self.triangles.len()];
        for (i, inst) in self.instances.iter().enumerate() {
            let r = inst.first_triangle as usize..(inst.first_triangle + inst.triangle_count) as usize;
            if let Some(s) = out.get_mut(r) {
                s.fill(i as u32);
            }
        }
        out
    }

    /// The linear RGBA albedo of `instance`'s surface at barycentric `(b1, b2)` of triangle `tri`:
    /// `baseColorFactor × COLOR_0 × baseColorTexture`, the texture sampled on the CPU
    /// ([`ambient_core::surface::Image::sample`]: bilinear, level 0, the sampler's wrap modes).
    pub fn albedo_at(&self, instance: &PrimitiveInstance, tri: usize, b1: f32, b2: f32) -> [f32; 4] {
        let t = self.triangles[tri].map(|i| i as usize);
        let b0 = 1.0 - b1 - b2;
        let lerp4 = |a: [f32; 4], b: [f32; 4], c: [f32; 4]| std::array::from_fn(|k| b0 * a[k] + b1 * b[k] + b2 * c[k]);
        let color: [f32; 4] = lerp4(self.colors[t[0]], self.colors[t[1]], self.colors[t[2]]);
        let m = self.material_of(instance);
        let mut out: [f32; 4] = std::array::from_fn(|k| color[k] * m.base_color[k]);
        if let Some(tex) = m.texture
            && let Some(img) = self.images.get(tex.image as usize)
        {
            let uv = tex.uv(lerp4(self.uvs[t[0]], self.uvs[t[1]], self.uvs[t[2]]));
            let s = img.sample(&tex.sampler, uv);
            for k in 0..4 {
                out[k] *= s[k];
            }
        }
        out
    }

    /// This scene's source, warnings, materials, images and view, without geometry: what
    /// subdivision and refinement fill with the scene's instances, split.
    pub fn without_geometry(&self) -> Scene {
        Scene {
            source: self.source.clone(),
            warnings: self.warnings.clone(),
            materials: self.materials.clone(),
            images: self.images.clone(),
            view: self.view,
            ..Scene::default()
        }
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// The bounds of all vertices, `None` for an empty scene.
    pub fn bounds(&self) -> Option<Bounds> {
        Bounds::of(&self.positions)
    }

    /// Records a problem that was skipped safely.
    pub(crate) fn warn(&mut self, message: String) {
        log::warn!("{}: {message}", self.source);
        self.warnings.push(message);
    }

    /// Checks the invariants every consumer relies on; the loaders and generators call it.
    pub fn validate(&self) -> Result<(), SceneInvariant> {
        let n = self.positions.len();
        if self.normals.len() != n || self.colors.len() != n {
            return Err(SceneInvariant::Lengths {
                positions: n,
                normals: self.normals.len(),
                colors: self.colors.len(),
            });
        }
        if self.uvs.len() != n {
            return Err(SceneInvariant::UvLength { positions: n, uvs: self.uvs.len() });
        }
        for (i, inst) in self.instances.iter().enumerate() {
            let bad = match inst.material {
                None => false,
                Some(m) => self
                    .materials
                    .get(m as usize)
                    .is_none_or(|m| m.texture.is_some_and(|t| t.image as usize >= self.images.len())),
            };
            if bad {
                return Err(SceneInvariant::MaterialIndex { instance: i });
            }
        }
        if self.triangles.is_empty() {
            return Err(SceneInvariant::NoTriangles);
        }
        if let Some(t) = self.triangles.iter().find(|t| t.iter().any(|&i| i as usize >= n)) {
            return Err(SceneInvariant::IndexPastEnd { triangle: *t, vertices: n });
        }
        if let Some(i) = self.positions.iter().position(|p| !p.is_finite()) {
            return Err(SceneInvariant::NonFinitePosition { vertex: i, position: self.positions[i] });
        }
        if let Some(i) = self.normals.iter().position(|v| !v.is_finite() || (v.length() - 1.0).abs() > 1e-3) {
            return Err(SceneInvariant::NonUnitNormal { vertex: i, normal: self.normals[i] });
        }
        Ok(())
    }

    /// Appends an instance whose vertices and triangles (indices local to the instance) are given;
    /// normals that are missing or degenerate are generated from the triangles (area-weighted).
    pub fn push_instance(
        &mut self,
        ids: (usize, usize, usize),
        positions: Vec<Vec3>,
        normals: Option<Vec<Vec3>>,
        colors: Option<Vec<[f32; 4]>>,
        triangles: Vec<[u32; 3]>,
        base_color: [f32; 4],
    ) {
        self.push_instance_uv(ids, positions, normals, colors, None, triangles, base_color);
    }

    /// [`Scene::push_instance`] with texture coordinates (`(TEXCOORD_0, TEXCOORD_1)` per vertex).
    #[allow(clippy::too_many_arguments)]
    pub fn push_instance_uv(
        &mut self,
        ids: (usize, usize, usize),
        positions: Vec<Vec3>,
        normals: Option<Vec<Vec3>>,
        colors: Option<Vec<[f32; 4]>>,
        uvs: Option<Vec<[f32; 4]>>,
        triangles: Vec<[u32; 3]>,
        base_color: [f32; 4],
    ) {
        let first_vertex = self.positions.len() as u32;
        let count = positions.len();
        let generated = vertex_normals(&positions, &triangles);
        let normals = match normals {
            Some(given) => {
                let mut bad = 0usize;
                let fixed: Vec<Vec3> = given
                    .iter()
                    .zip(&generated)
                    .map(|(n, g)| match n.try_normalize() {
                        Some(n) => n,
                        None => {
                            bad += 1;
                            *g
                        }
                    })
                    .collect();
                if bad > 0 {
                    self.warn(format!(
                        "mesh {} primitive {}: {bad} zero or non-finite normals replaced by generated ones",
                        ids.1, ids.2
                    ));
                }
                fixed
            }
            None => generated,
        };
        self.positions.extend(positions);
        self.normals.extend(normals);
        self.colors.extend(colors.unwrap_or_else(|| vec![[1.0; 4]; count]));
        self.uvs.extend(uvs.unwrap_or_else(|| vec![[0.0; 4]; count]));
        let first_triangle = self.triangles.len() as u32;
        let triangle_count = triangles.len() as u32;
        self.triangles.extend(triangles.into_iter().map(|t| t.map(|i| i + first_vertex)));
        self.instances.push(PrimitiveInstance {
            node: ids.0,
            mesh: ids.1,
            primitive: ids.2,
            first_vertex,
            vertex_count: count as u32,
            source_vertex_count: count as u32,
            first_triangle,
            triangle_count,
            base_color,
            world: glam::Mat4::IDENTITY.to_cols_array(),
            material: None,
            midpoints: Vec::new(),
        });
    }
}

/// Barycentric weights of `p` (assumed in the plane of the triangle) by sub-triangle areas.
pub fn barycentric(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> (f64, f64, f64) {
    let (e0, e1, e2) = (b - a, c - a, p - a);
    let (d00, d01, d11) = (e0.dot(e0), e0.dot(e1), e1.dot(e1));
    let (d20, d21) = (e2.dot(e0), e2.dot(e1));
    let denom = d00 * d11 - d01 * d01;
    if denom.abs() < f64::MIN_POSITIVE {
        return (1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0);
    }
    let v = ((d11 * d20 - d01 * d21) / denom).clamp(0.0, 1.0);
    let w = ((d00 * d21 - d01 * d20) / denom).clamp(0.0, 1.0 - v);
    (1.0 - v - w, v, w)
}

/// Area-weighted vertex normals of an indexed triangle list; a vertex that no triangle with area uses gets +Y.
///
/// For a non-indexed primitive (every triangle has its own vertices) this is exactly the flat normal the
/// glTF specification asks for when normals are missing; for indexed geometry it keeps the vertices (and so
/// the per-vertex bake) in accessor order instead of splitting them.
///
/// Summed in f32; where that overflows (coordinates beyond ~1e19, whose cross products pass f32's
/// range) the whole list is summed again in f64, so that a scene scaled by 1e20 gets the normals it
/// has at scale 1.
pub fn vertex_normals(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<Vec3> {
    let mut sums = vec![Vec3::ZERO; positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        // |cross| is twice the area: the sum is area-weighted.
        let n = (b - a).cross(c - a);
        for &i in t {
            sums[i as usize] += n;
        }
    }
    if sums.iter().all(|n| n.is_finite()) {
        // A finite sum can still square past f32's range: then normalise it scaled down first.
        let unit = |n: Vec3| n.try_normalize().or_else(|| (n / n.abs().max_element()).try_normalize());
        return sums.into_iter().map(|n| unit(n).unwrap_or(Vec3::Y)).collect();
    }
    let mut sums = vec![glam::DVec3::ZERO; positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| positions[i as usize].as_dvec3());
        let n = (b - a).cross(c - a);
        for &i in t {
            sums[i as usize] += n;
        }
    }
    sums.into_iter().map(|n| n.try_normalize().map_or(Vec3::Y, |n| n.as_vec3())).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Huge coordinates get the normals of scale 1.
    #[test]
    fn generated_normals_do_not_depend_on_scale() {
        let p: Vec<Vec3> =
            (0..16).map(|k| Vec3::new((k % 4) as f32, ((k * 7) % 5) as f32 * 0.3, (k / 4) as f32)).collect();
        let t: Vec<[u32; 3]> = (0..3)
            .flat_map(|j| (0..3).map(move |i| j * 4 + i))
            .flat_map(|a| [[a, a + 4, a + 1], [a + 1, a + 4, a + 5]])
            .collect();
        let unit = vertex_normals(&p, &t);
        // 1e18: the cross products are finite but their squares are not; 1e20: the products overflow.
        for scale in [1e18f32, 1e20] {
            let big: Vec<Vec3> = p.iter().map(|v| *v * scale).collect();
            for (a, b) in unit.iter().zip(vertex_normals(&big, &t)) {
                assert!((*a - b).length() < 1e-5, "scale {scale}: {a} vs {b}");
            }
        }
    }

    #[test]
    fn barycentric_recovers_weights() {
        let (a, b, c) = (DVec3::new(0.0, 0.0, 0.0), DVec3::new(2.0, 0.0, 1.0), DVec3::new(0.5, 3.0, 0.0));
        let p = a * 0.2 + b * 0.5 + c * 0.3;
        let (w0, w1, w2) = barycentric(p, a, b, c);
        assert!((w0 - 0.2).abs() < 1e-12 && (w1 - 0.5).abs() < 1e-12 && (w2 - 0.3).abs() < 1e-12);
    }

    #[test]
    fn generated_normals_of_a_ccw_triangle_face_the_viewer() {
        let p = vec![Vec3::ZERO, Vec3::X, Vec3::Y];
        let n = vertex_normals(&p, &[[0, 1, 2]]);
        assert!(n.iter().all(|n| (*n - Vec3::Z).length() < 1e-6));
    }

    #[test]
    fn validate_rejects_out_of_range_and_nan() {
        let mut s = Scene::default();
        s.push_instance((0, 0, 0), vec![Vec3::ZERO, Vec3::X, Vec3::Y], None, None, vec![[0, 1, 2]], [1.0; 4]);
        assert!(s.validate().is_ok());
        let mut bad = s.clone();
        bad.triangles[0][2] = 3;
        assert!(bad.validate().is_err());
        let mut bad = s.clone();
        bad.positions[1].x = f32::NAN;
        assert!(bad.validate().is_err());
    }

    /// Repeats are left out of drawing (by index and by copied corners), but not a copy with the
    /// other winding, a blended one, or an alpha-tested one whose texture coordinates differ.
    #[test]
    fn drawn_triangles_leave_out_only_repeats_that_cannot_show() {
        let corners = vec![Vec3::ZERO, Vec3::X, Vec3::Y];
        let uv = |u: f32| Some(vec![[u, 0.0, 0.0, 0.0]; 3]);
        let mut s = Scene::default();
        s.push_instance((0, 0, 0), corners.clone(), None, None, vec![[0, 1, 2], [0, 1, 2], [0, 2, 1]], [1.0; 4]);
        s.push_instance((1, 0, 0), corners.clone(), None, None, vec![[0, 1, 2]], [1.0; 4]);
        for (mode, u) in [
            (AlphaMode::Blend, 0.0),
            (AlphaMode::Blend, 0.0),
            (AlphaMode::Mask, 0.0),
            (AlphaMode::Mask, 0.5),
            (AlphaMode::Mask, 0.0),
        ] {
            let m = s.materials.iter().position(|m| m.alpha_mode == mode).unwrap_or_else(|| {
                s.materials.push(SurfaceMaterial { alpha_mode: mode, ..SurfaceMaterial::default() });
                s.materials.len() - 1
            });
            s.push_instance_uv((2, 0, 0), corners.clone(), None, None, uv(u), vec![[0, 1, 2]], [1.0; 4]);
            s.instances.last_mut().unwrap().material = Some(m as u32);
        }
        assert_eq!(s.drawn_triangles(), [true, false, true, false, true, true, true, true, false]);
    }
}
