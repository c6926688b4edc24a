//! The ambient reflection models of docs/design.md §2 as plain CPU functions (radiance towards the eye,
//! ambient light only), with the corrected diffuse constant.

use std::f64::consts::PI;

/// `∫_{H(N)} (N·L) dω = ∫_0^{2π} ∫_0^{π/2} cos α sin α dα dβ = π`.
///
/// **Erratum:** the paper's eq. (6) prints `2π i_a k_dL` for the convex Lambert term; the hemisphere
/// integral of the cosine is `π`, not `2π` (the `2π` is the solid angle `∫_{H} dω`, eq. (2)).
/// Consequently "traditional equals generalised" for convex objects holds with `k_a = k_d / 2`.
pub const LAMBERT_CONVEX_INTEGRAL: f64 = PI;

/// Solid angle of the hemisphere, `∫_{H(N)} dω = 2π` (eq. (2) for a convex point).
pub const HEMISPHERE_SOLID_ANGLE: f64 = 2.0 * PI;

/// Traditional ambient term with ambient occlusion: `k_a · 2π i_a · V_u` (eqs. (1), (2)).
pub fn traditional(k_a: f64, i_a: f64, v_u: f64) -> f64 {
    k_a * HEMISPHERE_SOLID_ANGLE * i_a * v_u
}

/// Generalised Lambert ambient term: `k_d · π i_a · V_c` (eq. (5), corrected eq. (6)), where
/// `V_c = (1/π) ∫_Π (N·L) dω` is the cosine-weighted visibility.
pub fn lambert(k_d: f64, i_a: f64, v_c: f64) -> f64 {
    k_d * LAMBERT_CONVEX_INTEGRAL * i_a * v_c
}

/// Generalised Phong ambient term of a convex surface (eqs. (9), (16)):
/// `k_d · π i_a · V_c + k_s · 2π i_a · η(θ, n)`, `θ` in radians.
pub fn phong(k_d: f64, k_s: f64, n: f64, i_a: f64, v_c: f64, theta: f64) -> f64 {
    lambert(k_d, i_a, v_c) + k_s * HEMISPHERE_SOLID_ANGLE * i_a * crate::eta::eta(theta, n)
}

/// Everything a renderer can draw: the three models of docs/design.md §2 and the debug views.
///
/// This enum is the one definition of the ids: the WGSL constants (`MODEL_TRADITIONAL`, …) are
/// generated from it by [`Model::wgsl_constants`], so Rust and the shaders cannot disagree.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum Model {
    /// `k_a · 2π i_a · V_u` (eqs. (1), (2)).
    Traditional = 0,
    /// `k_d · π i_a · V_c` (eq. (5), corrected constant).
    Lambert = 1,
    /// `k_d · π i_a · V_c + k_s · 2π i_a · η(θ, n)` (eqs. (9), (16)).
    Phong = 2,
    /// Beyond the paper (docs/design.md §5): diffuse as [`Model::Phong`]; specular `k_s · 2π i_a ·
    /// S(δ, α, n)`, the Phong lobe integrated over the mirrored unblocked cone
    /// ([`crate::cone::cone_specular`]), from the cone LUT.
    PhongCone = 3,
    /// `k_d · π i_a · lambert_cone(β, α)`: the Lambert term from the cone alone
    /// ([`crate::cone::lambert_cone`]), to measure the cone approximation against `V_c`.
    LambertCone = 4,
    /// The industry heuristic: [`Model::Phong`] with η scaled by Lagarde's specular occlusion of
    /// `V_c` ([`crate::cone::lagarde_specular_occlusion`]).
    PhongLagarde = 5,
    /// Beyond the paper (docs/design.md §5): diffuse as [`Model::Phong`]; specular over a per-vertex
    /// combination of two caps — the unblocked cone and the hemisphere minus an occluder cap, or
    /// two unblocked caps — chosen and weighted at bake time ([`crate::caps`]). The recommended
    /// specular model.
    PhongCaps = 6,
    /// The industry's baseline (docs/design.md §7): the unoccluded irradiance at `N` times `V_c`
    /// ("ambient occlusion" multiplying an irradiance map, as engines do). Under the uniform sky it
    /// is [`Model::Lambert`]; under an environment it ignores where the blocked light came from.
    LambertAo = 7,
    /// Debug: `V_u` as grey.
    VU = 16,
    /// Debug: `V_c` as grey.
    VC = 17,
    /// Debug: the bent normal `B` as colour `(B + 1) / 2`.
    BentNormal = 18,
    /// Debug: the aperture `α / 90°` as grey (`cos α = 1 − V_u`).
    Aperture = 19,
    /// Debug: `(n + 1) · η(θ, n)` from the LUT as grey (1 facing the eye, ½ at grazing).
    Eta = 20,
    /// Debug: `max(N·V, 0)` as grey.
    NDotV = 21,
    /// Debug: the surface's albedo (base colour × texture × vertex colour), as is.
    Albedo = 22,
    /// Debug: the two-cap model's mix `s / 2` as grey (0: hemisphere minus the occluder cap, ½: the
    /// cone, 1: two unblocked caps).
    CapsMix = 23,
}

impl Model {
    /// Every model and debug view, in the order the CLI and the viewer list them.
    pub const ALL: [Model; 16] = [
        Model::Traditional,
        Model::Lambert,
        Model::LambertCone,
        Model::LambertAo,
        Model::Phong,
        Model::PhongLagarde,
        Model::PhongCone,
        Model::PhongCaps,
        Model::VU,
        Model::VC,
        Model::BentNormal,
        Model::Aperture,
        Model::Eta,
        Model::NDotV,
        Model::Albedo,
        Model::CapsMix,
    ];

    /// The reflection models (not the debug views): the paper's three and the cone models.
    pub const REFLECTION: [Model; 8] = [
        Model::Traditional,
        Model::Lambert,
        Model::LambertCone,
        Model::LambertAo,
        Model::Phong,
        Model::PhongLagarde,
        Model::PhongCone,
        Model::PhongCaps,
    ];

    /// The paper's three models.
    pub const PAPER: [Model; 3] = [Model::Traditional, Model::Lambert, Model::Phong];

    /// The model whose exact integral this one approximates, which the CPU ground truth renders:
    /// the cone and heuristic variants approximate the same integral as the paper's model.
    pub fn ground_truth(self) -> Model {
        match self {
            Model::LambertCone | Model::LambertAo => Model::Lambert,
            Model::PhongCone | Model::PhongLagarde | Model::PhongCaps => Model::Phong,
            m => m,
        }
    }

    /// Whether the model has a specular term (its image depends on the Phong exponent): the
    /// Phong model and the approximations of its integral.
    pub fn has_specular(self) -> bool {
        self.ground_truth() == Model::Phong
    }

    /// The id the shaders switch on.
    pub fn id(self) -> u32 {
        self as u32
    }

    /// The name used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            Model::Traditional => "traditional",
            Model::Lambert => "lambert",
            Model::Phong => "phong",
            Model::PhongCone => "phong-cone",
            Model::LambertCone => "lambert-cone",
            Model::LambertAo => "lambert-ao",
            Model::PhongLagarde => "phong-lagarde",
            Model::PhongCaps => "phong-caps",
            Model::VU => "v-u",
            Model::VC => "v-c",
            Model::BentNormal => "bent-normal",
            Model::Aperture => "aperture",
            Model::Eta => "eta",
            Model::NDotV => "n-dot-v",
            Model::Albedo => "albedo",
            Model::CapsMix => "caps-mix",
        }
    }

    /// A label for figures and the viewer.
    pub fn title(self) -> &'static str {
        match self {
            Model::Traditional => "Traditional (ambient occlusion)",
            Model::Lambert => "Generalised Lambert",
            Model::Phong => "Generalised Phong",
            Model::PhongCone => "Phong, specular over the cone",
            Model::LambertCone => "Lambert from the cone",
            Model::LambertAo => "Irradiance × V_c (the industry's AO)",
            Model::PhongLagarde => "Phong × Lagarde occlusion",
            Model::PhongCaps => "Phong, specular over two caps",
            Model::VU => "V_u (unoccluded fraction)",
            Model::VC => "V_c (cosine-weighted visibility)",
            Model::BentNormal => "Bent normal",
            Model::Aperture => "Aperture α / 90°",
            Model::Eta => "(n+1)·η(θ, n)",
            Model::NDotV => "N·V",
            Model::Albedo => "Albedo (base colour)",
            Model::CapsMix => "Two-cap mix s / 2",
        }
    }

    /// Every [`Model::name`], in the order of [`Model::ALL`] (a test keeps them in step).
    pub const NAMES: [&'static str; 16] = [
        "traditional",
        "lambert",
        "lambert-cone",
        "lambert-ao",
        "phong",
        "phong-lagarde",
        "phong-cone",
        "phong-caps",
        "v-u",
        "v-c",
        "bent-normal",
        "aperture",
        "eta",
        "n-dot-v",
        "albedo",
        "caps-mix",
    ];

    /// Looks a model up by [`Model::name`].
    pub fn from_name(name: &str) -> Option<Model> {
        Model::ALL.into_iter().find(|m| m.name() == name)
    }

    /// Whether this is a debug view (shown as is: no exposure).
    pub fn is_debug(self) -> bool {
        !Model::REFLECTION.contains(&self)
    }

    /// The WGSL name of the id constant, e.g. `MODEL_BENT_NORMAL`.
    pub fn wgsl_name(self) -> String {
        format!("MODEL_{}", self.name().replace('-', "_").to_uppercase())
    }

    /// `const MODEL_…: u32 = …u;` for every model: prepended to the shaders.
    pub fn wgsl_constants() -> String {
        Model::ALL.iter().map(|m| format!("const {}: u32 = {}u;\n", m.wgsl_name(), m.id())).collect()
    }
}

impl std::fmt::Display for Model {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Model {
    type Err = crate::UnknownName;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Model::from_name(s).ok_or_else(|| crate::UnknownName { value: s.to_owned(), expected: &Model::NAMES })
    }
}

/// The material and light of docs/design.md §2: ambient radiance `i_a`, the coefficients `k_a`, `k_d`,
/// `k_s` and the (real) Phong exponent `n`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// Ambient radiance.
    pub i_a: f32,
    /// Ambient coefficient of the traditional model.
    pub k_a: f32,
    /// Diffuse coefficient.
    pub k_d: f32,
    /// Specular coefficient.
    pub k_s: f32,
    /// Phong exponent (real, ≥ 0).
    pub n: f32,
}

impl Default for Material {
    /// `k_a = k_d / 2`, so that the traditional and the generalised Lambert models agree on convex
    /// surfaces (the corrected eq. (6)); `k_d = 0.6`, `k_s = 1`, `n = 10`, `i_a = 0.25`: an
    /// unoccluded point seen head-on has radiance `i_a (k_d π + k_s 2π/(n+1)) ≈ 0.471 + 0.143 = 0.614`,
    /// mid-grey on screen at exposure 1, with room for the specular term to show.
    fn default() -> Self {
        Material { i_a: 0.25, k_a: 0.3, k_d: 0.6, k_s: 1.0, n: 10.0 }
    }
}

impl Material {
    /// Checks every value is finite and non-negative.
    pub fn validate(&self) -> Result<(), MaterialError> {
        for (name, value) in [("ia", self.i_a), ("ka", self.k_a), ("kd", self.k_d), ("ks", self.k_s), ("n", self.n)] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(MaterialError { name, value });
            }
        }
        Ok(())
    }
}

/// A material coefficient that is negative or not finite.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("--{name} {value}: must be finite and >= 0")]
pub struct MaterialError {
    /// The coefficient's option name (`ia`, `ka`, `kd`, `ks`, `n`).
    pub name: &'static str,
    /// Its value.
    pub value: f32,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_follow_all() {
        assert_eq!(Model::ALL.map(Model::name), Model::NAMES);
    }
    use std::f64::consts::FRAC_PI_2;

    /// Gauss–Legendre-free check: a midpoint rule in (α, β) over the hemisphere of the cosine.
    /// The integrand `cos α sin α` is smooth, so the midpoint rule's error is `O(h²)`:
    /// with 2000 steps in α it is ≈ (π/2)³/(24·2000²) ≈ 4e-8, hence the 1e-6 tolerance.
    #[test]
    fn convex_lambert_integral_is_pi_not_two_pi() {
        let steps = 2000;
        let h = FRAC_PI_2 / f64::from(steps);
        // The β integral of a β-independent integrand is exactly 2π.
        let integral: f64 = (0..steps)
            .map(|i| {
                let a = (f64::from(i) + 0.5) * h;
                a.cos() * a.sin() * h
            })
            .sum::<f64>()
            * 2.0
            * PI;
        assert!((integral - LAMBERT_CONVEX_INTEGRAL).abs() < 1e-6, "{integral}");
        assert!((integral - 2.0 * PI).abs() > 3.0, "the paper's 2π is wrong");
    }

    /// A second, independent route: by Archimedes' hat-box theorem `z = cos α` is uniform in
    /// `[0, 1]` for uniform directions on the hemisphere, so `∫ (N·L) dω = 2π · E[z]`. Stratified
    /// samples of `z` (midpoint rule of a linear function) make the estimate exact up to rounding:
    /// tolerance 1e-12.
    #[test]
    fn convex_lambert_integral_by_equal_area_sampling() {
        let k = 100_000u32;
        let mean_z = (0..k).map(|i| (f64::from(i) + 0.5) / f64::from(k)).sum::<f64>() / f64::from(k);
        let integral = HEMISPHERE_SOLID_ANGLE * mean_z;
        assert!((integral - PI).abs() < 1e-12, "{integral}");
    }

    /// With the corrected constants, traditional = generalised Lambert for a convex point when
    /// `k_a = k_d / 2` (and `V_u = V_c = 1`).
    #[test]
    fn traditional_matches_lambert_with_half_kd_when_convex() {
        let k_d = 0.8;
        assert!((traditional(k_d / 2.0, 1.3, 1.0) - lambert(k_d, 1.3, 1.0)).abs() < 1e-15);
    }

    #[test]
    fn model_names_round_trip_and_ids_are_unique() {
        let mut ids: Vec<u32> = Model::ALL.iter().map(|m| m.id()).collect();
        ids.sort_unstable();
        ids.dedup();
        assert_eq!(ids.len(), Model::ALL.len());
        for m in Model::ALL {
            assert_eq!(m.name().parse::<Model>(), Ok(m));
        }
        assert!("bogus".parse::<Model>().unwrap_err().to_string().contains("traditional"));
        assert!(Model::wgsl_constants().contains("const MODEL_BENT_NORMAL: u32 = 18u;"));
    }

    /// The default material keeps an unoccluded, head-on point displayable at exposure 1 and makes
    /// the traditional and Lambert models agree on convex surfaces.
    #[test]
    fn default_material_is_consistent() {
        let m = Material::default();
        let (ia, ka, kd, ks, n) =
            (f64::from(m.i_a), f64::from(m.k_a), f64::from(m.k_d), f64::from(m.k_s), f64::from(m.n));
        let head_on = phong(kd, ks, n, ia, 1.0, 0.0);
        assert!(head_on > 0.5 && head_on < 1.0, "{head_on}");
        assert!((traditional(ka, ia, 1.0) - lambert(kd, ia, 1.0)).abs() < 1e-6);
    }

    /// The convex Phong term is the Lambert term plus `k_s 2π i_a η`; at θ = 0 that is
    /// `k_s 2π i_a / (n+1)`.
    #[test]
    fn phong_adds_eta() {
        let v = phong(0.5, 0.25, 3.0, 2.0, 1.0, 0.0);
        let expect = 0.5 * PI * 2.0 + 0.25 * 2.0 * PI * 2.0 / 4.0;
        assert!((v - expect).abs() < 1e-13);
    }
}
