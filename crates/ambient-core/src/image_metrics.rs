//! Comparing and filtering RGBA images on the CPU: the error of an image against a reference
//! (RMSE, PSNR, bias, the reference's own noise taken out), the PSNR and coverage overlap of two
//! renders, and the box filter that turns a supersampled render into its image. One home for what
//! `ambient compare`, the commands' supersampling and the tests measure, so that each number means
//! the same everywhere.

/// Error of an image against a reference, over the pixels either covers.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Error {
    /// Root-mean-square difference of the RGB values.
    pub rmse: f64,
    /// `10 log10(peak² / MSE)` with `peak` the reference's largest value.
    pub psnr: f64,
    /// Mean signed difference (image − reference): the bias.
    pub mean_difference: f64,
    /// Root-mean-square standard error of the reference over the compared pixels: the part of the
    /// RMSE that is the reference's Monte Carlo noise.
    pub reference_noise: f64,
    /// `√max(RMSE² − noise², 0)`: the RMSE with the reference's noise taken out (an unbiased
    /// estimate of the RMSE against the noise-free integral).
    pub rmse_without_noise: f64,
    /// Pixels compared.
    pub pixels: usize,
}

/// RMSE, PSNR and bias of `image` against `reference` (linear RGB), over the pixels where either has
/// coverage (alpha > 0). The peak of the PSNR is the reference's largest channel value;
/// `std_error` is the reference's per-pixel standard error.
pub fn error(image: &[[f32; 4]], reference: &[[f32; 4]], std_error: &[f32]) -> Error {
    let (mut sq, mut sum, mut count, mut noise) = (0.0f64, 0.0f64, 0usize, 0.0f64);
    let mut peak = 0.0f64;
    for ((a, b), s) in image.iter().zip(reference).zip(std_error) {
        peak = peak.max(f64::from(b[0].max(b[1]).max(b[2])));
        if a[3] <= 0.0 && b[3] <= 0.0 {
            continue;
        }
        noise += f64::from(*s) * f64::from(*s);
        for k in 0..3 {
            let d = f64::from(a[k]) - f64::from(b[k]);
            sq += d * d;
            sum += d;
        }
        count += 1;
    }
    let n = (3 * count).max(1) as f64;
    let mse = sq / n;
    let psnr = if mse > 0.0 { 10.0 * (peak * peak / mse).log10() } else { f64::INFINITY };
    let noise = noise / count.max(1) as f64;
    Error {
        rmse: mse.sqrt(),
        psnr,
        mean_difference: sum / n,
        reference_noise: noise.sqrt(),
        rmse_without_noise: (mse - noise).max(0.0).sqrt(),
        pixels: count,
    }
}

/// PSNR of two displayed renders over every pixel: RGB clamped to `[0, 1]` (what a display shows),
/// peak 1; infinite where they are equal.
pub fn display_psnr(a: &[[f32; 4]], b: &[[f32; 4]]) -> f64 {
    let mut se = 0.0f64;
    for (p, q) in a.iter().zip(b) {
        for c in 0..3 {
            se += f64::from(p[c].clamp(0.0, 1.0) - q[c].clamp(0.0, 1.0)).powi(2);
        }
    }
    let mse = se / (3 * a.len().max(1)) as f64;
    if mse > 0.0 { 10.0 * (1.0 / mse).log10() } else { f64::INFINITY }
}

/// The pixels both renders cover ÷ the pixels either covers (coverage: alpha > 0); 1 where
/// neither covers any.
pub fn coverage_overlap(a: &[[f32; 4]], b: &[[f32; 4]]) -> f64 {
    let (mut both, mut either) = (0usize, 0usize);
    for (p, q) in a.iter().zip(b) {
        both += usize::from(p[3] > 0.0 && q[3] > 0.0);
        either += usize::from(p[3] > 0.0 || q[3] > 0.0);
    }
    if either == 0 { 1.0 } else { both as f64 / either as f64 }
}

/// The `size` image of a render `factor` times larger on each axis (rows of `size.0 · factor`
/// pixels): each pixel the mean of its `factor × factor` block, alpha the covered fraction. An
/// ordered grid of `factor²` samples per pixel, box-filtered like the reference's jittered samples.
pub fn box_filter(big: &[[f32; 4]], size: (u32, u32), factor: u32) -> Vec<[f32; 4]> {
    let (w, h, f) = (size.0 as usize, size.1 as usize, factor as usize);
    let mut pixels = vec![[0.0f32; 4]; w * h];
    for (i, row) in pixels.chunks_exact_mut(w).enumerate() {
        for (j, out) in row.iter_mut().enumerate() {
            for y in 0..f {
                for x in 0..f {
                    let p = big[(i * f + y) * w * f + j * f + x];
                    for k in 0..4 {
                        out[k] += p[k];
                    }
                }
            }
            *out = out.map(|v| v / (f * f) as f32);
        }
    }
    pixels
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A uniform offset d gives RMSE d, bias d and PSNR 20 log10(peak/d); uncovered pixels are ignored.
    #[test]
    fn error_of_a_known_offset() {
        let reference = vec![[0.5, 0.5, 0.5, 1.0], [1.0, 1.0, 1.0, 1.0], [0.0, 0.0, 0.0, 0.0]];
        let image: Vec<[f32; 4]> = reference.iter().map(|p| [p[0] + 0.25, p[1] + 0.25, p[2] + 0.25, p[3]]).collect();
        let e = error(&image, &reference, &[0.1, 0.0, 0.0]);
        assert_eq!(e.pixels, 2);
        assert!((e.rmse - 0.25).abs() < 1e-9 && (e.mean_difference - 0.25).abs() < 1e-9);
        assert!((e.psnr - 20.0 * (1.0f64 / 0.25).log10()).abs() < 1e-9);
        // Noise: RMS of (0.1, 0) over the two compared pixels.
        assert!((e.reference_noise - 0.005f64.sqrt()).abs() < 1e-6);
        assert!((e.rmse_without_noise - (0.0625f64 - 0.005).sqrt()).abs() < 1e-6);
    }

    /// Displayed PSNR: an offset of 0.1 on every channel is 20 dB; values past 1 are clamped, so
    /// 1.5 against 1 is no difference; coverage overlap counts alpha only.
    #[test]
    fn display_psnr_and_overlap_of_known_images() {
        let a = vec![[0.2, 0.2, 0.2, 1.0], [1.5, 1.5, 1.5, 1.0], [0.0, 0.0, 0.0, 0.0]];
        let b = vec![[0.3, 0.3, 0.3, 1.0], [1.0, 1.0, 1.0, 0.0], [0.1, 0.1, 0.1, 0.0]];
        // Squared error 0.01 on two of three pixels: MSE 0.02/3.
        assert!((display_psnr(&a, &b) - 10.0 * (3.0f64 / 0.02).log10()).abs() < 1e-6);
        assert_eq!(display_psnr(&a, &a), f64::INFINITY);
        assert!((coverage_overlap(&a, &b) - 0.5).abs() < 1e-12);
    }

    /// The box filter averages each block, so a 2× render of a checker gives its mean and the
    /// covered fraction of a half-covered block is ½.
    #[test]
    fn box_filter_averages_blocks() {
        // 4 × 2 samples → 2 × 1 pixels; the left block a checker of 0 and 1, the right one half covered.
        let big = vec![
            [0.0, 0.0, 0.0, 1.0],
            [1.0, 1.0, 1.0, 1.0],
            [0.5, 0.5, 0.5, 1.0],
            [0.5, 0.5, 0.5, 1.0],
            [1.0, 1.0, 1.0, 1.0],
            [0.0, 0.0, 0.0, 1.0],
            [0.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, 0.0],
        ];
        assert_eq!(box_filter(&big, (2, 1), 2), vec![[0.5, 0.5, 0.5, 1.0], [0.25, 0.25, 0.25, 0.5]]);
    }
}
