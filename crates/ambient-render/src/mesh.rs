//! What the GPU draws: [`GpuVertex`] (the scene's geometry and the bake, interleaved) and
//! [`GpuMesh`] (vertex and index buffers, split into chunks where a mesh passes the device's
//! buffer-size limit).

use ambient_core::baked::BakedVertex;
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
}

impl GpuVertex {
    /// The vertex attributes: tightly packed in field order (a test checks the offsets against the
    /// struct's, and the WGSL locations and types against `VertexIn`).
    pub const ATTRIBUTES: [wgpu::VertexAttribute; 8] = wgpu::vertex_attr_array![
        0 => Float32x3, 1 => Float32x3, 2 => Float32x4, 3 => Float32x3, 4 => Float32x4, 5 => Float32x4,
        6 => Float32x4, 7 => Float32x4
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
        })
        .collect()
}

/// A mesh on the GPU, in one or more chunks: a device limits each buffer's size
/// (`max_buffer_size`, 256 MiB by default; 116 bytes a vertex), so a mesh above that is split into
/// chunks of consecutive triangles, each with its own vertex and index buffer, drawn one after the
/// other. Vertices shared across a chunk boundary are copied into both.
pub struct GpuMesh {
    chunks: Vec<Chunk>,
    /// The materials; `None`: one plain surface (the renderer's).
    pub(crate) surfaces: Option<GpuSurfaces>,
    /// Whether the scene has an albedo of its own (materials, textures, vertex colours): what
    /// `--albedo` defaults to.
    pub has_albedo: bool,
    /// The view the scene asks to be shown from (`ambient_bake::Scene::view`), if any.
    pub default_view: Option<ambient_core::camera::Camera>,
    /// Whether the vertices' colours are read (true for [`GpuMesh::new`], whose colour is the
    /// whole albedo; the scene's upload sets it when `COLOR_0` is not all white).
    pub vertex_colors: bool,
    /// Bounds of the positions without stray vertices ([`ambient_core::extent`]), for framing and
    /// clip planes.
    pub bounds: (Vec3, Vec3),
}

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

/// Why a mesh cannot be drawn.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    /// Nothing to draw.
    #[error("the mesh has no triangles")]
    Empty,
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
        if triangles.is_empty() || vertices.is_empty() {
            return Err(MeshError::Empty);
        }
        if let Some(&index) = triangles.iter().flatten().find(|&&i| i as usize >= vertices.len()) {
            return Err(MeshError::Index { index, count: vertices.len() });
        }
        if let Some(i) = vertices.iter().position(|v| !Vec3::from(v.position).is_finite()) {
            return Err(MeshError::NotFinite(i));
        }
        // The robust extent: stray vertices far outside the rest would make the default framing a
        // dot and the clip range useless (the box of every vertex where there are none).
        let positions: Vec<Vec3> = vertices.iter().map(|v| Vec3::from(v.position)).collect();
        let (lo, hi) =
            ambient_core::extent::Extent::of(&positions).map_or((Vec3::ZERO, Vec3::ZERO), |e| (e.min, e.max));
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
        let upload = |v: &[GpuVertex], t: &[[u32; 3]], ids: &[u32]| Chunk {
            groups: runs(ids),
            vertices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("vertices"),
                contents: bytemuck::cast_slice(v),
                usage: wgpu::BufferUsages::VERTEX,
            }),
            indices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("indices"),
                contents: bytemuck::cast_slice(t),
                usage: wgpu::BufferUsages::INDEX,
            }),
            index_count: (t.len() * 3) as u32,
        };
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
        Ok(GpuMesh { chunks, surfaces, has_albedo: false, default_view: None, vertex_colors: true, bounds: (lo, hi) })
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> u32 {
        self.chunks.iter().map(|c| c.index_count / 3).sum()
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
        ];
        for (a, o) in GpuVertex::ATTRIBUTES.iter().zip(offsets) {
            assert_eq!(a.offset as usize, o, "location {}", a.shader_location);
        }
        let last = GpuVertex::ATTRIBUTES[7];
        assert_eq!(last.offset + last.format.size(), std::mem::size_of::<GpuVertex>() as u64);
    }
}
