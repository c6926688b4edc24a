//! The cone functions on the GPU (lavapipe in CI): the default cone LUT sampled through
//! `cone_lut.wgsl` and the renderer's sampler, `lambert_cone` and Lagarde's factor from
//! `models.wgsl`, read back and compared with the exact functions and the CPU emulation.

mod common;

use common::{device_or_skip, log_uncaptured};

use std::f64::consts::{FRAC_PI_2, PI};

use ambient_core::cone::{cone_g, lagarde_specular_occlusion, lambert_cone, phong_roughness};
use ambient_core::cone_lut::ConeLut;
use ambient_core::lut::Filter;
use ambient_render::gpu::GpuContext;
use ambient_render::lut_texture::{ConeLutTexture, sampler_descriptor};
use ambient_render::{default_lut, shaders};

/// (δ, α, n, cos β) points: a 4-D additive recurrence over δ ∈ [0, π], α ∈ [0, π/2], log-uniform
/// n ∈ [0, 1024], cos β ∈ [−1, 1], plus points on the rim δ = α and the unoccluded case.
fn probe_points() -> Vec<[f32; 4]> {
    const G: f64 = 1.167_303_978_261_418_7; // root of x⁵ = x + 1
    let a = [1.0 / G, 1.0 / G.powi(2), 1.0 / G.powi(3), 1.0 / G.powi(4)];
    let mut pts = Vec::new();
    for k in 0..600 {
        let u = a.map(|ai| (0.5 + f64::from(k) * ai).fract());
        let n = (u[2] * 1025f64.ln()).exp() - 1.0;
        pts.push([u[0] * PI, u[1] * FRAC_PI_2, n, 2.0 * u[3] - 1.0]);
    }
    for k in 0..64 {
        let x = f64::from(k) / 63.0;
        pts.push([x * FRAC_PI_2, x * FRAC_PI_2, 10.0, x]);
        pts.push([x * FRAC_PI_2, FRAC_PI_2, 100.0, 1.0 - x]);
    }
    pts.into_iter().map(|p| p.map(|v| v as f32)).collect()
}

fn run_probe(ctx: &GpuContext, lut: &ConeLut, points: &[[f32; 4]]) -> Vec<[f32; 4]> {
    let tex = ConeLutTexture::new(&ctx.device, &ctx.queue, lut).expect("the default cone LUT is f16");
    let sampler = ctx.device.create_sampler(&sampler_descriptor());
    let resources = [
        wgpu::BindingResource::TextureView(&tex.view),
        wgpu::BindingResource::Sampler(&sampler),
        tex.params.as_entire_binding(),
    ];
    common::dispatch(ctx, shaders::cone_probe_source(), &resources, points)
}

#[test]
fn cone_functions_on_gpu_match_the_cpu() {
    let Some(ctx) = device_or_skip() else { return };
    let (lut, meta) = default_lut::load_cone().expect("embedded cone LUT");
    let points = probe_points();
    let out = run_probe(&ctx, &lut, &points);
    let (mut worst_exact, mut worst_emulated, mut worst_lambert, mut worst_so) = (0.0_f64, 0.0_f64, 0.0_f64, 0.0_f64);
    // The table's own measured worst case, as sampled with 8-bit weights (cone_lut.json).
    let table_max = meta.errors.iter().map(|e| e.max_abs_error).fold(0.0, f64::max);
    for (p, o) in points.iter().zip(&out) {
        let [delta, alpha, n, cos_beta] = p.map(f64::from);
        let (delta, alpha) = (delta.clamp(0.0, PI), alpha.min(FRAC_PI_2));
        let g_gpu = f64::from(o[0]);
        // 1. The LUT as this GPU samples it, against the exact function: within the table's
        //    measured maximum (over its dense off-texel set) plus 2e-3 for the f32 mapping near
        //    the rim's sqrt and points between the measured ones.
        let exact = cone_g(delta, alpha, n);
        if alpha == FRAC_PI_2 && delta <= FRAC_PI_2 {
            // The unoccluded case: the cone term is η (the reduction, through the GPU's table).
            let eta_g = ambient_core::eta::g(delta, n);
            assert!((g_gpu - eta_g).abs() <= table_max + 2e-3, "unoccluded θ={delta} n={n}: {g_gpu} vs (n+1)η {eta_g}");
        }
        worst_exact = worst_exact.max((g_gpu - exact).abs());
        assert!(
            (g_gpu - exact).abs() <= table_max + 2e-3,
            "δ={delta} α={alpha} n={n}: GPU g_c {g_gpu} vs exact {exact}"
        );
        // 2. Against the CPU emulation of the sampler: the WGSL mapping mirrors the Rust one.
        //    They may differ by the GPU's weight rounding (8 sub-texel bits on three axes: ≤ 3·2⁻⁹
        //    of the spread of the 8 texels in the footprint) and by the f32 evaluation of the
        //    mappings (near the rim the sqrt mapping of d has an unbounded slope: an f32 error of
        //    1e-7 rad in d moves the coordinate by up to ~0.03 texel), so by at most 1/16 of the
        //    footprint's spread, plus 1e-5 of f16/f32 rounding.
        let emulated = lut.sample(delta, alpha, n, Filter::Exact);
        let s = lut.spec;
        let (x, y, z) = s.texel_coords(delta, alpha, n);
        let cell = |c: f64, len: u32| (c.clamp(0.0, f64::from(len - 1)).floor() as u32).min(len - 2);
        let (j, i, k) = (cell(x, s.width), cell(y, s.height), cell(z, s.depth));
        let footprint: Vec<f32> =
            (0..8).map(|b| lut.texel(j + (b & 1), i + ((b >> 1) & 1), k + ((b >> 2) & 1))).collect();
        let spread = f64::from(
            footprint.iter().copied().fold(f32::MIN, f32::max) - footprint.iter().copied().fold(f32::MAX, f32::min),
        );
        worst_emulated = worst_emulated.max((g_gpu - emulated).abs());
        assert!(
            (g_gpu - emulated).abs() <= spread / 16.0 + 1e-5,
            "δ={delta} α={alpha} n={n}: GPU {g_gpu} vs emulation {emulated} (footprint spread {spread:.2e})"
        );
        // 3. The clipped-cap closed form in f32 against f64: 1e-4 (acos/atan2 in f32 near the
        //    branch boundaries, where sin β √(1 − y²) loses digits).
        let lc = lambert_cone(cos_beta.clamp(-1.0, 1.0).acos(), alpha);
        worst_lambert = worst_lambert.max((f64::from(o[1]) - lc).abs());
        assert!((f64::from(o[1]) - lc).abs() <= 1e-4, "β=acos({cos_beta}) α={alpha}: GPU {} vs {lc}", o[1]);
        // 4. Lagarde's factor in f32: 1e-4.
        let so =
            lagarde_specular_occlusion(f64::from(p[0].cos() * 0.5 + 0.5), f64::from(p[1].cos()), phong_roughness(n));
        worst_so = worst_so.max((f64::from(o[2]) - so).abs());
        assert!((f64::from(o[2]) - so).abs() <= 1e-4, "Lagarde at {p:?}: GPU {} vs {so}", o[2]);
    }
    log_uncaptured(&format!(
        "{} cone points on {}: max |GPU − exact| of g_c = {worst_exact:.3e} (table's measured max {table_max:.3e}); \
         max |GPU − CPU emulation| = {worst_emulated:.3e}; lambert_cone {worst_lambert:.2e}; Lagarde {worst_so:.2e}",
        points.len(),
        ctx.adapter_name()
    ));
}
