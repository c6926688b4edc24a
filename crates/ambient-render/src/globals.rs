//! The uniform block every scene pipeline reads: [`Globals`], mirrored by `Globals` in
//! `shaders/ambient.wgsl` (a test checks the layouts agree), built by `Renderer::globals`.

use std::mem::offset_of;

use ambient_core::sun::MAX_SUNS;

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
    /// How far a point looked up in a sun's shadow map moves along its normal (world units; set
    /// by `Renderer::draw_in`).
    pub sun_offset: f32,
    /// Padding.
    pub _pad2: u32,
    /// Colour of the flat pipeline.
    pub flat_color: [f32; 4],
    /// `(n+1)·η` of the current `n` against `N·V`, for `phong-caps`
    /// ([`ambient_core::caps::HorizonFit::packed`]).
    pub horizon: [[f32; 4]; ambient_core::caps::HORIZON_VEC4S],
    /// The environment's SH coefficients, turned and scaled ([`crate::environment::EnvUniforms`]).
    pub env_sh: [[f32; 4]; ambient_core::sh::COEFFICIENTS],
    /// Its mean radiance.
    pub env_mean: [f32; 4],
    /// `(cos D, sin D, intensity, L)` of the rotation `D`, `L` the lobe map's level.
    pub env_params: [f32; 4],
    /// World → each sun's shadow map's clip space ([`crate::sun_shadow::light_view`]; set by
    /// `Renderer::draw_in`, which knows the scene's bounds).
    pub sun_view_proj: [[[f32; 4]; 4]; MAX_SUNS],
    /// The direction towards each of the environment's suns, turned (xyz), and its angular
    /// radius (w, radians).
    pub sun_dir: [[f32; 4]; MAX_SUNS],
    /// Each sun's power × intensity (rgb), and one shadow-map texel in texture coordinates (w; 0:
    /// no sun from this one on).
    pub sun_power: [[f32; 4]; MAX_SUNS],
}

impl Globals {
    /// Field names and byte offsets, compared with the WGSL struct in a test.
    pub const FIELD_OFFSETS: [(&'static str, usize); 19] = [
        ("view_proj", offset_of!(Self, view_proj)),
        ("eye", offset_of!(Self, eye)),
        ("exposure", offset_of!(Self, exposure)),
        ("i_a", offset_of!(Self, i_a)),
        ("k_a", offset_of!(Self, k_a)),
        ("k_d", offset_of!(Self, k_d)),
        ("k_s", offset_of!(Self, k_s)),
        ("n", offset_of!(Self, n)),
        ("eta_v", offset_of!(Self, eta_v)),
        ("sun_offset", offset_of!(Self, sun_offset)),
        ("_pad2", offset_of!(Self, _pad2)),
        ("flat_color", offset_of!(Self, flat_color)),
        ("horizon", offset_of!(Self, horizon)),
        ("env_sh", offset_of!(Self, env_sh)),
        ("env_mean", offset_of!(Self, env_mean)),
        ("env_params", offset_of!(Self, env_params)),
        ("sun_view_proj", offset_of!(Self, sun_view_proj)),
        ("sun_dir", offset_of!(Self, sun_dir)),
        ("sun_power", offset_of!(Self, sun_power)),
    ];
}
