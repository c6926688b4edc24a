//! The default η LUT sampled on the GPU (lavapipe in CI) through `eta_lut.wgsl` and the renderer's
//! sampler, read back and compared with the exact η and with the CPU emulation of the sampler.

mod common;

use common::{device_or_skip, log_uncaptured};

use ambient_core::eta;
use ambient_core::lut::{EtaLut, Filter};
use ambient_core::reference::r2;
use ambient_render::gpu::GpuContext;
use ambient_render::lut_texture::EtaLutTexture;
use ambient_render::{default_lut, shaders};

/// (θ radians, n) probe points: a 2D low-discrepancy (R2) set over θ ∈ [0°, 90°] and
/// log-uniform n ∈ [0, 1024], 64 more within 5° of grazing, and the domain's corners.
fn probe_points() -> Vec<[f32; 2]> {
    let log_n = |u: f64| (u * 1025f64.ln()).exp() - 1.0;
    let mut pts = Vec::new();
    for k in 0..400 {
        let (u, w) = r2(k);
        pts.push([u * 90.0, log_n(w)]);
    }
    for k in 0..64 {
        let (u, w) = r2(k);
        pts.push([85.0 + 5.0 * u, log_n(w)]);
    }
    pts.extend([[0.0, 0.0], [90.0, 0.0], [0.0, 1024.0], [90.0, 1024.0], [45.0, 1.0], [60.0, 2.5]]);
    // The GPU gets f32 inputs; the CPU side uses exactly those values widened back to f64.
    pts.into_iter().map(|[t, n]| [(t.to_radians() as f32).min(std::f32::consts::FRAC_PI_2), n as f32]).collect()
}

fn sample_on_gpu(ctx: &GpuContext, lut: &EtaLut, points: &[[f32; 2]]) -> Vec<f32> {
    let tex = EtaLutTexture::new(&ctx.device, &ctx.queue, lut).expect("the default LUT is f16");
    let resources = [
        wgpu::BindingResource::TextureView(&tex.view),
        wgpu::BindingResource::Sampler(&tex.sampler),
        tex.params.as_entire_binding(),
    ];
    common::dispatch(ctx, shaders::eta_lut_probe_source(), &resources, points)
}

#[test]
fn default_lut_sampled_on_gpu_matches_exact_eta() {
    let Some(ctx) = device_or_skip() else { return };
    let (lut, meta) = default_lut::load().expect("embedded LUT");
    let points = probe_points();
    let gpu = sample_on_gpu(&ctx, &lut, &points);

    let mut worst_exact = (0.0_f64, 0.0, 0.0);
    let mut worst_emulated = 0.0_f64;
    for (&[t, n], &e_gpu) in points.iter().zip(&gpu) {
        // f32 π/2 widens to slightly more than f64 π/2: clamp into the domain.
        let (t, n) = (f64::from(t).min(std::f64::consts::FRAC_PI_2), f64::from(n));
        let g_gpu = f64::from(e_gpu) * (n + 1.0);
        let g_exact = eta::g(t, n);
        // 1. Against the exact function: the LUT's goal, max |error| of (n+1)η ≤ 1e-3, must hold
        //    as this GPU samples it (the CPU emulation measured 4.9e-4 for the default table).
        let err = (g_gpu - g_exact).abs();
        if err > worst_exact.0 {
            worst_exact = (err, t.to_degrees(), n);
        }
        assert!(err <= 1e-3, "θ={:.4}° n={n:.4}: GPU (n+1)η={g_gpu:.6} exact {g_exact:.6}", t.to_degrees());

        // 2. Against the CPU emulation with exact weights: the WGSL mapping must mirror the Rust
        //    one. They may differ only by the GPU's weight rounding (8 sub-texel bits: ≤ 2⁻⁹ per
        //    axis) and the f32 evaluation of the mapping (≤ ~4e-3 texel near grazing), so by at
        //    most 2⁻⁶ of the spread of the 4 texels in the footprint, plus f32 rounding (1e-6).
        let (x, y) = lut.spec.texel_coords(t, n);
        let (j, i) = ((x.floor() as u32).min(lut.spec.width - 2), (y.floor() as u32).min(lut.spec.height - 2));
        let quad = [lut.texel(j, i), lut.texel(j + 1, i), lut.texel(j, i + 1), lut.texel(j + 1, i + 1)];
        let hi = quad.iter().copied().fold(f32::MIN, f32::max);
        let lo = quad.iter().copied().fold(f32::MAX, f32::min);
        let spread = f64::from(hi - lo);
        let emulated = lut.sample(t, n, Filter::Exact);
        let diff = (g_gpu - emulated).abs();
        worst_emulated = worst_emulated.max(diff);
        assert!(
            diff <= spread / 64.0 + 1e-6,
            "θ={:.4}° n={n:.4}: GPU {g_gpu:.7} vs CPU emulation {emulated:.7} (footprint spread {spread:.2e})",
            t.to_degrees()
        );
    }
    log_uncaptured(&format!(
        "{} points on {}: max |GPU - exact| of (n+1)η = {:.3e} at θ={:.3}° n={:.3} \
         (CPU-emulated max over the dense set: {:.3e}); max |GPU - CPU emulation| = {:.3e}",
        points.len(),
        ctx.adapter_name(),
        worst_exact.0,
        worst_exact.1,
        worst_exact.2,
        meta.errors.iter().map(|e| e.max_abs_error).fold(0.0, f64::max),
        worst_emulated
    ));
}
