//! The scene renderer: one pipeline that evaluates every ambient model and debug view per pixel
//! (`shaders/ambient.wgsl`) into any `TextureView` — a swapchain image or an offscreen texture, same
//! code — with a depth buffer, plus the flat-colour pipeline the benchmark compares against.
//!
//! Two kinds of target: a display target (`*Srgb` formats: radiance × exposure, clamped, sRGB-encoded
//! by the hardware; what the window and the `.png` show) and the linear target [`LINEAR_FORMAT`]
//! (radiance as is, before exposure: what the `.exr` holds and what `compare` measures).

use ambient_core::camera::Camera;
pub use ambient_core::lod::LodView;
use ambient_core::models::{Material, Model};

pub use crate::mesh::{GpuMesh, GpuVertex, MeshError, interleave};

pub use crate::{environment::EnvLight, globals::Globals};

use crate::default_lut::Luts;
use crate::environment::{EnvUniforms, GpuEnvironment};
use crate::lut_texture::{ConeSlice, EtaLutTexture, LutUploadError};
use crate::surfaces::{Faces, GpuSurfaces};

/// Depth buffer format.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// The linear-radiance target format (renderable on every Vulkan device; no blending is used).
pub const LINEAR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;
/// The offscreen display format (what a `.png` is read back from).
pub const DISPLAY_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;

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
    /// Levels of detail: the projected error allowed in pixels (`None`: every triangle, unculled).
    pub lod: Option<f32>,
    /// The environment map's rotation and intensity (`None`: the uniform sky `i_a`). The map is
    /// the renderer's ([`Renderer::set_environment`]).
    pub environment: Option<EnvLight>,
}

impl Frame {
    /// The view the levels of detail are chosen for, drawn with `globals` (whose projection may be
    /// a tile's: the frustum is the tile's, the pixel scale that of the full image, `full_height`
    /// pixels tall, so every tile chooses the same levels). `None` when the frame has no LOD.
    pub fn lod_view(&self, globals: &Globals, full_height: u32) -> Option<LodView> {
        let threshold = self.lod?;
        let view_proj = glam::Mat4::from_cols_array_2d(&globals.view_proj);
        Some(LodView::new(self.camera.eye, view_proj, self.camera.fov_y_deg, full_height, threshold))
    }

    /// The pipeline this frame is drawn with.
    pub fn shading(&self) -> Shading {
        Shading::Model { model: self.model, use_color: self.use_color, env: self.environment.is_some() }
    }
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
        /// Lit by the renderer's environment map (`ENV`).
        env: bool,
    },
    /// `fs_flat`: one flat colour (the benchmark's baseline).
    Flat,
    /// `fs_lit`: what any lit renderer pays for before its ambient model — the interpolated world
    /// position and normal, normalised per pixel, `N·V` — with a constant ambient term (the
    /// benchmark's honest baseline).
    Lit,
}

/// The pipelines for one target format, the LUT and the uniform buffer.
pub struct Renderer {
    /// The module with `fs_main` reading every location: the baselines' pipelines (`fs_flat`,
    /// `fs_lit`) are built from it, and any model's whose read set is all of them.
    module: wgpu::ShaderModule,
    /// The modules whose `fs_main` reads only some locations, by read set ([`crate::varyings`]).
    modules: std::sync::Mutex<std::collections::HashMap<u8, wgpu::ShaderModule>>,
    /// Every pipeline's `fs_main` reads every location ([`Renderer::reading_every_location`]).
    every_location: bool,
    layout: wgpu::PipelineLayout,
    pipelines: std::sync::Mutex<std::collections::HashMap<(Shading, Faces, bool, bool), wgpu::RenderPipeline>>,
    /// The surface of meshes uploaded without materials.
    plain: GpuSurfaces,
    group_layout: wgpu::BindGroupLayout,
    bind_group: wgpu::BindGroup,
    shadow_group: wgpu::BindGroup, // Group 0 of the sun's shadow pass ([`globals_groups`]).
    /// The environment map (a black stand-in until [`Renderer::set_environment`]).
    environment: GpuEnvironment,
    globals: wgpu::Buffer,
    /// The uploaded η LUT.
    pub lut: EtaLutTexture,
    lut_spec: ambient_core::lut::LutSpec,
    /// The cone LUT at the exponent drawn last: what the shader samples.
    cone_slice: ConeSlice,
    cone_spec: ambient_core::cone_lut::ConeLutSpec,
    /// The colour target format the pipelines were built for.
    pub format: wgpu::TextureFormat,
    /// η is drawn from the horizon fit, not the η table (`ETA_FROM_FIT` in `shaders/ambient.wgsl`):
    /// where the table is the embedded one. A different table (`--lut`) is sampled, so that it
    /// decides what is drawn.
    eta_from_fit: bool,
    /// The horizon fit of the last exponent drawn (bits of `n`, packed coefficients).
    horizon: std::sync::Mutex<Option<(u32, [[f32; 4]; ambient_core::caps::HORIZON_VEC4S])>>,
}

/// Group 0: the globals (binding 0), the η table and its sampler (2, 3), the cone slice (5), the
/// environment's irradiance map and its sampler (6, 7), its lobe map (8).
fn globals_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    use crate::surfaces::{sampler_entry, texture_entry, uniform_entry};
    let [env_map, env_sampler, env_lobe] = crate::environment::layout_entries();
    let [sun_map, sun_sampler] = crate::sun_shadow::layout_entries();
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("ambient globals"),
        entries: &[
            uniform_entry(0),
            texture_entry(2),
            sampler_entry(3),
            texture_entry(5),
            env_map,
            env_sampler,
            env_lobe,
            sun_map,
            sun_sampler,
        ],
    })
}

/// Group 0's bind groups: the frame's, and the shadow pass's (its shadow map the stand-in).
fn globals_groups(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    globals: &wgpu::Buffer,
    tables: (&EtaLutTexture, &ConeSlice),
    env: &GpuEnvironment,
) -> [wgpu::BindGroup; 2] {
    [env.shadow.view(), &env.shadow.stand_in].map(|shadow| globals_group(device, layout, globals, tables, env, shadow))
}

/// Group 0's bind group ([`globals_layout`]) with `shadow` as the sun's shadow map.
fn globals_group(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    globals: &wgpu::Buffer,
    (lut, cone_slice): (&EtaLutTexture, &ConeSlice),
    env: &GpuEnvironment,
    shadow: &wgpu::TextureView,
) -> wgpu::BindGroup {
    use wgpu::BindingResource::{Sampler, TextureView};
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("ambient globals"),
        layout,
        entries: &[
            wgpu::BindGroupEntry { binding: 0, resource: globals.as_entire_binding() },
            wgpu::BindGroupEntry { binding: 2, resource: TextureView(&lut.view) },
            wgpu::BindGroupEntry { binding: 3, resource: Sampler(&lut.sampler) },
            wgpu::BindGroupEntry { binding: 5, resource: TextureView(&cone_slice.view) },
            wgpu::BindGroupEntry { binding: 6, resource: TextureView(&env.view) },
            wgpu::BindGroupEntry { binding: 7, resource: Sampler(&env.sampler) },
            wgpu::BindGroupEntry { binding: 8, resource: TextureView(&env.lobe_view) },
            wgpu::BindGroupEntry { binding: 9, resource: TextureView(shadow) },
            wgpu::BindGroupEntry { binding: 10, resource: Sampler(&env.shadow.sampler) },
        ],
    })
}

/// "Over" blending: colour a·src + (1 − a)·dst; alpha (coverage) a + (1 − a)·dst.
const OVER: wgpu::BlendState = wgpu::BlendState {
    color: wgpu::BlendComponent {
        src_factor: wgpu::BlendFactor::SrcAlpha,
        dst_factor: wgpu::BlendFactor::OneMinusSrcAlpha,
        operation: wgpu::BlendOperation::Add,
    },
    alpha: wgpu::BlendComponent {
        src_factor: wgpu::BlendFactor::One,
        dst_factor: wgpu::BlendFactor::OneMinusSrcAlpha,
        operation: wgpu::BlendOperation::Add,
    },
};

impl Renderer {
    /// Builds the pipelines for colour targets of `format` and uploads the η LUT and the cone LUT's
    /// slice (the shapes of both become pipeline constants).
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        luts: &Luts,
        format: wgpu::TextureFormat,
    ) -> Result<Self, LutUploadError> {
        let lut_data = &luts.eta;
        let lut = EtaLutTexture::new(device, queue, lut_data)?;
        let cone_slice = ConeSlice::new(device, queue, &luts.cone)?;
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("ambient.wgsl"),
            source: wgpu::ShaderSource::Wgsl(crate::shaders::ambient_source().into()),
        });
        let layout = globals_layout(device);
        let globals = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("globals"),
            size: std::mem::size_of::<Globals>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let environment = GpuEnvironment::new(device, queue, None);
        let [bind_group, shadow_group] = globals_groups(device, &layout, &globals, (&lut, &cone_slice), &environment);
        let surface_layout = crate::surfaces::layout(device);
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("ambient"),
            bind_group_layouts: &[Some(&layout), Some(&surface_layout)],
            immediate_size: 0,
        });
        Ok(Renderer {
            module,
            modules: Default::default(),
            every_location: false,
            layout: pipeline_layout,
            pipelines: Default::default(),
            plain: GpuSurfaces::plain(device, queue),
            group_layout: layout,
            bind_group,
            shadow_group,
            environment,
            globals,
            lut,
            lut_spec: lut_data.spec,
            cone_slice,
            cone_spec: luts.cone.spec,
            format,
            // The embedded table cannot fail to load here unless the binary is broken; the table
            // is then sampled as it is.
            eta_from_fit: crate::default_lut::load().is_ok_and(|(embedded, _)| embedded == *lut_data),
            horizon: Default::default(),
        })
    }

    /// Sets the environment map frames with [`Frame::environment`] are lit by (`None`: none; such
    /// frames are then lit by a black sky). Its irradiance map is computed here, once.
    pub fn set_environment(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        env: Option<&ambient_core::environment::Environment>,
    ) {
        self.environment = GpuEnvironment::new(device, queue, env);
        let tables = (&self.lut, &self.cone_slice);
        [self.bind_group, self.shadow_group] =
            globals_groups(device, &self.group_layout, &self.globals, tables, &self.environment);
    }

    /// Whether an environment map is set.
    pub fn has_environment(&self) -> bool {
        self.environment.is_some()
    }

    /// The pipeline for `shading` of surfaces drawn as `faces` (with or without vertex colours),
    /// compiled now if it is not yet.
    pub fn pipeline(
        &self,
        device: &wgpu::Device,
        shading: Shading,
        faces: Faces,
        vertex_colors: bool,
    ) -> wgpu::RenderPipeline {
        let mut cache = self.pipelines.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        let key = (shading, faces, vertex_colors, !self.environment.suns().is_empty()); // suns: the map's
        cache.entry(key).or_insert_with(|| self.build(device, shading, faces, (vertex_colors, key.3))).clone()
    }

    /// This renderer with every fragment stage declaring all seven locations (slower on lavapipe, the
    /// same images): for the test that no model's read set leaves out a location it uses.
    pub fn reading_every_location(mut self) -> Self {
        self.every_location = true;
        self
    }

    /// Whether blended surfaces can be blended into this renderer's target (an `Rgba32Float`
    /// target needs the device's `FLOAT32_BLENDABLE`; without it they are drawn opaque).
    pub fn can_blend(&self, device: &wgpu::Device) -> bool {
        self.format != wgpu::TextureFormat::Rgba32Float || device.features().contains(wgpu::Features::FLOAT32_BLENDABLE)
    }

    /// The shader module whose `fs_main` reads the locations `reads` ([`crate::varyings`]),
    /// compiled once per set; every location is `self.module`'s.
    fn module_reading(&self, device: &wgpu::Device, reads: u8) -> wgpu::ShaderModule {
        if reads == crate::varyings::ALL {
            return self.module.clone();
        }
        let mut modules = self.modules.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        modules
            .entry(reads)
            .or_insert_with(|| {
                device.create_shader_module(wgpu::ShaderModuleDescriptor {
                    label: Some("ambient.wgsl"),
                    source: wgpu::ShaderSource::Wgsl(crate::shaders::ambient_source_reading(reads).into()),
                })
            })
            .clone()
    }

    fn build(
        &self,
        device: &wgpu::Device,
        shading: Shading,
        faces: Faces,
        (vertex_colors, suns): (bool, bool),
    ) -> wgpu::RenderPipeline {
        let linear = f64::from(u8::from(!self.format.is_srgb()));
        let blend = faces.blend && self.can_blend(device);
        // A model's pipeline: its constants and the locations its `fs_main` reads both come from
        // one description of the fragment stage (crate::varyings).
        let config = match shading {
            Shading::Model { model, use_color, env } => Some(crate::varyings::FragmentConfig {
                model,
                use_color,
                alpha_mask: faces.mask,
                alpha_blend: blend,
                vertex_color: vertex_colors,
                textured: faces.textured,
                uv_slot: crate::varyings::uv_slot(model, env, suns),
                eta_from_fit: self.eta_from_fit,
                env,
                suns,
            }),
            Shading::Flat | Shading::Lit => None,
        };
        let (entry, constants) = match (&config, shading) {
            (Some(c), _) => {
                let mut constants = c.constants().to_vec();
                constants.push(("LINEAR_OUTPUT", linear));
                constants.extend(self.table_constants());
                ("fs_main", constants)
            }
            (None, Shading::Lit) => ("fs_lit", vec![("LINEAR_OUTPUT", linear)]),
            (None, _) => ("fs_flat", vec![]),
        };
        // Only the constants the vertex stage uses (a stage is given no others).
        let vs_constants = config.as_ref().map_or_else(Vec::new, |c| c.vertex_constants().to_vec());
        // The model's pipelines get an `fs_main` that mentions only the locations it reads; one that
        // reads them all is `self.module`'s.
        let reads = match &config {
            Some(c) if !self.every_location => crate::varyings::fragment_reads(c),
            _ => crate::varyings::ALL,
        };
        let module = self.module_reading(device, reads);
        let mut depth = depth_state();
        if blend {
            // Blended surfaces are tested against the opaque depth but do not hide each other.
            depth.depth_write_enabled = Some(false);
        }
        device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(entry),
            layout: Some(&self.layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_main"),
                // The vertex stage reads UV_SLOT, MODEL and VERTEX_COLOR too: both stages must agree
                // where the texture coordinate and the two-cap data travel.
                compilation_options: wgpu::PipelineCompilationOptions {
                    constants: &vs_constants,
                    ..Default::default()
                },
                buffers: &[Some(GpuVertex::layout())],
            },
            // Back faces are culled where the material is single-sided (glTF `doubleSided`
            // false); the CPU reference skips them the same way.
            primitive: wgpu::PrimitiveState {
                cull_mode: faces.cull.then_some(wgpu::Face::Back),
                front_face: wgpu::FrontFace::Ccw,
                ..Default::default()
            },
            depth_stencil: Some(depth),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some(entry),
                compilation_options: wgpu::PipelineCompilationOptions { constants: &constants, ..Default::default() },
                targets: &[Some(wgpu::ColorTargetState {
                    format: self.format,
                    blend: blend.then_some(OVER),
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        })
    }

    /// The tables' shapes as the fragment stage's pipeline constants (`ETA_LUT_*`, `CONE_LUT_*` in
    /// `shaders/ambient.wgsl`): they are fixed for the renderer's life.
    fn table_constants(&self) -> [(&'static str, f64); 14] {
        let (e, c) = (self.lut_spec, self.cone_spec);
        [
            ("ETA_LUT_WIDTH", f64::from(e.width)),
            ("ETA_LUT_HEIGHT", f64::from(e.height)),
            ("ETA_LUT_N_MIN", e.n_min),
            ("ETA_LUT_N_MAX", e.n_max),
            ("ETA_LUT_THETA_MAPPING", f64::from(e.theta_mapping.shader_id())),
            ("ETA_LUT_N_MAPPING", f64::from(e.n_mapping.shader_id())),
            ("CONE_LUT_WIDTH", f64::from(c.width)),
            ("CONE_LUT_HEIGHT", f64::from(c.height)),
            ("CONE_LUT_DEPTH", f64::from(c.depth)),
            ("CONE_LUT_N_MIN", c.n_min),
            ("CONE_LUT_N_MAX", c.n_max),
            ("CONE_LUT_DELTA_MAPPING", f64::from(c.delta_mapping.shader_id())),
            ("CONE_LUT_ALPHA_MAPPING", f64::from(c.alpha_mapping.shader_id())),
            ("CONE_LUT_N_MAPPING", f64::from(c.n_mapping.shader_id())),
        ]
    }

    /// The uniform block of `frame` for a `width × height` target: the one place a [`Globals`] is
    /// built. The tables' texture coordinates of the exponent `n` are computed here, once per frame.
    pub fn globals(&self, frame: &Frame, width: u32, height: u32) -> Globals {
        let aspect = width as f32 / height.max(1) as f32;
        let m = frame.material;
        let (_, y) = self.lut_spec.texel_coords(0.0, f64::from(m.n));
        let env = frame.environment.map_or(EnvUniforms::NONE, |l| self.environment.uniforms(&l, m.n));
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
            sun_offset: 0.0,
            _pad2: 0,
            flat_color: [0.5, 0.5, 0.5, 1.0],
            horizon: self.horizon(m.n),
            env_sh: env.sh,
            env_mean: env.mean,
            env_params: env.params,
            sun_view_proj: [glam::Mat4::IDENTITY.to_cols_array_2d(); ambient_core::sun::MAX_SUNS],
            sun_dir: env.sun_dir,
            sun_power: env.sun_power,
        }
    }

    /// The packed horizon fit of `n`, rebuilt only when `n` changes (32 evaluations of η).
    fn horizon(&self, n: f32) -> [[f32; 4]; ambient_core::caps::HORIZON_VEC4S] {
        let mut cache = self.horizon.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        match *cache {
            Some((k, table)) if k == n.to_bits() => table,
            _ => {
                let table = ambient_core::caps::HorizonFit::new(f64::from(n)).packed();
                *cache = Some((n.to_bits(), table));
                table
            }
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
        lod: Option<&LodView>,
    ) {
        self.draw_in(device, queue, encoder, target, None, mesh, globals, shading, lod);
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
        lod: Option<&LodView>,
    ) {
        let surfaces = mesh.surfaces.as_ref().unwrap_or(&self.plain);
        let mut globals = *globals; // The sun's view of this mesh, for the models that read it.
        if let Shading::Model { model, env: true, .. } = shading
            && crate::sun_shadow::reads_sun(model)
        {
            let pass = (device, &self.module, &self.layout, &self.shadow_group);
            self.environment.shadow.prepare(pass, encoder, &mut globals, (mesh, lod), (surfaces, &self.plain));
        }
        let globals = &globals;
        queue.write_buffer(&self.globals, 0, bytemuck::bytes_of(globals));
        self.cone_slice.update(queue, globals.n);
        if let Shading::Model { model, env: true, .. } = shading
            && model.has_specular()
        {
            self.environment.update_lobe(queue, globals.n);
        }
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
        if let Some([x, y, w, h]) = viewport {
            pass.set_viewport(x, y, w, h, 0.0, 1.0);
        }
        pass.set_bind_group(0, &self.bind_group, &[]);
        // With levels of detail: the chosen clusters, gathered into one run per surface.
        let gathered = lod.and_then(|view| mesh.gather(queue, view));
        let draws: Vec<crate::mesh::Draw<'_>> = match &gathered {
            Some(g) => vec![crate::mesh::Draw { vertices: g.vertices, indices: g.indices, groups: &g.groups }],
            None => mesh.draws().collect(),
        };
        // The opaque and masked surfaces first, then the blended ones over them (unsorted: where
        // blended surfaces overlap, the order of their triangles decides).
        for blended in [false, true] {
            let mut current: Option<Faces> = None;
            for draw in &draws {
                pass.set_vertex_buffer(0, draw.vertices.slice(..));
                pass.set_index_buffer(draw.indices.slice(..), wgpu::IndexFormat::Uint32);
                for &(s, first, count) in draw.groups {
                    let Some(surface) = surfaces.surfaces.get(s as usize).or(self.plain.surfaces.first()) else {
                        continue;
                    };
                    if surface.faces.blend != blended {
                        continue;
                    }
                    if current != Some(surface.faces) {
                        pass.set_pipeline(&self.pipeline(device, shading, surface.faces, mesh.vertex_colors));
                        current = Some(surface.faces);
                    }
                    pass.set_bind_group(1, &surface.bind_group, &[]);
                    pass.draw_indexed(first..first + count, 0, 0..1);
                }
            }
        }
    }
}
