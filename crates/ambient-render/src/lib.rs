//! The wgpu side of ambient: a headless device, the η LUT texture with the renderer's sampler,
//! the WGSL shaders and the scene renderer (into any `TextureView`, with offscreen readback). It never sees glTF; the math comes from `ambient-core`.
//!
//! Entry points: [`gpu::GpuContext`] (a device, or a clear error without one), [`mesh::GpuMesh`]
//! (a baked scene's vertices, split into chunks past the buffer limit), [`renderer::Renderer`]
//! (one pipeline per model, drawing a [`renderer::Frame`] into any view), [`readback`]
//! (images back to the CPU, tiled past the device's limits), [`default_lut`] (the embedded tables,
//! or generated ones). `examples/render_png.rs` renders a scene end to end.
//!
//! ```no_run
//! use ambient_render::{default_lut, gpu::GpuContext, renderer};
//! let ctx = GpuContext::headless()?;
//! let luts = default_lut::load_all()?;
//! let r = renderer::Renderer::new(&ctx.device, &ctx.queue, &luts, renderer::DISPLAY_FORMAT)?;
//! # let _ = r;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod allocator;
pub mod default_lut;
pub mod environment;
pub mod globals;
pub mod gpu;
pub mod lut_texture;
pub mod mesh;
pub mod readback;
pub mod renderer;
pub mod shaders;
pub mod sun_shadow;
pub mod surfaces;
pub mod varyings;
