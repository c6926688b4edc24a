//! Screenshots: the window's frame read back through the renderer's [`Readback`] and written as PNG.

use std::path::{Path, PathBuf};

use ambient_render::readback::Readback;
use anyhow::Context;

/// `ambient-<unix time>.png` in the working folder.
pub(super) fn screenshot_path() -> PathBuf {
    let stamp = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs());
    PathBuf::from(format!("ambient-{stamp}.png"))
}

/// Records the copy of the swapchain `texture` (4 bytes per pixel) into a new readback buffer.
pub(super) fn copy_frame(
    device: &wgpu::Device,
    encoder: &mut wgpu::CommandEncoder,
    texture: &wgpu::Texture,
) -> Readback {
    let readback = Readback::new(device, texture.width(), texture.height(), 4);
    readback.record(encoder, texture);
    readback
}

/// Waits for the copy and writes the frame to `path` as RGB PNG (BGRA swapchains swizzled).
pub(super) fn save_frame(
    device: &wgpu::Device,
    readback: &Readback,
    (w, h): (u32, u32),
    format: wgpu::TextureFormat,
    path: &Path,
) -> anyhow::Result<()> {
    let data = readback.read(device).context("reading the frame back")?;
    let bgra = matches!(format, wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Bgra8UnormSrgb);
    let rgb: Vec<u8> =
        data.chunks_exact(4).flat_map(|p| if bgra { [p[2], p[1], p[0]] } else { [p[0], p[1], p[2]] }).collect();
    let image = image::RgbImage::from_raw(w, h, rgb).context("internal error: screenshot size")?;
    crate::images::save_png(path, &image)
}
