// models.wgsl — the ambient reflection models of DESIGN.md §2 as pure functions (no bindings).
//
// The MODEL_* constants are generated from ambient_core::models::Model and prepended to this file;
// the η lookup comes from eta_lut.wgsl. Radiance is towards the eye, ambient light only.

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

struct Light {
    i_a: f32,
    k_a: f32,
    k_d: f32,
    k_s: f32,
    n: f32,
};

// Traditional ambient term with ambient occlusion: k_a · 2π i_a · V_u (eqs. (1), (2)).
fn model_traditional(s: Surface, l: Light) -> vec3<f32> {
    return s.albedo * (l.k_a * 2.0 * PI * l.i_a * s.v_u);
}

// Generalised Lambert: k_d · π i_a · V_c (eq. (5); eq. (6)'s 2π is an erratum, the cosine integral is π).
fn model_lambert(s: Surface, l: Light) -> vec3<f32> {
    return s.albedo * (l.k_d * PI * l.i_a * s.v_c);
}

// Generalised Phong: the Lambert term plus k_s · 2π i_a · η(θ, n) (eqs. (9), (16)), η from the LUT.
fn model_phong(s: Surface, l: Light, eta: f32) -> vec3<f32> {
    return model_lambert(s, l) + vec3<f32>(l.k_s * 2.0 * PI * l.i_a * eta);
}

// θ = acos(N·V) with N·V clamped to [0, 1] (a back-facing interpolated normal is seen at grazing).
fn view_angle(n_dot_v: f32) -> f32 {
    return acos(clamp(n_dot_v, 0.0, 1.0));
}

// Every model and debug view; `eta` is η(θ, n) for this fragment.
fn shade(model: u32, s: Surface, l: Light, eta: f32) -> vec3<f32> {
    switch model {
        case MODEL_TRADITIONAL: { return model_traditional(s, l); }
        case MODEL_LAMBERT: { return model_lambert(s, l); }
        case MODEL_PHONG: { return model_phong(s, l, eta); }
        case MODEL_V_U: { return vec3<f32>(s.v_u); }
        case MODEL_V_C: { return vec3<f32>(s.v_c); }
        case MODEL_BENT_NORMAL: { return 0.5 * (s.bent + 1.0); }
        case MODEL_APERTURE: { return vec3<f32>(acos(clamp(s.cos_alpha, 0.0, 1.0)) / (0.5 * PI)); }
        case MODEL_ETA: { return vec3<f32>(eta * (l.n + 1.0)); }
        case MODEL_N_DOT_V: { return vec3<f32>(clamp(s.n_dot_v, 0.0, 1.0)); }
        default: { return vec3<f32>(1.0, 0.0, 1.0); }
    }
}
