//! The cone LUT: `g_c = (n+1)·S(δ, α, n) ∈ [0, 1]` ([`crate::cone`]) on a 3D grid, for the
//! `phong-cone` model. Generated in double precision, stored in f16 (`R16Float`, filterable
//! everywhere), and measured as a GPU samples it (trilinear, clamp to edge).
//!
//! # Why these coordinates
//!
//! `g_c` is a smooth step in `δ` from `1 − cos^{n+1} α` (V at the cap's centre) to 0 (the cap
//! beyond the lobe), centred on `δ = α` (the cap's rim passing through `V`) with a width of about
//! `1/√n`. A grid in `δ` would have to be fine everywhere to follow the rim as `α` changes, so the
//! first axis is the signed distance of `V` from the rim, `d = δ − α ∈ [−π/2, π/2]`; at `d ≥ π/2`
//! the cap lies beyond the lobe (`g_c = 0`, the clamped edge), and `d < −α` (`δ < 0`) cannot occur —
//! those texels hold the even extension `g_c(|δ|)`, which is what `g_c` continues to smoothly
//! across `δ = 0`, so filtering near `δ = 0` stays exact to second order. Texels are packed
//! towards the rim by [`DeltaMapping::Sqrt`]. The second axis is `α` ([`AlphaMapping`]), the third
//! `n` (the η LUT's [`NMapping`]).
//!
//! # Texel ↔ parameter mapping
//!
//! As for the η LUT: texel centre `j` of `W` holds `p = j/(W − 1)`, sampled at `u = (p (W − 1) + 0.5)/W`
//! (likewise `v`, `w`). Texel `(j, i, k)`, `j` along `d`, `i` along `α`, `k` along `n`, is `values[(k·H + i)·W + j]`.

use std::f64::consts::{FRAC_PI_2, PI};
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::cone::cone_g;
use crate::lut::{Filter, LutSpecError, NMapping, StorageFormat, split};
use crate::lut_files::{self, LutFileError};

/// How `d = δ − α ∈ [−π/2, π/2]` maps to the first axis's `p`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DeltaMapping {
    /// `p = ½ + d/π`.
    Linear,
    /// `p = ½ + ½ sign(d) √(|d|/(π/2))`: texels packed towards the rim `d = 0`.
    Sqrt,
}

impl DeltaMapping {
    /// All mappings, for sweeps.
    pub const ALL: [DeltaMapping; 2] = [Self::Linear, Self::Sqrt];

    /// The id the WGSL shader uses (`shaders/cone_lut.wgsl`).
    pub fn shader_id(self) -> u32 {
        match self {
            Self::Linear => 0,
            Self::Sqrt => 1,
        }
    }

    /// `p` of `d` (radians).
    pub fn param(self, d: f64) -> f64 {
        let x = (d / FRAC_PI_2).clamp(-1.0, 1.0);
        match self {
            Self::Linear => 0.5 + 0.5 * x,
            Self::Sqrt => 0.5 + 0.5 * x.signum() * x.abs().sqrt(),
        }
    }

    /// `d` (radians) of `p`: the inverse of [`Self::param`].
    pub fn d(self, p: f64) -> f64 {
        let y = 2.0 * p.clamp(0.0, 1.0) - 1.0;
        match self {
            Self::Linear => y * FRAC_PI_2,
            Self::Sqrt => y.signum() * y * y * FRAC_PI_2,
        }
    }

    /// The mapping in words, for the metadata.
    pub fn describe(self) -> &'static str {
        match self {
            Self::Linear => "d = delta - alpha; p = 1/2 + d / pi",
            Self::Sqrt => "d = delta - alpha; p = 1/2 + sign(d) sqrt(|d| / (pi/2)) / 2",
        }
    }
}

/// How the aperture `α ∈ [0, π/2]` maps to the second axis's `p`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AlphaMapping {
    /// `p = α/(π/2)`.
    Linear,
    /// `p = √(α/(π/2))`: texels packed towards narrow cones, where `1 − cos^{n+1} α` rises within
    /// `α ≈ 1/√n`.
    Sqrt,
}

impl AlphaMapping {
    /// All mappings, for sweeps.
    pub const ALL: [AlphaMapping; 2] = [Self::Linear, Self::Sqrt];

    /// The id the WGSL shader uses.
    pub fn shader_id(self) -> u32 {
        match self {
            Self::Linear => 0,
            Self::Sqrt => 1,
        }
    }

    /// `p` of `α` (radians).
    pub fn param(self, alpha: f64) -> f64 {
        let x = (alpha / FRAC_PI_2).clamp(0.0, 1.0);
        match self {
            Self::Linear => x,
            Self::Sqrt => x.sqrt(),
        }
    }

    /// `α` of `p`.
    pub fn alpha(self, p: f64) -> f64 {
        let p = p.clamp(0.0, 1.0);
        match self {
            Self::Linear => p * FRAC_PI_2,
            Self::Sqrt => p * p * FRAC_PI_2,
        }
    }

    /// The mapping in words.
    pub fn describe(self) -> &'static str {
        match self {
            Self::Linear => "p = alpha / (pi/2)",
            Self::Sqrt => "p = sqrt(alpha / (pi/2))",
        }
    }
}

/// What to generate.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConeLutSpec {
    /// Texels along `d = δ − α`.
    pub width: u32,
    /// Texels along `α`.
    pub height: u32,
    /// Texels (layers) along `n`.
    pub depth: u32,
    /// Smallest exponent (layer 0).
    pub n_min: f64,
    /// Largest exponent (last layer).
    pub n_max: f64,
    /// First axis.
    pub delta_mapping: DeltaMapping,
    /// Second axis.
    pub alpha_mapping: AlphaMapping,
    /// Third axis.
    pub n_mapping: NMapping,
    /// Storage precision.
    pub format: StorageFormat,
}

impl Default for ConeLutSpec {
    /// The committed table, chosen by `ambient lut --kind cone --sweep` (docs/design.md §4).
    fn default() -> Self {
        Self {
            width: 128,
            height: 64,
            depth: 32,
            n_min: 0.0,
            n_max: 1024.0,
            delta_mapping: DeltaMapping::Sqrt,
            alpha_mapping: AlphaMapping::Sqrt,
            n_mapping: NMapping::Log,
            format: StorageFormat::F16,
        }
    }
}

impl ConeLutSpec {
    /// Check the spec before generating (3D textures: at most 2048 per side).
    pub fn validate(&self) -> Result<(), LutSpecError> {
        let side = 2..=2048;
        if !side.contains(&self.width) || !side.contains(&self.height) || !side.contains(&self.depth) {
            return Err(LutSpecError::Size3(self.width, self.height, self.depth));
        }
        if !(self.n_min.is_finite() && self.n_max.is_finite() && self.n_min >= 0.0 && self.n_min < self.n_max) {
            return Err(LutSpecError::Range(self.n_min, self.n_max));
        }
        Ok(())
    }

    /// `d` at column `j`.
    pub fn column_d(&self, j: u32) -> f64 {
        self.delta_mapping.d(f64::from(j) / f64::from(self.width - 1))
    }

    /// `α` at row `i`.
    pub fn row_alpha(&self, i: u32) -> f64 {
        self.alpha_mapping.alpha(f64::from(i) / f64::from(self.height - 1))
    }

    /// `n` at layer `k`.
    pub fn layer_n(&self, k: u32) -> f64 {
        self.n_mapping.n(f64::from(k) / f64::from(self.depth - 1), self.n_min, self.n_max)
    }

    /// Continuous texel coordinates of `(δ, α, n)`, texel centres at integers.
    pub fn texel_coords(&self, delta: f64, alpha: f64, n: f64) -> (f64, f64, f64) {
        (
            self.delta_mapping.param(delta - alpha) * f64::from(self.width - 1),
            self.alpha_mapping.param(alpha) * f64::from(self.height - 1),
            self.n_mapping.param(n, self.n_min, self.n_max) * f64::from(self.depth - 1),
        )
    }

    /// The value texel `(d, α, n)` holds: `g_c(δ, α, n)` with `δ = d + α`, evenly extended to
    /// `δ < 0` and capped at `π`.
    pub fn texel_value(d: f64, alpha: f64, n: f64) -> f64 {
        cone_g((d + alpha).abs().min(PI), alpha, n)
    }
}

/// A generated cone table.
#[derive(Clone, Debug, PartialEq)]
pub struct ConeLut {
    /// What was generated.
    pub spec: ConeLutSpec,
    /// `values[(k·H + i)·W + j]`, rounded to `spec.format`.
    pub values: Vec<f32>,
}

/// The measured error of `g_c` as sampled, over one region of the domain.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConeLutErrors {
    /// How the sampler was emulated.
    pub filter: String,
    /// Which points: the whole domain, or apertures of at least 15° (`V_u ≥ 0.034`: all but the
    /// most occluded points).
    pub region: String,
    /// Number of points.
    pub points: usize,
    /// Largest |sampled − exact| of `g_c`.
    pub max_abs_error: f64,
    /// Root-mean-square of the same.
    pub rms_abs_error: f64,
    /// Where the maximum is: `δ` in degrees.
    pub max_at_delta_deg: f64,
    /// `α` in degrees.
    pub max_at_alpha_deg: f64,
    /// `n`.
    pub max_at_n: f64,
}

/// Apertures of at least this many degrees form the second error region.
pub const WIDE_ALPHA_DEG: f64 = 15.0;

impl ConeLut {
    /// Generate the table, layers in parallel; deterministic.
    pub fn generate(spec: ConeLutSpec) -> Result<Self, LutSpecError> {
        spec.validate()?;
        let values = (0..spec.depth * spec.height)
            .into_par_iter()
            .flat_map_iter(|ki| {
                let (n, alpha) = (spec.layer_n(ki / spec.height), spec.row_alpha(ki % spec.height));
                crate::progress::done(u64::from(spec.width));
                (0..spec.width).map(move |j| spec.format.round(ConeLutSpec::texel_value(spec.column_d(j), alpha, n)))
            })
            .collect();
        Ok(Self { spec, values })
    }

    /// Texel `(j, i, k)`.
    pub fn texel(&self, j: u32, i: u32, k: u32) -> f32 {
        let s = &self.spec;
        self.values[((k * s.height + i) * s.width + j) as usize]
    }

    /// Emulates `textureSampleLevel(lut, linear clamp-to-edge sampler, uvw, 0)`: trilinear
    /// between the 8 nearest texel centres. Returns `g_c`.
    pub fn sample(&self, delta: f64, alpha: f64, n: f64, filter: Filter) -> f64 {
        let s = &self.spec;
        let (x, y, z) = s.texel_coords(delta, alpha, n);
        let (j, fx) = split(x, s.width, filter);
        let (i, fy) = split(y, s.height, filter);
        let (k, fz) = split(z, s.depth, filter);
        let t = |dj, di, dk| f64::from(self.texel(j + dj, i + di, k + dk));
        let lerp = |a: f64, b: f64, f: f64| a * (1.0 - f) + b * f;
        let plane = |dk| lerp(lerp(t(0, 0, dk), t(1, 0, dk), fx), lerp(t(0, 1, dk), t(1, 1, dk), fx), fy);
        lerp(plane(0), plane(1), fz)
    }

    /// Measure the sampled table against the exact `g_c`, once per filter and region: two points
    /// inside every texel cell (at fractions (½, ½, ½) and (0.3, 0.7, 0.9), so weight quantization
    /// shows), those with `δ ≥ 0` (the rest is never asked for).
    pub fn measure(&self, filters: &[Filter]) -> Vec<ConeLutErrors> {
        let s = self.spec;
        let mut points = Vec::new();
        for k in 0..s.depth - 1 {
            for i in 0..s.height - 1 {
                for j in 0..s.width - 1 {
                    for (a, b, c) in [(0.5, 0.5, 0.5), (0.3, 0.7, 0.9)] {
                        let d = s.delta_mapping.d((f64::from(j) + a) / f64::from(s.width - 1));
                        let alpha = s.alpha_mapping.alpha((f64::from(i) + b) / f64::from(s.height - 1));
                        let n = s.n_mapping.n((f64::from(k) + c) / f64::from(s.depth - 1), s.n_min, s.n_max);
                        if d + alpha >= 0.0 {
                            points.push((d + alpha, alpha, n));
                        }
                    }
                }
            }
        }
        let exact: Vec<f64> =
            points.par_iter().inspect(|_| crate::progress::done(1)).map(|&(d, a, n)| cone_g(d, a, n)).collect();
        let mut out = Vec::new();
        for &filter in filters {
            let errors: Vec<f64> =
                points.par_iter().zip(&exact).map(|(&(d, a, n), e)| self.sample(d, a, n, filter) - e).collect();
            for (region, min_alpha) in [("all", 0.0), ("alpha >= 15 deg", WIDE_ALPHA_DEG.to_radians())] {
                let mut max = (0.0_f64, 0usize);
                let (mut sum_sq, mut count) = (0.0, 0usize);
                for (idx, e) in errors.iter().enumerate() {
                    if points[idx].1 < min_alpha {
                        continue;
                    }
                    count += 1;
                    sum_sq += e * e;
                    if e.abs() > max.0 {
                        max = (e.abs(), idx);
                    }
                }
                let (d, a, n) = points[max.1];
                out.push(ConeLutErrors {
                    filter: match filter {
                        Filter::Exact => "trilinear, exact weights".to_owned(),
                        Filter::Quantized(bits) => format!("trilinear, weights rounded to {bits} fractional bits"),
                    },
                    region: region.to_owned(),
                    points: count,
                    max_abs_error: max.0,
                    rms_abs_error: (sum_sq / count.max(1) as f64).sqrt(),
                    max_at_delta_deg: d.to_degrees(),
                    max_at_alpha_deg: a.to_degrees(),
                    max_at_n: n,
                });
            }
        }
        out
    }
}

/// Base name of the files.
pub const BASE_NAME: &str = "cone_lut";
/// Version of the metadata layout.
pub const METADATA_VERSION: u32 = 1;

/// Everything `cone_lut.json` records.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConeLutMetadata {
    /// Layout version.
    pub version: u32,
    /// What each texel holds.
    pub quantity: String,
    /// How to get S back, and what S is.
    pub reconstruction: String,
    /// Texel layout and sampling.
    pub mapping: String,
    /// The generator's settings.
    pub spec: ConeLutSpec,
    /// The three axis mappings as formulas.
    pub formulas: Vec<String>,
    /// `d = δ − α` in degrees at every column centre.
    pub d_deg: Vec<f64>,
    /// `α` in degrees at every row centre.
    pub alpha_deg: Vec<f64>,
    /// `n` at every layer.
    pub n: Vec<f64>,
    /// The files and their layout.
    pub files: Vec<String>,
    /// Errors measured as a shader samples the table.
    pub errors: Vec<ConeLutErrors>,
    /// The id of the set's files (`lut_set`); absent in files written before it was.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub set_id: Option<String>,
}

impl ConeLutMetadata {
    /// Metadata of a generated table.
    pub fn new(lut: &ConeLut, errors: Vec<ConeLutErrors>) -> Self {
        let s = lut.spec;
        Self {
            version: METADATA_VERSION,
            quantity:
                "g_c = (n+1) * S(delta, alpha, n), S = (1/2pi) * integral over the cap C(B', alpha) of max(R.V, 0)^n"
                    .to_owned(),
            reconstruction: "S = texel / (n + 1); delta = angle(V, B'), B' = 2N(N.B) - B, cos(alpha) = 1 - V_u"
                .to_owned(),
            mapping: format!(
                "texel (j, i, k), j < {w} along d = delta - alpha, i < {h} along alpha, k < {dp} along n, holds the value \
                 at p = j/{wm}, i/{hm}, k/{dm}; sampled at ((p * (size - 1) + 0.5) / size) with a trilinear clamp-to-edge \
                 sampler. Texels with delta = d + alpha < 0 hold g_c(|delta|).",
                w = s.width,
                h = s.height,
                dp = s.depth,
                wm = s.width - 1,
                hm = s.height - 1,
                dm = s.depth - 1
            ),
            spec: s,
            formulas: [s.delta_mapping.describe(), s.alpha_mapping.describe(), s.n_mapping.describe()]
                .map(str::to_owned)
                .to_vec(),
            d_deg: (0..s.width).map(|j| s.column_d(j).to_degrees()).collect(),
            alpha_deg: (0..s.height).map(|i| s.row_alpha(i).to_degrees()).collect(),
            n: (0..s.depth).map(|k| s.layer_n(k)).collect(),
            files: vec![
                format!(
                    "{BASE_NAME}.exr: OpenEXR, one channel 'R', {:?}, {} x {}: the {} layers stacked, scanline k*{} + i",
                    s.format,
                    s.width,
                    s.height * s.depth,
                    s.depth,
                    s.height
                ),
                format!("{BASE_NAME}.f32: raw little-endian f32, index (k*{} + i)*{} + j", s.height, s.width),
                format!("{BASE_NAME}.json: this file"),
                format!(
                    "{BASE_NAME}.ktx2 and {BASE_NAME}.dds (written by `ambient lut --kind cone`, not committed): a true \
                     3D texture {} x {} x {} (width: d, height: alpha, depth: n), one level, VK_FORMAT_R16_SFLOAT (76) / \
                     DXGI_FORMAT_R16_FLOAT (54, DX10 header, TEXTURE3D), the f32 texels rounded to f16; sample \
                     trilinear, clamp to edge, as the mapping above says",
                    s.width, s.height, s.depth
                ),
                "--header FILE.h|FILE.wgsl: the same f16 texels as an f32 array in the .f32 order, with the \
                 mapping's constants"
                    .to_owned(),
            ],
            errors,
            set_id: Some(crate::lut_set::id(&lut.values)),
        }
    }
}

/// Paths of the three files in `dir`.
pub fn paths(dir: &Path) -> [PathBuf; 3] {
    lut_files::paths_named(dir, BASE_NAME)
}

/// Generate `spec`, measure it with [`crate::lut::MEASURED_FILTERS`], and build its metadata.
pub fn generate_with_metadata(spec: ConeLutSpec) -> Result<(ConeLut, ConeLutMetadata), LutSpecError> {
    let lut = ConeLut::generate(spec)?;
    let errors = lut.measure(&crate::lut::MEASURED_FILTERS);
    let meta = ConeLutMetadata::new(&lut, errors);
    Ok((lut, meta))
}

/// Stage the three files for `dir` in `batch` (the EXR stacks the layers): nothing is written
/// until the batch is committed, and then all together. Returns their paths.
pub fn write(
    batch: &mut crate::atomic::Batch,
    dir: &Path,
    lut: &ConeLut,
    meta: &ConeLutMetadata,
) -> Result<[PathBuf; 3], LutFileError> {
    let s = lut.spec;
    let size = (s.width as usize, (s.height * s.depth) as usize);
    lut_files::stage_files(batch, dir, BASE_NAME, size, &lut.values, s.format, meta)
}

/// Parse metadata text (`path` names the source in errors) and check it is consistent.
pub fn parse_metadata(path: &Path, text: &str) -> Result<ConeLutMetadata, LutFileError> {
    let bad = |message: String| LutFileError::Metadata { path: path.to_owned(), message };
    let meta: ConeLutMetadata = serde_json::from_str(text).map_err(|e| bad(e.to_string()))?;
    meta.spec.validate().map_err(|e| bad(e.to_string()))?;
    if meta.version != METADATA_VERSION
        || meta.d_deg.len() != meta.spec.width as usize
        || meta.alpha_deg.len() != meta.spec.height as usize
        || meta.n.len() != meta.spec.depth as usize
    {
        return Err(bad("version or axis lengths are inconsistent with the spec".to_owned()));
    }
    Ok(meta)
}

/// Build a table from the `.f32` bytes and the metadata text; `path` names the source in errors.
pub fn from_parts(path: &Path, f32_bytes: &[u8], json: &str) -> Result<(ConeLut, ConeLutMetadata), LutFileError> {
    let meta = parse_metadata(path, json)?;
    let s = meta.spec;
    let expected = (s.width * s.height * s.depth) as usize;
    if f32_bytes.len() != 4 * expected {
        return Err(LutFileError::Metadata {
            path: path.to_owned(),
            message: format!("{} bytes of texels, expected {} ({} texels)", f32_bytes.len(), 4 * expected, expected),
        });
    }
    let values = f32_bytes.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
    Ok((ConeLut { spec: s, values }, meta))
}

/// Check the files in `dir` are what the generator produces now for `spec`: identical texels in
/// the `.f32` and the `.exr`, and metadata equal (measured numbers to 1e-9 relative).
pub fn check_fresh(dir: &Path, spec: ConeLutSpec) -> Result<(), lut_files::Stale> {
    let (lut, meta) = generate_with_metadata(spec).map_err(|e| lut_files::Stale { problems: vec![e.to_string()] })?;
    let [exr_path, f32_path, json_path] = paths(dir);
    let mut problems = Vec::new();
    let size = (spec.width as usize, (spec.height * spec.depth) as usize);
    lut_files::check_texels(&exr_path, &f32_path, size, &lut.values, &mut problems);
    match std::fs::read_to_string(&json_path)
        .map_err(|source| LutFileError::Io { path: json_path.clone(), source })
        .and_then(|text| parse_metadata(&json_path, &text))
    {
        Ok(stored) => {
            // Round-tripping through JSON text keeps f64 exactly (serde_json prints shortest
            // round-trip decimals), but compare numbers with a tolerance anyway.
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(b.abs()) + 1e-300;
            let lists = |a: &[f64], b: &[f64]| a.len() == b.len() && a.iter().zip(b).all(|(x, y)| close(*x, *y));
            let errors = stored.errors.len() == meta.errors.len()
                && stored.errors.iter().zip(&meta.errors).all(|(a, b)| {
                    a.filter == b.filter
                        && a.region == b.region
                        && a.points == b.points
                        && close(a.max_abs_error, b.max_abs_error)
                        && close(a.rms_abs_error, b.rms_abs_error)
                });
            let axes = lists(&stored.d_deg, &meta.d_deg)
                && lists(&stored.alpha_deg, &meta.alpha_deg)
                && lists(&stored.n, &meta.n);
            let strip = |m: &ConeLutMetadata| ConeLutMetadata {
                errors: vec![],
                d_deg: vec![],
                alpha_deg: vec![],
                n: vec![],
                ..m.clone()
            };
            if !(errors && axes && strip(&stored) == strip(&meta)) {
                problems.push(format!("{}: metadata differs from the generator's", json_path.display()));
            }
        }
        Err(e) => problems.push(e.to_string()),
    }
    if problems.is_empty() { Ok(()) } else { Err(lut_files::Stale { problems }) }
}

kebab_from_str!(DeltaMapping, "linear" => DeltaMapping::Linear, "sqrt" => DeltaMapping::Sqrt);
kebab_from_str!(AlphaMapping, "linear" => AlphaMapping::Linear, "sqrt" => AlphaMapping::Sqrt);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mappings_invert() {
        for m in DeltaMapping::ALL {
            for k in 0..=100 {
                let p = f64::from(k) / 100.0;
                assert!((m.param(m.d(p)) - p).abs() < 1e-12, "{m:?} {p}");
            }
        }
        for m in AlphaMapping::ALL {
            for k in 0..=100 {
                let p = f64::from(k) / 100.0;
                assert!((m.param(m.alpha(p)) - p).abs() < 1e-12, "{m:?} {p}");
            }
        }
    }

    /// The reduction to η through the table: the last row (α = 90°) holds (n+1)η(θ, n) at
    /// θ = d + 90° (to f16 rounding, 2⁻¹¹ relative), and sampling at (δ = θ, α = 90°) between the
    /// texel centres — where the table interpolates along d and n only — stays within the η
    /// table's own kind of interpolation error (1e-2 for this coarse 64 × 3 × 12 grid).
    #[test]
    fn unoccluded_row_is_eta() {
        let spec = ConeLutSpec { width: 64, height: 3, depth: 12, ..ConeLutSpec::default() };
        let lut = ConeLut::generate(spec).expect("valid");
        for k in 0..spec.depth {
            for j in 0..spec.width {
                let (d, n) = (spec.column_d(j), spec.layer_n(k));
                if d > 0.0 {
                    continue;
                }
                let eta_g = crate::eta::g((d + FRAC_PI_2).clamp(0.0, FRAC_PI_2), n);
                let t = f64::from(lut.texel(j, spec.height - 1, k));
                assert!((t - eta_g).abs() <= eta_g * 2f64.powi(-11), "d={d} n={n}: {t} vs {eta_g}");
            }
        }
        for q in 0..200 {
            let theta = f64::from(q) / 199.0 * FRAC_PI_2;
            let n = [1.0, 10.0, 100.0][q as usize % 3];
            let g = lut.sample(theta, FRAC_PI_2, n, Filter::Exact);
            assert!((g - crate::eta::g(theta, n)).abs() < 1e-2, "θ={theta} n={n}");
        }
    }

    /// At texel centres the emulated sampler returns the texel.
    #[test]
    fn sampling_at_centres_returns_texels() {
        let spec = ConeLutSpec { width: 9, height: 5, depth: 4, ..ConeLutSpec::default() };
        let lut = ConeLut::generate(spec).expect("valid");
        for k in 0..4 {
            for i in 0..5 {
                for j in 0..9 {
                    let (d, a, n) = (spec.column_d(j), spec.row_alpha(i), spec.layer_n(k));
                    let v = lut.sample(d + a, a, n, Filter::Exact);
                    assert!((v - f64::from(lut.texel(j, i, k))).abs() < 1e-9, "{j},{i},{k}");
                }
            }
        }
    }
}
