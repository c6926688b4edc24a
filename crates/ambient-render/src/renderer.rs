//! The scene renderer: one pipeline that evaluates every ambient model and debug view per pixel
//! (`shaders/ambient.wgsl`) into any `TextureView` — a swapchain image or an offscreen texture, same
//! code — with a depth buffer, plus the flat-colour pipeline the benchmark compares against.
//!
//! Two kinds of target: a display target (`*Srgb` formats: radiance × exposure, clamped, sRGB-encoded
//! by the hardware; what the window and the `.png` show) and the linear target [`LINEAR_FORMAT`]
//! (radiance as is, before exposure: what the `.exr` holds and what `compare` measures).

use std::mem::offset_of;

use ambient_core::baked::BakedVertex;
use ambient_core::camera::Camera;
use ambient_core::models::{Material, Model};
use glam::Vec3;
use wgpu::util::DeviceExt;

use crate::default_lut::Luts;
use crate::lut_texture::{ConeLutTexture, EtaLutTexture, LutUploadError};

/// Depth buffer format.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// The linear-radiance target format (renderable on every Vulkan device; no blending is used).
pub const LINEAR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;
/// The offscreen display format (what a `.png` is read back from).
pub const DISPLAY_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;

/// One vertex as the GPU reads it: geometry and colour from the scene, the bake's unblocked cone.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuVertex {
    /// World position.
    pub position: [f32; 3],
    /// World unit normal.
    pub normal: [f32; 3],
    /// Vertex colour × base colour (linear RGBA).
    pub color: [f32; 4],
    /// Bent normal `B`.
    pub bent: [f32; 3],
    /// `(V_u, V_c, cos α)`.
    pub visibility: [f32; 3],
}

impl GpuVertex {
    /// The vertex attributes: tightly packed in field order (a test checks the offsets against the
    /// struct's, and the WGSL locations and types against `VertexIn`).
    pub const ATTRIBUTES: [wgpu::VertexAttribute; 5] =
        wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x4, 3 => Float32x3, 4 => Float32x3];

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
/// per vertex (the shortest one bounds the result).
pub fn interleave(positions: &[Vec3], normals: &[Vec3], colors: &[[f32; 4]], baked: &[BakedVertex]) -> Vec<GpuVertex> {
    positions
        .iter()
        .zip(normals)
        .zip(colors)
        .zip(baked)
        .map(|(((p, n), c), b)| GpuVertex {
            position: p.to_array(),
            normal: n.to_array(),
            color: *c,
            bent: b.bent,
            visibility: [b.v_u, b.v_c, b.cos_alpha],
        })
        .collect()
}

/// The uniform block mirrored by `Globals` in `shaders/ambient.wgsl`. The model, the colour
/// switch and the output kind are not here: they specialise the pipeline ([`Shading`]).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Globals {
    /// World → clip.
    pub view_proj: [[f32; 4]; 4],
    /// Eye position.
    pub eye: [f32; 3],
    /// Display scale of the radiance (display targets only).
    pub exposure: f32,
    /// Ambient radiance.
    pub i_a: f32,
    /// Ambient coefficient.
    pub k_a: f32,
    /// Diffuse coefficient.
    pub k_d: f32,
    /// Specular coefficient.
    pub k_s: f32,
    /// Phong exponent.
    pub n: f32,
    /// The η LUT's v texture coordinate of `n` (computed by [`Renderer::globals`]).
    pub eta_v: f32,
    /// The cone LUT's z texture coordinate of `n` (computed by [`Renderer::globals`]).
    pub cone_w: f32,
    /// Padding.
    pub _pad2: u32,
    /// Colour of the flat pipeline.
    pub flat_color: [f32; 4],
}

impl Globals {
    /// Field names and byte offsets, compared with the WGSL struct in a test.
    pub const FIELD_OFFSETS: [(&'static str, usize); 12] = [
        ("view_proj", offset_of!(Self, view_proj)),
        ("eye", offset_of!(Self, eye)),
        ("exposure", offset_of!(Self, exposure)),
        ("i_a", offset_of!(Self, i_a)),
        ("k_a", offset_of!(Self, k_a)),
        ("k_d", offset_of!(Self, k_d)),
        ("k_s", offset_of!(Self, k_s)),
        ("n", offset_of!(Self, n)),
        ("eta_v", offset_of!(Self, eta_v)),
        ("cone_w", offset_of!(Self, cone_w)),
        ("_pad2", offset_of!(Self, _pad2)),
        ("flat_color", offset_of!(Self, flat_color)),
    ];
}

/// The depth test every scene pass uses: [`DEPTH_FORMAT`], nearer wins, depth written.
pub fn depth_state() -> wgpu::DepthStencilState {
    wgpu::DepthStencilState {
        format: DEPTH_FORMAT,
        depth_write_enabled: Some(true),
        depth_compare: Some(wgpu::CompareFunction::Less),
        stencil: Default::default(),
        bias: Default::default(),
    }
}

/// Everything one frame needs besides the mesh.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// The camera.
    pub camera: Camera,
    /// Near and far clip distances.
    pub clip: (f32, f32),
    /// The model or debug view.
    pub model: Model,
    /// Material and light.
    pub material: Material,
    /// Display scale of the radiance (display targets only).
    pub exposure: f32,
    /// Multiply the ambient and diffuse coefficients by the vertex colour.
    pub use_color: bool,
}

impl Frame {
    /// The pipeline this frame is drawn with.
    pub fn shading(&self) -> Shading {
        Shading::Model { model: self.model, use_color: self.use_color }
    }
}

/// A mesh on the GPU, in one or more chunks: a device limits each buffer's size
/// (`max_buffer_size`, 256 MiB by default; 44 bytes a vertex), so a mesh above that is split into
/// chunks of consecutive triangles, each with its own vertex and index buffer, drawn one after the
/// other. Vertices shared across a chunk boundary are copied into both.
pub struct GpuMesh {
    chunks: Vec<Chunk>,
    /// Bounds of the positions (for framing and clip planes).
    pub bounds: (Vec3, Vec3),
}

struct Chunk {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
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
    /// Uploads vertices and triangle indices.
    pub fn new(device: &wgpu::Device, vertices: &[GpuVertex], triangles: &[[u32; 3]]) -> Result<Self, MeshError> {
        if triangles.is_empty() || vertices.is_empty() {
            return Err(MeshError::Empty);
        }
        if let Some(&index) = triangles.iter().flatten().find(|&&i| i as usize >= vertices.len()) {
            return Err(MeshError::Index { index, count: vertices.len() });
        }
        if let Some(i) = vertices.iter().position(|v| !Vec3::from(v.position).is_finite()) {
            return Err(MeshError::NotFinite(i));
        }
        let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        for v in vertices {
            lo = lo.min(v.position.into());
            hi = hi.max(v.position.into());
        }
        let limit = device.limits().max_buffer_size;
        let max_vertices = (limit / std::mem::size_of::<GpuVertex>() as u64).min(u64::from(u32::MAX)) as usize;
        let max_triangles = (limit / 12).min(u64::from(u32::MAX / 3)) as usize;
        let upload = |v: &[GpuVertex], t: &[[u32; 3]]| Chunk {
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
        let chunks = split_into_chunks(vertices, triangles, max_vertices, max_triangles)
            .iter()
            .map(|c| match c {
                ChunkData::Whole => upload(vertices, triangles),
                ChunkData::Part(v, t) => upload(v, t),
            })
            .collect();
        Ok(GpuMesh { chunks, bounds: (lo, hi) })
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> u32 {
        self.chunks.iter().map(|c| c.index_count / 3).sum()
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

/// Which pipeline draws: one per model and colour switch (specialised by the shader's override
/// constants, compiled on first use), or the flat colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Shading {
    /// `fs_main` specialised for a model or debug view.
    Model {
        /// The model or debug view.
        model: Model,
        /// Multiply by the vertex colour.
        use_color: bool,
    },
    /// `fs_flat`: one flat colour (the benchmark's baseline).
    Flat,
}

/// The pipelines for one target format, the LUT and the uniform buffer.
pub struct Renderer {
    module: wgpu::ShaderModule,
    layout: wgpu::PipelineLayout,
    pipelines: std::sync::Mutex<std::collections::HashMap<Shading, wgpu::RenderPipeline>>,
    bind_group: wgpu::BindGroup,
    globals: wgpu::Buffer,
    /// The uploaded η LUT.
    pub lut: EtaLutTexture,
    lut_spec: ambient_core::lut::LutSpec,
    /// The uploaded cone LUT.
    pub cone_lut: ConeLutTexture,
    cone_spec: ambient_core::cone_lut::ConeLutSpec,
    /// The colour target format the pipelines were built for.
    pub format: wgpu::TextureFormat,
}

impl Renderer {
    /// Builds the pipelines for colour targets of `format` and uploads the η and cone LUTs.
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        luts: &Luts,
        format: wgpu::TextureFormat,
    ) -> Result<Self, LutUploadError> {
        let lut_data = &luts.eta;
        let lut = EtaLutTexture::new(device, queue, lut_data)?;
        let cone_lut = ConeLutTexture::new(device, queue, &luts.cone)?;
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("ambient.wgsl"),
            source: wgpu::ShaderSource::Wgsl(crate::shaders::ambient_source().into()),
        });
        let uniform = |binding| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("ambient globals"),
            entries: &[
                uniform(0),
                uniform(1),
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 3,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
                uniform(4),
                wgpu::BindGroupLayoutEntry {
                    binding: 5,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D3,
                        multisampled: false,
                    },
                    count: None,
                },
            ],
        });
        let globals = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("globals"),
            size: std::mem::size_of::<Globals>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("ambient globals"),
            layout: &layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: globals.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 1, resource: lut.params.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::TextureView(&lut.view) },
                wgpu::BindGroupEntry { binding: 3, resource: wgpu::BindingResource::Sampler(&lut.sampler) },
                wgpu::BindGroupEntry { binding: 4, resource: cone_lut.params.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 5, resource: wgpu::BindingResource::TextureView(&cone_lut.view) },
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("ambient"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        Ok(Renderer {
            module,
            layout: pipeline_layout,
            pipelines: Default::default(),
            bind_group,
            globals,
            lut,
            lut_spec: lut_data.spec,
            cone_lut,
            cone_spec: luts.cone.spec,
            format,
        })
    }

    /// The pipeline for `shading`, compiled now if it is not yet.
    pub fn pipeline(&self, device: &wgpu::Device, shading: Shading) -> wgpu::RenderPipeline {
        let mut cache = self.pipelines.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        cache.entry(shading).or_insert_with(|| self.build(device, shading)).clone()
    }

    fn build(&self, device: &wgpu::Device, shading: Shading) -> wgpu::RenderPipeline {
        let linear = f64::from(u8::from(!self.format.is_srgb()));
        let (entry, constants) = match shading {
            Shading::Model { model, use_color } => (
                "fs_main",
                vec![
                    ("MODEL", f64::from(model.id())),
                    ("USE_COLOR", f64::from(u8::from(use_color))),
                    ("LINEAR_OUTPUT", linear),
                ],
            ),
            Shading::Flat => ("fs_flat", vec![]),
        };
        device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(entry),
            layout: Some(&self.layout),
            vertex: wgpu::VertexState {
                module: &self.module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[Some(GpuVertex::layout())],
            },
            // No culling: glTF surfaces may be open or double-sided, and the CPU reference's
            // ray tracer sees both sides too.
            primitive: wgpu::PrimitiveState { cull_mode: None, ..Default::default() },
            depth_stencil: Some(depth_state()),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &self.module,
                entry_point: Some(entry),
                compilation_options: wgpu::PipelineCompilationOptions { constants: &constants, ..Default::default() },
                targets: &[Some(wgpu::ColorTargetState {
                    format: self.format,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        })
    }

    /// The uniform block of `frame` for a `width × height` target: the one place a [`Globals`] is
    /// built. The tables' texture coordinates of the exponent `n` are computed here, once per frame.
    pub fn globals(&self, frame: &Frame, width: u32, height: u32) -> Globals {
        let aspect = width as f32 / height.max(1) as f32;
        let m = frame.material;
        let (_, y) = self.lut_spec.texel_coords(0.0, f64::from(m.n));
        let (_, _, z) = self.cone_spec.texel_coords(0.0, 0.0, f64::from(m.n));
        Globals {
            view_proj: frame.camera.view_proj(aspect, frame.clip.0, frame.clip.1).to_cols_array_2d(),
            eye: frame.camera.eye.to_array(),
            exposure: frame.exposure,
            i_a: m.i_a,
            k_a: m.k_a,
            k_d: m.k_d,
            k_s: m.k_s,
            n: m.n,
            eta_v: ((y + 0.5) / f64::from(self.lut_spec.height)) as f32,
            cone_w: ((z + 0.5) / f64::from(self.cone_spec.depth)) as f32,
            _pad2: 0,
            flat_color: [0.5, 0.5, 0.5, 1.0],
        }
    }

    /// [`Renderer::globals`] for the tile `[x0, x0 + w) × [y0, y0 + h)` (pixels) of a `full`-sized
    /// image: the same camera, with the projection narrowed to the tile, so that the tile's pixel
    /// centres are exactly the full image's (NDC `x' = x·W/w + (W − 2x0)/w − 1`, and likewise for y,
    /// whose rows run downwards).
    pub fn globals_tile(&self, frame: &Frame, full: (u32, u32), [x0, y0, w, h]: [u32; 4]) -> Globals {
        let g = self.globals(frame, full.0, full.1);
        let (fw, fh, x0, y0, w, h) = (full.0 as f32, full.1 as f32, x0 as f32, y0 as f32, w as f32, h as f32);
        let tile = glam::Mat4::from_cols(
            glam::Vec4::new(fw / w, 0.0, 0.0, 0.0),
            glam::Vec4::new(0.0, fh / h, 0.0, 0.0),
            glam::Vec4::Z,
            glam::Vec4::new((fw - 2.0 * x0) / w - 1.0, 1.0 - (fh - 2.0 * y0) / h, 0.0, 1.0),
        );
        Globals { view_proj: (tile * glam::Mat4::from_cols_array_2d(&g.view_proj)).to_cols_array_2d(), ..g }
    }

    /// Records one frame into `encoder`: clears `color` to transparent black and `depth` to 1, then
    /// draws `mesh` over the whole target. `globals` is written to the uniform buffer now (one frame
    /// per submit).
    #[allow(clippy::too_many_arguments)]
    pub fn draw(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        target: (&wgpu::TextureView, &wgpu::TextureView),
        mesh: &GpuMesh,
        globals: &Globals,
        shading: Shading,
    ) {
        self.draw_in(device, queue, encoder, target, None, mesh, globals, shading);
    }

    /// [`Renderer::draw`] into the viewport `(x, y, width, height)` (pixels) of the target: the
    /// whole target is cleared, the scene drawn inside the viewport (the window's 3D region).
    #[allow(clippy::too_many_arguments)]
    pub fn draw_in(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        target: (&wgpu::TextureView, &wgpu::TextureView),
        viewport: Option<[f32; 4]>,
        mesh: &GpuMesh,
        globals: &Globals,
        shading: Shading,
    ) {
        let pipeline = self.pipeline(device, shading);
        queue.write_buffer(&self.globals, 0, bytemuck::bytes_of(globals));
        let (color, depth) = target;
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("ambient"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: color,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: depth,
                depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Discard }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&pipeline);
        if let Some([x, y, w, h]) = viewport {
            pass.set_viewport(x, y, w, h, 0.0, 1.0);
        }
        pass.set_bind_group(0, &self.bind_group, &[]);
        for chunk in &mesh.chunks {
            pass.set_vertex_buffer(0, chunk.vertices.slice(..));
            pass.set_index_buffer(chunk.indices.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..chunk.index_count, 0, 0..1);
        }
    }
}

#[cfg(test)]
mod tests {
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
        ];
        for (a, o) in GpuVertex::ATTRIBUTES.iter().zip(offsets) {
            assert_eq!(a.offset as usize, o, "location {}", a.shader_location);
        }
        let last = GpuVertex::ATTRIBUTES[4];
        assert_eq!(last.offset + last.format.size(), std::mem::size_of::<GpuVertex>() as u64);
    }
}
