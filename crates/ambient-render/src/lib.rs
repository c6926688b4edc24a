//! The wgpu side of ambient: a headless device, the η LUT texture with the renderer's sampler,
//! the WGSL shaders and the scene renderer (into any `TextureView`, with offscreen readback). It never sees glTF; the math comes from `ambient-core`.

pub mod allocator;
pub mod default_lut;
pub mod gpu;
pub mod lut_texture;
pub mod mesh;
pub mod readback;
pub mod renderer;
pub mod shaders;
