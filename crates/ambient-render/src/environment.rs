//! An environment map on the GPU (docs/design.md §7): its irradiance map as an `Rgba16Float` cube
//! texture (computed once per map on the CPU, [`Environment::irradiance_cube`]; half floats keep
//! 11 bits, 5·10⁻⁴ relative, and are filterable on every device; a cube map is read with the
//! normal itself, where an equirectangular one costs an `atan2` and an `acos` per fragment), its
//! sampler, and the map's SH coefficients for the rotation drawn last (recomputed only when the
//! rotation changes: rotating costs no upload and no re-bake; the lookup turns the normal).

use ambient_core::environment::{Environment, Rgb};
use ambient_core::sh::COEFFICIENTS;
use wgpu::util::DeviceExt;

/// How an environment lights a frame: its rotation about +Y and its intensity (a scale of the
/// map's radiance).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnvLight {
    /// Degrees, by the right-hand rule about +Y (+X towards −Z).
    pub rotation_deg: f32,
    /// Scale of the radiance.
    pub intensity: f32,
}

impl Default for EnvLight {
    fn default() -> Self {
        EnvLight { rotation_deg: 0.0, intensity: 1.0 }
    }
}

/// The environment's part of the uniform block, as `Globals` carries it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnvUniforms {
    /// `L_lm` of the turned map × intensity (rgb, w unused).
    pub sh: [[f32; 4]; COEFFICIENTS],
    /// The mean radiance × intensity (rgb, w unused).
    pub mean: [f32; 4],
    /// `(cos D, sin D, intensity, 0)` of the rotation `D`.
    pub params: [f32; 4],
}

impl EnvUniforms {
    /// No environment: all zero.
    pub const NONE: EnvUniforms = EnvUniforms { sh: [[0.0; 4]; COEFFICIENTS], mean: [0.0; 4], params: [0.0; 4] };
}

/// The uploaded environment (or a black 1×1 stand-in, so that the bind group is always whole).
pub struct GpuEnvironment {
    /// The irradiance map's view.
    pub view: wgpu::TextureView,
    /// Its sampler.
    pub sampler: wgpu::Sampler,
    /// The map's SH source and mean (`None` for the stand-in).
    source: Option<(Environment, Rgb)>,
    /// The SH of the last rotation (bits of the angle in radians).
    last: std::sync::Mutex<Option<(u64, [Rgb; COEFFICIENTS])>>,
}

/// The SH projection's copy: 64 rows (what [`Environment::sh`] sums over).
const SH_HEIGHT: u32 = 64;

/// Texels a side of the irradiance cube: 32 (2.8° at a face's centre, as fine as the 128 × 64
/// equirectangular grid; the cosine convolution is smooth, tested against the exact irradiance).
pub const CUBE_SIZE: u32 = 32;

impl GpuEnvironment {
    /// Uploads `env`'s irradiance map (`None`: the black stand-in).
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, env: Option<&Environment>) -> GpuEnvironment {
        let (size, texels) = match env {
            Some(e) => (CUBE_SIZE, e.irradiance_cube(CUBE_SIZE)),
            None => (1, vec![[0.0; 3]; 6]),
        };
        let data: Vec<u16> =
            texels.iter().flat_map(|t| [t[0], t[1], t[2], 1.0]).map(|x| half::f16::from_f32(x).to_bits()).collect();
        let texture = device.create_texture_with_data(
            queue,
            &wgpu::TextureDescriptor {
                label: Some("environment irradiance"),
                size: wgpu::Extent3d { width: size, height: size, depth_or_array_layers: 6 },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: wgpu::TextureFormat::Rgba16Float,
                usage: wgpu::TextureUsages::TEXTURE_BINDING,
                view_formats: &[],
            },
            wgpu::util::TextureDataOrder::LayerMajor,
            bytemuck::cast_slice(&data),
        );
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("environment"),
            address_mode_u: wgpu::AddressMode::ClampToEdge,
            address_mode_v: wgpu::AddressMode::ClampToEdge,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        GpuEnvironment {
            view: texture.create_view(&wgpu::TextureViewDescriptor {
                dimension: Some(wgpu::TextureViewDimension::Cube),
                ..Default::default()
            }),
            sampler,
            source: env.map(|e| (e.downsampled(SH_HEIGHT), e.mean())),
            last: Default::default(),
        }
    }

    /// Whether a map was uploaded.
    pub fn is_some(&self) -> bool {
        self.source.is_some()
    }

    /// The uniforms of `light` (all zero without a map).
    pub fn uniforms(&self, light: &EnvLight) -> EnvUniforms {
        let Some((source, mean)) = &self.source else { return EnvUniforms::NONE };
        let rotation = f64::from(light.rotation_deg).to_radians();
        let sh = {
            let mut last = self.last.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
            match *last {
                Some((bits, sh)) if bits == rotation.to_bits() => sh,
                _ => {
                    let sh = source.sh(rotation);
                    *last = Some((rotation.to_bits(), sh));
                    sh
                }
            }
        };
        let k = light.intensity;
        let (sin, cos) = rotation.sin_cos();
        EnvUniforms {
            sh: sh.map(|c| [c[0] * k, c[1] * k, c[2] * k, 0.0]),
            mean: [mean[0] * k, mean[1] * k, mean[2] * k, 0.0],
            params: [cos as f32, sin as f32, k, 0.0],
        }
    }
}

/// The bind group layout entries of the map (6) and its sampler (7): both stages read them
/// (lambert-cone's vertex stage reads the irradiance around the bent normal).
pub(crate) fn layout_entries() -> [wgpu::BindGroupLayoutEntry; 2] {
    let both = wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT;
    [
        wgpu::BindGroupLayoutEntry {
            binding: 6,
            visibility: both,
            ty: wgpu::BindingType::Texture {
                sample_type: wgpu::TextureSampleType::Float { filterable: true },
                view_dimension: wgpu::TextureViewDimension::Cube,
                multisampled: false,
            },
            count: None,
        },
        wgpu::BindGroupLayoutEntry {
            binding: 7,
            visibility: both,
            ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
            count: None,
        },
    ]
}
