//! Which of the vertex stage's locations a pipeline's fragment stage reads, and the fragment entry
//! point that declares only those.
//!
//! lavapipe sets up the interpolation of every location a fragment shader mentions, even where the
//! mention sits in code the pipeline's override constants make dead (measured: a dead branch
//! reading the unused locations took `lambert` from 0.87× to 1.07–1.13× the lit baseline at
//! 320×180, where per-pixel work is small). `shade_fragment` in `shaders/ambient.wgsl` serves every
//! model and reads whatever any of them reads, so its entry point `fs_main` is generated per
//! pipeline: a `FragmentIn` struct with only the locations [`fragment_reads`] names, copied into a
//! zeroed `VertexOut` for `shade_fragment`. Whatever a model does not read arrives as zero, which
//! it never looks at: [`fragment_reads`] mirrors `shade_fragment`'s branches, and
//! `tests/varyings_gpu.rs` guards it, drawing every model and debug view with textured, alpha-tested,
//! blended and plain materials, with and without vertex colours, both with these entry points and
//! with one that declares all seven locations, on vertices that differ in every attribute (a
//! location left out changes the image: leaving out `phong-caps`' colour location without vertex
//! colours moved pixels by 0.16).

use ambient_core::models::Model;

/// The vertex stage's varyings after the position: (location, name, WGSL type), as in `VertexOut`.
pub const LOCATIONS: [(u32, &str, &str); 7] = [
    (0, "world_vu", "vec4<f32>"),
    (1, "normal_vc", "vec4<f32>"),
    (2, "color", "vec4<f32>"),
    (3, "bent_ca", "vec4<f32>"),
    (4, "uv", "vec2<f32>"),
    (5, "cap2", "vec4<f32>"),
    (6, "horizon", "vec4<f32>"),
];

/// Every location: what `fs_main` of [`crate::shaders::ambient_source`] declares.
pub const ALL: u8 = 0x7F;

const WORLD: u8 = 1 << 0;
const NORMAL: u8 = 1 << 1;
const COLOR: u8 = 1 << 2;
const BENT: u8 = 1 << 3;
const UV: u8 = 1 << 4;
const CAP2: u8 = 1 << 5;
const HORIZON: u8 = 1 << 6;

/// What decides a fragment stage's reads besides the model: the pipeline constants of
/// `shaders/ambient.wgsl` that `shade_fragment` branches on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct FragmentConfig {
    /// The model or debug view (`MODEL`).
    pub model: Model,
    /// `USE_COLOR`.
    pub use_color: bool,
    /// `ALPHA_MASK`.
    pub alpha_mask: bool,
    /// `ALPHA_BLEND`.
    pub alpha_blend: bool,
    /// `VERTEX_COLOR`.
    pub vertex_color: bool,
    /// `TEXTURED`.
    pub textured: bool,
    /// `UV_SLOT`.
    pub uv_slot: u32,
    /// `ETA_FROM_FIT`.
    pub eta_from_fit: bool,
}

impl FragmentConfig {
    /// The pipeline constants of `shaders/ambient.wgsl` this describes, by name: the vertex
    /// stage's ([`FragmentConfig::vertex_constants`]) and the fragment stage's own.
    pub fn constants(&self) -> [(&'static str, f64); 8] {
        let flag = |b: bool| f64::from(u8::from(b));
        let [model, vertex_color, uv_slot, eta_from_fit] = self.vertex_constants();
        [
            model,
            vertex_color,
            uv_slot,
            eta_from_fit,
            ("USE_COLOR", flag(self.use_color)),
            ("ALPHA_MASK", flag(self.alpha_mask)),
            ("ALPHA_BLEND", flag(self.alpha_blend)),
            ("TEXTURED", flag(self.textured)),
        ]
    }

    /// The constants the vertex stage reads too: both stages must agree where each model's
    /// varyings travel (`MODEL`, `VERTEX_COLOR`, `UV_SLOT`) and whether the horizon expansion is
    /// computed (`ETA_FROM_FIT`).
    pub fn vertex_constants(&self) -> [(&'static str, f64); 4] {
        let flag = |b: bool| f64::from(u8::from(b));
        [
            ("MODEL", f64::from(self.model.id())),
            ("VERTEX_COLOR", flag(self.vertex_color)),
            ("UV_SLOT", f64::from(self.uv_slot)),
            ("ETA_FROM_FIT", flag(self.eta_from_fit)),
        ]
    }
}

/// The locations (bit `k`: location `k`) that `shade_fragment` reads under `c`, branch by branch.
pub fn fragment_reads(c: &FragmentConfig) -> u8 {
    let view_and_normal = WORLD | NORMAL;
    let mut reads = match c.model {
        // V_u in world_vu.w; V_c (lambert-cone: its illuminance E) in normal_vc.w.
        Model::Traditional | Model::VU => WORLD,
        Model::Lambert | Model::LambertCone | Model::VC => NORMAL,
        // N·V, V_c, and η from the horizon expansion or from the table at N·V; phong-lagarde's
        // factor from the vertex stage in world_vu.w.
        Model::Phong | Model::PhongLagarde | Model::Eta => view_and_normal | if c.eta_from_fit { HORIZON } else { 0 },
        // The view, the mirrored cone (bent_ca) and V_c (world_vu.w): vs_main mirrors the cone.
        Model::PhongCone => WORLD | BENT,
        // Cap 1 in bent_ca, the mix in world_vu.w, cap 2 in cap2 (in the colour's location
        // without vertex colours), g_h from the horizon expansion.
        Model::PhongCaps => view_and_normal | BENT | HORIZON | if c.vertex_color { CAP2 } else { COLOR },
        Model::BentNormal | Model::Aperture => BENT,
        Model::NDotV => view_and_normal,
        Model::Albedo => 0,
        // The mix s in cap2.w.
        Model::CapsMix => CAP2,
    };
    if c.use_color || c.alpha_mask || c.alpha_blend || c.model == Model::Albedo {
        if c.vertex_color {
            reads |= COLOR;
        }
        if c.textured {
            reads |= match c.uv_slot {
                1 => WORLD,
                2 => NORMAL,
                3 => BENT,
                _ => UV,
            };
        }
    }
    reads
}

/// The WGSL of `fs_main` reading the locations `reads`: appended to the rest of
/// `shaders/ambient.wgsl`, which defines `VertexOut` and `shade_fragment`.
pub fn fragment_entry(reads: u8) -> String {
    let mut fields = String::new();
    let mut copies = String::new();
    for &(location, name, ty) in &LOCATIONS {
        if reads & (1 << location) != 0 {
            fields.push_str(&format!("    @location({location}) {name}: {ty},\n"));
            copies.push_str(&format!("    f.{name} = i.{name};\n"));
        }
    }
    if fields.is_empty() {
        // WGSL has no empty structs; the position is not read.
        fields.push_str("    @builtin(position) clip: vec4<f32>,\n");
    }
    format!(
        "struct FragmentIn {{\n{fields}}};\n\n@fragment\nfn fs_main(i: FragmentIn) -> @location(0) vec4<f32> {{\n    var f: VertexOut;\n{copies}    return shade_fragment(f);\n}}\n"
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn configs() -> impl Iterator<Item = FragmentConfig> {
        Model::ALL.into_iter().flat_map(|model| {
            (0..64u32).flat_map(move |bits| {
                (0..4u32).map(move |uv_slot| FragmentConfig {
                    model,
                    use_color: bits & 1 != 0,
                    alpha_mask: bits & 2 != 0,
                    alpha_blend: bits & 4 != 0,
                    vertex_color: bits & 8 != 0,
                    textured: bits & 16 != 0,
                    uv_slot,
                    eta_from_fit: bits & 32 != 0,
                })
            })
        })
    }

    /// Every generated entry point is valid WGSL with the rest of the module, for every read set
    /// any configuration produces.
    #[test]
    fn every_entry_point_validates() {
        let mut sets: Vec<u8> = configs().map(|c| fragment_reads(&c)).collect();
        sets.push(ALL);
        sets.sort_unstable();
        sets.dedup();
        assert!(sets.len() > 8, "{} read sets", sets.len());
        for reads in sets {
            let source = crate::shaders::ambient_source_reading(reads);
            let module = wgpu::naga::front::wgsl::parse_str(&source)
                .unwrap_or_else(|e| panic!("reads {reads:#09b}: {}", e.emit_to_string(&source)));
            wgpu::naga::valid::Validator::new(Default::default(), wgpu::naga::valid::Capabilities::all())
                .validate(&module)
                .unwrap_or_else(|e| panic!("reads {reads:#09b}: {e:?}"));
        }
    }

    /// Every location `shade_fragment` mentions is read under some configuration, and the table's
    /// entries for a few plain configurations are what the models' formulas take (`models.wgsl`).
    /// The guard of the whole table is the GPU test `tests/varyings_gpu.rs`, which compares images.
    #[test]
    fn the_table_covers_the_sources_mentions() {
        let source = crate::shaders::AMBIENT;
        let body = &source[source.find("fn shade_fragment").expect("shade_fragment")..];
        for &(location, name, _) in &LOCATIONS {
            if body.contains(&format!("f.{name}")) {
                assert!(
                    configs().any(|c| fragment_reads(&c) & (1 << location) != 0),
                    "f.{name} is read in the source but by no configuration"
                );
            }
        }
        let plain = |model| FragmentConfig {
            model,
            use_color: false,
            alpha_mask: false,
            alpha_blend: false,
            vertex_color: false,
            textured: false,
            uv_slot: 0,
            eta_from_fit: true,
        };
        assert_eq!(fragment_reads(&plain(Model::Traditional)), WORLD, "V_u");
        assert_eq!(fragment_reads(&plain(Model::Lambert)), NORMAL, "V_c");
        assert_eq!(fragment_reads(&plain(Model::Phong)), WORLD | NORMAL | HORIZON, "N·V, V_c, η");
        assert_eq!(fragment_reads(&plain(Model::PhongCone)), WORLD | BENT, "the view, the mirrored cone, V_c");
        assert_eq!(
            fragment_reads(&plain(Model::PhongCaps)),
            WORLD | NORMAL | BENT | COLOR | HORIZON,
            "cap 2 in the colour's location without vertex colours"
        );
        let textured =
            FragmentConfig { use_color: true, vertex_color: true, textured: true, uv_slot: 2, ..plain(Model::Lambert) };
        assert_eq!(fragment_reads(&textured), NORMAL | COLOR, "the coordinate in normal_vc.xy");
    }
}
