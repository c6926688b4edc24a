// models.wgsl — the ambient reflection models of docs/design.md §2 as pure functions (no bindings).
//
// The MODEL_* constants are generated from ambient_core::models::Model and prepended to this file;
// the η and cone lookups come from eta_lut.wgsl and cone_lut.wgsl. Radiance is towards the eye,
// ambient light only. The cone models (ids 3–5, beyond the paper) mirror ambient_core::cone.

const PI: f32 = 3.14159265358979;

// What one fragment knows: the interpolated bake and geometry, the material and light.
struct Surface {
    n_dot_v: f32,
    v_u: f32,
    v_c: f32,
    cos_alpha: f32,
    bent: vec3<f32>,
    albedo: vec3<f32>,
};

struct Material {
    i_a: f32,
    k_a: f32,
    k_d: f32,
    k_s: f32,
    n: f32,
};

// Traditional ambient term with ambient occlusion: k_a · 2π i_a · V_u (eqs. (1), (2)).
fn model_traditional(s: Surface, m: Material) -> vec3<f32> {
    return s.albedo * (m.k_a * 2.0 * PI * m.i_a * s.v_u);
}

// Generalised Lambert: k_d · π i_a · V_c (eq. (5); eq. (6)'s 2π is an erratum, the cosine integral is π).
fn model_lambert(s: Surface, m: Material) -> vec3<f32> {
    return s.albedo * (m.k_d * PI * m.i_a * s.v_c);
}

// Generalised Phong: the Lambert term plus k_s · 2π i_a · η(θ, n) (eqs. (9), (16)), η from the LUT.
fn model_phong(s: Surface, m: Material, eta: f32) -> vec3<f32> {
    return model_lambert(s, m) + vec3<f32>(m.k_s * 2.0 * PI * m.i_a * eta);
}

// (1/π) ∫ over the cap C(B, α) clipped to the hemisphere of N of (N·L) dω: the illuminance of a
// horizon-clipped spherical cap (Snyder 1996; Lagarde & de Rousiers 2014), ambient_core::cone::lambert_cone.
fn lambert_cone(cos_beta: f32, cos_alpha: f32) -> f32 {
    let cb = clamp(cos_beta, -1.0, 1.0);
    let sb = sqrt(max(1.0 - cb * cb, 0.0));
    let ca = clamp(cos_alpha, 0.0, 1.0);
    let sa = sqrt(max(1.0 - ca * ca, 0.0));
    if cb >= sa {
        return sa * sa * cb;
    }
    if -cb >= sa {
        return 0.0;
    }
    // Here |cos β| < sin α, so sin β > 0 and sin α > 0.
    let x = ca / sa;
    let y = clamp(-x * cb / sb, -1.0, 1.0);
    let z = sb * sqrt(max(1.0 - y * y, 0.0));
    return clamp(((cb * acos(y) - x * z) * sa * sa + atan2(z, x)) / PI, 0.0, 1.0);
}

// Generalised Lambert from the cone alone: k_d · π i_a · E, E = lambert_cone(N·B, cos α) (the
// renderer evaluates E per vertex, ambient.wgsl).
fn model_lambert_cone(s: Surface, m: Material, e: f32) -> vec3<f32> {
    return s.albedo * (m.k_d * PI * m.i_a * e);
}

// Phong with the specular lobe integrated over the mirrored unblocked cone: `cone_s` = S(δ, α, n).
fn model_phong_cone(s: Surface, m: Material, cone_s: f32) -> vec3<f32> {
    return model_lambert(s, m) + vec3<f32>(m.k_s * 2.0 * PI * m.i_a * cone_s);
}

// GGX roughness of a Phong exponent: 1/√(2n + 1) (ambient_core::cone::phong_roughness).
fn phong_roughness(n: f32) -> f32 {
    return inverseSqrt(2.0 * n + 1.0);
}

// Lagarde's specular occlusion: clamp((N·V + ao)^(2^(−16 r − 1)) − 1 + ao, 0, 1).
fn lagarde_specular_occlusion(n_dot_v: f32, ao: f32, roughness: f32) -> f32 {
    let base = max(max(n_dot_v, 0.0) + ao, 1e-6);
    return clamp(pow(base, exp2(-16.0 * roughness - 1.0)) - 1.0 + ao, 0.0, 1.0);
}

// Phong with η scaled by Lagarde's specular occlusion `so` of ao = V_c: the industry heuristic
// (the renderer evaluates so per vertex, ambient.wgsl).
fn model_phong_lagarde(s: Surface, m: Material, eta: f32, so: f32) -> vec3<f32> {
    return model_lambert(s, m) + vec3<f32>(m.k_s * 2.0 * PI * m.i_a * eta * so);
}

// θ = acos(N·V) with N·V clamped to [0, 1] (a back-facing interpolated normal is seen at grazing).
fn view_angle(n_dot_v: f32) -> f32 {
    return acos(clamp(n_dot_v, 0.0, 1.0));
}

// Every model and debug view; `eta` is η(θ, n) and `occlusion` the model's occlusion term: the
// specular term over the cone (phong-cone: S(δ, α, n)) or the two caps (phong-caps) for this
// fragment, lambert-cone's illuminance E, or phong-lagarde's specular occlusion factor.
fn shade(model: u32, s: Surface, m: Material, eta: f32, occlusion: f32) -> vec3<f32> {
    switch model {
        case MODEL_TRADITIONAL: { return model_traditional(s, m); }
        case MODEL_LAMBERT: { return model_lambert(s, m); }
        // Under the uniform sky the irradiance is π i_a everywhere, and lambert-ao is lambert.
        case MODEL_LAMBERT_AO: { return model_lambert(s, m); }
        case MODEL_PHONG: { return model_phong(s, m, eta); }
        case MODEL_PHONG_CONE: { return model_phong_cone(s, m, occlusion); }
        case MODEL_LAMBERT_CONE: { return model_lambert_cone(s, m, occlusion); }
        case MODEL_PHONG_LAGARDE: { return model_phong_lagarde(s, m, eta, occlusion); }
        case MODEL_PHONG_CAPS: { return model_phong_cone(s, m, occlusion); }
        case MODEL_V_U: { return vec3<f32>(s.v_u); }
        case MODEL_V_C: { return vec3<f32>(s.v_c); }
        case MODEL_BENT_NORMAL: { return 0.5 * (s.bent + 1.0); }
        case MODEL_APERTURE: { return vec3<f32>(acos(clamp(s.cos_alpha, 0.0, 1.0)) / (0.5 * PI)); }
        case MODEL_ETA: { return vec3<f32>(eta * (m.n + 1.0)); }
        case MODEL_N_DOT_V: { return vec3<f32>(clamp(s.n_dot_v, 0.0, 1.0)); }
        case MODEL_ALBEDO: { return s.albedo; }
        // The mix s arrives in v_u (ambient.wgsl puts it there for this view), shown as s / 2.
        case MODEL_CAPS_MIX: { return vec3<f32>(0.5 * s.v_u); }
        default: { return vec3<f32>(1.0, 0.0, 1.0); }
    }
}
