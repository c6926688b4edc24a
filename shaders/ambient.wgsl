// ambient.wgsl — bindings and entry points of the scene renderer. Composed after the generated
// MODEL_* constants, eta_lut.wgsl, cone_lut.wgsl and models.wgsl. `Globals` mirrors
// crates/ambient-render/src/renderer.rs (a test checks the layouts agree).
//
// Every pipeline is specialised by the override constants below: the driver then compiles only the
// chosen model, and the varyings that model does not read are dropped between the stages.

// The model or debug view (a Model id).
override MODEL: u32 = MODEL_PHONG;
// Multiply the diffuse and ambient coefficients by the vertex colour × base colour.
override USE_COLOR: bool = false;
// true: linear radiance as is (an Rgba32Float target, the .exr); false: display (× exposure,
// clamped to [0, 1], the target's sRGB encoding does the rest). Debug views are shown as data: no
// exposure, and the stored display value is the value itself.
override LINEAR_OUTPUT: bool = false;
// The surface is alpha-tested (glTF MASK): texels under the cutoff are discarded.
override ALPHA_MASK: bool = false;
// The surface is blended (glTF BLEND): the output's alpha is the surface's.
override ALPHA_BLEND: bool = false;
// The mesh has vertex colours (COLOR_0 not all white): the albedo reads them.
override VERTEX_COLOR: bool = true;
// The surface has a base-colour texture (without, the pipeline has no sampling code).
override TEXTURED: bool = true;
// Where the texture coordinate travels to the fragment stage: 0 its own location; 1, 2, 3 the xy
// of the world, normal or bent-normal location, for a model that does not read that one — on
// llvmpipe every location a fragment shader reads costs per-triangle setup
// (docs/notebook/renderer.md#only-the-locations-a-model-reads).
override UV_SLOT: u32 = 0u;

// η of phong, phong-lagarde and the eta view from the horizon fit's per-vertex expansion (as
// phong-caps' g_h) instead of the table: set where the η table is the embedded one, which the fit
// matches within both their errors; a table of the user's own (--lut) is sampled as given.
override ETA_FROM_FIT: bool = true;

// The environment map has suns split off (docs/design.md §7): the models whose diffuse is the
// generalised Lambert's read their shadow maps, and the world position for it.
override SUNS: bool = false;

// An environment map lights the scene (docs/design.md §7): the diffuse models read its irradiance
// map (env_map) and its SH coefficients (Globals.env_sh) instead of i_a.
override ENV: bool = false;

// The tables' shapes (EtaLutSpec, ConeLutSpec), fixed for the renderer's life and set as pipeline
// constants: on llvmpipe every uniform a fragment reads is a load per fragment, with a bounds check
// (docs/notebook/renderer.md#fewer-loads-per-fragment), and constants also fold the mapping switches away.
override ETA_LUT_WIDTH: f32 = 2.0;
override ETA_LUT_HEIGHT: f32 = 2.0;
override ETA_LUT_N_MIN: f32 = 0.0;
override ETA_LUT_N_MAX: f32 = 1.0;
override ETA_LUT_THETA_MAPPING: u32 = 0u;
override ETA_LUT_N_MAPPING: u32 = 0u;
override CONE_LUT_WIDTH: f32 = 2.0;
override CONE_LUT_HEIGHT: f32 = 2.0;
override CONE_LUT_DEPTH: f32 = 2.0;
override CONE_LUT_N_MIN: f32 = 0.0;
override CONE_LUT_N_MAX: f32 = 1.0;
override CONE_LUT_DELTA_MAPPING: u32 = 0u;
override CONE_LUT_ALPHA_MAPPING: u32 = 0u;
override CONE_LUT_N_MAPPING: u32 = 0u;

fn lut_params() -> EtaLutParams {
    return EtaLutParams(vec2<f32>(ETA_LUT_WIDTH, ETA_LUT_HEIGHT), ETA_LUT_N_MIN, ETA_LUT_N_MAX, ETA_LUT_THETA_MAPPING, ETA_LUT_N_MAPPING, vec2<u32>(0u));
}

fn cone_params() -> ConeLutParams {
    return ConeLutParams(vec3<f32>(CONE_LUT_WIDTH, CONE_LUT_HEIGHT, CONE_LUT_DEPTH), CONE_LUT_N_MIN, CONE_LUT_N_MAX, CONE_LUT_DELTA_MAPPING, CONE_LUT_ALPHA_MAPPING, CONE_LUT_N_MAPPING);
}

struct Globals {
    view_proj: mat4x4<f32>,
    eye: vec3<f32>,
    exposure: f32,
    i_a: f32,
    k_a: f32,
    k_d: f32,
    k_s: f32,
    n: f32,
    // The η LUT's v coordinate of n (set by the renderer each frame).
    eta_v: f32,
    // How far a point looked up in a sun's shadow map moves along its normal (world units).
    sun_offset: f32,
    _pad2: u32,
    flat_color: vec4<f32>,
    // (n+1)η of the current n against N·V (ambient_core::caps::HorizonFit): the coefficients of
    // t⁰ … t¹¹ four to a vec4, then 1/X in horizon[3].x.
    horizon: array<vec4<f32>, 4>,
    // The environment turned by its rotation D, times its intensity: SH coefficients L_lm (rgb),
    // the mean radiance (rgb), then (cos D, sin D, intensity, the lobe map's level).
    env_sh: array<vec4<f32>, 25>,
    env_mean: vec4<f32>,
    env_params: vec4<f32>,
    // The suns split off the environment (crates/ambient-render/src/sun_shadow.rs), packed
    // first: world → each one's shadow map's clip space; the direction towards it (xyz) and its
    // angular radius (w); its power (rgb) and a shadow-map texel in texture coordinates (w; 0: no
    // sun from here on).
    sun_view_proj: array<mat4x4<f32>, 4>,
    sun_dir: array<vec4<f32>, 4>,
    sun_power: array<vec4<f32>, 4>,
};

@group(0) @binding(0) var<uniform> globals: Globals;
@group(0) @binding(2) var lut: texture_2d<f32>;
@group(0) @binding(3) var lut_sampler: sampler;
// The cone LUT at this frame's exponent (the renderer's ConeSlice).
@group(0) @binding(5) var cone_slice: texture_2d<f32>;
// The environment's irradiance map, unrotated, as a cube map.
@group(0) @binding(6) var env_map: texture_cube<f32>;
@group(0) @binding(7) var env_sampler: sampler;
// The environment prefiltered with the Phong lobe of this frame's exponent, unrotated, as a cube
// map: the level env_params.w holds it (crates/ambient-render/src/environment.rs).
@group(0) @binding(8) var env_lobe: texture_cube<f32>;
// The suns' shadow maps, a layer each: depth seen from the sun, orthographic (a 1×1 stand-in
// without a sun).
@group(0) @binding(9) var sun_shadow: texture_depth_2d_array;
@group(0) @binding(10) var sun_compare: sampler_comparison;

// One material (crates/ambient-render/src/surfaces.rs mirrors it): the base-colour factor, the
// texture's transform rows (a b c | which TEXCOORD) and (d e f | alpha cutoff). Whether it has a
// texture and how it uses alpha are pipeline constants (TEXTURED, ALPHA_MASK, ALPHA_BLEND).
struct SurfaceParams {
    // baseColorFactor (linear RGBA).
    factor: vec4<f32>,
    row0: vec4<f32>,
    row1: vec4<f32>,
};

@group(1) @binding(0) var<uniform> surface: SurfaceParams;
@group(1) @binding(1) var base_color_texture: texture_2d<f32>;
@group(1) @binding(2) var base_color_sampler: sampler;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
    @location(3) bent: vec3<f32>,
    // (V_u, V_c, cos α, s): s the two-cap model's mix
    @location(4) visibility: vec4<f32>,
    // (TEXCOORD_0, TEXCOORD_1)
    @location(5) uv: vec4<f32>,
    // The two-cap model's caps: (axis, cos aperture) each.
    @location(6) cap1: vec4<f32>,
    @location(7) cap2: vec4<f32>,
    // The blocked light's 25 SH coefficients B_lm (bands 0–4), four to a location, the last alone.
    @location(8) sh0: vec4<f32>,
    @location(9) sh1: vec4<f32>,
    @location(10) sh2: vec4<f32>,
    @location(11) sh3: vec4<f32>,
    @location(12) sh4: vec4<f32>,
    @location(13) sh5: vec4<f32>,
    @location(14) sh24: f32,
};

// The environment's irradiance at the unit normal `n`: the unrotated irradiance map read at n
// turned back by the rotation D (−D about +Y), times the intensity.
fn env_irradiance(n: vec3<f32>) -> vec3<f32> {
    return textureSampleLevel(env_map, env_sampler, env_turned_back(n), 0.0).rgb * globals.env_params.z;
}

// World direction `d` turned back by the rotation D (−D about +Y): where the unrotated maps are read.
fn env_turned_back(d: vec3<f32>) -> vec3<f32> {
    let c = globals.env_params.x;
    let s = globals.env_params.y;
    return vec3<f32>(c * d.x - s * d.z, d.y, s * d.x + c * d.z);
}

// The share of sun `k` the point `p` (normal `n`, facing it at `cosine` > 0) sees, 1 lit, 0 in
// shadow: one bilinear comparison of its shadow map, the 2 × 2 texels around the point (a
// penumbra a texel wide: a real sun's, tan 0.27° of the distance, is narrower than a texel within
// 200 texels of its occluder), against the receiver's own plane (its slope towards the sun,
// tan θ), so that a slanted lit surface does not shadow itself. Four such taps half a texel apart
// scored the same against Cycles (docs/design.md §7) and cost more.
fn sun_lit(k: u32, p: vec3<f32>, n: vec3<f32>, cosine: f32) -> f32 {
    let t = globals.sun_power[k].w;
    let c = globals.sun_view_proj[k] * vec4<f32>(p + n * globals.sun_offset, 1.0);
    let uv = vec2<f32>(0.5 + 0.5 * c.x, 0.5 - 0.5 * c.y);
    let facing = clamp(cosine, 0.05, 1.0);
    let bias = 0.71 * t * sqrt(1.0 - facing * facing) / facing;
    return textureSampleCompareLevel(sun_shadow, sun_compare, uv, k, c.z - bias);
}

// What the suns split off the map add at `p` (normal `n`, mirror direction `r`): the irradiance
// their shadow maps say is blocked, Σ (1 − seen) Φ max(N·s, 0) (docs/design.md §7), and their
// specular over 2π, Σ seen? · ∫_sun L (R·ω)^n dω / 2π, shadowed where `shadow_specular`. A sun is
// a disc of radius β: the lobe, near its axis exp(−nθ²/2), convolved with the disc (a Gaussian of
// variance β²/4 a side) is (R·s)^(n/k) / k with k = 1 + nβ²/4 (§8). Nothing below a point's
// horizon, nothing looked up there; `lookups` false: no shadow at all (phong-lagarde).
struct SunLight {
    blocked: vec3<f32>,
    specular: vec3<f32>,
};

fn suns(p: vec3<f32>, n: vec3<f32>, r: vec3<f32>, lookups: bool, shadow_specular: bool) -> SunLight {
    var out = SunLight(vec3<f32>(0.0), vec3<f32>(0.0));
    for (var k = 0u; k < 4u; k++) {
        let power = globals.sun_power[k];
        if power.w == 0.0 {
            break;
        }
        let s = globals.sun_dir[k];
        let cosine = dot(n, s.xyz);
        if cosine <= 0.0 {
            continue;
        }
        var seen = 1.0;
        if lookups {
            seen = sun_lit(k, p, n, cosine);
        }
        out.blocked += (1.0 - seen) * cosine * power.rgb;
        let spread = 1.0 + globals.n * s.w * s.w * 0.25;
        let specular = power.rgb * pow(max(dot(r, s.xyz), 0.0), globals.n / spread) / (spread * 2.0 * PI);
        out.specular += select(specular, specular * seen, shadow_specular);
    }
    return out;
}

// The environment's lobe-weighted mean radiance around the mirror direction `r`, P_n(r)
// (ambient_core::lobe_map): the prefiltered map read at r turned back by the rotation, times the
// intensity.
fn env_lobe_radiance(r: vec3<f32>) -> vec3<f32> {
    return textureSampleLevel(env_lobe, env_sampler, env_turned_back(r), globals.env_params.w).rgb * globals.env_params.z;
}

// The mean, in units of σ, of a unit normal distribution cut to [a, b] (b ≥ a), by
// (φ(a) − φ(b))/(Φ(b) − Φ(a)), Φ by the logistic 1/(1 + exp(−1.702 x)) (within 0.01).
fn truncated_mean(a: f32, b: f32) -> f32 {
    let pa = 0.3989423 * exp(-0.5 * a * a);
    let pb = select(0.3989423 * exp(-0.5 * b * b), 0.0, b > 30.0);
    let mass = 1.0 / (1.0 + exp(-1.702 * b)) - 1.0 / (1.0 + exp(-1.702 * a));
    return (pa - pb) / max(mass, 1e-4);
}

// `r` turned by the angle `t` towards the unit direction `to`, in their plane.
fn turn_towards(r: vec3<f32>, to: vec3<f32>, t: f32) -> vec3<f32> {
    let along = to - r * dot(r, to);
    let len = length(along);
    if len < 1e-6 {
        return r;
    }
    return r * cos(t) + (along / len) * sin(t);
}

// How far the lobe map's reading direction is raised from the mirror direction R towards the
// normal, for a view at `n_dot_v` (docs/design.md §8): the lobe clipped by the horizon is centred
// higher than R. The lobe max(R·ω, 0)^n ≈ exp(−n γ²/2) spreads its elevation like a normal
// distribution of deviation σ = 1/√(n+1) about R's elevation e (= the view's); clipped at 0 its
// mean is e′ = e + σ φ(e/σ)/Φ(e/σ) (the inverse Mills ratio). Returned as k, R′ = normalize(R + kN):
// R + kN has elevation e′ where k = sin(e′ − e)/cos e′. Per vertex (it depends on N·V and n only),
// interpolated: the fragment pays a multiply-add and a normalisation.
fn lobe_raise_at(n_dot_v: f32, n: f32) -> f32 {
    let e = asin(clamp(n_dot_v, 0.0, 1.0));
    let sigma = inverseSqrt(n + 1.0);
    let raised = min(e + sigma * truncated_mean(-e / sigma, 1e9), 0.5 * PI);
    return sin(raised - e) / max(cos(raised), 0.05);
}

// How far the lobe map's reading direction for the part of the lobe inside a cap is turned from
// the mirror direction R towards the cap's own axis A (docs/design.md §8): by the mean of the
// lobe's spread along the arc from R to A cut to the cap's extent on it, [δ − α, δ + α], with
// δ = ∠(R, A) = ∠(V, M), M the axis mirrored about N and α the aperture. It depends on V, M and
// α only, all smooth over a triangle: computed per vertex (`cap2_turn`) and interpolated.
fn cap_turn_at(view: vec3<f32>, m: vec3<f32>, alpha: f32) -> f32 {
    let delta = acos(clamp(dot(view, unit_or_zero(m)), -1.0, 1.0));
    let sigma = inverseSqrt(globals.n + 1.0);
    return sigma * truncated_mean((delta - alpha) / sigma, (delta + alpha) / sigma);
}

// Where the lobe map is read for the part of the lobe inside a cap mirrored about `normal` in
// vs_main (`cap`: the interpolated mirrored axis M, not unit): `r` turned by `turn`
// (`cap_turn_at`) towards the cap's own axis A = 2N(N·M) − M.
fn cap_lobe_direction(r: vec3<f32>, normal: vec3<f32>, cap: vec4<f32>, turn: f32) -> vec3<f32> {
    return turn_towards(r, reflect(-unit_or_zero(cap.xyz), normal), turn);
}

// `m` over its length, or zero where it has none (an interpolated axis, or a missing cap).
fn unit_or_zero(m: vec3<f32>) -> vec3<f32> {
    return m * inverseSqrt(max(dot(m, m), 1e-12));
}

// phong-caps' specular under the environment, in S's units: each part of the two-cap model
// (`two_caps`) times the lobe map where that part of the lobe lies — cap 2's (an unblocked second
// cap added, or the occluder's cap taken away) at its own direction, cap 1's and the horizon's at
// the raised mirror direction (cap 1 holds most of the lobe; turning towards its axis measured
// worse, docs/design.md §8) — scaled by the clamp `two_caps` applies to the shares' sum.
fn two_caps_light(f: VertexOut, s: Surface, view: vec3<f32>, normal: vec3<f32>, r: vec3<f32>) -> vec3<f32> {
    let mix_s = clamp(caps_mix(f), 0.0, 2.0);
    let w1 = min(mix_s, 1.0);
    let g1 = mirrored_cap_g(view, cap1(f));
    let g2 = mirrored_cap_g(view, cap2(f));
    let gh = horizon_eta(f, s.n_dot_v);
    let total = w1 * g1 + (mix_s - 1.0) * g2 + (1.0 - w1) * gh;
    if total <= 1e-6 {
        return vec3<f32>(0.0);
    }
    // Cap 1's part and the horizon's are read at the same raised direction: one fetch.
    let ph = env_lobe_radiance(normalize(r + lobe_raise(f) * normal));
    let p2 = env_lobe_radiance(cap_lobe_direction(r, normal, cap2(f), cap2_turn(f)));
    let light = max((w1 * g1 + (1.0 - w1) * gh) * ph + (mix_s - 1.0) * g2 * p2, vec3<f32>(0.0));
    return light * (min(total, gh) / total) / (globals.n + 1.0);
}

// The irradiance the vertex's blocked directions would have received: π Σ B_lm L_lm.
fn env_blocked_irradiance(v: VertexIn) -> vec3<f32> {
    let b = array<vec4<f32>, 6>(v.sh0, v.sh1, v.sh2, v.sh3, v.sh4, v.sh5);
    var e = v.sh24 * globals.env_sh[24].xyz;
    for (var k = 0; k < 6; k++) {
        e += b[k].x * globals.env_sh[4 * k].xyz + b[k].y * globals.env_sh[4 * k + 1].xyz
            + b[k].z * globals.env_sh[4 * k + 2].xyz + b[k].w * globals.env_sh[4 * k + 3].xyz;
    }
    return PI * e;
}

// `VertexOut` and the accessors of its values by name (`v_c(f)`, `put_v_c(&out, x)`) are generated
// from crates/ambient-render/src/varyings.rs (VARYINGS), the one description of which value
// travels in which location for which model: several values share a location across models (on
// llvmpipe the cost over the flat shader is mostly per-triangle setup, which grows with the
// locations a fragment shader reads: docs/notebook/renderer.md#packing), never within one.

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip = globals.view_proj * vec4<f32>(v.position, 1.0);
    // What every model writes first; a model's own values below replace what shares their place.
    put_world(&out, v.position);
    put_normal(&out, v.normal);
    put_vertex_color(&out, v.color);
    put_v_u(&out, v.visibility.x);
    put_v_c(&out, v.visibility.y);
    put_bent(&out, v.bent);
    put_cos_alpha(&out, v.visibility.z);
    put_caps_mix(&out, v.visibility.w);
    if MODEL == MODEL_PHONG_CAPS {
        // The caps' axes are mirrored about the vertex normal here, not per fragment, and their
        // apertures turned into angles: a mirror image is linear in the axis, and the interpolated
        // images differ from the images of the interpolated axes only where the normal turns within
        // a triangle (second order); on a convex surface (axis = normal) both are the normal itself.
        put_cap1(&out, vec4<f32>(reflect(-v.cap1.xyz, v.normal), acos(clamp(v.cap1.w, 0.0, 1.0))));
        let cap2 = vec4<f32>(reflect(-v.cap2.xyz, v.normal), acos(clamp(v.cap2.w, 0.0, 1.0)));
        put_cap2(&out, cap2);
        if ENV {
            put_cap2_turn(&out, cap_turn_at(normalize(globals.eye - v.position), cap2.xyz, cap2.w));
        }
    }
    if MODEL == MODEL_PHONG_CONE {
        // phong-cone's cone mirrored here as phong-caps' caps are, so that its fragments read two
        // locations, as the lit baseline's do
        // (docs/notebook/renderer.md#only-the-locations-a-model-reads).
        put_cone(&out, vec4<f32>(reflect(-v.bent, v.normal), acos(clamp(v.visibility.z, 0.0, 1.0))));
    }
    if MODEL == MODEL_PHONG_LAGARDE {
        // Lagarde's factor (N·V + V_c)^k − 1 + V_c at the vertex's own N·V: its fragments then
        // compute no power, and the images' error against the ground truth is unchanged
        // (docs/notebook/renderer.md#lagardes-factor-per-vertex). The factor is a heuristic of N·V
        // and V_c, both smooth over a triangle, with an exponent k = 2^(−16r−1) ≤ ½ that flattens
        // its dependence on N·V.
        put_lagarde(&out, lagarde_specular_occlusion(dot(normalize(v.normal), normalize(globals.eye - v.position)), v.visibility.y, phong_roughness(globals.n)));
    }
    if MODEL == MODEL_LAMBERT_CONE {
        // lambert-cone's illuminance E depends only on the vertex's own normal and cone: evaluated
        // here, so that its fragments read one value, as lambert's do, instead of an acos, an atan2
        // and two square roots (docs/notebook/renderer.md#lambert-cone-per-vertex). E of the
        // interpolated inputs and the interpolated E differ at second order where the normal or the
        // cone turns within a triangle. The bake's bent normal is a unit vector (the normal where
        // no ray is unblocked).
        put_cone_e(&out, lambert_cone(dot(normalize(v.normal), normalize(v.bent)), v.visibility.z));
    }
    if ENV && (MODEL == MODEL_LAMBERT || MODEL == MODEL_PHONG || MODEL == MODEL_PHONG_CONE || MODEL == MODEL_PHONG_CAPS) {
        // Linear in B_lm, so the sum per vertex interpolates exactly as the coefficients would.
        put_env_blocked(&out, env_blocked_irradiance(v));
    }
    if ENV && (MODEL == MODEL_PHONG || MODEL == MODEL_PHONG_LAGARDE || MODEL == MODEL_PHONG_CONE || MODEL == MODEL_PHONG_CAPS) {
        put_lobe_raise(&out, lobe_raise_at(dot(normalize(v.normal), normalize(globals.eye - v.position)), globals.n));
    }
    if ENV && MODEL == MODEL_LAMBERT_CONE {
        // The cone's share of the cosine integral times the irradiance around its axis (§7).
        let b = normalize(v.bent);
        put_env_cone(&out, env_irradiance(b) * lambert_cone(dot(normalize(v.normal), b), v.visibility.z));
    }
    if MODEL == MODEL_PHONG_CAPS || (ETA_FROM_FIT && (MODEL == MODEL_PHONG || MODEL == MODEL_PHONG_LAGARDE || MODEL == MODEL_ETA)) {
        // (n+1)η per vertex, interpolated as an expansion and evaluated per fragment at the
        // fragment's own N·V (horizon_eta): read per fragment, the fit's 13 coefficients are
        // uniform loads, each with a bounds check on llvmpipe
        // (docs/notebook/renderer.md#the-horizon-term-per-vertex).
        let inv_x = globals.horizon[3].x;
        put_horizon(&out, vec4<f32>(horizon_expansion(horizon_t(dot(v.normal, normalize(globals.eye - v.position)), inv_x)), inv_x));
    }
    // Last: the texture coordinate takes the xy of a location the model does not read (UV_SLOT).
    let coords = select(v.uv.xy, v.uv.zw, surface.row0.w > 0.5);
    put_uv(&out, vec2<f32>(dot(surface.row0.xyz, vec3<f32>(coords, 1.0)), dot(surface.row1.xyz, vec3<f32>(coords, 1.0))));
    return out;
}

// The inverse of the sRGB transfer function (IEC 61966-2-1).
fn srgb_to_linear(c: vec3<f32>) -> vec3<f32> {
    return select(pow((c + 0.055) / 1.055, vec3<f32>(2.4)), c / 12.92, c <= vec3<f32>(0.04045));
}

fn finish(value: vec3<f32>, debug: bool, alpha: f32) -> vec4<f32> {
    if LINEAR_OUTPUT {
        return vec4<f32>(value, alpha);
    }
    if debug {
        // A debug value is data, not radiance: the display target's sRGB encoding is undone so the
        // stored 8-bit value is the value itself (a v-c pixel of 128 means V_c = 0.5).
        return vec4<f32>(srgb_to_linear(clamp(value, vec3<f32>(0.0), vec3<f32>(1.0))), alpha);
    }
    return vec4<f32>(clamp(value * globals.exposure, vec3<f32>(0.0), vec3<f32>(1.0)), alpha);
}

// The surface's linear RGBA albedo: base-colour factor × vertex colour × texture.
fn base_color(f: VertexOut) -> vec4<f32> {
    var c = surface.factor;
    if VERTEX_COLOR {
        c = c * vertex_color(f);
    }
    if TEXTURED {
        c = c * textureSample(base_color_texture, base_color_sampler, uv(f));
    }
    return c;
}

// The fragment stage of every model and debug view. Its entry point, fs_main, is generated per
// pipeline (crates/ambient-render/src/varyings.rs): it declares only the locations this pipeline's
// model reads and hands the others on as zeros. lavapipe interpolates every location a fragment
// shader mentions, even in code the pipeline constants make dead, and that per-triangle setup was
// most of what the models cost over the lit baseline
// (docs/notebook/renderer.md#only-the-locations-a-model-reads).
fn shade_fragment(f: VertexOut) -> vec4<f32> {
    let normal = normalize(normal(f));
    let view = normalize(globals.eye - world(f));
    var s: Surface;
    s.n_dot_v = dot(normal, view);
    s.v_u = v_u(f);
    s.v_c = v_c(f);
    s.cos_alpha = cos_alpha(f);
    s.bent = normalize(bent(f));
    var base = vec4<f32>(1.0);
    if USE_COLOR || ALPHA_MASK || ALPHA_BLEND || MODEL == MODEL_ALBEDO {
        base = base_color(f);
    }
    if ALPHA_MASK && base.a < surface.row1.w {
        discard;
    }
    s.albedo = select(vec3<f32>(1.0), base.rgb, USE_COLOR || MODEL == MODEL_ALBEDO);
    let m = Material(globals.i_a, globals.k_a, globals.k_d, globals.k_s, globals.n);
    var eta = 0.0;
    if MODEL == MODEL_PHONG || MODEL == MODEL_ETA || MODEL == MODEL_PHONG_LAGARDE {
        if ETA_FROM_FIT {
            eta = max(horizon_eta(f, s.n_dot_v), 0.0) / (globals.n + 1.0);
        } else {
            eta = eta_lut_eta_v(lut, lut_sampler, view_angle(s.n_dot_v), globals.eta_v, globals.n, lut_params());
        }
    }
    // The model's occlusion term, what `shade` takes beside η: the unblocked lobe's S for the cone
    // models, lambert-cone's illuminance E, Lagarde's factor.
    var occlusion = 0.0;
    if MODEL == MODEL_PHONG_CONE {
        // The unblocked cone mirrored about N (in vs_main): axis B′ = 2N(N·B) − B, interpolated,
        // so cos δ = V·B′/|B′|; the aperture arrives as an angle.
        occlusion = mirrored_cap_g(view, cone(f)) / (globals.n + 1.0);
    }
    if MODEL == MODEL_PHONG_CAPS {
        occlusion = two_caps(f, s, view);
    }
    if MODEL == MODEL_LAMBERT_CONE {
        occlusion = cone_e(f);
    }
    if MODEL == MODEL_PHONG_LAGARDE {
        occlusion = lagarde(f);
    }
    if MODEL == MODEL_CAPS_MIX {
        s.v_u = caps_mix(f);
    }
    if ENV && MODEL == MODEL_LAMBERT {
        var blocked = env_blocked(f);
        if SUNS {
            blocked += suns(world(f), normal, normal, true, false).blocked;
        }
        let e = max(env_irradiance(normal) - blocked, vec3<f32>(0.0));
        return finish(s.albedo * m.k_d * e, false, select(1.0, base.a, ALPHA_BLEND));
    }
    if ENV && (MODEL == MODEL_PHONG || MODEL == MODEL_PHONG_LAGARDE || MODEL == MODEL_PHONG_CONE || MODEL == MODEL_PHONG_CAPS) {
        // The specular under the environment (docs/design.md §8): k_s (2π/(n+1)) P_n(R) times the
        // unblocked share of the lobe the model computes under the uniform sky, (n+1) times η,
        // η × Lagarde's factor, or S; the diffuse the generalised Lambert's (phong-lagarde: the
        // industry's, the unoccluded irradiance times V_c).
        var share = eta;
        if MODEL == MODEL_PHONG_LAGARDE {
            share = eta * occlusion;
        }
        if MODEL == MODEL_PHONG_CONE || MODEL == MODEL_PHONG_CAPS {
            share = occlusion;
        }
        // R_V = 2N(N·V) − V, with V laid onto the tangent plane where the interpolated normal faces
        // away from the eye (the ground truth's mirrored_view).
        var v = view;
        if s.n_dot_v < 0.0 {
            v = normalize(view - normal * s.n_dot_v);
        }
        let r = reflect(-v, normal);
        var light = share * env_lobe_radiance(normalize(r + lobe_raise(f) * normal));
        if MODEL == MODEL_PHONG_CAPS {
            light = two_caps_light(f, s, v, normal, r);
        }
        // The suns split off the map (the lobe map holds the rest): unoccluded for phong, under
        // Lagarde's factor for phong-lagarde (whose diffuse, lambert-ao's, has no shadow), shadowed
        // per pixel for the occluded models; one shadow lookup for a sun's diffuse and specular.
        let occluded = MODEL == MODEL_PHONG_CONE || MODEL == MODEL_PHONG_CAPS;
        var sun = SunLight(vec3<f32>(0.0), vec3<f32>(0.0));
        if SUNS {
            sun = suns(world(f), normal, r, MODEL != MODEL_PHONG_LAGARDE, occluded);
        }
        light += select(sun.specular, sun.specular * occlusion, MODEL == MODEL_PHONG_LAGARDE);
        let specular = m.k_s * 2.0 * PI * light;
        var diffuse = max(env_irradiance(normal) - env_blocked(f) - sun.blocked, vec3<f32>(0.0));
        if MODEL == MODEL_PHONG_LAGARDE {
            diffuse = env_irradiance(normal) * s.v_c;
        }
        return finish(s.albedo * m.k_d * diffuse + specular, false, select(1.0, base.a, ALPHA_BLEND));
    }
    if ENV && MODEL == MODEL_LAMBERT_AO {
        return finish(s.albedo * m.k_d * env_irradiance(normal) * s.v_c, false, select(1.0, base.a, ALPHA_BLEND));
    }
    if ENV && MODEL == MODEL_LAMBERT_CONE {
        return finish(s.albedo * m.k_d * env_cone(f), false, select(1.0, base.a, ALPHA_BLEND));
    }
    if ENV && MODEL == MODEL_TRADITIONAL {
        let e = 2.0 * PI * globals.env_mean.rgb * s.v_u;
        return finish(s.albedo * m.k_a * e, false, select(1.0, base.a, ALPHA_BLEND));
    }
    return finish(shade(MODEL, s, m, eta, occlusion), MODEL >= MODEL_V_U, select(1.0, base.a, ALPHA_BLEND));
}

// The horizon fit's variable t = 2q − 1 = 1 − 2√(1 − N·V/X) (ambient_core::caps::HorizonFit::t).
fn horizon_t(n_dot_v: f32, inv_x: f32) -> f32 {
    return 1.0 - 2.0 * sqrt(max(1.0 - clamp(n_dot_v, 0.0, 1.0) * inv_x, 0.0));
}

// The horizon fit's polynomial g_h(t) = Σ c_k t^k expanded about t₀ to second order and written in
// powers of t: (a₀, a₁, a₂) with g_h(t) ≈ a₀ + a₁ t + a₂ t², by Horner's rule with derivatives
// (ambient_core::caps::HorizonFit::expansion, same arithmetic).
fn horizon_expansion(t0: f32) -> vec3<f32> {
    var p = 0.0;
    var d = 0.0;
    var dd = 0.0;
    for (var k = 11; k >= 0; k--) {
        dd = dd * t0 + d;
        d = d * t0 + p;
        p = p * t0 + globals.horizon[k / 4][k % 4];
    }
    // p = g(t₀), d = g'(t₀), dd = g''(t₀)/2.
    return vec3<f32>(p - d * t0 + dd * t0 * t0, d - 2.0 * dd * t0, dd);
}

// (n+1)η at the fragment's N·V from the vertex's expansion of the horizon fit (vs_main).
fn horizon_eta(f: VertexOut, n_dot_v: f32) -> f32 {
    let h = horizon(f);
    let t = horizon_t(n_dot_v, h.w);
    return (h.z * t + h.y) * t + h.x;
}

// (n+1)·S of the Phong lobe around V over a cap mirrored about N in vs_main: `cap` is the
// interpolated mirrored axis M (not unit) and the aperture as an angle; cos δ = V·M/|M|.
fn mirrored_cap_g(view: vec3<f32>, cap: vec4<f32>) -> f32 {
    let delta = acos(clamp(dot(view, cap.xyz) * inverseSqrt(dot(cap.xyz, cap.xyz)), -1.0, 1.0));
    return cone_lut_g_slice(cone_slice, lut_sampler, delta, cap.w, cone_params());
}

// The two-cap specular term S (ambient_core::caps): with the weights of the mix s,
// clamp(w₁ g₁ + w₂ g₂ + w_h (n+1)η, 0, (n+1)η) / (n + 1), g_k the lobe over cap k mirrored about N.
// The apertures arrive as angles, (n+1)η as each vertex's expansion of the horizon fit (vs_main).
fn two_caps(f: VertexOut, s: Surface, view: vec3<f32>) -> f32 {
    let mix_s = clamp(caps_mix(f), 0.0, 2.0);
    let w1 = min(mix_s, 1.0);
    let g1 = mirrored_cap_g(view, cap1(f));
    let g2 = mirrored_cap_g(view, cap2(f));
    let gh = horizon_eta(f, s.n_dot_v);
    return clamp(w1 * g1 + (mix_s - 1.0) * g2 + (1.0 - w1) * gh, 0.0, gh) / (globals.n + 1.0);
}

// The benchmark's honest baseline: what a lit renderer pays for anyway — the interpolated world
// position and normal, normalised per pixel, N·V — and a constant ambient term k_a · 2π i_a.
@fragment
fn fs_lit(f: VertexOut) -> @location(0) vec4<f32> {
    let normal = normalize(normal(f));
    let view = normalize(globals.eye - world(f));
    let n_dot_v = clamp(dot(normal, view), 0.0, 1.0);
    let ambient = globals.k_a * 2.0 * PI * globals.i_a;
    return finish(vec3<f32>(ambient * (0.5 + 0.5 * n_dot_v)), false, 1.0);
}

// The benchmark's baseline: the same vertex stage and attributes, one flat colour.
@fragment
fn fs_flat(f: VertexOut) -> @location(0) vec4<f32> {
    return globals.flat_color;
}

// The sun's shadow map (crates/ambient-render/src/sun_shadow.rs): the scene's depth seen from the
// sun; an alpha-tested surface's cut-away texels discarded, as the ground truth's rays pass them.
// The sun whose shadow map the pass draws (its layer).
override SHADOW_LAYER: u32 = 0u;

struct ShadowOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
};

@vertex
fn vs_shadow(v: VertexIn) -> ShadowOut {
    var out: ShadowOut;
    out.clip = globals.sun_view_proj[SHADOW_LAYER] * vec4<f32>(v.position, 1.0);
    let coords = select(v.uv.xy, v.uv.zw, surface.row0.w > 0.5);
    out.uv = vec2<f32>(dot(surface.row0.xyz, vec3<f32>(coords, 1.0)), dot(surface.row1.xyz, vec3<f32>(coords, 1.0)));
    return out;
}

@fragment
fn fs_shadow(o: ShadowOut) {
    var alpha = surface.factor.a;
    if TEXTURED {
        alpha = alpha * textureSample(base_color_texture, base_color_sampler, o.uv).a;
    }
    if alpha < surface.row1.w {
        discard;
    }
}
