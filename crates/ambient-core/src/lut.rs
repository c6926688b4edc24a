//! The η lookup table: `g = (n+1)·η(θ, n) ∈ [1/2, 1]` on a 2D grid, generated in double precision,
//! stored in 16- or 32-bit floats, and measured as a GPU samples it.
//!
//! # Texel ↔ parameter mapping
//!
//! Each axis has a normalised parameter `p ∈ [0, 1]`: `p_θ = P_θ(θ)` along the width, `p_n = P_n(n)`
//! along the height (see [`ThetaMapping`], [`NMapping`]). Texel centre `j` of `W` holds the value at
//! `p = j / (W − 1)`, so the first and last centres lie exactly on the domain's edges and bilinear
//! filtering between centres covers the whole domain. The runtime rebuilds the value as
//!
//! ```text
//! u = (p_θ (W − 1) + 0.5) / W,   v = (p_n (H − 1) + 0.5) / H,   η = textureSample(lut, u, v) / (n + 1)
//! ```
//!
//! with a linear, clamp-to-edge sampler. Row 0 is `n = n_min`, column 0 is `θ = 0`.

use std::f64::consts::FRAC_PI_2;

use half::f16;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::eta;

/// How the viewing angle θ ∈ [0°, 90°] maps to the normalised column parameter `p_θ`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ThetaMapping {
    /// `p = θ / 90°`: uniform in angle.
    Linear,
    /// `p = 1 − √(1 − θ/90°)`: uniform near normal incidence, texels packed towards grazing, where
    /// `g` drops from 1 to ½ over a width of about `1/√n`.
    Grazing,
    /// `p = 1 − cos θ`.
    OneMinusCos,
}

impl ThetaMapping {
    /// All mappings, for sweeps.
    pub const ALL: [ThetaMapping; 3] = [Self::Linear, Self::Grazing, Self::OneMinusCos];

    /// The id the WGSL shader uses for this mapping (`shaders/eta_lut.wgsl`).
    pub fn shader_id(self) -> u32 {
        match self {
            Self::Linear => 0,
            Self::Grazing => 1,
            Self::OneMinusCos => 2,
        }
    }

    /// `p_θ` of `θ` (radians).
    pub fn param(self, theta: f64) -> f64 {
        let x = (theta / FRAC_PI_2).clamp(0.0, 1.0);
        match self {
            Self::Linear => x,
            Self::Grazing => 1.0 - (1.0 - x).sqrt(),
            Self::OneMinusCos => 1.0 - theta.clamp(0.0, FRAC_PI_2).cos(),
        }
    }

    /// `θ` (radians) of `p_θ`: the inverse of [`Self::param`].
    pub fn theta(self, p: f64) -> f64 {
        let p = p.clamp(0.0, 1.0);
        match self {
            Self::Linear => p * FRAC_PI_2,
            Self::Grazing => (1.0 - (1.0 - p) * (1.0 - p)) * FRAC_PI_2,
            Self::OneMinusCos => (1.0 - p).acos(),
        }
    }

    /// The mapping in words, for the metadata file.
    pub fn describe(self) -> &'static str {
        match self {
            Self::Linear => "p_theta = theta / 90deg",
            Self::Grazing => "p_theta = 1 - sqrt(1 - theta / 90deg)  (inverse: theta = 90deg * (1 - (1 - p)^2))",
            Self::OneMinusCos => "p_theta = 1 - cos(theta)",
        }
    }
}

/// How the Phong exponent `n ∈ [n_min, n_max]` maps to the normalised row parameter `p_n`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NMapping {
    /// `p = (n − n_min) / (n_max − n_min)`.
    Linear,
    /// `p = ln((1 + n)/(1 + n_min)) / ln((1 + n_max)/(1 + n_min))`: `g` depends on `n` roughly through
    /// `√n · cos θ`, so equal steps in `ln n` change it by similar amounts.
    Log,
    /// `p = (√(1 + n) − √(1 + n_min)) / (√(1 + n_max) − √(1 + n_min))`.
    Sqrt,
}

impl NMapping {
    /// All mappings, for sweeps.
    pub const ALL: [NMapping; 3] = [Self::Linear, Self::Log, Self::Sqrt];

    /// The id the WGSL shader uses for this mapping (`shaders/eta_lut.wgsl`).
    pub fn shader_id(self) -> u32 {
        match self {
            Self::Linear => 0,
            Self::Log => 1,
            Self::Sqrt => 2,
        }
    }

    fn warp(self, n: f64) -> f64 {
        match self {
            Self::Linear => n,
            Self::Log => (1.0 + n).ln(),
            Self::Sqrt => (1.0 + n).sqrt(),
        }
    }

    fn unwarp(self, w: f64) -> f64 {
        match self {
            Self::Linear => w,
            Self::Log => w.exp() - 1.0,
            Self::Sqrt => w * w - 1.0,
        }
    }

    /// `p_n` of `n` for the range `[n_min, n_max]`.
    pub fn param(self, n: f64, n_min: f64, n_max: f64) -> f64 {
        let (a, b) = (self.warp(n_min), self.warp(n_max));
        ((self.warp(n.clamp(n_min, n_max)) - a) / (b - a)).clamp(0.0, 1.0)
    }

    /// `n` of `p_n`: the inverse of [`Self::param`], exact at both ends of the range.
    pub fn n(self, p: f64, n_min: f64, n_max: f64) -> f64 {
        let p = p.clamp(0.0, 1.0);
        if p == 0.0 {
            return n_min;
        }
        if p == 1.0 {
            return n_max;
        }
        let (a, b) = (self.warp(n_min), self.warp(n_max));
        self.unwarp(a + p * (b - a)).clamp(n_min, n_max)
    }

    /// The mapping in words, for the metadata file.
    pub fn describe(self) -> &'static str {
        match self {
            Self::Linear => "p_n = (n - n_min) / (n_max - n_min)",
            Self::Log => "p_n = ln((1 + n) / (1 + n_min)) / ln((1 + n_max) / (1 + n_min))",
            Self::Sqrt => "p_n = (sqrt(1 + n) - sqrt(1 + n_min)) / (sqrt(1 + n_max) - sqrt(1 + n_min))",
        }
    }
}

/// The precision the table's texels are stored in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StorageFormat {
    /// IEEE binary16 (`R16Float` on the GPU: filterable everywhere).
    F16,
    /// IEEE binary32 (`R32Float`: filterable only with the `FLOAT32_FILTERABLE` feature).
    F32,
}

impl StorageFormat {
    /// Round a value to this storage precision.
    pub fn round(self, x: f64) -> f32 {
        match self {
            Self::F16 => f16::from_f64(x).to_f32(),
            // Rounding to nearest f32 is the intent of this cast.
            Self::F32 => x as f32,
        }
    }

    /// The texture format name in Vulkan / WebGPU terms.
    pub fn gpu_format(self) -> &'static str {
        match self {
            Self::F16 => "R16_SFLOAT (wgpu R16Float)",
            Self::F32 => "R32_SFLOAT (wgpu R32Float)",
        }
    }
}

/// What to generate: size, exponent range, parameterisation and storage format.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LutSpec {
    /// Texels along θ.
    pub width: u32,
    /// Texels along n.
    pub height: u32,
    /// Smallest exponent (row 0).
    pub n_min: f64,
    /// Largest exponent (last row).
    pub n_max: f64,
    /// Column mapping.
    pub theta_mapping: ThetaMapping,
    /// Row mapping.
    pub n_mapping: NMapping,
    /// Storage precision.
    pub format: StorageFormat,
}

impl Default for LutSpec {
    /// The committed default table, chosen by the measurements recorded in docs/design.md §4.
    fn default() -> Self {
        Self {
            width: 128,
            height: 128,
            n_min: 0.0,
            n_max: 1024.0,
            theta_mapping: ThetaMapping::Grazing,
            n_mapping: NMapping::Log,
            format: StorageFormat::F16,
        }
    }
}

/// Why a [`LutSpec`] cannot be generated.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum LutSpecError {
    /// Fewer than 2 texels along an axis, or more than the GPU limit of 8192.
    #[error("LUT size {0}x{1} is out of range: each side must be between 2 and 8192 texels")]
    Size(u32, u32),
    /// A 3D table with fewer than 2 texels along an axis, or more than the 3D-texture limit of 2048.
    #[error("LUT size {0}x{1}x{2} is out of range: each side must be between 2 and 2048 texels")]
    Size3(u32, u32, u32),
    /// The exponent range is empty, negative or not finite.
    #[error("exponent range {0}..{1} is invalid: need finite 0 <= n_min < n_max")]
    Range(f64, f64),
}

impl LutSpec {
    /// Check the spec before generating.
    pub fn validate(&self) -> Result<(), LutSpecError> {
        let side = 2..=8192;
        if !side.contains(&self.width) || !side.contains(&self.height) {
            return Err(LutSpecError::Size(self.width, self.height));
        }
        if !(self.n_min.is_finite() && self.n_max.is_finite() && self.n_min >= 0.0 && self.n_min < self.n_max) {
            return Err(LutSpecError::Range(self.n_min, self.n_max));
        }
        Ok(())
    }

    /// θ (radians) at the centre of column `j`.
    pub fn column_theta(&self, j: u32) -> f64 {
        self.theta_mapping.theta(f64::from(j) / f64::from(self.width - 1))
    }

    /// n at the centre of row `i`.
    pub fn row_n(&self, i: u32) -> f64 {
        self.n_mapping.n(f64::from(i) / f64::from(self.height - 1), self.n_min, self.n_max)
    }

    /// Continuous texel coordinates `(x, y)` of `(θ, n)`, with texel centres at integers.
    pub fn texel_coords(&self, theta: f64, n: f64) -> (f64, f64) {
        let x = self.theta_mapping.param(theta) * f64::from(self.width - 1);
        let y = self.n_mapping.param(n, self.n_min, self.n_max) * f64::from(self.height - 1);
        (x, y)
    }
}

/// A generated table: `values[i * width + j] = g(θ_j, n_i)` rounded to the storage precision.
#[derive(Clone, Debug, PartialEq)]
pub struct EtaLut {
    /// What was generated.
    pub spec: LutSpec,
    /// Row-major texels, row 0 first (`n = n_min`), already rounded to `spec.format`.
    pub values: Vec<f32>,
}

/// Sub-texel precision of the emulated GPU sampler (lavapipe and most desktop GPUs: 8 bits).
pub const GPU_SUBTEXEL_BITS: u32 = 8;

/// The samplers every generated LUT is measured with: exact weights, and the GPU's quantized ones.
pub const MEASURED_FILTERS: [Filter; 2] = [Filter::Exact, Filter::Quantized(GPU_SUBTEXEL_BITS)];

/// How a sampler forms bilinear weights.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Filter {
    /// Exact (real-valued) weights.
    Exact,
    /// Weights rounded to `bits` fractional bits, as fixed-function samplers do (Vulkan requires
    /// at least 4 sub-texel bits; lavapipe and most desktop GPUs use 8).
    Quantized(u32),
}

impl EtaLut {
    /// Generate the table in double precision, rows in parallel. Deterministic: every texel is a
    /// pure function of the spec.
    pub fn generate(spec: LutSpec) -> Result<Self, LutSpecError> {
        spec.validate()?;
        let values = (0..spec.height)
            .into_par_iter()
            .flat_map_iter(|i| {
                let n = spec.row_n(i);
                crate::progress::done(u64::from(spec.width));
                (0..spec.width).map(move |j| spec.format.round(eta::g(spec.column_theta(j), n)))
            })
            .collect();
        Ok(Self { spec, values })
    }

    /// The texel at column `j`, row `i`.
    pub fn texel(&self, j: u32, i: u32) -> f32 {
        self.values[(i * self.spec.width + j) as usize]
    }

    /// Emulates a GPU's `textureSampleLevel(lut, linear clamp-to-edge sampler, uv, 0)` at the `uv`
    /// of the module docs: bilinear between the 4 nearest texel centres in storage precision.
    /// Returns `g`; divide by `n + 1` for η.
    pub fn sample(&self, theta: f64, n: f64, filter: Filter) -> f64 {
        let (x, y) = self.spec.texel_coords(theta, n);
        let (j0, fx) = split(x, self.spec.width, filter);
        let (i0, fy) = split(y, self.spec.height, filter);
        let t = |j, i| f64::from(self.texel(j, i));
        let top = t(j0, i0) * (1.0 - fx) + t(j0 + 1, i0) * fx;
        let bottom = t(j0, i0 + 1) * (1.0 - fx) + t(j0 + 1, i0 + 1) * fx;
        top * (1.0 - fy) + bottom * fy
    }

    /// η at `(θ, n)` as the GPU sees it: [`Self::sample`] divided by `n + 1`.
    pub fn sample_eta(&self, theta: f64, n: f64, filter: Filter) -> f64 {
        self.sample(theta, n, filter) / (n + 1.0)
    }

    /// Measure the sampled table against the exact `g` at a dense set of off-texel points, once
    /// per filter: along each axis, the two domain edges and 5 points inside every texel interval
    /// (at 0.1, 0.3, 0.5, 0.7, 0.9 of it; not all dyadic, so weight quantization shows), so
    /// `(5(W−1)+2) × (5(H−1)+2)` points in all, none on a texel centre but the edges.
    pub fn measure(&self, filters: &[Filter]) -> Vec<LutErrors> {
        let axis = |len: u32| -> Vec<f64> {
            let intervals = f64::from(len - 1);
            let mut p = vec![0.0];
            for k in 0..len - 1 {
                for f in [0.1, 0.3, 0.5, 0.7, 0.9] {
                    p.push((f64::from(k) + f) / intervals);
                }
            }
            p.push(1.0);
            p
        };
        let spec = self.spec;
        let thetas: Vec<f64> = axis(spec.width).into_iter().map(|p| spec.theta_mapping.theta(p)).collect();
        let ns: Vec<f64> = axis(spec.height).into_iter().map(|p| spec.n_mapping.n(p, spec.n_min, spec.n_max)).collect();
        let exact: Vec<f64> = ns
            .par_iter()
            .flat_map_iter(|&n| {
                crate::progress::done(thetas.len() as u64);
                thetas.iter().map(move |&t| eta::g(t, n))
            })
            .collect();
        filters
            .iter()
            .map(|&filter| {
                // Errors per point in a fixed order, then reduced sequentially: bit-identical for
                // any thread count.
                let errors: Vec<f64> = (0..exact.len())
                    .into_par_iter()
                    .map(|k| {
                        let (n, t) = (ns[k / thetas.len()], thetas[k % thetas.len()]);
                        self.sample(t, n, filter) - exact[k]
                    })
                    .collect();
                let mut max = (0.0_f64, 0usize);
                let mut sum_sq = 0.0;
                for (k, e) in errors.iter().enumerate() {
                    if e.abs() > max.0 {
                        max = (e.abs(), k);
                    }
                    sum_sq += e * e;
                }
                LutErrors {
                    filter: match filter {
                        Filter::Exact => "bilinear, exact weights".to_owned(),
                        Filter::Quantized(bits) => format!("bilinear, weights rounded to {bits} fractional bits"),
                    },
                    points: errors.len(),
                    max_abs_error: max.0,
                    rms_abs_error: (sum_sq / errors.len() as f64).sqrt(),
                    max_at_theta_deg: thetas[max.1 % thetas.len()].to_degrees(),
                    max_at_n: ns[max.1 / thetas.len()],
                }
            })
            .collect()
    }
}

/// Integer texel index and fractional weight along one axis, clamped to the edge (shared with the
/// cone table's trilinear emulation).
pub(crate) fn split(x: f64, len: u32, filter: Filter) -> (u32, f64) {
    let last = f64::from(len - 1);
    let x = x.clamp(0.0, last);
    // x ∈ [0, len−1]; the cell index is at most len−2 so that index+1 stays inside.
    let i = (x.floor() as u32).min(len - 2);
    let mut f = x - f64::from(i);
    if let Filter::Quantized(bits) = filter {
        let scale = f64::from(1u32 << bits);
        f = (f * scale).round() / scale;
    }
    (i, f)
}

/// The measured error of `g = (n+1)η` as sampled, over the dense off-texel set of
/// [`EtaLut::measure`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LutErrors {
    /// How the sampler was emulated.
    pub filter: String,
    /// Number of points measured.
    pub points: usize,
    /// Largest |sampled − exact| of `(n+1)η`.
    pub max_abs_error: f64,
    /// Root-mean-square of the same.
    pub rms_abs_error: f64,
    /// θ (degrees) where the maximum occurs.
    pub max_at_theta_deg: f64,
    /// n where the maximum occurs.
    pub max_at_n: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mappings_invert() {
        for m in ThetaMapping::ALL {
            for k in 0..=100 {
                let p = f64::from(k) / 100.0;
                assert!((m.param(m.theta(p)) - p).abs() < 1e-12, "{m:?} {p}");
            }
            assert_eq!(m.theta(0.0), 0.0);
            assert!((m.theta(1.0) - FRAC_PI_2).abs() < 1e-15);
        }
        for m in NMapping::ALL {
            for k in 0..=100 {
                let p = f64::from(k) / 100.0;
                assert!((m.param(m.n(p, 0.0, 1024.0), 0.0, 1024.0) - p).abs() < 1e-12, "{m:?} {p}");
            }
            assert_eq!(m.n(1.0, 0.0, 1024.0), 1024.0);
        }
    }

    #[test]
    fn bad_specs_are_rejected() {
        let s = LutSpec { width: 1, ..LutSpec::default() };
        assert_eq!(EtaLut::generate(s).unwrap_err(), LutSpecError::Size(1, 128));
        let s = LutSpec { n_min: 5.0, n_max: 5.0, ..LutSpec::default() };
        assert!(matches!(EtaLut::generate(s), Err(LutSpecError::Range(..))));
        let s = LutSpec { n_max: f64::NAN, ..LutSpec::default() };
        assert!(matches!(EtaLut::generate(s), Err(LutSpecError::Range(..))));
    }

    /// At texel centres the emulated sampler returns the stored texel exactly (weights 0 or 1).
    #[test]
    fn sampling_at_centres_returns_texels() {
        let spec = LutSpec { width: 16, height: 8, ..LutSpec::default() };
        let lut = EtaLut::generate(spec).expect("valid spec");
        for i in 0..8 {
            for j in 0..16 {
                let v = lut.sample(spec.column_theta(j), spec.row_n(i), Filter::Exact);
                assert!((v - f64::from(lut.texel(j, i))).abs() < 1e-9, "{j},{i}");
            }
        }
    }
}

kebab_from_str!(ThetaMapping, "linear" => ThetaMapping::Linear, "grazing" => ThetaMapping::Grazing, "one-minus-cos" => ThetaMapping::OneMinusCos);
kebab_from_str!(NMapping, "linear" => NMapping::Linear, "log" => NMapping::Log, "sqrt" => NMapping::Sqrt);
kebab_from_str!(StorageFormat, "f16" => StorageFormat::F16, "f32" => StorageFormat::F32);
