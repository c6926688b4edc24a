//! What the GPU draws: [`GpuVertex`] (the scene's geometry and the bake, interleaved) and
//! [`GpuMesh`] (vertex and index buffers, split into chunks where a mesh passes the device's
//! buffer-size limit).

use ambient_core::baked::BakedVertex;
use ambient_core::lod::LodMesh;
use glam::Vec3;
use wgpu::util::DeviceExt;

use crate::surfaces::GpuSurfaces;

/// One vertex as the GPU reads it: geometry and colour from the scene, the bake's unblocked cone.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuVertex {
    /// World position.
    pub position: [f32; 3],
    /// World unit normal.
    pub normal: [f32; 3],
    /// Vertex colour (linear RGBA): `COLOR_0` for a scene's mesh (its materials' factors are
    /// uniforms); the whole albedo for a mesh without materials.
    pub color: [f32; 4],
    /// Bent normal `B`.
    pub bent: [f32; 3],
    /// `(V_u, V_c, cos α, s)`: `s` the two-cap model's mix.
    pub visibility: [f32; 4],
    /// `(TEXCOORD_0, TEXCOORD_1)`.
    pub uv: [f32; 4],
    /// The two-cap model's caps: axis and cos aperture each.
    pub caps: [[f32; 4]; 2],
    /// The blocked light's first 24 SH coefficients `B_lm`, four to a location
    /// ([`BakedVertex::blocked_sh`]).
    pub sh: [[f32; 4]; 6],
    /// Its 25th, the last of band 4.
    pub sh24: f32,
}

impl GpuVertex {
    /// The vertex attributes: tightly packed in field order (a test checks the offsets against the
    /// struct's, and the WGSL locations and types against `VertexIn`).
    pub const ATTRIBUTES: [wgpu::VertexAttribute; 15] = wgpu::vertex_attr_array![
        0 => Float32x3, 1 => Float32x3, 2 => Float32x4, 3 => Float32x3, 4 => Float32x4, 5 => Float32x4,
        6 => Float32x4, 7 => Float32x4, 8 => Float32x4, 9 => Float32x4, 10 => Float32x4, 11 => Float32x4,
        12 => Float32x4, 13 => Float32x4, 14 => Float32
    ];

    /// The vertex buffer layout.
    pub fn layout() -> wgpu::VertexBufferLayout<'static> {
        wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<GpuVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &Self::ATTRIBUTES,
        }
    }
}

/// Interleaves per-vertex scene data and the bake into GPU vertices. The slices must have one entry
/// per vertex (the shortest one bounds the result); `uvs` may be empty (all zero).
pub fn interleave(
    positions: &[Vec3],
    normals: &[Vec3],
    colors: &[[f32; 4]],
    uvs: &[[f32; 4]],
    baked: &[BakedVertex],
) -> Vec<GpuVertex> {
    positions
        .iter()
        .zip(normals)
        .zip(colors)
        .zip(baked)
        .enumerate()
        .map(|(i, (((p, n), c), b))| GpuVertex {
            position: p.to_array(),
            normal: n.to_array(),
            color: *c,
            bent: b.bent,
            visibility: [b.v_u, b.v_c, b.cos_alpha, b.mix],
            uv: uvs.get(i).copied().unwrap_or_default(),
            caps: b.caps,
            sh: [0, 4, 8, 12, 16, 20].map(|k| std::array::from_fn(|j| b.blocked_sh[k + j])),
            sh24: b.blocked_sh[24],
        })
        .collect()
}

/// A mesh on the GPU, in one or more chunks: a device limits each buffer's size
/// (`max_buffer_size`, 256 MiB by default; 216 bytes a vertex), so a mesh above that is split into
/// chunks of consecutive triangles, each with its own vertex and index buffer, drawn one after the
/// other. Vertices shared across a chunk boundary are copied into both.
pub struct GpuMesh {
    chunks: Vec<Chunk>,
    /// The materials; `None`: one plain surface (the renderer's).
    pub(crate) surfaces: Option<GpuSurfaces>,
    /// Whether the scene has an albedo of its own (materials, textures, vertex colours): what
    /// `--albedo` defaults to.
    pub has_albedo: bool,
    /// The view the scene asks to be shown from (`ambient_scene::Scene::view`), if any.
    pub default_view: Option<ambient_core::camera::Camera>,
    /// Whether the vertices' colours are read (true for [`GpuMesh::new`], whose colour is the
    /// whole albedo; the scene's upload sets it when `COLOR_0` is not all white).
    pub vertex_colors: bool,
    /// Bounds of the positions without stray vertices ([`ambient_core::extent`]), for framing and
    /// clip planes.
    pub bounds: (Vec3, Vec3),
    /// The cluster hierarchy ([`GpuMesh::with_lod`]) and the buffer the chosen clusters' indices
    /// are gathered into.
    lod: Option<Lod>,
}

/// A mesh's levels of detail on the GPU side: the hierarchy (with its indices, which the chosen
/// clusters' are copied from), the buffer they are gathered into, and what it holds now.
struct Lod {
    mesh: LodMesh,
    gathered: wgpu::Buffer,
    /// The runs of the last selection and the per-surface runs of the gathered buffer.
    last: std::sync::Mutex<Option<Selection>>,
    /// The suns' shadow passes' own gathered clusters ([`GpuMesh::gather_shadow`]): the view's
    /// threshold and pixel size (bits), the buffer and its per-surface runs.
    shadow: std::sync::Mutex<Option<ShadowSelection>>,
}

/// The shadow passes' choice: its key (threshold and pixel size, bits), buffer and runs.
type ShadowSelection = ([u32; 2], wgpu::Buffer, Vec<(u32, u32, u32)>);

impl Lod {
    /// The indices of `runs` (sorted here by surface) copied out of the hierarchy's, and their runs
    /// in the copy, one per surface.
    fn collect(&self, runs: &mut [ambient_core::lod::Run]) -> (Vec<u32>, Vec<(u32, u32, u32)>) {
        runs.sort_by_key(|r| (r.0, r.1));
        let mut indices: Vec<u32> = Vec::with_capacity(LodMesh::triangles_in(runs) * 3);
        let mut groups: Vec<(u32, u32, u32)> = Vec::new();
        for &(s, first, count) in runs.iter() {
            let start = indices.len() as u32;
            indices.extend_from_slice(&self.mesh.indices[first as usize..(first + count) as usize]);
            match groups.last_mut() {
                Some(g) if g.0 == s => g.2 += count,
                _ => groups.push((s, start, count)),
            }
        }
        (indices, groups)
    }
}

/// A selection's runs (into the hierarchy's indices) and the gathered buffer's runs per surface.
type Selection = (Vec<ambient_core::lod::Run>, Vec<(u32, u32, u32)>);

struct Chunk {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
    /// Runs of triangles of one surface: `(surface, first index, index count)`.
    groups: Vec<(u32, u32, u32)>,
}

/// One draw: a chunk's buffers and its runs of one surface each.
pub(crate) struct Draw<'a> {
    pub vertices: &'a wgpu::Buffer,
    pub indices: &'a wgpu::Buffer,
    pub groups: &'a [(u32, u32, u32)],
}

/// The gathered draw of a mesh with levels of detail ([`GpuMesh::gather`], and
/// [`GpuMesh::gather_shadow`], whose index buffer is its own clone of the mesh's).
pub(crate) struct Gathered<'a, I = &'a wgpu::Buffer> {
    pub vertices: &'a wgpu::Buffer,
    pub indices: I,
    pub groups: Vec<(u32, u32, u32)>,
}

/// Why a mesh cannot be drawn.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    /// Nothing to draw.
    #[error("the mesh has no triangles")]
    Empty,
    /// The levels of detail need the mesh in one buffer, and it passes the device's limit.
    #[error("{0} vertices or {1} indices pass the device's buffer-size limit for levels of detail")]
    TooLargeForLod(usize, usize),
    /// An index points past the vertices.
    #[error("index {index} is out of range for {count} vertices")]
    Index {
        /// The offending index.
        index: u32,
        /// How many vertices there are.
        count: usize,
    },
    /// A position is NaN or infinite.
    #[error("vertex {0} has a non-finite position")]
    NotFinite(usize),
}

impl GpuMesh {
    /// Uploads vertices and triangle indices, drawn as one plain surface (white, unculled).
    pub fn new(device: &wgpu::Device, vertices: &[GpuVertex], triangles: &[[u32; 3]]) -> Result<Self, MeshError> {
        Self::build(device, vertices, triangles, &vec![0; triangles.len()], None)
    }

    /// Uploads a mesh whose triangle `i` has material `surface_of[i]` (an index into `surfaces`).
    /// The triangles are reordered so that each material's are consecutive, the blended ones last.
    pub fn with_surfaces(
        device: &wgpu::Device,
        vertices: &[GpuVertex],
        triangles: &[[u32; 3]],
        surface_of: &[u32],
        surfaces: GpuSurfaces,
    ) -> Result<Self, MeshError> {
        // A triangle without a (valid) surface gets the last one, the default material.
        let last = surfaces.surfaces.len().saturating_sub(1) as u32;
        let surface = |i: usize| surface_of.get(i).copied().unwrap_or(last).min(last);
        let blended = |s: u32| surfaces.surfaces.get(s as usize).is_some_and(|g| g.faces.blend);
        let mut order: Vec<(bool, u32, u32)> =
            (0..triangles.len()).map(|i| (blended(surface(i)), surface(i), i as u32)).collect();
        order.sort_unstable();
        let sorted: Vec<[u32; 3]> = order.iter().map(|&(_, _, i)| triangles[i as usize]).collect();
        let ids: Vec<u32> = order.iter().map(|&(_, s, _)| s).collect();
        Self::build(device, vertices, &sorted, &ids, Some(surfaces))
    }

    fn build(
        device: &wgpu::Device,
        vertices: &[GpuVertex],
        triangles: &[[u32; 3]],
        ids: &[u32],
        surfaces: Option<GpuSurfaces>,
    ) -> Result<Self, MeshError> {
        let (lo, hi) = check(vertices, triangles.as_flattened())?;
        let limit = device.limits().max_buffer_size;
        let max_vertices = (limit / std::mem::size_of::<GpuVertex>() as u64).min(u64::from(u32::MAX)) as usize;
        let max_triangles = (limit / 12).min(u64::from(u32::MAX / 3)) as usize;
        let runs = |ids: &[u32]| {
            let mut out: Vec<(u32, u32, u32)> = Vec::new();
            for (i, &s) in ids.iter().enumerate() {
                match out.last_mut() {
                    Some(last) if last.0 == s => last.2 += 3,
                    _ => out.push((s, 3 * i as u32, 3)),
                }
            }
            out
        };
        let upload = |v: &[GpuVertex], t: &[[u32; 3]], ids: &[u32]| upload(device, v, t.as_flattened(), runs(ids));
        let mut first = 0usize;
        let chunks = split_into_chunks(vertices, triangles, max_vertices, max_triangles)
            .iter()
            .map(|c| match c {
                ChunkData::Whole => upload(vertices, triangles, ids),
                ChunkData::Part(v, t) => {
                    first += t.len();
                    upload(v, t, &ids[first - t.len()..first])
                }
            })
            .collect();
        Ok(GpuMesh {
            chunks,
            surfaces,
            has_albedo: false,
            default_view: None,
            vertex_colors: true,
            bounds: (lo, hi),
            lod: None,
        })
    }

    /// Uploads a mesh with levels of detail (`ambient_scene::lod`): the index buffer holds every level
    /// of every cluster; a frame with a [`ambient_core::lod::LodView`] draws what
    /// [`LodMesh::select`] picks, one without draws every cluster's level 0 (the original
    /// triangles). The mesh must fit one buffer ([`MeshError::TooLargeForLod`] otherwise: the caller
    /// uploads it without levels).
    pub fn with_lod(
        device: &wgpu::Device,
        vertices: &[GpuVertex],
        mut lod: LodMesh,
        surfaces: GpuSurfaces,
    ) -> Result<Self, MeshError> {
        let (lo, hi) = check(vertices, &lod.indices)?;
        let limit = device.limits().max_buffer_size;
        if std::mem::size_of_val(vertices) as u64 > limit
            || lod.indices.len() as u64 * 4 > limit
            || lod.indices.len() > u32::MAX as usize
        {
            return Err(MeshError::TooLargeForLod(vertices.len(), lod.indices.len()));
        }
        let last = surfaces.surfaces.len().saturating_sub(1) as u32;
        for c in &mut lod.clusters {
            c.surface = c.surface.min(last);
        }
        let chunk = upload(device, vertices, &lod.indices, lod.full_runs());
        let gathered = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("chosen clusters"),
            size: (lod.indices.len() as u64 * 4).max(4),
            usage: wgpu::BufferUsages::INDEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let (last, shadow) = (std::sync::Mutex::new(None), std::sync::Mutex::new(None));
        Ok(GpuMesh {
            chunks: vec![chunk],
            surfaces: Some(surfaces),
            has_albedo: false,
            default_view: None,
            vertex_colors: true,
            bounds: (lo, hi),
            lod: Some(Lod { mesh: lod, gathered, last, shadow }),
        })
    }

    /// Whether the mesh has levels of detail.
    pub fn has_lod(&self) -> bool {
        self.lod.is_some()
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> u32 {
        match &self.lod {
            Some(lod) => lod.mesh.full_triangles() as u32,
            None => self.chunks.iter().map(|c| c.index_count / 3).sum(),
        }
    }

    /// The runs a frame seen as `view` draws (`None`: the mesh has no levels of detail).
    fn select(&self, view: &ambient_core::lod::LodView) -> Option<Vec<ambient_core::lod::Run>> {
        let lod = self.lod.as_ref()?;
        let culled =
            |s: u32| self.surfaces.as_ref().and_then(|g| g.surfaces.get(s as usize)).is_some_and(|g| g.faces.cull);
        Some(lod.mesh.select(view, culled))
    }

    /// What a frame seen as `view` draws, with the levels of detail: the chosen clusters' indices
    /// gathered (copied on the CPU, written to the GPU only when the choice changed) into one run per
    /// surface. `None`: the mesh has no levels (draw [`GpuMesh::draws`]).
    pub(crate) fn gather(&self, queue: &wgpu::Queue, view: &ambient_core::lod::LodView) -> Option<Gathered<'_>> {
        let lod = self.lod.as_ref()?;
        let mut runs = self.select(view)?;
        let mut last = lod.last.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        if last.as_ref().is_none_or(|(chosen, _)| *chosen != runs) {
            let key = runs.clone();
            let (indices, groups) = lod.collect(&mut runs);
            if !indices.is_empty() {
                queue.write_buffer(&lod.gathered, 0, bytemuck::cast_slice(&indices));
            }
            *last = Some((key, groups));
        }
        let vertices = &self.chunks.first()?.vertices;
        let groups = last.as_ref().map(|(_, g)| g.clone()).unwrap_or_default();
        Some(Gathered { vertices, indices: &lod.gathered, groups })
    }

    /// What a sun's shadow pass draws with the levels of detail, seen as `view`
    /// ([`ambient_core::lod::LodView::orthographic`]): the clusters it chooses, none culled (both
    /// faces cast shadows, and the map holds the whole scene), gathered into a buffer of their own
    /// and kept while the threshold and the map's pixel size stay the same (logged when chosen); the
    /// sun's direction changes nothing but the stand-in eye's slack. `None`: the mesh has no levels (draw
    /// [`GpuMesh::draws`]).
    pub(crate) fn gather_shadow(
        &self,
        device: &wgpu::Device,
        view: &ambient_core::lod::LodView,
    ) -> Option<Gathered<'_, wgpu::Buffer>> {
        let lod = self.lod.as_ref()?;
        let vertices = &self.chunks.first()?.vertices;
        let key = [view.threshold_px.to_bits(), view.focal_px.to_bits()];
        let mut held = lod.shadow.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        if held.as_ref().is_none_or(|h| h.0 != key) {
            let (indices, groups) = lod.collect(&mut lod.mesh.select(view, |_| false));
            let full = lod.mesh.full_triangles();
            log::info!("levels of detail: the suns' shadows draw {} of {full} triangles", indices.len() / 3);
            let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("shadow clusters"),
                contents: bytemuck::cast_slice(if indices.is_empty() { &[0u32; 3] } else { &indices }),
                usage: wgpu::BufferUsages::INDEX,
            });
            *held = Some((key, buffer, groups));
        }
        let (_, indices, groups) = held.as_ref()?;
        Some(Gathered { vertices, indices: indices.clone(), groups: groups.clone() })
    }

    /// Triangles drawn for `view`: the levels chosen, clusters culled (all of them without levels).
    pub fn triangles_drawn(&self, view: &ambient_core::lod::LodView) -> usize {
        self.select(view).map_or(self.triangle_count() as usize, |runs| LodMesh::triangles_in(&runs))
    }

    /// Each chunk's buffers and runs of one surface, in drawing order.
    pub(crate) fn draws(&self) -> impl Iterator<Item = Draw<'_>> {
        self.chunks.iter().map(|c| Draw { vertices: &c.vertices, indices: &c.indices, groups: &c.groups })
    }

    /// Number of chunks (separate draws).
    pub fn chunk_count(&self) -> usize {
        self.chunks.len()
    }
}

/// Checks indices and positions; the robust bounds of the positions (stray vertices far outside the
/// rest would make the default framing a dot and the clip range useless).
fn check(vertices: &[GpuVertex], indices: &[u32]) -> Result<(Vec3, Vec3), MeshError> {
    if indices.is_empty() || vertices.is_empty() {
        return Err(MeshError::Empty);
    }
    if let Some(&index) = indices.iter().find(|&&i| i as usize >= vertices.len()) {
        return Err(MeshError::Index { index, count: vertices.len() });
    }
    if let Some(i) = vertices.iter().position(|v| !Vec3::from(v.position).is_finite()) {
        return Err(MeshError::NotFinite(i));
    }
    let positions: Vec<Vec3> = vertices.iter().map(|v| Vec3::from(v.position)).collect();
    Ok(ambient_core::extent::Extent::of(&positions).map_or((Vec3::ZERO, Vec3::ZERO), |e| (e.min, e.max)))
}

fn upload(device: &wgpu::Device, v: &[GpuVertex], indices: &[u32], groups: Vec<(u32, u32, u32)>) -> Chunk {
    Chunk {
        groups,
        vertices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("vertices"),
            contents: bytemuck::cast_slice(v),
            usage: wgpu::BufferUsages::VERTEX,
        }),
        indices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("indices"),
            contents: bytemuck::cast_slice(indices),
            usage: wgpu::BufferUsages::INDEX,
        }),
        index_count: indices.len() as u32,
    }
}

/// One chunk's data: the whole mesh when it fits, else its own vertices and re-indexed triangles.
enum ChunkData {
    Whole,
    Part(Vec<GpuVertex>, Vec<[u32; 3]>),
}

/// Splits a mesh into chunks of consecutive triangles with at most `max_vertices` vertices and
/// `max_triangles` triangles each (both at least 3 and 1).
fn split_into_chunks(
    vertices: &[GpuVertex],
    triangles: &[[u32; 3]],
    max_vertices: usize,
    max_triangles: usize,
) -> Vec<ChunkData> {
    let (max_vertices, max_triangles) = (max_vertices.max(3), max_triangles.max(1));
    if vertices.len() <= max_vertices && triangles.len() <= max_triangles {
        return vec![ChunkData::Whole];
    }
    let mut out = Vec::new();
    let mut local = vec![u32::MAX; vertices.len()];
    let (mut v, mut t): (Vec<GpuVertex>, Vec<[u32; 3]>) = (Vec::new(), Vec::new());
    let mut used: Vec<u32> = Vec::new();
    for tri in triangles {
        let new = tri.iter().filter(|&&i| local[i as usize] == u32::MAX).count();
        if v.len() + new > max_vertices || t.len() == max_triangles {
            for &i in &used {
                local[i as usize] = u32::MAX;
            }
            used.clear();
            out.push(ChunkData::Part(std::mem::take(&mut v), std::mem::take(&mut t)));
        }
        let mut mapped = [0u32; 3];
        for (m, &i) in mapped.iter_mut().zip(tri) {
            if local[i as usize] == u32::MAX {
                local[i as usize] = v.len() as u32;
                v.push(vertices[i as usize]);
                used.push(i);
            }
            *m = local[i as usize];
        }
        t.push(mapped);
    }
    if !t.is_empty() {
        out.push(ChunkData::Part(v, t));
    }
    out
}

#[cfg(test)]
mod tests {
    use std::mem::offset_of;

    use super::*;

    /// Chunks hold every triangle once, in order, with the same vertices as the whole mesh, and
    /// respect both caps.
    #[test]
    fn chunks_keep_every_triangle_and_respect_the_caps() {
        let mut rng = 12345u64;
        let mut next = || {
            rng = rng.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (rng >> 33) as u32
        };
        let vertices: Vec<GpuVertex> =
            (0..500).map(|i| GpuVertex { position: [i as f32, 0.0, 0.0], ..Default::default() }).collect();
        let triangles: Vec<[u32; 3]> = (0..2000).map(|_| [next() % 500, next() % 500, next() % 500]).collect();
        assert!(matches!(split_into_chunks(&vertices, &triangles, 500, 2000)[..], [ChunkData::Whole]));
        for (mv, mt) in [(50, 2000), (500, 7), (3, 1), (97, 333)] {
            let chunks = split_into_chunks(&vertices, &triangles, mv, mt);
            let mut rebuilt = Vec::new();
            for c in &chunks {
                let ChunkData::Part(v, t) = c else { panic!("a split mesh has a whole chunk") };
                assert!(v.len() <= mv.max(3) && t.len() <= mt && !t.is_empty());
                rebuilt.extend(t.iter().map(|tri| tri.map(|i| v[i as usize].position[0] as u32)));
            }
            assert_eq!(rebuilt, triangles, "caps {mv}, {mt}");
        }
    }

    /// The attribute offsets are the struct's field offsets, and the stride its size.
    #[test]
    fn vertex_attributes_follow_the_struct() {
        let offsets = [
            offset_of!(GpuVertex, position),
            offset_of!(GpuVertex, normal),
            offset_of!(GpuVertex, color),
            offset_of!(GpuVertex, bent),
            offset_of!(GpuVertex, visibility),
            offset_of!(GpuVertex, uv),
            offset_of!(GpuVertex, caps),
            offset_of!(GpuVertex, caps) + 16,
            offset_of!(GpuVertex, sh),
            offset_of!(GpuVertex, sh) + 16,
            offset_of!(GpuVertex, sh) + 32,
            offset_of!(GpuVertex, sh) + 48,
            offset_of!(GpuVertex, sh) + 64,
            offset_of!(GpuVertex, sh) + 80,
            offset_of!(GpuVertex, sh24),
        ];
        for (a, o) in GpuVertex::ATTRIBUTES.iter().zip(offsets) {
            assert_eq!(a.offset as usize, o, "location {}", a.shader_location);
        }
        let last = GpuVertex::ATTRIBUTES[GpuVertex::ATTRIBUTES.len() - 1];
        assert_eq!(last.offset + last.format.size(), std::mem::size_of::<GpuVertex>() as u64);
    }
}
