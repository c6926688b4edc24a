// eta_lut.wgsl — sampling the η lookup table (functions only, no bindings).
//
// The texel stores g = (n+1)·η(θ, n) (paper eq. (16), extended to real n). The mapping mirrors
// ambient_core::lut exactly: texel centre j of W holds p = j / (W − 1), so
//   u = (p_θ (W − 1) + 0.5) / W,  v = (p_n (H − 1) + 0.5) / H,  η = textureSampleLevel(...) / (n + 1).
// Mapping ids are ThetaMapping::shader_id / NMapping::shader_id; the struct is EtaLutParams in
// crates/ambient-render/src/lut_texture.rs (a test checks that the layouts agree).

struct EtaLutParams {
    // Texels along θ and n.
    size: vec2<f32>,
    n_min: f32,
    n_max: f32,
    // 0 linear, 1 grazing (p = 1 − √(1 − θ/90°)), 2 one-minus-cos.
    theta_mapping: u32,
    // 0 linear, 1 log (p ∝ ln(1 + n)), 2 sqrt (p ∝ √(1 + n)).
    n_mapping: u32,
    _pad: vec2<u32>,
};

const ETA_LUT_HALF_PI: f32 = 1.5707963267948966;

// p_θ of θ (radians).
fn eta_lut_theta_param(theta: f32, mapping: u32) -> f32 {
    let x = clamp(theta / ETA_LUT_HALF_PI, 0.0, 1.0);
    switch mapping {
        case 1u: { return 1.0 - sqrt(1.0 - x); }
        case 2u: { return 1.0 - cos(clamp(theta, 0.0, ETA_LUT_HALF_PI)); }
        default: { return x; }
    }
}

fn eta_lut_warp_n(n: f32, mapping: u32) -> f32 {
    switch mapping {
        case 1u: { return log(1.0 + n); }
        case 2u: { return sqrt(1.0 + n); }
        default: { return n; }
    }
}

// p_n of n for the table's exponent range.
fn eta_lut_n_param(n: f32, params: EtaLutParams) -> f32 {
    let a = eta_lut_warp_n(params.n_min, params.n_mapping);
    let b = eta_lut_warp_n(params.n_max, params.n_mapping);
    let w = eta_lut_warp_n(clamp(n, params.n_min, params.n_max), params.n_mapping);
    return clamp((w - a) / (b - a), 0.0, 1.0);
}

// Texture coordinates of (θ, n): texel centres at the domain's edges.
fn eta_lut_uv(theta: f32, n: f32, params: EtaLutParams) -> vec2<f32> {
    let p = vec2<f32>(eta_lut_theta_param(theta, params.theta_mapping), eta_lut_n_param(n, params));
    return (p * (params.size - 1.0) + 0.5) / params.size;
}

// η(θ, n) from the table: θ = acos(N·V) in radians, n the real Phong exponent.
fn eta_lut_eta(lut: texture_2d<f32>, lut_sampler: sampler, theta: f32, n: f32, params: EtaLutParams) -> f32 {
    let g = textureSampleLevel(lut, lut_sampler, eta_lut_uv(theta, n, params), 0.0).r;
    return g / (n + 1.0);
}

// η(θ, n) with the table's v coordinate given: v depends on n alone, so a renderer computes it once
// per frame (EtaLutSpec::texel_coords on the CPU) instead of three logarithms per pixel.
fn eta_lut_eta_v(lut: texture_2d<f32>, lut_sampler: sampler, theta: f32, v: f32, n: f32, params: EtaLutParams) -> f32 {
    let u = (eta_lut_theta_param(theta, params.theta_mapping) * (params.size.x - 1.0) + 0.5) / params.size.x;
    return textureSampleLevel(lut, lut_sampler, vec2<f32>(u, v), 0.0).r / (n + 1.0);
}
