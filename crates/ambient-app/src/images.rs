//! Image files and image arithmetic: PNG (display, sRGB) and EXR (linear radiance) writers, the
//! display transform the GPU's sRGB targets apply, and the error metrics of `compare`.

use std::path::Path;

use ambient_core::atomic::Batch;
use anyhow::{Context, bail};

/// The sRGB transfer function (IEC 61966-2-1) of a linear value in `[0, 1]`.
pub fn srgb_encode(linear: f32) -> f32 {
    let x = linear.clamp(0.0, 1.0);
    if x <= 0.003_130_8 { 12.92 * x } else { 1.055 * x.powf(1.0 / 2.4) - 0.055 }
}

/// The display transform of the renderer's display targets: radiance × exposure, clamped to
/// `[0, 1]`, sRGB-encoded (the GPU does the last step in the `*Srgb` target format). A debug view
/// is data: shown as its value, clamped, without exposure or encoding.
pub fn display(linear: [f32; 4], exposure: f32, debug: bool) -> [f32; 4] {
    let [r, g, b, a] = linear;
    if debug {
        return [r.clamp(0.0, 1.0), g.clamp(0.0, 1.0), b.clamp(0.0, 1.0), a];
    }
    [srgb_encode(r * exposure), srgb_encode(g * exposure), srgb_encode(b * exposure), a]
}

/// Writes display values (sRGB-encoded, `[0, 1]`) as an 8-bit RGB PNG (alpha dropped: the
/// background is black).
pub fn write_png(path: &Path, width: u32, height: u32, pixels: &[[f32; 4]]) -> anyhow::Result<()> {
    let image = rgb8(width, height, pixels)?;
    save_png(path, &image)
}

/// Display values as an 8-bit RGB image.
fn rgb8(width: u32, height: u32, pixels: &[[f32; 4]]) -> anyhow::Result<image::RgbImage> {
    let bytes: Vec<u8> =
        pixels.iter().flat_map(|p| [p[0], p[1], p[2]]).map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8).collect();
    image::RgbImage::from_raw(width, height, bytes).context("internal error: image buffer size")
}

/// Writes an RGB image as PNG, atomically (encoded in memory first: an encoder or disk error leaves
/// no partial file). The path must end in `.png`.
pub fn save_png(path: &Path, image: &image::RgbImage) -> anyhow::Result<()> {
    Ok(ambient_core::atomic::write(path, &encode_png(path, image)?)?)
}

/// The PNG file of `image`, for `path` (which must end in `.png`).
pub fn encode_png(path: &Path, image: &image::RgbImage) -> anyhow::Result<Vec<u8>> {
    if !path.extension().is_some_and(|e| e.eq_ignore_ascii_case("png")) {
        bail!("{}: only .png images are written", path.display());
    }
    let mut bytes = std::io::Cursor::new(Vec::new());
    image.write_to(&mut bytes, image::ImageFormat::Png).with_context(|| format!("encoding {}", path.display()))?;
    Ok(bytes.into_inner())
}

/// [`write_png`]'s file, staged in `batch` (written when the batch is committed).
pub fn stage_png(batch: &mut Batch, path: &Path, width: u32, height: u32, pixels: &[[f32; 4]]) -> anyhow::Result<()> {
    Ok(batch.add(path, &encode_png(path, &rgb8(width, height, pixels)?)?)?)
}

/// Writes linear RGB radiance and coverage as a 32-bit float EXR (channels R, G, B, A).
pub fn write_exr(path: &Path, width: u32, height: u32, pixels: &[[f32; 4]]) -> anyhow::Result<()> {
    Ok(ambient_core::atomic::write(path, &encode_exr(path, width, height, pixels)?)?)
}

/// [`write_exr`]'s file, staged in `batch`.
pub fn stage_exr(batch: &mut Batch, path: &Path, width: u32, height: u32, pixels: &[[f32; 4]]) -> anyhow::Result<()> {
    Ok(batch.add(path, &encode_exr(path, width, height, pixels)?)?)
}

/// The EXR file of [`write_exr`].
fn encode_exr(path: &Path, width: u32, height: u32, pixels: &[[f32; 4]]) -> anyhow::Result<Vec<u8>> {
    use exr::prelude::*;
    let w = width as usize;
    let mut bytes = std::io::Cursor::new(Vec::new());
    Image::from_channels(
        (w, height as usize),
        SpecificChannels::rgba(|p: Vec2<usize>| {
            let [r, g, b, a] = pixels[p.y() * w + p.x()];
            (r, g, b, a)
        }),
    )
    .write()
    .to_buffered(&mut bytes)
    .map_err(|e| anyhow::anyhow!("encoding {}: {e}", path.display()))?;
    Ok(bytes.into_inner())
}

/// What kind of file a path names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// `.png`: the displayed sRGB image.
    Png,
    /// `.exr`: linear radiance before exposure.
    Exr,
}

/// The kind of output `path` by its extension, once it is known that it can be written
/// (`ambient_core::atomic::check_destination`): commands call this before any work.
pub fn kind(path: &Path) -> anyhow::Result<Kind> {
    let kind = match path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
        Some("png") => Kind::Png,
        Some("exr") => Kind::Exr,
        _ => bail!("{}: the output must end in .png (display image) or .exr (linear radiance)", path.display()),
    };
    ambient_core::atomic::check_destination(path)?;
    Ok(kind)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sRGB curve at its published anchor points (IEC 61966-2-1): 0, the linear segment's end,
    /// 18% grey → 0.4613, 1.
    #[test]
    fn srgb_anchor_points() {
        assert_eq!(srgb_encode(0.0), 0.0);
        assert!((srgb_encode(0.003_130_8) - 0.040_45).abs() < 1e-5);
        assert!((srgb_encode(0.18) - 0.4613).abs() < 1e-4);
        assert!((srgb_encode(1.0) - 1.0).abs() < 1e-6);
        assert!((srgb_encode(7.0) - 1.0).abs() < 1e-6, "values above 1 clamp");
    }
}
