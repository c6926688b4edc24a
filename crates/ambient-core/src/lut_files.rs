//! Reading and writing the η LUT files: `eta_lut.exr` (OpenEXR, one channel `R`, half or float),
//! `eta_lut.f32` (raw little-endian f32, row-major, row 0 first) and `eta_lut.json` (metadata).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::lut::{EtaLut, LutErrors, LutSpec, LutSpecError, MEASURED_FILTERS, StorageFormat};

/// Base name of the files.
pub const BASE_NAME: &str = "eta_lut";
/// The quantity the table stores.
pub const QUANTITY: &str = "(n+1)*eta";
/// Version of the metadata layout.
pub const METADATA_VERSION: u32 = 1;

/// Everything `eta_lut.json` records.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LutMetadata {
    /// Layout version of this file.
    pub version: u32,
    /// Texels along θ (columns).
    pub width: u32,
    /// Texels along n (rows).
    pub height: u32,
    /// What each texel holds.
    pub quantity: String,
    /// How to get η back.
    pub reconstruction: String,
    /// The texel ↔ parameter mapping in words.
    pub mapping: String,
    /// The generator's settings.
    pub spec: LutSpec,
    /// `p_θ` as a formula.
    pub theta_mapping_formula: String,
    /// `p_n` as a formula.
    pub n_mapping_formula: String,
    /// θ in degrees at every column centre.
    pub theta_deg: Vec<f64>,
    /// n at every row centre.
    pub n: Vec<f64>,
    /// Storage of the texels in the files.
    pub storage: Storage,
    /// Errors measured as a shader samples the table (exact weights and 8-bit weights).
    pub errors: Vec<LutErrors>,
    /// The id every file of this set carries (`ambient_core::lut_set`); absent in files written
    /// before it was.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub set_id: Option<String>,
}

/// How the texels are stored.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Storage {
    /// Storage precision.
    pub format: StorageFormat,
    /// Matching GPU texture format.
    pub gpu_format: String,
    /// The files written and what they contain.
    pub files: Vec<String>,
}

/// Paths of the three files in `dir`.
pub fn paths(dir: &Path) -> [PathBuf; 3] {
    paths_named(dir, BASE_NAME)
}

/// Paths of a table's three files `BASE.exr`, `BASE.f32`, `BASE.json` in `dir`.
pub fn paths_named(dir: &Path, base: &str) -> [PathBuf; 3] {
    ["exr", "f32", "json"].map(|ext| dir.join(format!("{base}.{ext}")))
}

/// Errors while reading or writing the LUT files; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum LutFileError {
    /// An I/O error.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        source: std::io::Error,
    },
    /// The EXR encoder or decoder failed.
    #[error("{path}: OpenEXR: {message}")]
    Exr {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// The folder's files are not one set.
    #[error(transparent)]
    Set(#[from] crate::lut_set::SetError),
    /// The metadata is not valid.
    #[error("{path}: invalid LUT metadata: {message}")]
    Metadata {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

impl LutMetadata {
    /// Metadata for a generated table and its measured errors.
    pub fn new(lut: &EtaLut, errors: Vec<LutErrors>) -> Self {
        let spec = lut.spec;
        Self {
            version: METADATA_VERSION,
            width: spec.width,
            height: spec.height,
            quantity: QUANTITY.to_owned(),
            reconstruction: "eta(theta, n) = texel / (n + 1)".to_owned(),
            mapping: format!(
                "column j (0..{w}) holds theta = theta_of(p_theta = j / {wm}); row i (0..{h}) holds n = n_of(p_n = i / {hm}); \
                 row 0 is n = n_min and is stored first. A shader samples at u = (p_theta * {wm} + 0.5) / {w}, \
                 v = (p_n * {hm} + 0.5) / {h} with a linear, clamp-to-edge sampler.",
                w = spec.width,
                wm = spec.width - 1,
                h = spec.height,
                hm = spec.height - 1
            ),
            spec,
            theta_mapping_formula: spec.theta_mapping.describe().to_owned(),
            n_mapping_formula: spec.n_mapping.describe().to_owned(),
            theta_deg: (0..spec.width).map(|j| spec.column_theta(j).to_degrees()).collect(),
            n: (0..spec.height).map(|i| spec.row_n(i)).collect(),
            storage: Storage {
                format: spec.format,
                gpu_format: spec.format.gpu_format().to_owned(),
                files: vec![
                    format!("{BASE_NAME}.exr: OpenEXR, one channel 'R', {:?}, scanline 0 = row 0", spec.format),
                    format!(
                        "{BASE_NAME}.f32: raw little-endian f32, row-major, row 0 first; the same values as the EXR"
                    ),
                    format!("{BASE_NAME}.json: this file"),
                    format!(
                        "{BASE_NAME}.ktx2 and {BASE_NAME}.dds (written by `ambient lut`, not committed): a 2D texture \
                         {w} x {h}, one level, VK_FORMAT_R16_SFLOAT (76) / DXGI_FORMAT_R16_FLOAT (54), the f32 texels \
                         rounded to f16, row 0 first; sample as the mapping above says (linear, clamp to edge)",
                        w = spec.width,
                        h = spec.height
                    ),
                    "--header FILE.h|FILE.wgsl: the same f16 texels as an f32 array, row-major, with the mapping's \
                     constants (ids as in the shader's mapping functions)"
                        .to_owned(),
                ],
            },
            errors,
            set_id: Some(crate::lut_set::id(&lut.values)),
        }
    }
}

/// Stage the three files for `dir` in `batch`: nothing is written until the batch is committed,
/// and then all together. Returns their paths.
pub fn write(
    batch: &mut crate::atomic::Batch,
    dir: &Path,
    lut: &EtaLut,
    meta: &LutMetadata,
) -> Result<[PathBuf; 3], LutFileError> {
    let s = lut.spec;
    stage_files(batch, dir, BASE_NAME, (s.width as usize, s.height as usize), &lut.values, s.format, meta)
}

/// Stage a table's three files for `dir` in `batch`: `values` as an EXR of `size` (width ×
/// height, row 0 first) in `format` and as raw little-endian f32, and `meta` as pretty-printed
/// JSON. Returns their paths.
pub fn stage_files<M: Serialize>(
    batch: &mut crate::atomic::Batch,
    dir: &Path,
    base: &str,
    size: (usize, usize),
    values: &[f32],
    format: StorageFormat,
    meta: &M,
) -> Result<[PathBuf; 3], LutFileError> {
    let [exr_path, f32_path, json_path] = paths_named(dir, base);
    let io = |e: crate::atomic::WriteError| LutFileError::Io { path: e.path, source: e.source };
    batch.add(&exr_path, &exr_r_bytes(&exr_path, size.0, size.1, values, format)?).map_err(io)?;
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    batch.add(&f32_path, &bytes).map_err(io)?;
    let mut json = serde_json::to_string_pretty(meta)
        .map_err(|e| LutFileError::Metadata { path: json_path.clone(), message: e.to_string() })?;
    json.push('\n');
    batch.add(&json_path, json.as_bytes()).map_err(io)?;
    Ok([exr_path, f32_path, json_path])
}

/// Freshness of a table's texels: the `.f32` and the `.exr` (of `size`, width × height) must hold
/// exactly `values`; what differs is pushed to `problems`.
pub fn check_texels(
    exr_path: &Path,
    f32_path: &Path,
    size: (usize, usize),
    values: &[f32],
    problems: &mut Vec<String>,
) {
    match read_f32(f32_path) {
        Ok(v) if v == values => {}
        Ok(_) => problems.push(format!("{}: texels differ from the generator's", f32_path.display())),
        Err(e) => problems.push(e.to_string()),
    }
    match read_exr(exr_path) {
        Ok((w, h, v)) if (w, h) == size && v == values => {}
        Ok(_) => problems.push(format!("{}: size or texels differ from the generator's", exr_path.display())),
        Err(e) => problems.push(e.to_string()),
    }
}

/// Write `values` (row-major, `width × height`, row 0 first) as an OpenEXR file with one channel
/// `R` in `format`.
pub fn write_exr_r(
    path: &Path,
    width: usize,
    height: usize,
    values: &[f32],
    format: StorageFormat,
) -> Result<(), LutFileError> {
    let bytes = exr_r_bytes(path, width, height, values, format)?;
    crate::atomic::write(path, &bytes).map_err(|e| LutFileError::Io { path: path.to_owned(), source: e.source })
}

/// The bytes of [`write_exr_r`]'s file (`path` names it in errors).
fn exr_r_bytes(
    path: &Path,
    width: usize,
    height: usize,
    values: &[f32],
    format: StorageFormat,
) -> Result<Vec<u8>, LutFileError> {
    use exr::prelude::*;
    let at = |p: Vec2<usize>| values[p.y() * width + p.x()];
    // Encoded in memory, then written atomically: a failed write leaves no partial file.
    let mut bytes = std::io::Cursor::new(Vec::new());
    // The set id (`lut_set`) as a header attribute; its characters are hexadecimal digits.
    let id = crate::lut_set::id(values);
    let tag = |attributes: &mut ImageAttributes| {
        let value = exr::meta::attribute::AttributeValue::Text(Text::new_or_panic(&id));
        attributes.other.insert(Text::new_or_panic(crate::lut_set::EXR_ATTRIBUTE), value);
    };
    let result = match format {
        StorageFormat::F16 => {
            let mut image = Image::from_channels(
                (width, height),
                SpecificChannels::build().with_channel("R").with_pixel_fn(|p| (f16::from_f32(at(p)),)),
            );
            tag(&mut image.attributes);
            image.write().to_buffered(&mut bytes)
        }
        StorageFormat::F32 => {
            let mut image = Image::from_channels(
                (width, height),
                SpecificChannels::build().with_channel("R").with_pixel_fn(|p| (at(p),)),
            );
            tag(&mut image.attributes);
            image.write().to_buffered(&mut bytes)
        }
    };
    result.map_err(|e| LutFileError::Exr { path: path.to_owned(), message: e.to_string() })?;
    Ok(bytes.into_inner())
}

/// Read the `R` channel of an EXR written by [`write`] as f32, row-major, row 0 first.
pub fn read_exr(path: &Path) -> Result<(usize, usize, Vec<f32>), LutFileError> {
    use exr::prelude::*;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .specific_channels()
        .required("R")
        .collect_pixels(
            |size: Vec2<usize>, _| (size.width(), vec![0.0_f32; size.area()]),
            |(w, data): &mut (usize, Vec<f32>), p: Vec2<usize>, (r,): (f32,)| data[p.y() * *w + p.x()] = r,
        )
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .map_err(|e| LutFileError::Exr { path: path.to_owned(), message: e.to_string() })?;
    let size = image.layer_data.size;
    let (_, data) = image.layer_data.channel_data.pixels;
    Ok((size.width(), size.height(), data))
}

/// Read a raw `.f32` file.
pub fn read_f32(path: &Path) -> Result<Vec<f32>, LutFileError> {
    let bytes = std::fs::read(path).map_err(|source| LutFileError::Io { path: path.to_owned(), source })?;
    if bytes.len() % 4 != 0 {
        return Err(LutFileError::Metadata {
            path: path.to_owned(),
            message: format!("length {} is not a multiple of 4", bytes.len()),
        });
    }
    Ok(bytes.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect())
}

/// Parse metadata JSON text (`path` only names the source in errors).
pub fn parse_metadata(path: &Path, text: &str) -> Result<LutMetadata, LutFileError> {
    let meta: LutMetadata = serde_json::from_str(text)
        .map_err(|e| LutFileError::Metadata { path: path.to_owned(), message: e.to_string() })?;
    meta.spec.validate().map_err(|e| LutFileError::Metadata { path: path.to_owned(), message: e.to_string() })?;
    if meta.version != METADATA_VERSION || meta.width != meta.spec.width || meta.height != meta.spec.height {
        return Err(LutFileError::Metadata {
            path: path.to_owned(),
            message: "version or size fields are inconsistent".to_owned(),
        });
    }
    Ok(meta)
}

/// Generate `spec`, measure it with [`MEASURED_FILTERS`], and build its metadata.
pub fn generate_with_metadata(spec: LutSpec) -> Result<(EtaLut, LutMetadata), LutSpecError> {
    let lut = EtaLut::generate(spec)?;
    let errors = lut.measure(&MEASURED_FILTERS);
    let meta = LutMetadata::new(&lut, errors);
    Ok((lut, meta))
}

/// Committed table files that differ from what the generator makes now: one line per problem.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}", problems.join("\n"))]
pub struct Stale {
    /// Each file that is missing, unreadable or different, and how.
    pub problems: Vec<String>,
}

/// Check that the LUT files in `dir` are exactly what the generator produces now for `spec`:
/// identical texels in the `.f32` and the `.exr`, and metadata equal field by field (measured
/// errors to 1e-9 relative, since they are sums over 4·10⁵ points). Returns what differs.
pub fn check_fresh(dir: &Path, spec: LutSpec) -> Result<(), Stale> {
    let (lut, meta) = generate_with_metadata(spec).map_err(|e| Stale { problems: vec![e.to_string()] })?;
    let [exr_path, f32_path, json_path] = paths(dir);
    let mut problems = Vec::new();
    check_texels(&exr_path, &f32_path, (spec.width as usize, spec.height as usize), &lut.values, &mut problems);
    match std::fs::read_to_string(&json_path)
        .map_err(|source| LutFileError::Io { path: json_path.clone(), source })
        .and_then(|text| parse_metadata(&json_path, &text))
    {
        Ok(stored) => {
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(b.abs()) + 1e-300;
            let errors_match = stored.errors.len() == meta.errors.len()
                && stored.errors.iter().zip(&meta.errors).all(|(a, b)| {
                    a.filter == b.filter
                        && a.points == b.points
                        && close(a.max_abs_error, b.max_abs_error)
                        && close(a.rms_abs_error, b.rms_abs_error)
                        && close(a.max_at_theta_deg, b.max_at_theta_deg)
                        && close(a.max_at_n, b.max_at_n)
                });
            let params_match = stored.theta_deg.len() == meta.theta_deg.len()
                && stored.theta_deg.iter().zip(&meta.theta_deg).all(|(a, b)| close(*a, *b))
                && stored.n.len() == meta.n.len()
                && stored.n.iter().zip(&meta.n).all(|(a, b)| close(*a, *b));
            let rest_match = LutMetadata { errors: vec![], theta_deg: vec![], n: vec![], ..stored.clone() }
                == LutMetadata { errors: vec![], theta_deg: vec![], n: vec![], ..meta.clone() };
            if !(errors_match && params_match && rest_match) {
                problems.push(format!("{}: metadata differs from the generator's", json_path.display()));
            }
        }
        Err(e) => problems.push(e.to_string()),
    }
    if problems.is_empty() { Ok(()) } else { Err(Stale { problems }) }
}
