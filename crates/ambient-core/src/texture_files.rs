//! The lookup tables in the formats engines load: KTX2 and DDS (one channel, 16-bit float:
//! `VK_FORMAT_R16_SFLOAT` = 76, `DXGI_FORMAT_R16_FLOAT` = 54 — Vulkan's 97 is the four-channel
//! `R16G16B16A16_SFLOAT`; one uncompressed level; the cone table as a true 3D texture), and source code — a C header and a WGSL module with the texels as an array
//! and the mapping's constants beside them.
//!
//! DDS is written by the `ddsfile` crate. KTX2 is written here: a single uncompressed level needs
//! only the 80-byte header, one level index entry and the basic data-format descriptor, and the
//! tests read the result back with the `ktx2` crate. All files are written atomically.

use std::fmt::Write as _;
use std::path::Path;

use half::f16;

use crate::atomic::{self, WriteError};

/// `VK_FORMAT_R16_SFLOAT`.
pub const VK_FORMAT_R16_SFLOAT: u32 = 76;
/// `DXGI_FORMAT_R16_FLOAT`.
pub const DXGI_FORMAT_R16_FLOAT: u32 = 54;

/// Why a table file was not written.
#[derive(Debug, thiserror::Error)]
pub enum TextureFileError {
    /// The file could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
    /// The DDS encoder refused.
    #[error("{}: {message}", path.display())]
    Dds {
        /// The file.
        path: std::path::PathBuf,
        /// Why.
        message: String,
    },
}

/// A table's size: `depth` 1 for a 2D table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Extent3 {
    /// Texels per row.
    pub width: u32,
    /// Rows per layer.
    pub height: u32,
    /// Layers (1: a 2D texture).
    pub depth: u32,
}

impl Extent3 {
    fn texels(self) -> usize {
        self.width as usize * self.height as usize * self.depth as usize
    }
}

/// The texels as little-endian f16 (round to nearest even), row-major, layer after layer.
pub fn f16_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| f16::from_f32(*v).to_le_bytes()).collect()
}

/// The KTX2 file of `values` (f16 texels, width fastest, then rows, then layers).
pub fn ktx2_bytes(size: Extent3, values: &[f32]) -> Vec<u8> {
    assert_eq!(values.len(), size.texels(), "texel count");
    // Data format descriptor: total size, then one basic block with one sample.
    let mut dfd = Vec::new();
    let block_size: u16 = 24 + 16;
    dfd.extend_from_slice(&(4 + u32::from(block_size)).to_le_bytes());
    dfd.extend_from_slice(&0u32.to_le_bytes()); // vendor 0 (Khronos), descriptor type 0 (basic)
    dfd.extend_from_slice(&2u16.to_le_bytes()); // version 2 (KDF 1.3)
    dfd.extend_from_slice(&block_size.to_le_bytes());
    dfd.extend_from_slice(&[1, 1, 1, 0]); // RGBSDA model, BT.709 primaries, linear transfer, straight alpha
    dfd.extend_from_slice(&[0, 0, 0, 0]); // texel block 1×1×1×1 (stored minus one)
    dfd.extend_from_slice(&[2, 0, 0, 0, 0, 0, 0, 0]); // bytes per plane
    dfd.extend_from_slice(&0u16.to_le_bytes()); // bit offset
    dfd.push(15); // bit length minus one
    dfd.push(0xC0); // channel R, signed float
    dfd.extend_from_slice(&[0, 0, 0, 0]); // sample position
    dfd.extend_from_slice(&(-1.0f32).to_bits().to_le_bytes()); // sample lower (float formats: −1)
    dfd.extend_from_slice(&1.0f32.to_bits().to_le_bytes()); // sample upper (+1)
    let data = f16_bytes(values);
    // Key/value data: the set id (`lut_set`), one entry padded to 4 bytes.
    let mut entry = crate::lut_set::KTX2_KEY.as_bytes().to_vec();
    entry.push(0);
    entry.extend_from_slice(crate::lut_set::id(values).as_bytes());
    entry.push(0);
    let mut kvd = (entry.len() as u32).to_le_bytes().to_vec();
    kvd.extend_from_slice(&entry);
    kvd.resize(kvd.len().next_multiple_of(4), 0);
    const HEADER: usize = 12 + 9 * 4 + 4 * 4 + 2 * 8;
    let level_index = 3 * 8;
    let dfd_offset = HEADER + level_index;
    let kvd_offset = dfd_offset + dfd.len();
    // Level data aligned to lcm(texel size 2, 4) = 4.
    let data_offset = (kvd_offset + kvd.len()).next_multiple_of(4);
    let mut out = Vec::with_capacity(data_offset + data.len());
    out.extend_from_slice(&[0xAB, 0x4B, 0x54, 0x58, 0x20, 0x32, 0x30, 0xBB, 0x0D, 0x0A, 0x1A, 0x0A]);
    let depth = if size.depth > 1 { size.depth } else { 0 };
    for v in [VK_FORMAT_R16_SFLOAT, 2, size.width, size.height, depth, 0, 1, 1, 0] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    for v in [dfd_offset as u32, dfd.len() as u32, kvd_offset as u32, kvd.len() as u32] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    for v in [0u64, 0] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    for v in [data_offset as u64, data.len() as u64, data.len() as u64] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.extend_from_slice(&dfd);
    out.extend_from_slice(&kvd);
    out.resize(data_offset, 0);
    out.extend_from_slice(&data);
    out
}

/// Writes [`ktx2_bytes`] to `path`.
pub fn write_ktx2(path: &Path, size: Extent3, values: &[f32]) -> Result<(), TextureFileError> {
    Ok(atomic::write(path, &ktx2_bytes(size, values))?)
}

/// The DDS file of `values`: DX10 header, `R16_FLOAT`, `TEXTURE2D` or (depth > 1) `TEXTURE3D`.
pub fn dds_bytes(path: &Path, size: Extent3, values: &[f32]) -> Result<Vec<u8>, TextureFileError> {
    use ddsfile::{AlphaMode, Caps2, D3D10ResourceDimension, Dds, DxgiFormat, NewDxgiParams};
    let volume = size.depth > 1;
    let err = |e: ddsfile::Error| TextureFileError::Dds { path: path.to_owned(), message: e.to_string() };
    let mut dds = Dds::new_dxgi(NewDxgiParams {
        height: size.height,
        width: size.width,
        depth: volume.then_some(size.depth),
        format: DxgiFormat::R16_Float,
        mipmap_levels: Some(1),
        array_layers: None,
        caps2: volume.then_some(Caps2::VOLUME),
        is_cubemap: false,
        resource_dimension: if volume { D3D10ResourceDimension::Texture3D } else { D3D10ResourceDimension::Texture2D },
        alpha_mode: AlphaMode::Unknown,
    })
    .map_err(err)?;
    let data = f16_bytes(values);
    if dds.data.len() != data.len() {
        return Err(TextureFileError::Dds {
            path: path.to_owned(),
            message: format!("{} bytes of texels for a {}-byte surface", data.len(), dds.data.len()),
        });
    }
    dds.data = data;
    let mut out = Vec::new();
    dds.write(&mut out).map_err(err)?;
    // The set id in the header's reserved words (`lut_set`: `ddsfile` keeps them private).
    let at = crate::lut_set::DDS_OFFSET;
    out[at..at + 4].copy_from_slice(crate::lut_set::DDS_TAG);
    out[at + 4..at + 20].copy_from_slice(crate::lut_set::id(values).as_bytes());
    Ok(out)
}

/// Writes [`dds_bytes`] to `path`.
pub fn write_dds(path: &Path, size: Extent3, values: &[f32]) -> Result<(), TextureFileError> {
    let bytes = dds_bytes(path, size, values)?;
    Ok(atomic::write(path, &bytes)?)
}

/// The table as source code: a C header (`lang` "h") with `static const float NAME[]` and
/// `#define`s, or a WGSL module (`lang` "wgsl") with `const NAME: array<f32, N>` and `const`s. The
/// values are the stored f16 texels as f32 literals; `constants` are the mapping's parameters
/// (`name`, value, comment).
pub fn source(lang: &str, name: &str, size: Extent3, values: &[f32], constants: &[(&str, f64, &str)]) -> String {
    let upper = name.to_uppercase();
    let mut s = String::new();
    let texels = values.iter().map(|v| f16::from_f32(*v).to_f32());
    let _ = writeln!(
        s,
        "// {name}: {}x{}x{} texels, width fastest, then rows, then layers. Generated by `ambient lut`.",
        size.width, size.height, size.depth
    );
    let id = crate::lut_set::id(values);
    let _ = writeln!(s, "// Set id {id}: the id in the table's .json, .exr, .ktx2 and .dds written with it.");
    if lang == "wgsl" {
        for (n, v, c) in constants {
            let _ = writeln!(s, "// {c}\nconst {upper}_{}: f32 = {v:?};", n.to_uppercase());
        }
        for (n, v) in [("WIDTH", size.width), ("HEIGHT", size.height), ("DEPTH", size.depth)] {
            let _ = writeln!(s, "const {upper}_{n}: u32 = {v}u;");
        }
        let _ = writeln!(s, "const {upper}: array<f32, {}> = array<f32, {}>(", values.len(), values.len());
    } else {
        let _ = writeln!(s, "#pragma once");
        let _ = writeln!(s, "#define {upper}_SET_ID \"{id}\"");
        for (n, v, c) in constants {
            let _ = writeln!(s, "/* {c} */\n#define {upper}_{} {v:?}", n.to_uppercase());
        }
        for (n, v) in [("WIDTH", size.width), ("HEIGHT", size.height), ("DEPTH", size.depth)] {
            let _ = writeln!(s, "#define {upper}_{n} {v}");
        }
        let _ = writeln!(s, "static const float {upper}[{}] = {{", values.len());
    }
    let f = if lang == "wgsl" { "" } else { "f" };
    let items: Vec<String> = texels.map(|v| format!("{v:?}{f}")).collect();
    for line in items.chunks(8) {
        let _ = writeln!(s, "    {},", line.join(", "));
    }
    s.push_str(if lang == "wgsl" { ");\n" } else { "};\n" });
    s
}

/// Writes [`source`] to `path`, the language from its extension (`.h` or `.wgsl`).
pub fn write_source(
    path: &Path,
    name: &str,
    size: Extent3,
    values: &[f32],
    constants: &[(&str, f64, &str)],
) -> Result<(), TextureFileError> {
    let lang = if path.extension().is_some_and(|e| e == "wgsl") { "wgsl" } else { "h" };
    Ok(atomic::write(path, source(lang, name, size, values, constants).as_bytes())?)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(size: Extent3) -> Vec<f32> {
        (0..size.texels()).map(|i| (i as f32 * 0.37).sin()).collect()
    }

    /// An independent reader (the `ktx2` crate) sees R16_SFLOAT of the right size and the f16 texels.
    #[test]
    fn ktx2_reads_back_with_the_ktx2_crate() {
        for size in [Extent3 { width: 7, height: 5, depth: 1 }, Extent3 { width: 6, height: 4, depth: 3 }] {
            let values = table(size);
            let bytes = ktx2_bytes(size, &values);
            let reader = ktx2::Reader::new(&bytes[..]).expect("a valid KTX2 file");
            let h = reader.header();
            assert_eq!(h.format, Some(ktx2::Format::R16_SFLOAT));
            assert_eq!((h.pixel_width, h.pixel_height), (size.width, size.height));
            assert_eq!(h.pixel_depth, if size.depth > 1 { size.depth } else { 0 });
            assert_eq!((h.level_count, h.face_count, h.supercompression_scheme), (1, 1, None));
            let level = reader.levels().next().expect("one level");
            let read: Vec<f32> =
                level.data.chunks_exact(2).map(|c| f16::from_le_bytes([c[0], c[1]]).to_f32()).collect();
            let want: Vec<f32> = values.iter().map(|v| f16::from_f32(*v).to_f32()).collect();
            assert_eq!(read, want);
            assert!(!reader.dfd_blocks().is_empty(), "no data format descriptor");
            let kvd: Vec<(&str, &[u8])> = reader.key_value_data().collect();
            let id = crate::lut_set::id(&values);
            assert_eq!(kvd, [(crate::lut_set::KTX2_KEY, format!("{id}\0").as_bytes())], "the set id");
        }
    }

    /// The `ddsfile` reader sees R16_FLOAT, the dimension and the texels.
    #[test]
    fn dds_reads_back_with_ddsfile() {
        for size in [Extent3 { width: 7, height: 5, depth: 1 }, Extent3 { width: 6, height: 4, depth: 3 }] {
            let values = table(size);
            let bytes = dds_bytes(Path::new("t.dds"), size, &values).expect("dds");
            let dds = ddsfile::Dds::read(&bytes[..]).expect("a valid DDS file");
            assert_eq!(dds.get_dxgi_format(), Some(ddsfile::DxgiFormat::R16_Float));
            assert_eq!((dds.get_width(), dds.get_height(), dds.get_depth()), (size.width, size.height, size.depth));
            let dim = dds.header10.as_ref().map(|h| h.resource_dimension);
            let want_dim = if size.depth > 1 {
                ddsfile::D3D10ResourceDimension::Texture3D
            } else {
                ddsfile::D3D10ResourceDimension::Texture2D
            };
            assert_eq!(dim, Some(want_dim));
            assert_eq!(dds.data, f16_bytes(&values));
            let id = crate::lut_set::id(&values);
            assert_eq!(&bytes[32..52], [&b"AMBS"[..], id.as_bytes()].concat(), "the set id in dwReserved1");
        }
    }

    #[test]
    fn sources_hold_every_texel_and_the_constants() {
        let size = Extent3 { width: 3, height: 2, depth: 1 };
        let values = table(size);
        for lang in ["h", "wgsl"] {
            let s = source(lang, "eta_lut", size, &values, &[("n_max", 1024.0, "largest exponent")]);
            assert!(s.contains("ETA_LUT_N_MAX") && s.contains("1024.0") && s.contains("ETA_LUT_WIDTH"), "{s}");
            let numbers = s
                .lines()
                .filter(|l| l.starts_with("    "))
                .flat_map(|l| l.split(','))
                .filter(|t| !t.trim().is_empty())
                .count();
            assert_eq!(numbers, values.len(), "{lang}");
        }
    }
}
