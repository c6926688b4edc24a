// cone_lut.wgsl — sampling the cone table of the phong-cone model (functions only, no bindings).
// Composed after eta_lut.wgsl (it reuses eta_lut_warp_n for the exponent axis).
//
// The texel stores g_c = (n+1)·S(δ, α, n), S = (1/2π) ∫_{C(B′,α)} max(R·V, 0)^n dω, δ = angle(V, B′)
// (ambient_core::cone). Axes, as ambient_core::cone_lut: x along d = δ − α ∈ [−π/2, π/2], y along
// α ∈ [0, π/2], z along n; texel centre j of W holds p = j / (W − 1), sampled at
// (p (W − 1) + 0.5) / W with a trilinear clamp-to-edge sampler. The struct is ConeLutParams in
// crates/ambient-render/src/lut_texture.rs (a test checks the layouts agree).

struct ConeLutParams {
    size: vec3<f32>,
    n_min: f32,
    n_max: f32,
    // 0 linear (p = ½ + d/π), 1 sqrt (p = ½ + ½ sign(d) √(|d|/(π/2))).
    delta_mapping: u32,
    // 0 linear (p = α/(π/2)), 1 sqrt (p = √(α/(π/2))).
    alpha_mapping: u32,
    // NMapping::shader_id, as the η table.
    n_mapping: u32,
};

fn cone_lut_d_param(d: f32, mapping: u32) -> f32 {
    let x = clamp(d / ETA_LUT_HALF_PI, -1.0, 1.0);
    if mapping == 1u {
        return 0.5 + 0.5 * sign(x) * sqrt(abs(x));
    }
    return 0.5 + 0.5 * x;
}

fn cone_lut_alpha_param(alpha: f32, mapping: u32) -> f32 {
    let x = clamp(alpha / ETA_LUT_HALF_PI, 0.0, 1.0);
    if mapping == 1u {
        return sqrt(x);
    }
    return x;
}

// The z texture coordinate of n (it depends on n alone: a renderer computes it once per frame,
// ConeLutSpec::texel_coords on the CPU).
fn cone_lut_w(n: f32, params: ConeLutParams) -> f32 {
    let a = eta_lut_warp_n(params.n_min, params.n_mapping);
    let b = eta_lut_warp_n(params.n_max, params.n_mapping);
    let w = eta_lut_warp_n(clamp(n, params.n_min, params.n_max), params.n_mapping);
    let p = clamp((w - a) / (b - a), 0.0, 1.0);
    return (p * (params.size.z - 1.0) + 0.5) / params.size.z;
}

// The (x, y) texture coordinates of (δ, α), radians.
fn cone_lut_uv(delta: f32, alpha: f32, params: ConeLutParams) -> vec2<f32> {
    let p = vec2<f32>(cone_lut_d_param(delta - alpha, params.delta_mapping), cone_lut_alpha_param(alpha, params.alpha_mapping));
    return (p * (params.size.xy - 1.0) + 0.5) / params.size.xy;
}

// g_c(δ, α, n) with n's z coordinate `w` given; δ and α in radians.
fn cone_lut_g_w(lut: texture_3d<f32>, lut_sampler: sampler, delta: f32, alpha: f32, w: f32, params: ConeLutParams) -> f32 {
    return textureSampleLevel(lut, lut_sampler, vec3<f32>(cone_lut_uv(delta, alpha, params), w), 0.0).r;
}

// g_c(δ, α, n) from the table's slice at one n (the renderer's ConeSlice: the layers around n
// mixed on the CPU, so a bilinear fetch here equals the trilinear one of cone_lut_g_w).
fn cone_lut_g_slice(slice: texture_2d<f32>, lut_sampler: sampler, delta: f32, alpha: f32, params: ConeLutParams) -> f32 {
    return textureSampleLevel(slice, lut_sampler, cone_lut_uv(delta, alpha, params), 0.0).r;
}
