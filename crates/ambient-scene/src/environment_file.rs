//! Reading an environment map from a file: Radiance `.hdr` (RGBE) and OpenEXR, decoded by the
//! `image` crate into linear RGB and handed to [`ambient_core::environment::Environment`], which
//! checks the shape and the values. The file's size, the decoded size and the memory budget are
//! checked before anything large is allocated; every problem names the file.

use std::path::Path;

use ambient_core::environment::{Environment, EnvironmentError};

/// The largest side accepted (a 16k × 8k map is 1.5 GiB of f32 RGB).
pub const MAX_SIDE: u32 = 16384;

/// Why an environment file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum EnvFileError {
    /// It cannot be read.
    #[error("{name}: {source}")]
    Io {
        /// The file.
        name: String,
        /// What failed.
        source: std::io::Error,
    },
    /// Not a file (a folder, a device, a FIFO).
    #[error("{0}: not a regular file")]
    NotAFile(String),
    /// Neither format.
    #[error("{0}: not a Radiance .hdr or OpenEXR image (its first bytes are neither's signature)")]
    Format(String),
    /// The decoder refused it.
    #[error("{name}: cannot be decoded: {source}")]
    Decode {
        /// The file.
        name: String,
        /// The decoder's message.
        source: image::ImageError,
    },
    /// Too large a side.
    #[error("{name}: {width}x{height} is larger than {MAX_SIDE} texels a side")]
    TooLarge {
        /// The file.
        name: String,
        /// Width.
        width: u32,
        /// Height.
        height: u32,
    },
    /// Its header claims more texels than its bytes can encode.
    #[error(
        "{name}: its header says {width}x{height} texels, more than its {bytes} bytes can encode (the file is truncated or its header lies)"
    )]
    Lies {
        /// The file.
        name: String,
        /// Width.
        width: u32,
        /// Height.
        height: u32,
        /// The file's length.
        bytes: u64,
    },
    /// Above the memory limit.
    #[error("{name}: {source}")]
    Budget {
        /// The file.
        name: String,
        /// The budget's refusal.
        source: ambient_core::budget::BudgetError,
    },
    /// Decoded but unusable (not 2:1, NaN or infinite texels).
    #[error(transparent)]
    Map(#[from] EnvironmentError),
}

/// A map read from `path`, with warnings (negative texels set to zero).
pub fn load(path: &Path) -> Result<(Environment, Vec<String>), EnvFileError> {
    let name = path.display().to_string();
    let io = |source| EnvFileError::Io { name: name.clone(), source };
    let meta = std::fs::metadata(path).map_err(io)?;
    if !meta.is_file() {
        return Err(EnvFileError::NotAFile(name));
    }
    ambient_core::budget::check(&format!("reading {name}"), meta.len())
        .map_err(|source| EnvFileError::Budget { name: name.clone(), source })?;
    let bytes = std::fs::read(path).map_err(io)?;
    let format = if bytes.starts_with(b"#?RADIANCE") || bytes.starts_with(b"#?RGBE") {
        image::ImageFormat::Hdr
    } else if bytes.starts_with(&[0x76, 0x2f, 0x31, 0x01]) {
        image::ImageFormat::OpenExr
    } else {
        return Err(EnvFileError::Format(name));
    };
    let decode = |source| EnvFileError::Decode { name: name.clone(), source };
    let reader = || image::ImageReader::with_format(std::io::Cursor::new(&bytes[..]), format);
    let (width, height) = reader().into_dimensions().map_err(decode)?;
    if width > MAX_SIDE || height > MAX_SIDE {
        return Err(EnvFileError::TooLarge { name, width, height });
    }
    // The decoder's RGBA f32 image, the RGB f32 copy, and the file's bytes held meanwhile.
    let texels = u64::from(width) * u64::from(height);
    // A short OpenEXR file fails in the decoder, which allocates within the budget checked below.
    if crate::asset_files::most_texels(format, meta.len()).is_some_and(|most| texels > most) {
        return Err(EnvFileError::Lies { name, width, height, bytes: meta.len() });
    }
    ambient_core::budget::check(&format!("decoding {name} ({width}×{height})"), texels * (16 + 12) + meta.len())
        .map_err(|source| EnvFileError::Budget { name: name.clone(), source })?;
    let mut r = reader();
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_SIDE);
    limits.max_image_height = Some(MAX_SIDE);
    limits.max_alloc = Some(texels * 16 + (1 << 20));
    r.limits(limits);
    let decoded = r.decode().map_err(decode)?;
    let rgb = decoded.into_rgb32f();
    let (w, h) = rgb.dimensions();
    let texels: Vec<[f32; 3]> = rgb.into_raw().chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    let (env, negative) = Environment::new(&name, w, h, texels)?;
    let mut warnings = Vec::new();
    if negative > 0 {
        warnings.push(format!("{name}: {negative} negative texel values set to 0"));
    }
    Ok((env, warnings))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write_hdr(path: &Path, w: u32, h: u32, value: f32) {
        let pixels: Vec<image::Rgb<f32>> = (0..w * h).map(|_| image::Rgb([value, value * 0.5, value * 0.25])).collect();
        let file = std::fs::File::create(path).unwrap();
        image::codecs::hdr::HdrEncoder::new(file).encode(&pixels, w as usize, h as usize).unwrap();
    }

    #[test]
    fn a_radiance_file_reads_back_and_bad_ones_are_named() {
        let dir = tempfile::tempdir().unwrap();
        let good = dir.path().join("sky.hdr");
        write_hdr(&good, 16, 8, 2.0);
        let (env, warnings) = load(&good).unwrap();
        assert!(warnings.is_empty());
        assert_eq!((env.width(), env.height()), (16, 8));
        // RGBE keeps 8 bits of mantissa: 2.0, 1.0 and 0.5 are exact.
        assert_eq!(env.texels()[17], [2.0, 1.0, 0.5]);

        let square = dir.path().join("square.hdr");
        write_hdr(&square, 8, 8, 1.0);
        let e = load(&square).unwrap_err().to_string();
        assert!(e.contains("square.hdr") && e.contains("8x8"), "{e}");

        let missing = dir.path().join("missing.exr");
        assert!(load(&missing).unwrap_err().to_string().contains("missing.exr"));
        assert!(matches!(load(dir.path()), Err(EnvFileError::NotAFile(_))));

        let junk = dir.path().join("junk.hdr");
        std::fs::write(&junk, b"not an image at all").unwrap();
        assert!(matches!(load(&junk), Err(EnvFileError::Format(n)) if n.contains("junk.hdr")));

        // A valid header over truncated data.
        let cut = dir.path().join("cut.hdr");
        let bytes = std::fs::read(&good).unwrap();
        std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
        let e = load(&cut).unwrap_err().to_string();
        assert!(e.contains("cut.hdr"), "{e}");
    }
}
