//! The shadow maps of an environment's suns ([`ambient_core::sun`], docs/design.md §7), one layer each: the
//! scene's depth seen from the sun, orthographic over the scene's bounding sphere,
//! [`SIZE`]² `Depth32Float`, drawn by the renderer (`vs_shadow`, and `fs_shadow` for
//! alpha-tested surfaces, which discards the cut-away texels as the ground truth's rays pass
//! them) before a frame that reads it, and kept while the sun's direction and the scene stay the
//! same: rotating the environment redraws it, a depth-only pass. Blended surfaces cast no shadow.
//!
//! The lookup (`sun_lit` in `shaders/ambient.wgsl`) offsets the point along its normal by
//! [`NORMAL_OFFSET_TEXELS`] texels and makes one bilinear comparison (the 2 × 2 texels around it): a
//! penumbra a texel wide, against the real sun's `distance × tan(radius)`
//! (docs/design.md §7 on why not a penumbra from a blocker search).

use glam::{Mat4, Vec3};

/// The shadow maps' format (their own: the frame's depth buffer need not match it).
pub const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// Texels a side of the shadow map.
pub const SIZE: u32 = 2048;
/// How far a looked-up point is moved along its normal, in shadow-map texels (against acne on
/// surfaces lit at a grazing angle).
pub const NORMAL_OFFSET_TEXELS: f32 = 1.5;

/// The suns' shadow maps, one layer each (or a 1×1 stand-in without a sun, so that the bind group
/// is always whole).
pub struct SunShadow {
    /// The array view the lookup reads.
    view: wgpu::TextureView,
    /// One view per layer, the shadow passes' attachments.
    layers: Vec<wgpu::TextureView>,
    /// A 1×1 map bound in the shadow pass's own group 0 (a texture cannot be drawn into while
    /// the pass's bind group holds it for sampling).
    pub stand_in: wgpu::TextureView,
    /// The comparison sampler the lookup filters with.
    pub sampler: wgpu::Sampler,
    /// The first sun's direction, the bounds, the triangle count and the levels' threshold (−1:
    /// none) the maps were drawn for (bits; the suns turn together).
    drawn: std::sync::Mutex<Option<[u32; 11]>>,
    /// The shadow pipelines by (alpha-tested, textured, layer).
    pipelines: std::sync::Mutex<std::collections::HashMap<(bool, bool, u32), wgpu::RenderPipeline>>,
}

/// The light's view of a scene: world → the shadow map's clip space, and the size of one texel in
/// world units.
pub fn light_view(bounds: (Vec3, Vec3), towards_sun: Vec3) -> (Mat4, f32) {
    let (centre, radius) = bounding_sphere(bounds);
    let up = if towards_sun.y.abs() > 0.99 { Vec3::X } else { Vec3::Y };
    let view = glam::camera::rh::view::look_at_mat4(centre + towards_sun * 2.0 * radius, centre, up);
    let proj = glam::camera::rh::proj::directx::orthographic(-radius, radius, -radius, radius, radius, 3.0 * radius);
    (proj * view, 2.0 * radius / SIZE as f32)
}

/// The view the levels of detail of a shadow map are chosen for, of a scene within `bounds` and
/// a sun `towards_sun` (unit), at `threshold` texels ([`ambient_core::lod::LodView::orthographic`]):
/// the map holds the scene's bounding sphere, so nothing is culled, and the choice barely depends
/// on the sun.
pub fn lod_view(bounds: (Vec3, Vec3), towards_sun: Vec3, threshold: f32) -> ambient_core::lod::LodView {
    let (view_proj, texel) = light_view(bounds, towards_sun);
    let (centre, radius) = bounding_sphere(bounds);
    ambient_core::lod::LodView::orthographic(centre, radius, towards_sun, view_proj, texel, threshold)
}

/// The sphere the shadow map holds: the bounds' centre and half their diagonal.
fn bounding_sphere(bounds: (Vec3, Vec3)) -> (Vec3, f32) {
    ((bounds.0 + bounds.1) * 0.5, ((bounds.1 - bounds.0).length() * 0.5).max(1e-6))
}

/// A depth texture `size`² of `layers` layers: its array view and one view per layer.
fn depth_texture(device: &wgpu::Device, size: u32, layers: u32) -> (wgpu::TextureView, Vec<wgpu::TextureView>) {
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("sun shadow"),
        size: wgpu::Extent3d { width: size, height: size, depth_or_array_layers: layers },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: FORMAT,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::RENDER_ATTACHMENT,
        view_formats: &[],
    });
    let array =
        wgpu::TextureViewDescriptor { dimension: Some(wgpu::TextureViewDimension::D2Array), ..Default::default() };
    let layer = |k| wgpu::TextureViewDescriptor {
        dimension: Some(wgpu::TextureViewDimension::D2),
        base_array_layer: k,
        array_layer_count: Some(1),
        ..Default::default()
    };
    (texture.create_view(&array), (0..layers).map(|k| texture.create_view(&layer(k))).collect())
}

impl SunShadow {
    /// Shadow maps for `suns` suns (0: the stand-in).
    pub fn new(device: &wgpu::Device, suns: u32) -> SunShadow {
        let (stand_in, _) = depth_texture(device, 1, 1);
        let (view, layers) = if suns > 0 { depth_texture(device, SIZE, suns) } else { (stand_in.clone(), Vec::new()) };
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("sun shadow"),
            address_mode_u: wgpu::AddressMode::ClampToEdge,
            address_mode_v: wgpu::AddressMode::ClampToEdge,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            compare: Some(wgpu::CompareFunction::LessEqual),
            ..Default::default()
        });
        SunShadow { view, layers, stand_in, sampler, drawn: Default::default(), pipelines: Default::default() }
    }

    /// The depth array view the lookup reads.
    pub fn view(&self) -> &wgpu::TextureView {
        &self.view
    }

    /// Records the shadow pass of sun `layer` over `draws` (a mesh's chunks, with their surfaces
    /// `surfaces`, the renderer's plain one for an unknown index) into `encoder`, with group 0
    /// `group0` (whose globals hold the lights' views), the pipelines built from the renderer's
    /// `module` on first use.
    #[allow(clippy::too_many_arguments)]
    fn draw(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        (module, layout): (&wgpu::ShaderModule, &wgpu::PipelineLayout),
        group0: &wgpu::BindGroup,
        (layer, draws): (u32, &[crate::mesh::Draw<'_>]),
        surfaces: &crate::surfaces::GpuSurfaces,
        plain: &crate::surfaces::GpuSurfaces,
    ) {
        let mut pass = self.begin(encoder, layer);
        pass.set_bind_group(0, group0, &[]);
        let mut current = None;
        for draw in draws {
            pass.set_vertex_buffer(0, draw.vertices.slice(..));
            pass.set_index_buffer(draw.indices.slice(..), wgpu::IndexFormat::Uint32);
            for &(s, first, count) in draw.groups {
                let Some(surface) = surfaces.surfaces.get(s as usize).or(plain.surfaces.first()) else { continue };
                if surface.faces.blend {
                    continue;
                }
                let key = (surface.faces.mask, surface.faces.mask && surface.faces.textured, layer);
                if current != Some(key) {
                    pass.set_pipeline(&self.pipeline(device, module, layout, key));
                    current = Some(key);
                }
                pass.set_bind_group(1, &surface.bind_group, &[]);
                pass.draw_indexed(first..first + count, 0, 0..1);
            }
        }
    }

    /// The shadow pipeline of opaque (`mask` false) or alpha-tested surfaces (with or without a
    /// texture), compiled on first use.
    fn pipeline(
        &self,
        device: &wgpu::Device,
        module: &wgpu::ShaderModule,
        layout: &wgpu::PipelineLayout,
        (mask, textured, layer): (bool, bool, u32),
    ) -> wgpu::RenderPipeline {
        let mut cache = self.pipelines.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        cache
            .entry((mask, textured, layer))
            .or_insert_with(|| {
                let constants = [("TEXTURED", f64::from(u8::from(textured)))];
                let vs_constants = [("SHADOW_LAYER", f64::from(layer))];
                device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                    label: Some("sun shadow"),
                    layout: Some(layout),
                    vertex: wgpu::VertexState {
                        module,
                        entry_point: Some("vs_shadow"),
                        compilation_options: wgpu::PipelineCompilationOptions {
                            constants: &vs_constants,
                            ..Default::default()
                        },
                        buffers: &[Some(crate::mesh::GpuVertex::layout())],
                    },
                    // Both faces: a single-sided surface seen from behind by the sun still blocks it.
                    primitive: wgpu::PrimitiveState { cull_mode: None, ..Default::default() },
                    depth_stencil: Some(depth_state()),
                    multisample: Default::default(),
                    fragment: mask.then_some(wgpu::FragmentState {
                        module,
                        entry_point: Some("fs_shadow"),
                        compilation_options: wgpu::PipelineCompilationOptions {
                            constants: &constants,
                            ..Default::default()
                        },
                        targets: &[],
                    }),
                    multiview_mask: None,
                    cache: None,
                })
            })
            .clone()
    }

    /// For a frame of `mesh` lit by suns (`globals.sun_power[k].w` > 0): each light's view of the
    /// mesh and the normal offset into `globals`, and the maps drawn into `encoder` (with the
    /// renderer's module, layout and shadow-pass group 0) where they do not hold those views. With
    /// the frame's levels of detail (`lod`, whose threshold is in pixels) the maps draw the mesh's
    /// levels whose error is at most that many of the map's texels ([`lod_view`]); without, every
    /// triangle.
    pub(crate) fn prepare(
        &self,
        (device, module, layout, group0): (&wgpu::Device, &wgpu::ShaderModule, &wgpu::PipelineLayout, &wgpu::BindGroup),
        encoder: &mut wgpu::CommandEncoder,
        globals: &mut crate::globals::Globals,
        (mesh, lod): (&crate::mesh::GpuMesh, Option<&ambient_core::lod::LodView>),
        (surfaces, plain): (&crate::surfaces::GpuSurfaces, &crate::surfaces::GpuSurfaces),
    ) {
        let suns = self.layers.len().min(globals.sun_power.iter().take_while(|p| p[3] > 0.0).count());
        if suns == 0 {
            return;
        }
        for k in 0..suns {
            let (view_proj, texel) = light_view(mesh.bounds, glam::Vec4::from(globals.sun_dir[k]).truncate());
            globals.sun_view_proj[k] = view_proj.to_cols_array_2d();
            // The same for every sun: the texel's size depends on the bounds only.
            globals.sun_offset = NORMAL_OFFSET_TEXELS * texel;
        }
        let (d, (lo, hi)) = (globals.sun_dir[0], mesh.bounds);
        let lod = lod.map(|v| v.threshold_px);
        let threshold = lod.unwrap_or(-1.0);
        let key = [d[0], d[1], d[2], lo.x, lo.y, lo.z, hi.x, hi.y, hi.z, mesh.triangle_count() as f32, threshold]
            .map(f32::to_bits);
        if self.needs_drawing(key) {
            let towards = glam::Vec4::from(d).truncate();
            let gathered = lod.and_then(|t| mesh.gather_shadow(device, &lod_view(mesh.bounds, towards, t)));
            let draws: Vec<crate::mesh::Draw<'_>> = match &gathered {
                Some(g) => vec![crate::mesh::Draw { vertices: g.vertices, indices: &g.indices, groups: &g.groups }],
                None => mesh.draws().collect(),
            };
            for k in 0..suns {
                self.draw(device, encoder, (module, layout), group0, (k as u32, &draws), surfaces, plain);
            }
        }
    }

    /// Whether the maps must be drawn for `key` (the first sun's direction, the scene's bounds,
    /// triangle count and levels' threshold, as bits) before a frame reads them; marks them drawn. Never for the
    /// stand-in.
    fn needs_drawing(&self, key: [u32; 11]) -> bool {
        let mut drawn = self.drawn.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        if self.layers.is_empty() || *drawn == Some(key) {
            return false;
        }
        *drawn = Some(key);
        true
    }

    /// Begins the shadow pass of sun `layer` into `encoder`: its map cleared to the far plane.
    fn begin<'e>(&self, encoder: &'e mut wgpu::CommandEncoder, layer: u32) -> wgpu::RenderPass<'e> {
        encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("sun shadow"),
            color_attachments: &[],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &self.layers[layer as usize],
                depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Store }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        })
    }
}

/// Whether `model` reads the sun's shadow under an environment: the models whose diffuse is the
/// generalised Lambert's (`E_0(N)` less the blocked light: the sun's share of it is the shadow's).
pub fn reads_sun(model: ambient_core::models::Model) -> bool {
    use ambient_core::models::Model::{Lambert, Phong, PhongCaps, PhongCone};
    matches!(model, Lambert | Phong | PhongCone | PhongCaps)
}

/// The shadow pass's depth state: nearer wins, depth written, slope-scaled bias against acne
/// where the sun grazes a surface.
pub(crate) fn depth_state() -> wgpu::DepthStencilState {
    wgpu::DepthStencilState {
        format: FORMAT,
        depth_write_enabled: Some(true),
        depth_compare: Some(wgpu::CompareFunction::Less),
        stencil: Default::default(),
        bias: wgpu::DepthBiasState { constant: 0, slope_scale: 1.5, clamp: 0.0 },
    }
}

/// The bind group layout entries of the map (9) and its comparison sampler (10).
pub(crate) fn layout_entries() -> [wgpu::BindGroupLayoutEntry; 2] {
    [
        wgpu::BindGroupLayoutEntry {
            binding: 9,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Texture {
                sample_type: wgpu::TextureSampleType::Depth,
                view_dimension: wgpu::TextureViewDimension::D2Array,
                multisampled: false,
            },
            count: None,
        },
        wgpu::BindGroupLayoutEntry {
            binding: 10,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Comparison),
            count: None,
        },
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_light_view_holds_the_scene_and_looks_from_the_sun() {
        let bounds = (Vec3::new(-1.0, 0.0, -2.0), Vec3::new(3.0, 1.0, 2.0));
        let sun = Vec3::new(0.3, 0.8, -0.5).normalize();
        let (m, texel) = light_view(bounds, sun);
        // Every corner of the box inside the clip volume (x, y in [−1, 1], depth in [0, 1]).
        for k in 0..8 {
            let p = Vec3::new(
                if k & 1 == 0 { bounds.0.x } else { bounds.1.x },
                if k & 2 == 0 { bounds.0.y } else { bounds.1.y },
                if k & 4 == 0 { bounds.0.z } else { bounds.1.z },
            );
            let c = m.project_point3(p);
            assert!(c.x.abs() <= 1.0 && c.y.abs() <= 1.0 && (0.0..=1.0).contains(&c.z), "corner {p} at {c}");
        }
        // Nearer the sun is nearer in depth.
        let centre = (bounds.0 + bounds.1) * 0.5;
        assert!(m.project_point3(centre + sun * 0.5).z < m.project_point3(centre).z);
        assert!((texel - (bounds.1 - bounds.0).length() / SIZE as f32).abs() < 1e-6);
    }
}
