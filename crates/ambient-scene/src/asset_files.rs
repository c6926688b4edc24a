//! Reading the files a glTF asset refers to, safely: a relative URI is percent-decoded and resolved
//! against the asset's folder with symbolic links followed, and must name a regular file inside that
//! folder (unless the caller allows otherwise); reads are bounded by what the file claims and checked
//! against its real size before anything is allocated. A FIFO or device is refused, never read, so a
//! hostile file can neither leak other files' bytes as geometry nor hang or exhaust memory.

use std::path::{Path, PathBuf};

/// How much a glTF file may reach outside itself.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LoadOptions {
    /// Read external URIs wherever they point: absolute paths, `..` out of the asset's folder,
    /// symbolic links leaving it. Off by default; unsafe for files from untrusted sources, whose
    /// URIs could otherwise name any file the process may read (its bytes would come out as
    /// geometry in the bake's outputs).
    pub allow_outside_uris: bool,
}

/// Why a referenced file was not read.
#[derive(Debug, thiserror::Error)]
pub enum AssetFileError {
    /// A URL with a scheme (`http:`, `file:`, …): only relative paths are files.
    #[error("URI {0:?} is not a relative file path")]
    Scheme(String),
    /// An absolute path.
    #[error("URI {0:?} is an absolute path: {OUTSIDE}")]
    Absolute(String),
    /// A path that resolves outside the asset's folder (`..`, a symbolic link).
    #[error("URI {0:?} leads outside the asset's folder: {OUTSIDE}")]
    Outside(String),
    /// Not a regular file.
    #[error("{} is not a regular file (a folder, FIFO or device is not read)", .0.display())]
    NotRegular(PathBuf),
    /// Smaller than the asset says it is.
    #[error("{} is short: byteLength {want} but the file has {have} bytes", path.display())]
    Short {
        /// The file.
        path: PathBuf,
        /// The length the asset declares.
        want: u64,
        /// The file's size.
        have: u64,
    },
    /// The file system refused.
    #[error("cannot read {}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
}

const OUTSIDE: &str =
    "only files inside the asset's folder are read (--allow-outside-uris reads it anyway; unsafe for untrusted files)";

/// Resolves the external `uri` of an asset in folder `base`: percent-decoded, symbolic links
/// followed, and — unless `options.allow_outside_uris` — refused when it is absolute or ends up
/// outside the folder. A URI with a scheme is always refused.
pub fn resolve_uri(base: &Path, uri: &str, options: LoadOptions) -> Result<PathBuf, AssetFileError> {
    let rel = percent_decode(uri);
    let scheme = rel
        .split_once(':')
        .is_some_and(|(s, _)| s.len() > 1 && s.chars().all(|c| c.is_ascii_alphanumeric() || "+-.".contains(c)));
    if scheme {
        return Err(AssetFileError::Scheme(uri.to_owned()));
    }
    let p = Path::new(&rel);
    if !options.allow_outside_uris && (p.is_absolute() || rel.starts_with('\\')) {
        return Err(AssetFileError::Absolute(uri.to_owned()));
    }
    let joined = base.join(p);
    let real = joined.canonicalize().map_err(|source| AssetFileError::Io { path: joined.clone(), source })?;
    if !options.allow_outside_uris {
        let root = base.canonicalize().map_err(|source| AssetFileError::Io { path: base.to_owned(), source })?;
        if !real.starts_with(&root) {
            return Err(AssetFileError::Outside(uri.to_owned()));
        }
    }
    Ok(real)
}

/// The first `want` bytes of the regular file `path`, its size checked first.
pub fn read_regular(path: &Path, want: u64) -> Result<Vec<u8>, AssetFileError> {
    let io = |source| AssetFileError::Io { path: path.to_owned(), source };
    let meta = std::fs::metadata(path).map_err(io)?;
    if !meta.is_file() {
        return Err(AssetFileError::NotRegular(path.to_owned()));
    }
    if meta.len() < want {
        return Err(AssetFileError::Short { path: path.to_owned(), want, have: meta.len() });
    }
    let data = read_at_most(path, want).map_err(io)?;
    if (data.len() as u64) < want {
        return Err(AssetFileError::Short { path: path.to_owned(), want, have: data.len() as u64 });
    }
    Ok(data)
}

/// A whole regular file (its size bounds the read).
pub fn read_whole(path: &Path) -> Result<Vec<u8>, AssetFileError> {
    let meta = std::fs::metadata(path).map_err(|source| AssetFileError::Io { path: path.to_owned(), source })?;
    if !meta.is_file() {
        return Err(AssetFileError::NotRegular(path.to_owned()));
    }
    read_at_most(path, meta.len()).map_err(|source| AssetFileError::Io { path: path.to_owned(), source })
}

/// Reads at most `limit` bytes of `path`: the limit bounds the allocation even if the file grows
/// meanwhile.
fn read_at_most(path: &Path, limit: u64) -> std::io::Result<Vec<u8>> {
    use std::io::Read as _;
    let mut data = Vec::with_capacity(usize::try_from(limit).unwrap_or(usize::MAX).min(1 << 30));
    std::fs::File::open(path)?.take(limit).read_to_end(&mut data)?;
    Ok(data)
}

/// Decodes `%XX` escapes of a relative URI (glTF URIs are RFC 3986).
pub fn percent_decode(uri: &str) -> String {
    let b = uri.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%'
            && i + 2 < b.len()
            && let (Some(hi), Some(lo)) = (hex(b[i + 1]), hex(b[i + 2]))
        {
            out.push(hi << 4 | lo);
            i += 3;
            continue;
        }
        out.push(b[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

fn hex(c: u8) -> Option<u8> {
    (c as char).to_digit(16).map(|d| d as u8)
}

/// The most texels an image file of `len` bytes can encode, from the densest coding its format
/// allows (`None`: a format without such a bound, whose decoder allocates within the budget):
///
/// - JPEG (Huffman coded; the `image` crate decodes no arithmetic-coded files): every 8×8 block of a
///   component is coded with at least one bit (its DC symbol; a Huffman code is never shorter), and a
///   component covers at least 1/16 of the image's blocks (sampling factors are at most 4 on each
///   axis): at most `len · 8 · 16 · 64` texels.
/// - PNG: deflate codes at most 258 bytes in two bits (a length and a distance symbol), 1032:1,
///   and a row of `w` texels is at least `1 + w/8` bytes (one bit a texel and the filter byte): at
///   most `8 · 1032 · len` texels, plus a margin for the headers.
/// - Radiance `.hdr`: its densest coding is a run, 127 bytes of one of a texel's four channels in
///   two bytes: at most `127/8` texels a byte, plus a margin for the header. (OpenEXR's compressors
///   have no such simple bound.)
///
/// The bounds are loose by large factors on real images; a file beyond them cannot be an image of
/// the size its header claims (it is truncated, or its header lies), and is refused before a
/// decoder allocates the claimed size.
pub(crate) fn most_texels(format: image::ImageFormat, len: u64) -> Option<u64> {
    match format {
        image::ImageFormat::Jpeg => Some(len * 8 * 16 * 64),
        image::ImageFormat::Png => Some(8 * 1032 * len + (1 << 16)),
        image::ImageFormat::Hdr => Some(len * 127 / 8 + (1 << 16)),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percent_escapes_decode() {
        assert_eq!(percent_decode("a%20b%2Fc%2e%2E"), "a b/c..");
        assert_eq!(percent_decode("100%"), "100%");
        assert_eq!(percent_decode("%zz%4"), "%zz%4");
    }
}
