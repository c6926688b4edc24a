//! The varyings: what the vertex stage hands each model's fragment stage, by name, and where each
//! travels — written once, in [`VARYINGS`], and generated from there into the shader's
//! `VertexOut` (locations `l0`…`l6`), its accessors (`NAME(f)` to read, `put_NAME(&out, x)` to
//! write, per model and pipeline constant), and [`fragment_reads`], the locations a pipeline's
//! fragment stage reads.
//!
//! A location carries different values for different models (each location a fragment shader
//! reads costs per-triangle set-up on lavapipe, so a model's values are packed into few of them),
//! but a model reads each value by its name: `V_c` is `v_c(f)` whether it rides in `l1.w` or, for
//! `phong-cone`, in `l0.w`. A test checks that no two values a pipeline reads share a component.
//!
//! lavapipe sets up the interpolation of every location a fragment shader mentions, even where the
//! mention sits in code the pipeline's override constants make dead, and that set-up is
//! per triangle, whatever the pixels (docs/notebook/renderer.md#only-the-locations-a-model-reads).
//! `shade_fragment` in `shaders/ambient.wgsl` serves every
//! model, so its entry point `fs_main` is generated per pipeline: a `FragmentIn` struct with only the
//! locations [`fragment_reads`] names, copied into a zeroed `VertexOut` for `shade_fragment`.
//! `tests/varyings_gpu.rs` guards it, drawing every model and debug view with textured,
//! alpha-tested, blended and plain materials, with and without vertex colours, both with these
//! entry points and with one that declares every location, on vertices that differ in every
//! attribute (a location left out changes the image).

use ambient_core::models::Model;
use ambient_core::models::Model::*;

/// The vertex stage's locations after the position: (location, name, WGSL type) of `VertexOut`.
pub const LOCATIONS: [(u32, &str, &str); 8] = [
    (0, "l0", "vec4<f32>"),
    (1, "l1", "vec4<f32>"),
    (2, "l2", "vec4<f32>"),
    (3, "l3", "vec4<f32>"),
    (4, "l4", "vec2<f32>"),
    (5, "l5", "vec4<f32>"),
    (6, "l6", "vec4<f32>"),
    (7, "l7", "vec4<f32>"),
];

/// Every location: what `fs_main` of [`crate::shaders::ambient_source`] declares.
pub const ALL: u8 = 0xFF;

/// A condition on the pipeline constants besides the model.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum When {
    /// Always.
    Always,
    /// `VERTEX_COLOR`.
    VertexColor,
    /// Not `VERTEX_COLOR`.
    NoVertexColor,
    /// `ETA_FROM_FIT`.
    EtaFromFit,
    /// `TEXTURED`.
    Textured,
    /// `UV_SLOT == k`.
    UvSlot(u32),
    /// `ENV`: lit by an environment map.
    Env,
    /// Not `ENV`.
    NoEnv,
    /// `SUNS`: lit by a map with suns split off (their shadow maps read).
    Suns,
}

/// Where a value travels for the models listed (none: every model) when `when` holds: location
/// `location`, components `components` (`"w"`, `"xy"`, `"xyz"`, `"xyzw"`).
#[derive(Clone, Copy, Debug)]
pub struct Route {
    /// The models it applies to; empty: every model.
    pub models: &'static [Model],
    /// The condition besides the model.
    pub when: When,
    /// The location.
    pub location: u32,
    /// The components it takes.
    pub components: &'static str,
}

/// Who reads a value.
#[derive(Clone, Copy, Debug)]
pub enum Readers {
    /// These models, each group when its condition holds.
    Models(&'static [(&'static [Model], When)]),
    /// Every pipeline that uses the albedo (`USE_COLOR`, `ALPHA_MASK`, `ALPHA_BLEND` or the albedo
    /// view), when the condition holds.
    Albedo(When),
}

/// A named value of the vertex stage's output.
#[derive(Clone, Copy, Debug)]
pub struct Varying {
    /// Its name in the shader: `NAME(f)` reads it, `put_NAME(&out, x)` writes it.
    pub name: &'static str,
    /// What it is.
    pub doc: &'static str,
    /// Who reads it.
    pub read_by: Readers,
    /// Where it travels: the first route that applies.
    pub routes: &'static [Route],
}

const fn route(models: &'static [Model], when: When, location: u32, components: &'static str) -> Route {
    Route { models, when, location, components }
}

/// Every model.
const EVERY: &[Model] = &[];

/// The vertex stage's output, by name: the one description of the layout. Values every model
/// writes come first (`world`, `normal`, `color`): the vertex stage writes in this order, so a
/// model's own values, written later, replace whatever shares their components.
pub const VARYINGS: &[Varying] = &[
    Varying {
        name: "world",
        doc: "the world position",
        read_by: Readers::Models(&[
            (&[Phong, PhongLagarde, Eta, PhongCone, PhongCaps, NDotV], When::Always),
            (&[Lambert], When::Suns),
        ]),
        routes: &[route(EVERY, When::Always, 0, "xyz")],
    },
    Varying {
        name: "normal",
        doc: "the vertex normal",
        read_by: Readers::Models(&[
            (&[Phong, PhongLagarde, Eta, PhongCaps, NDotV], When::Always),
            (&[Lambert, LambertAo, PhongCone], When::Env),
        ]),
        routes: &[route(EVERY, When::Always, 1, "xyz")],
    },
    Varying {
        name: "vertex_color",
        doc: "the vertex colour (COLOR_0)",
        read_by: Readers::Albedo(When::VertexColor),
        routes: &[route(EVERY, When::VertexColor, 2, "xyzw")],
    },
    Varying {
        name: "v_u",
        doc: "V_u",
        read_by: Readers::Models(&[(&[Traditional, VU], When::Always)]),
        routes: &[route(&[Traditional, VU], When::Always, 0, "w")],
    },
    Varying {
        name: "v_c",
        doc: "V_c",
        // Under a map phong-caps' diffuse is the irradiance less the blocked part: no V_c.
        read_by: Readers::Models(&[
            (&[Lambert, LambertAo, VC, Phong, PhongLagarde, PhongCone], When::Always),
            (&[PhongCaps], When::NoEnv),
        ]),
        routes: &[
            route(&[PhongCone], When::Always, 0, "w"),
            route(&[Lambert, LambertAo, VC, Phong, PhongLagarde, PhongCaps], When::Always, 1, "w"),
        ],
    },
    Varying {
        name: "bent",
        doc: "the bent normal",
        read_by: Readers::Models(&[(&[BentNormal], When::Always)]),
        routes: &[route(&[BentNormal], When::Always, 3, "xyz")],
    },
    Varying {
        name: "cos_alpha",
        doc: "the cosine of the unblocked cone's aperture",
        read_by: Readers::Models(&[(&[Aperture], When::Always)]),
        routes: &[route(&[Aperture], When::Always, 3, "w")],
    },
    Varying {
        name: "cone_e",
        doc: "lambert-cone's illuminance of the unblocked cone, per vertex",
        read_by: Readers::Models(&[(&[LambertCone], When::Always)]),
        routes: &[route(&[LambertCone], When::Always, 1, "w")],
    },
    Varying {
        name: "env_blocked",
        doc: "the blocked irradiance under the environment, π Σ B_lm L_lm, per vertex (the generalised Lambert's and the Phong models' diffuse)",
        read_by: Readers::Models(&[(&[Lambert, Phong, PhongCone, PhongCaps], When::Env)]),
        routes: &[
            route(&[Lambert, Phong], When::Env, 3, "xyz"),
            route(&[PhongCaps], When::VertexColor, 7, "xyz"),
            route(&[PhongCone, PhongCaps], When::Env, 5, "xyz"),
        ],
    },
    Varying {
        name: "lobe_raise",
        doc: "how far the lobe map's reading direction is raised towards the normal under the environment, k of normalize(R + kN), per vertex",
        read_by: Readers::Models(&[(&[Phong, PhongLagarde, PhongCone, PhongCaps], When::Env)]),
        routes: &[
            route(&[Phong, PhongLagarde], When::Env, 3, "w"),
            route(&[PhongCaps], When::VertexColor, 7, "w"),
            route(&[PhongCone, PhongCaps], When::Env, 5, "w"),
        ],
    },
    Varying {
        name: "cap2_turn",
        doc: "how far phong-caps turns the lobe map's reading direction for cap 2's part towards its axis under the environment, per vertex",
        read_by: Readers::Models(&[(&[PhongCaps], When::Env)]),
        routes: &[route(&[PhongCaps], When::Env, 1, "w")],
    },
    Varying {
        name: "env_cone",
        doc: "lambert-cone's irradiance under the environment: the irradiance at B times the cone's E, per vertex",
        read_by: Readers::Models(&[(&[LambertCone], When::Env)]),
        routes: &[route(&[LambertCone], When::Env, 3, "xyz")],
    },
    Varying {
        name: "lagarde",
        doc: "Lagarde's specular occlusion factor, per vertex",
        read_by: Readers::Models(&[(&[PhongLagarde], When::Always)]),
        routes: &[route(&[PhongLagarde], When::Always, 0, "w")],
    },
    Varying {
        name: "cone",
        doc: "phong-cone's unblocked cone mirrored about the normal: axis, aperture as an angle",
        read_by: Readers::Models(&[(&[PhongCone], When::Always)]),
        routes: &[route(&[PhongCone], When::Always, 3, "xyzw")],
    },
    Varying {
        name: "caps_mix",
        doc: "the two-cap model's mix s",
        read_by: Readers::Models(&[(&[PhongCaps, CapsMix], When::Always)]),
        routes: &[route(&[PhongCaps], When::Always, 0, "w"), route(&[CapsMix], When::Always, 5, "w")],
    },
    Varying {
        name: "cap1",
        doc: "the two-cap model's first cap mirrored about the normal: axis, aperture as an angle",
        read_by: Readers::Models(&[(&[PhongCaps], When::Always)]),
        routes: &[route(&[PhongCaps], When::Always, 3, "xyzw")],
    },
    Varying {
        name: "cap2",
        doc: "its second cap (in the vertex colour's location where the mesh has none)",
        read_by: Readers::Models(&[(&[PhongCaps], When::Always)]),
        routes: &[
            route(&[PhongCaps], When::VertexColor, 5, "xyzw"),
            route(&[PhongCaps], When::NoVertexColor, 2, "xyzw"),
        ],
    },
    Varying {
        name: "horizon",
        doc: "the horizon fit's second-order expansion at the vertex: (a0, a1, a2) in powers of t, and 1/X",
        read_by: Readers::Models(&[(&[PhongCaps], When::Always), (&[Phong, PhongLagarde, Eta], When::EtaFromFit)]),
        routes: &[route(EVERY, When::Always, 6, "xyzw")],
    },
    Varying {
        name: "uv",
        doc: "the base-colour texture's coordinate, transformed (in a location the model does not read: UV_SLOT)",
        read_by: Readers::Albedo(When::Textured),
        routes: &[
            route(EVERY, When::UvSlot(1), 0, "xy"),
            route(EVERY, When::UvSlot(2), 1, "xy"),
            route(EVERY, When::UvSlot(3), 3, "xy"),
            route(EVERY, When::Always, 4, "xy"),
        ],
    },
];

/// Where the texture coordinate travels for `model` (`UV_SLOT`), lit by an environment or not
/// (`env`): the xy of a location the model does not read (1: `l0`, 2: `l1`, 3: `l3`), else its
/// own (0: `l4`).
pub fn uv_slot(model: Model, env: bool, suns: bool) -> u32 {
    match model {
        Traditional | LambertCone => 1,
        // Under a map with suns lambert reads the world position too (their shadows).
        Lambert if env && suns => 0,
        Lambert | LambertAo if env => 1,
        Lambert | LambertAo => 2,
        Phong if env => 0,
        Phong | PhongLagarde => 3,
        _ => 0,
    }
}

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
    /// `ENV`.
    pub env: bool,
    /// `SUNS` (with `ENV`).
    pub suns: bool,
}

impl FragmentConfig {
    /// The pipeline constants of `shaders/ambient.wgsl` this describes, by name: the vertex
    /// stage's ([`FragmentConfig::vertex_constants`]) and the fragment stage's own.
    pub fn constants(&self) -> [(&'static str, f64); 10] {
        let flag = |b: bool| f64::from(u8::from(b));
        let [model, vertex_color, uv_slot, eta_from_fit, env] = self.vertex_constants();
        [
            model,
            vertex_color,
            uv_slot,
            eta_from_fit,
            env,
            ("USE_COLOR", flag(self.use_color)),
            ("ALPHA_MASK", flag(self.alpha_mask)),
            ("ALPHA_BLEND", flag(self.alpha_blend)),
            ("TEXTURED", flag(self.textured)),
            ("SUNS", flag(self.env && self.suns)),
        ]
    }

    /// The constants the vertex stage reads too: both stages must agree where each model's
    /// varyings travel (`MODEL`, `VERTEX_COLOR`, `UV_SLOT`) and whether the horizon expansion is
    /// computed (`ETA_FROM_FIT`), and whether an environment lights the scene (`ENV`).
    pub fn vertex_constants(&self) -> [(&'static str, f64); 5] {
        let flag = |b: bool| f64::from(u8::from(b));
        [
            ("MODEL", f64::from(self.model.id())),
            ("VERTEX_COLOR", flag(self.vertex_color)),
            ("UV_SLOT", f64::from(self.uv_slot)),
            ("ETA_FROM_FIT", flag(self.eta_from_fit)),
            ("ENV", flag(self.env)),
        ]
    }
}

impl When {
    /// Whether the condition holds under `c`.
    fn holds(self, c: &FragmentConfig) -> bool {
        match self {
            When::Always => true,
            When::VertexColor => c.vertex_color,
            When::NoVertexColor => !c.vertex_color,
            When::EtaFromFit => c.eta_from_fit,
            When::Textured => c.textured,
            When::UvSlot(k) => c.uv_slot == k,
            When::Env => c.env,
            When::NoEnv => !c.env,
            When::Suns => c.env && c.suns,
        }
    }

    /// The condition in WGSL.
    fn wgsl(self) -> String {
        match self {
            When::Always => "true".to_owned(),
            When::VertexColor => "VERTEX_COLOR".to_owned(),
            When::NoVertexColor => "!VERTEX_COLOR".to_owned(),
            When::EtaFromFit => "ETA_FROM_FIT".to_owned(),
            When::Textured => "TEXTURED".to_owned(),
            When::UvSlot(k) => format!("UV_SLOT == {k}u"),
            When::Env => "ENV".to_owned(),
            When::NoEnv => "!ENV".to_owned(),
            When::Suns => "SUNS".to_owned(),
        }
    }
}

impl Route {
    /// Whether the route applies under `c`.
    fn applies(&self, c: &FragmentConfig) -> bool {
        (self.models.is_empty() || self.models.contains(&c.model)) && self.when.holds(c)
    }

    /// The route's condition in WGSL.
    fn wgsl_condition(&self) -> String {
        let models: Vec<String> = self.models.iter().map(|m| format!("MODEL == {}", m.wgsl_name())).collect();
        match (models.is_empty(), self.when) {
            (true, w) => w.wgsl(),
            (false, When::Always) => format!("({})", models.join(" || ")),
            (false, w) => format!("({}) && {}", models.join(" || "), w.wgsl()),
        }
    }
}

impl Varying {
    /// The WGSL type of the value.
    fn wgsl_type(&self) -> &'static str {
        match self.routes[0].components.len() {
            1 => "f32",
            2 => "vec2<f32>",
            3 => "vec3<f32>",
            _ => "vec4<f32>",
        }
    }

    /// Whether the fragment stage reads it under `c`.
    pub fn read_under(&self, c: &FragmentConfig) -> bool {
        match self.read_by {
            Readers::Models(groups) => groups.iter().any(|(models, when)| models.contains(&c.model) && when.holds(c)),
            Readers::Albedo(when) => {
                (c.use_color || c.alpha_mask || c.alpha_blend || c.model == Albedo) && when.holds(c)
            }
        }
    }

    /// The route it takes under `c`, if any.
    pub fn route_under(&self, c: &FragmentConfig) -> Option<&Route> {
        self.routes.iter().find(|r| r.applies(c))
    }
}

/// The locations (bit `k`: location `k`) whose values the fragment stage reads under `c`.
pub fn fragment_reads(c: &FragmentConfig) -> u8 {
    VARYINGS
        .iter()
        .filter(|v| v.read_under(c))
        .filter_map(|v| v.route_under(c))
        .fold(0, |reads, r| reads | 1 << r.location)
}

/// The WGSL of `VertexOut` and of every varying's accessors, generated from [`LOCATIONS`] and
/// [`VARYINGS`]: `NAME(f)` reads the value where the pipeline's constants route it (zero where
/// they route it nowhere), `put_NAME(&out, x)` writes it there (nothing where nowhere).
pub fn layout_source() -> String {
    let mut s = String::from(
        "// Generated from crates/ambient-render/src/varyings.rs (VARYINGS): the vertex stage's output and\n\
         // each model's values by name.\nstruct VertexOut {\n    @builtin(position) clip: vec4<f32>,\n",
    );
    for &(location, name, ty) in &LOCATIONS {
        s.push_str(&format!("    @location({location}) {name}: {ty},\n"));
    }
    s.push_str("};\n");
    for v in VARYINGS {
        let ty = v.wgsl_type();
        let mut get = format!("\n// {}.\nfn {}(f: VertexOut) -> {ty} {{\n", v.doc, v.name);
        let mut put = format!("fn put_{}(out: ptr<function, VertexOut>, x: {ty}) {{\n", v.name);
        for r in v.routes {
            let field = LOCATIONS[r.location as usize].1;
            let cond = r.wgsl_condition();
            get.push_str(&format!("    if {cond} {{\n        return f.{field}.{};\n    }}\n", r.components));
            let full = if LOCATIONS[r.location as usize].2 == "vec2<f32>" { "xy" } else { "xyzw" };
            let store = match (r.components, full) {
                (c, f) if c == f => format!("(*out).{field} = x;"),
                ("w", _) => format!("(*out).{field}.w = x;"),
                ("xyz", _) => format!("(*out).{field} = vec4<f32>(x, (*out).{field}.w);"),
                ("xy", _) => format!("(*out).{field} = vec4<f32>(x, (*out).{field}.zw);"),
                (c, _) => panic!("{}: components {c} have no store", v.name),
            };
            put.push_str(&format!("    if {cond} {{\n        {store}\n        return;\n    }}\n"));
        }
        get.push_str(&format!("    return {ty}();\n}}\n"));
        put.push_str("}\n");
        s.push_str(&get);
        s.push_str(&put);
    }
    s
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
            (0..256u32).flat_map(move |bits| {
                (0..4u32).map(move |uv_slot| FragmentConfig {
                    model,
                    use_color: bits & 1 != 0,
                    alpha_mask: bits & 2 != 0,
                    alpha_blend: bits & 4 != 0,
                    vertex_color: bits & 8 != 0,
                    textured: bits & 16 != 0,
                    uv_slot,
                    eta_from_fit: bits & 32 != 0,
                    env: bits & 64 != 0,
                    suns: bits & 128 != 0,
                })
            })
        })
    }

    /// The configurations a renderer builds: the texture coordinate where [`uv_slot`] puts it.
    fn built() -> impl Iterator<Item = FragmentConfig> {
        configs().filter(|c| c.uv_slot == uv_slot(c.model, c.env, c.suns))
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

    /// No two values a pipeline reads share a component of a location, and each has a route: every
    /// value arrives as written. (A value written but not read may be overwritten.)
    #[test]
    fn the_values_a_pipeline_reads_never_share_a_component() {
        for c in built() {
            let mut taken: Vec<(u32, char, &str)> = Vec::new();
            for v in VARYINGS.iter().filter(|v| v.read_under(&c)) {
                let r = v.route_under(&c).unwrap_or_else(|| panic!("{c:?}: {} is read but has no route", v.name));
                for comp in r.components.chars() {
                    if let Some((_, _, other)) = taken.iter().find(|(l, k, _)| *l == r.location && *k == comp) {
                        panic!("{c:?}: {} and {other} share l{}.{comp}", v.name, r.location);
                    }
                    taken.push((r.location, comp, v.name));
                }
            }
        }
    }

    /// The shader reads and writes the values by their names only: `shaders/ambient.wgsl` never
    /// names a location itself outside `fs_lit`, whose lit baseline reads the position and normal
    /// every model writes; and every name it reads is in the table.
    #[test]
    fn the_shader_names_values_not_locations() {
        let source = crate::shaders::AMBIENT;
        let before_lit = &source[..source.find("fn fs_lit").expect("fs_lit")];
        for &(_, field, _) in &LOCATIONS {
            assert!(!before_lit.contains(&format!(".{field}")), "ambient.wgsl names {field} directly");
        }
        for v in VARYINGS {
            assert!(
                source.contains(&format!("{}(f", v.name)) || source.contains(&format!("put_{}(", v.name)),
                "{} is in the table but the shader neither reads nor writes it",
                v.name
            );
        }
    }

    /// The table's reads for a few plain configurations are what the models' formulas take
    /// (`models.wgsl`). The guard of the whole table is the GPU test `tests/varyings_gpu.rs`, which
    /// compares images.
    #[test]
    fn the_table_gives_each_model_its_locations() {
        let plain = |model| FragmentConfig {
            model,
            use_color: false,
            alpha_mask: false,
            alpha_blend: false,
            vertex_color: false,
            textured: false,
            uv_slot: uv_slot(model, false, false),
            eta_from_fit: true,
            env: false,
            suns: false,
        };
        let bits = |ls: &[u32]| ls.iter().fold(0u8, |b, l| b | 1 << l);
        assert_eq!(fragment_reads(&plain(Traditional)), bits(&[0]), "V_u");
        assert_eq!(fragment_reads(&plain(Lambert)), bits(&[1]), "V_c");
        assert_eq!(fragment_reads(&plain(Phong)), bits(&[0, 1, 6]), "N·V, V_c, η");
        assert_eq!(fragment_reads(&plain(PhongCone)), bits(&[0, 3]), "the view, the mirrored cone, V_c");
        assert_eq!(fragment_reads(&plain(PhongCaps)), bits(&[0, 1, 2, 3, 6]), "cap 2 in the colour's location");
        let textured = FragmentConfig { use_color: true, vertex_color: true, textured: true, ..plain(Lambert) };
        assert_eq!(fragment_reads(&textured), bits(&[1, 2]), "the coordinate in l1.xy");
        let env = |model| FragmentConfig { env: true, uv_slot: uv_slot(model, true, false), ..plain(model) };
        assert_eq!(fragment_reads(&env(Lambert)), bits(&[1, 3]), "the normal, the blocked irradiance");
        let suns = FragmentConfig { suns: true, uv_slot: uv_slot(Lambert, true, true), ..env(Lambert) };
        assert_eq!(fragment_reads(&suns), bits(&[0, 1, 3]), "and the position, for the suns' shadows");
        assert_eq!(fragment_reads(&env(LambertAo)), bits(&[1]), "the normal, V_c");
        assert_eq!(fragment_reads(&env(LambertCone)), bits(&[1, 3]), "E of the cone (unused), the cone's irradiance");
        assert_eq!(fragment_reads(&env(PhongCaps)), bits(&[0, 1, 2, 3, 5, 6]), "cap 2's turn in V_c's place");
    }
}
