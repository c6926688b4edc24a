//! The η LUT (2D) and the cone LUT (3D) as GPU textures: `R16Float` (filterable everywhere), the
//! linear clamp-to-edge sampler both are read with, and their uniform parameters (what the GPU
//! probes read); and the cone table's slice at one exponent ([`ConeSlice`]), which is what the
//! renderer samples instead of the 3D texture.

use std::mem::offset_of;

use ambient_core::cone_lut::ConeLut;
use ambient_core::lut::{EtaLut, StorageFormat};
use half::f16;
use wgpu::util::DeviceExt;

/// Uniform block mirrored by `EtaLutParams` in `shaders/eta_lut.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct EtaLutParams {
    /// Texels along θ and n.
    pub size: [f32; 2],
    /// Smallest exponent of the table.
    pub n_min: f32,
    /// Largest exponent of the table.
    pub n_max: f32,
    /// [`ambient_core::lut::ThetaMapping::shader_id`].
    pub theta_mapping: u32,
    /// [`ambient_core::lut::NMapping::shader_id`].
    pub n_mapping: u32,
    /// Padding to 16 bytes.
    pub _pad: [u32; 2],
}

impl EtaLutParams {
    /// Field names and byte offsets, compared with the WGSL struct in a test.
    pub const FIELD_OFFSETS: [(&'static str, usize); 6] = [
        ("size", offset_of!(Self, size)),
        ("n_min", offset_of!(Self, n_min)),
        ("n_max", offset_of!(Self, n_max)),
        ("theta_mapping", offset_of!(Self, theta_mapping)),
        ("n_mapping", offset_of!(Self, n_mapping)),
        ("_pad", offset_of!(Self, _pad)),
    ];

    /// Parameters of a table.
    pub fn of(lut: &EtaLut) -> Self {
        let s = lut.spec;
        Self {
            size: [s.width as f32, s.height as f32],
            n_min: s.n_min as f32,
            n_max: s.n_max as f32,
            theta_mapping: s.theta_mapping.shader_id(),
            n_mapping: s.n_mapping.shader_id(),
            _pad: [0; 2],
        }
    }
}

/// The sampler every η lookup uses: bilinear, clamp to edge, no mipmaps.
pub fn sampler_descriptor() -> wgpu::SamplerDescriptor<'static> {
    wgpu::SamplerDescriptor {
        label: Some("eta-lut sampler"),
        address_mode_u: wgpu::AddressMode::ClampToEdge,
        address_mode_v: wgpu::AddressMode::ClampToEdge,
        address_mode_w: wgpu::AddressMode::ClampToEdge,
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        mipmap_filter: wgpu::MipmapFilterMode::Nearest,
        ..Default::default()
    }
}

/// Why a table cannot be uploaded.
#[derive(Debug, thiserror::Error)]
pub enum LutUploadError {
    /// Only 16-bit tables are uploaded: `R32Float` is not filterable on every device.
    #[error("the η LUT must be stored as f16 to be sampled with filtering (got {0:?})")]
    Format(StorageFormat),
}

/// The uploaded table.
pub struct EtaLutTexture {
    /// The `R16Float` texture.
    pub texture: wgpu::Texture,
    /// A view of it.
    pub view: wgpu::TextureView,
    /// [`sampler_descriptor`]'s sampler.
    pub sampler: wgpu::Sampler,
    /// The uniform buffer holding [`EtaLutParams`].
    pub params: wgpu::Buffer,
}

impl EtaLutTexture {
    /// Upload `lut` (an f16 table) to the device.
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, lut: &EtaLut) -> Result<Self, LutUploadError> {
        let size = wgpu::Extent3d { width: lut.spec.width, height: lut.spec.height, depth_or_array_layers: 1 };
        let (texture, view) =
            upload_r16(device, queue, "eta-lut", size, wgpu::TextureDimension::D2, lut.spec.format, &lut.values)?;
        let sampler = device.create_sampler(&sampler_descriptor());
        let params = uniform(device, "eta-lut params", bytemuck::bytes_of(&EtaLutParams::of(lut)));
        Ok(Self { texture, view, sampler, params })
    }
}

/// Uniform block mirrored by `ConeLutParams` in `shaders/cone_lut.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct ConeLutParams {
    /// Texels along `d = δ − α`, `α` and `n`.
    pub size: [f32; 3],
    /// Smallest exponent of the table.
    pub n_min: f32,
    /// Largest exponent of the table.
    pub n_max: f32,
    /// [`ambient_core::cone_lut::DeltaMapping::shader_id`].
    pub delta_mapping: u32,
    /// [`ambient_core::cone_lut::AlphaMapping::shader_id`].
    pub alpha_mapping: u32,
    /// [`ambient_core::lut::NMapping::shader_id`].
    pub n_mapping: u32,
}

impl ConeLutParams {
    /// Field names and byte offsets, compared with the WGSL struct in a test.
    pub const FIELD_OFFSETS: [(&'static str, usize); 6] = [
        ("size", offset_of!(Self, size)),
        ("n_min", offset_of!(Self, n_min)),
        ("n_max", offset_of!(Self, n_max)),
        ("delta_mapping", offset_of!(Self, delta_mapping)),
        ("alpha_mapping", offset_of!(Self, alpha_mapping)),
        ("n_mapping", offset_of!(Self, n_mapping)),
    ];

    /// Parameters of a table.
    pub fn of(lut: &ConeLut) -> Self {
        let s = lut.spec;
        Self {
            size: [s.width as f32, s.height as f32, s.depth as f32],
            n_min: s.n_min as f32,
            n_max: s.n_max as f32,
            delta_mapping: s.delta_mapping.shader_id(),
            alpha_mapping: s.alpha_mapping.shader_id(),
            n_mapping: s.n_mapping.shader_id(),
        }
    }
}

/// The uploaded cone table: a 3D `R16Float` texture (trilinear filtering, sampled with
/// [`sampler_descriptor`]'s sampler) and its uniform parameters.
pub struct ConeLutTexture {
    /// The 3D texture.
    pub texture: wgpu::Texture,
    /// A view of it.
    pub view: wgpu::TextureView,
    /// The uniform buffer holding [`ConeLutParams`].
    pub params: wgpu::Buffer,
}

impl ConeLutTexture {
    /// Upload `lut` (an f16 table).
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, lut: &ConeLut) -> Result<Self, LutUploadError> {
        let s = lut.spec;
        let size = wgpu::Extent3d { width: s.width, height: s.height, depth_or_array_layers: s.depth };
        let (texture, view) =
            upload_r16(device, queue, "cone-lut", size, wgpu::TextureDimension::D3, s.format, &lut.values)?;
        let params = uniform(device, "cone-lut params", bytemuck::bytes_of(&ConeLutParams::of(lut)));
        Ok(Self { texture, view, params })
    }
}

/// An `R16Float` texture of `size` holding `values` (x fastest, then y, then layers), and a view of
/// it. Only f16 tables are uploaded: `R32Float` is not filterable on every device.
fn upload_r16(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    label: &str,
    size: wgpu::Extent3d,
    dimension: wgpu::TextureDimension,
    format: StorageFormat,
    values: &[f32],
) -> Result<(wgpu::Texture, wgpu::TextureView), LutUploadError> {
    if format != StorageFormat::F16 {
        return Err(LutUploadError::Format(format));
    }
    let texels: Vec<u16> = values.iter().map(|&v| f16::from_f32(v).to_bits()).collect();
    let texture = device.create_texture_with_data(
        queue,
        &wgpu::TextureDescriptor {
            label: Some(label),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension,
            format: wgpu::TextureFormat::R16Float,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        },
        wgpu::util::TextureDataOrder::LayerMajor,
        bytemuck::cast_slice(&texels),
    );
    let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
    Ok((texture, view))
}

/// A uniform buffer holding `contents`.
fn uniform(device: &wgpu::Device, label: &str, contents: &[u8]) -> wgpu::Buffer {
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some(label),
        contents,
        usage: wgpu::BufferUsages::UNIFORM,
    })
}

/// The cone table at one exponent `n`, a 2D `R16Float` texture: texel `(j, i)` is the 3D table's
/// `(j, i)` interpolated linearly between the two layers around `n`, which is the trilinear
/// filter's interpolation along `n` done once per exponent instead of per pixel: the renderer's
/// exponent is one uniform per frame, and a fragment then reads four texels instead of eight
/// (docs/notebook/renderer.md#fewer-loads-per-fragment). The only difference
/// to the 3D fetch is one more rounding to f16 of the interpolated value (at most 2.5·10⁻⁴ for
/// values in `[0, 1]`).
pub struct ConeSlice {
    texture: wgpu::Texture,
    /// A view of the slice.
    pub view: wgpu::TextureView,
    /// The 3D table's values (f16-representable, as the 3D texture holds them).
    values: Vec<f32>,
    spec: ambient_core::cone_lut::ConeLutSpec,
    /// Bits of the exponent the texture holds now.
    current: std::sync::Mutex<Option<u32>>,
}

impl ConeSlice {
    /// The slice texture of `lut` (an f16 table), holding the first layer until the first
    /// [`ConeSlice::update`] (every draw updates it before it samples).
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, lut: &ConeLut) -> Result<Self, LutUploadError> {
        let s = lut.spec;
        let size = wgpu::Extent3d { width: s.width, height: s.height, depth_or_array_layers: 1 };
        let layer = (s.width * s.height) as usize;
        let (texture, view) = upload_r16(
            device,
            queue,
            "cone-lut slice",
            size,
            wgpu::TextureDimension::D2,
            s.format,
            &lut.values[..layer.min(lut.values.len())],
        )?;
        // An f16 table's values are f16 already (`ConeLut::values` is rounded to its format).
        Ok(Self { texture, view, values: lut.values.clone(), spec: s, current: std::sync::Mutex::new(None) })
    }

    /// The slice's texels at `n` (f16 bits, x fastest): layers `k` and `k + 1` around the
    /// continuous layer coordinate of `n` (`ConeLutSpec::texel_coords`, clamped to the table's
    /// range as the sampler clamps), mixed by its fraction.
    pub fn texels(values: &[f32], spec: ambient_core::cone_lut::ConeLutSpec, n: f32) -> Vec<u16> {
        let (_, _, z) = spec.texel_coords(0.0, 0.0, f64::from(n));
        let last = spec.depth.saturating_sub(1) as usize;
        let z = z.clamp(0.0, last as f64);
        let k0 = (z.floor() as usize).min(last);
        let k1 = (k0 + 1).min(last);
        let t = (z - k0 as f64) as f32;
        let layer = (spec.width * spec.height) as usize;
        let (a, b) = (&values[k0 * layer..(k0 + 1) * layer], &values[k1 * layer..(k1 + 1) * layer]);
        a.iter().zip(b).map(|(&a, &b)| f16::from_f32(a + (b - a) * t).to_bits()).collect()
    }

    /// Refills the slice for `n` when it holds another exponent. The write lands before the next
    /// submitted command buffer, so (as the renderer's uniforms) one exponent per submit.
    pub fn update(&self, queue: &wgpu::Queue, n: f32) {
        let mut current = self.current.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        if *current == Some(n.to_bits()) {
            return;
        }
        let texels = Self::texels(&self.values, self.spec, n);
        queue.write_texture(
            self.texture.as_image_copy(),
            bytemuck::cast_slice(&texels),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(2 * self.spec.width),
                rows_per_image: Some(self.spec.height),
            },
            wgpu::Extent3d { width: self.spec.width, height: self.spec.height, depth_or_array_layers: 1 },
        );
        *current = Some(n.to_bits());
    }
}
