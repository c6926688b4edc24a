//! An environment map on the GPU (docs/design.md §7): its irradiance map as an `Rgba16Float` cube
//! texture (computed once per map on the CPU, [`Environment::irradiance_cube`]; half floats keep
//! 11 bits, 5·10⁻⁴ relative, and are filterable on every device; a cube map is read with the
//! normal itself, where an equirectangular one costs an `atan2` and an `acos` per fragment), its
//! sampler, and the map's SH coefficients for the rotation drawn last (recomputed only when the
//! rotation changes: rotating costs no upload and no re-bake; the lookup turns the normal).
//!
//! The Phong models' specular reads the map prefiltered with the lobe of the frame's exponent
//! ([`ambient_core::lobe_map`]): one `Rgba16Float` cube texture [`lobe_map::MAX_CUBE_SIZE`] a
//! side with its mip levels, the prefiltered map written into the level whose size the exponent
//! needs when the exponent changes (the shader reads that level, `env_params.w`); the other levels
//! are never read. Made only for frames that draw a specular model under the map.

use ambient_core::environment::{Environment, Rgb};
use ambient_core::lobe_map;
use ambient_core::sh::COEFFICIENTS;
use ambient_core::sun::{self, MAX_SUNS, Sun};

use crate::sun_shadow::SunShadow;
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
    /// `(cos D, sin D, intensity, L)` of the rotation `D`, `L` the lobe map's mip level
    /// ([`lobe_level`]).
    pub params: [f32; 4],
    /// The direction towards each sun, turned (xyz), and its angular radius (w).
    pub sun_dir: [[f32; 4]; MAX_SUNS],
    /// Each sun's power × intensity (rgb) and a shadow-map texel in texture coordinates (w); all
    /// zero past the last sun.
    pub sun_power: [[f32; 4]; MAX_SUNS],
}

impl EnvUniforms {
    /// No environment: all zero.
    pub const NONE: EnvUniforms = EnvUniforms {
        sh: [[0.0; 4]; COEFFICIENTS],
        mean: [0.0; 4],
        params: [0.0; 4],
        sun_dir: [[0.0; 4]; MAX_SUNS],
        sun_power: [[0.0; 4]; MAX_SUNS],
    };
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
    /// The lobe map's texture (a 1×1 stand-in without a map) and its cube view.
    lobe: wgpu::Texture,
    /// The cube view of every level of `lobe`.
    pub lobe_view: wgpu::TextureView,
    /// The copy the lobe map is summed from (256 rows at most, what [`lobe_map`] reads).
    lobe_source: Option<Environment>,
    /// The exponent whose lobe map the texture holds (bits of `n`).
    lobe_n: std::sync::Mutex<Option<u32>>,
    /// The map's suns, split off ([`ambient_core::sun`]): the SH source is then the rest.
    suns: Vec<Sun>,
    /// The suns' shadow maps (a stand-in without a sun).
    pub shadow: SunShadow,
}

/// The mip level of the lobe texture that holds the map of exponent `n`.
pub fn lobe_level(n: f32) -> u32 {
    (lobe_map::MAX_CUBE_SIZE / lobe_map::cube_size(f64::from(n))).trailing_zeros()
}

/// The lobe texture's mip levels: [`lobe_map::MAX_CUBE_SIZE`] down to [`lobe_map::MIN_CUBE_SIZE`].
const LOBE_LEVELS: u32 = (lobe_map::MAX_CUBE_SIZE / lobe_map::MIN_CUBE_SIZE).trailing_zeros() + 1;

/// Half floats of linear RGB (alpha 1), as the cube textures hold them.
fn half_texels(texels: &[Rgb]) -> Vec<u16> {
    texels.iter().flat_map(|t| [t[0], t[1], t[2], 1.0]).map(|x| half::f16::from_f32(x).to_bits()).collect()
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
        let data = half_texels(&texels);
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
        let (lobe_size, levels) = if env.is_some() { (lobe_map::MAX_CUBE_SIZE, LOBE_LEVELS) } else { (1, 1) };
        let lobe = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("environment lobe"),
            size: wgpu::Extent3d { width: lobe_size, height: lobe_size, depth_or_array_layers: 6 },
            mip_level_count: levels,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba16Float,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        let cube =
            wgpu::TextureViewDescriptor { dimension: Some(wgpu::TextureViewDimension::Cube), ..Default::default() };
        // With suns split off, the blocked light's SH and the lobe map are the rest's; the
        // irradiance map and the mean stay the whole map's.
        let split = env.and_then(sun::split);
        if let (Some(e), Some(s)) = (env, &split) {
            for sun in &s.suns {
                let d = sun.direction;
                log::info!(
                    "{}: a sun split off as a shadowed light: {:.0} % of the light, {:.2}° in radius, towards ({:.3}, {:.3}, {:.3}) before the rotation",
                    e.name,
                    100.0 * sun.share,
                    sun.radius.to_degrees(),
                    d.x,
                    d.y,
                    d.z
                );
            }
        }
        let rest = split.as_ref().map(|s| &s.rest).or(env);
        GpuEnvironment {
            view: texture.create_view(&cube),
            sampler,
            source: rest.zip(env).map(|(r, e)| (r.downsampled(SH_HEIGHT), e.mean())),
            last: Default::default(),
            lobe_view: lobe.create_view(&cube),
            lobe,
            lobe_source: rest.map(|r| r.downsampled(lobe_map::MAX_SOURCE_HEIGHT)),
            lobe_n: Default::default(),
            shadow: SunShadow::new(device, split.as_ref().map_or(0, |s| s.suns.len() as u32)),
            suns: split.map_or_else(Vec::new, |s| s.suns),
        }
    }

    /// The map's suns split off (none where it has none).
    pub fn suns(&self) -> &[Sun] {
        &self.suns
    }

    /// Makes the lobe texture hold the prefiltered map of exponent `n` (at level [`lobe_level`]),
    /// unless it already does; nothing without a map.
    pub fn update_lobe(&self, queue: &wgpu::Queue, n: f32) {
        let Some(source) = &self.lobe_source else { return };
        let mut held = self.lobe_n.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        if *held == Some(n.to_bits()) {
            return;
        }
        let (size, texels) = lobe_map::prefiltered_cube(source, f64::from(n));
        let data = half_texels(&texels);
        queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &self.lobe,
                mip_level: lobe_level(n),
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            bytemuck::cast_slice(&data),
            wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(size * 8), rows_per_image: Some(size) },
            wgpu::Extent3d { width: size, height: size, depth_or_array_layers: 6 },
        );
        *held = Some(n.to_bits());
    }

    /// Whether a map was uploaded.
    pub fn is_some(&self) -> bool {
        self.source.is_some()
    }

    /// The uniforms of `light` at exponent `n` (all zero without a map).
    pub fn uniforms(&self, light: &EnvLight, n: f32) -> EnvUniforms {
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
        let (mut sun_dir, mut sun_power) = ([[0.0; 4]; MAX_SUNS], [[0.0; 4]; MAX_SUNS]);
        for (i, s) in self.suns.iter().enumerate() {
            let d = ambient_core::environment::rotate_y(s.direction, rotation).as_vec3();
            let p = s.power;
            sun_dir[i] = [d.x, d.y, d.z, s.radius as f32];
            sun_power[i] = [p[0] * k, p[1] * k, p[2] * k, 1.0 / crate::sun_shadow::SIZE as f32];
        }
        EnvUniforms {
            sh: sh.map(|c| [c[0] * k, c[1] * k, c[2] * k, 0.0]),
            mean: [mean[0] * k, mean[1] * k, mean[2] * k, 0.0],
            params: [cos as f32, sin as f32, k, lobe_level(n) as f32],
            sun_dir,
            sun_power,
        }
    }
}

/// The bind group layout entries of the map (6), its sampler (7) and the lobe map (8): both stages
/// read them (lambert-cone's vertex stage reads the irradiance around the bent normal).
pub(crate) fn layout_entries() -> [wgpu::BindGroupLayoutEntry; 3] {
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
        wgpu::BindGroupLayoutEntry {
            binding: 8,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Texture {
                sample_type: wgpu::TextureSampleType::Float { filterable: true },
                view_dimension: wgpu::TextureViewDimension::Cube,
                multisampled: false,
            },
            count: None,
        },
    ]
}
