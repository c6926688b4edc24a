//! The wgpu side of ambient: a headless device, the η LUT texture with the renderer's sampler,
//! and the WGSL shaders. It never sees glTF; the math comes from `ambient-core`.

pub mod default_lut;
pub mod gpu;
pub mod lut_texture;
pub mod shaders;
