//! The scene's materials on the GPU: one bind group (group 1 of `shaders/ambient.wgsl`) per
//! material, holding its base-colour texture (sRGB, with mipmaps), its sampler and [`SurfaceParams`];
//! and whether it is drawn culled, blended or alpha-tested (that picks the pipeline).
//!
//! Mipmaps are made on the CPU by a 2×2 box filter in linear light (texels decoded from sRGB,
//! averaged, encoded again), the way GPU mipmap generators for sRGB textures do; an odd side takes
//! its last texel twice. An image larger than the device's texture limit starts at the first level
//! that fits (with a warning).

use std::mem::offset_of;

use ambient_core::surface::{AlphaMode, Filter, Image, SurfaceMaterial, Wrap, linear_to_srgb, srgb_to_linear};
use wgpu::util::DeviceExt;

/// Mirrored by `SurfaceParams` in `shaders/ambient.wgsl` (a test checks the layouts agree).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct SurfaceParams {
    /// `baseColorFactor` (linear RGBA).
    pub factor: [f32; 4],
    /// First row of the texture transform `(a, b, c)`, then which `TEXCOORD_n` (0 or 1).
    pub row0: [f32; 4],
    /// Second row of the texture transform `(d, e, f)`, then the alpha cutoff.
    pub row1: [f32; 4],
}

impl SurfaceParams {
    /// Field names and byte offsets, compared with the WGSL struct in a test.
    pub const FIELD_OFFSETS: [(&'static str, usize); 3] =
        [("factor", offset_of!(Self, factor)), ("row0", offset_of!(Self, row0)), ("row1", offset_of!(Self, row1))];
}

/// How a material is drawn besides its bind group: what specialises its pipeline.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Faces {
    /// Back faces culled (`doubleSided` false).
    pub cull: bool,
    /// Blended after the opaque surfaces (`BLEND`).
    pub blend: bool,
    /// Texels under the cutoff discarded (`MASK`).
    pub mask: bool,
    /// A base-colour texture is sampled (the pipeline without one has no sampling code at all).
    pub textured: bool,
}

/// One material on the GPU.
pub struct GpuSurface {
    /// Group 1's bind group.
    pub bind_group: wgpu::BindGroup,
    /// Its pipeline state.
    pub faces: Faces,
}

/// A filterable 2D float texture the fragment stage samples, at `binding`.
pub(crate) fn texture_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable: true },
            view_dimension: wgpu::TextureViewDimension::D2,
            multisampled: false,
        },
        count: None,
    }
}

/// A filtering sampler of the fragment stage, at `binding`.
pub(crate) fn sampler_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
        count: None,
    }
}

/// A uniform buffer both stages read, at `binding`.
pub(crate) fn uniform_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

/// The bind group layout of group 1 (the same entries give the same layout object: wgpu
/// deduplicates layouts, so meshes and pipelines built apart fit together).
pub fn layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("surface"),
        entries: &[uniform_entry(0), texture_entry(1), sampler_entry(2)],
    })
}

/// The mip chain of `image` (level 0 first), down to 1×1: `(width, height, byte offset)` of each
/// level in one buffer, which holds them all in order (the upload's layout), built level by level
/// from the one before without copying any.
pub fn mip_chain(image: &Image) -> (Vec<(u32, u32, usize)>, Vec<u8>) {
    let (mut w, mut h) = (image.width, image.height);
    let mut levels = vec![(w, h, 0usize)];
    let mut total = image.rgba.len();
    while w > 1 || h > 1 {
        (w, h) = ((w / 2).max(1), (h / 2).max(1));
        levels.push((w, h, total));
        total += w as usize * h as usize * 4;
    }
    let mut data = Vec::with_capacity(total);
    data.extend_from_slice(&image.rgba);
    for k in 1..levels.len() {
        let (pw, ph, po) = levels[k - 1];
        let (nw, nh, _) = levels[k];
        let (pw, ph) = (pw as usize, ph as usize);
        for y in 0..nh as usize {
            for x in 0..nw as usize {
                let mut sum = [0.0f32; 4];
                for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    let (sx, sy) = ((2 * x + dx).min(pw - 1), (2 * y + dy).min(ph - 1));
                    let i = po + 4 * (sy * pw + sx);
                    for c in 0..3 {
                        sum[c] += srgb_to_linear(data[i + c]);
                    }
                    sum[3] += f32::from(data[i + 3]) / 255.0;
                }
                for v in &sum[..3] {
                    data.push((linear_to_srgb(v / 4.0) * 255.0).round() as u8);
                }
                data.push((sum[3] / 4.0 * 255.0).round() as u8);
            }
        }
    }
    (levels, data)
}

fn address(w: Wrap) -> wgpu::AddressMode {
    match w {
        Wrap::Repeat => wgpu::AddressMode::Repeat,
        Wrap::ClampToEdge => wgpu::AddressMode::ClampToEdge,
        Wrap::MirroredRepeat => wgpu::AddressMode::MirrorRepeat,
    }
}

fn filter(f: Filter) -> wgpu::FilterMode {
    match f {
        Filter::Nearest => wgpu::FilterMode::Nearest,
        Filter::Linear => wgpu::FilterMode::Linear,
    }
}

fn mip_filter(f: Filter) -> wgpu::MipmapFilterMode {
    match f {
        Filter::Nearest => wgpu::MipmapFilterMode::Nearest,
        Filter::Linear => wgpu::MipmapFilterMode::Linear,
    }
}

/// Uploads `image` with its mipmaps (as many as `mipmaps` asks for), starting at the first level
/// within the device's limit.
fn upload(device: &wgpu::Device, queue: &wgpu::Queue, image: &Image, mipmaps: bool) -> wgpu::TextureView {
    let max = device.limits().max_texture_dimension_2d;
    let (mut levels, mut data) = mip_chain(image);
    let skip = levels.iter().position(|(w, h, _)| *w <= max && *h <= max).unwrap_or(levels.len() - 1);
    if skip > 0 {
        log::warn!(
            "image {} ({}×{}) is larger than the GPU's {max}-texel limit; drawn from its mipmap {skip}",
            image.name,
            image.width,
            image.height
        );
        let start = levels[skip].2;
        data.drain(..start);
        levels.drain(..skip);
        for l in &mut levels {
            l.2 -= start;
        }
    }
    if !mipmaps {
        levels.truncate(1);
        data.truncate(levels[0].0 as usize * levels[0].1 as usize * 4);
    }
    let (w, h, _) = levels[0];
    let texture = device.create_texture_with_data(
        queue,
        &wgpu::TextureDescriptor {
            label: Some("base colour"),
            size: wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
            mip_level_count: levels.len() as u32,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba8UnormSrgb,
            usage: wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        },
        wgpu::util::TextureDataOrder::LayerMajor,
        &data,
    );
    drop(data);
    texture.create_view(&Default::default())
}

/// The GPU form of every material of a scene, in the scene's order, then the glTF default material
/// (for primitives without one).
pub struct GpuSurfaces {
    /// One per material, then the default.
    pub surfaces: Vec<GpuSurface>,
}

impl GpuSurfaces {
    /// Uploads `materials` and the `images` their textures use (each image once, with mipmaps if
    /// any sampler of it asks for them). `faces_default`: how the default material is drawn.
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        materials: &[SurfaceMaterial],
        images: &[Image],
        default: &SurfaceMaterial,
    ) -> Self {
        let layout = layout(device);
        let white = Image { name: "white".into(), width: 1, height: 1, rgba: vec![255; 4] };
        let mut views: Vec<Option<wgpu::TextureView>> = (0..images.len()).map(|_| None).collect();
        let white_view = upload(device, queue, &white, false);
        let surfaces = materials
            .iter()
            .chain(std::iter::once(default))
            .map(|m| {
                let tex = m.texture.filter(|t| (t.image as usize) < images.len());
                let view = match tex {
                    Some(t) => {
                        let slot = &mut views[t.image as usize];
                        slot.get_or_insert_with(|| upload(device, queue, &images[t.image as usize], true)).clone()
                    }
                    None => white_view.clone(),
                };
                let s = tex.map(|t| t.sampler).unwrap_or_default();
                let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
                    label: Some("base colour"),
                    address_mode_u: address(s.wrap_s),
                    address_mode_v: address(s.wrap_t),
                    mag_filter: filter(s.mag),
                    min_filter: filter(s.min),
                    mipmap_filter: mip_filter(s.mipmap.unwrap_or(Filter::Nearest)),
                    lod_max_clamp: if s.mipmap.is_some() { 32.0 } else { 0.0 },
                    ..Default::default()
                });
                let t = tex.map_or(ambient_core::surface::IDENTITY_TRANSFORM, |t| t.transform);
                let params = SurfaceParams {
                    factor: m.base_color,
                    row0: [t[0], t[1], t[2], tex.map_or(0.0, |t| t.tex_coord as f32)],
                    row1: [t[3], t[4], t[5], m.alpha_cutoff],
                };
                let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("surface params"),
                    contents: bytemuck::bytes_of(&params),
                    usage: wgpu::BufferUsages::UNIFORM,
                });
                let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("surface"),
                    layout: &layout,
                    entries: &[
                        wgpu::BindGroupEntry { binding: 0, resource: buffer.as_entire_binding() },
                        wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::TextureView(&view) },
                        wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::Sampler(&sampler) },
                    ],
                });
                let faces = Faces {
                    cull: !m.double_sided,
                    blend: m.alpha_mode == AlphaMode::Blend,
                    mask: m.alpha_mode == AlphaMode::Mask,
                    textured: tex.is_some(),
                };
                GpuSurface { bind_group, faces }
            })
            .collect();
        GpuSurfaces { surfaces }
    }

    /// One white, opaque, double-sided surface: meshes that come without materials (tests, generated
    /// geometry drawn directly) are drawn as they always were, unculled.
    pub fn plain(device: &wgpu::Device, queue: &wgpu::Queue) -> Self {
        let m = SurfaceMaterial { double_sided: true, ..Default::default() };
        Self::new(device, queue, &[], &[], &m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 3×2 image: level 1 is 1×1, the mean in linear light of the texels its 2×2 box covers (the
    /// odd column repeated is outside it); the last level is 1×1.
    #[test]
    fn mip_levels_average_in_linear_light() {
        let px = |v: u8| [v, v, v, 255];
        let rgba: Vec<u8> = [0u8, 255, 9, 255, 0, 9].iter().flat_map(|&v| px(v)).collect();
        let (levels, data) = mip_chain(&Image { name: "t".into(), width: 3, height: 2, rgba });
        assert_eq!(levels, [(3, 2, 0), (1, 1, 24)]);
        assert_eq!(data.len(), 28);
        // Texels (0,0) (1,0) (0,1) (1,1) = 0, 255, 255, 0: mean linear 0.5, sRGB 0.7354 → 188.
        assert_eq!(data[24], 188);
        assert_eq!(data[27], 255);
    }
}
