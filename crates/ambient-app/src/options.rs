//! The options every command that loads, bakes or renders a scene shares: [`BakeArgs`] (the bake
//! and how the scene is read) and [`ViewArgs`] (the view, the material, the tables, the levels
//! of detail), with what they resolve to. The commands and the viewer take them from here.

use std::path::PathBuf;

use ambient_bake::BakeRequest;
use ambient_core::camera::{self, Camera};
use ambient_core::models::{Material, Model};
use ambient_render::renderer::{EnvLight, Frame, GpuMesh};
use ambient_scene::LoadOptions;
use ambient_scene::settings::{BakeSettings, ValidSettings};
use anyhow::{Context, bail};
use glam::Vec3;

/// `WxH`.
pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(|| format!("'{s}': expected WIDTHxHEIGHT, e.g. 1280x720"))?;
    let parse = |v: &str| v.trim().parse::<u32>().map_err(|_| format!("'{s}': expected WIDTHxHEIGHT, e.g. 1280x720"));
    let (w, h) = (parse(w)?, parse(h)?);
    if w == 0 || h == 0 || w > 16384 || h > 16384 {
        return Err(format!("'{s}': each side must be 1 to 16384 pixels"));
    }
    Ok((w, h))
}

/// `x,y,z`.
pub fn parse_vec3(s: &str) -> Result<Vec3, String> {
    let v: Vec<f32> = s
        .split(',')
        .map(|p| p.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("'{s}': expected three numbers x,y,z"))?;
    match v[..] {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok(Vec3::new(x, y, z)),
        _ => Err(format!("'{s}': expected three finite numbers x,y,z")),
    }
}

/// The view, material and display options shared by every command that renders.
#[derive(clap::Args, Clone, Debug)]
pub struct ViewArgs {
    /// Image size. Default: 1280x720 (render, figure3: each panel 640x480; reference and compare: 480x270).
    #[arg(long, value_name = "WxH", value_parser = parse_size)]
    pub size: Option<(u32, u32)>,
    /// Camera position. Default: the scene's own view where it has one (the embedded airliner
    /// does), else framing the scene's bounds from 35° above, 30° around.
    #[arg(long, value_name = "x,y,z", value_parser = parse_vec3, allow_hyphen_values = true)]
    pub eye: Option<Vec3>,
    /// The point at the image centre. Default: the centre of the scene's bounds.
    #[arg(long, value_name = "x,y,z", value_parser = parse_vec3, allow_hyphen_values = true)]
    pub target: Option<Vec3>,
    /// The world direction shown upwards.
    #[arg(long, value_name = "x,y,z", value_parser = parse_vec3, allow_hyphen_values = true, default_value = "0,1,0")]
    pub up: Vec3,
    /// Vertical field of view in degrees.
    #[arg(long, value_name = "DEG", default_value_t = camera::DEFAULT_FOV_DEG)]
    pub fov: f32,
    /// Ambient radiance i_a.
    #[arg(long, value_name = "V", default_value_t = Material::default().i_a)]
    pub ia: f32,
    /// Ambient coefficient k_a (traditional model).
    #[arg(long, value_name = "V", default_value_t = Material::default().k_a)]
    pub ka: f32,
    /// Diffuse coefficient k_d.
    #[arg(long, value_name = "V", default_value_t = Material::default().k_d)]
    pub kd: f32,
    /// Specular coefficient k_s.
    #[arg(long, value_name = "V", default_value_t = Material::default().k_s)]
    pub ks: f32,
    /// Phong exponent n (real, >= 0).
    #[arg(long, value_name = "V", default_value_t = Material::default().n)]
    pub n: f32,
    /// Display scale of the radiance (PNG only; debug views are shown as they are).
    #[arg(long, value_name = "V", default_value_t = 1.0)]
    pub exposure: f32,
    /// The albedo k_a and k_d are multiplied by: `material` (the glTF base colour × its texture ×
    /// COLOR_0) or `white`. Default: `material` when the scene has a material, a texture or vertex
    /// colours, else `white`.
    #[arg(long, value_name = "MODE")]
    pub albedo: Option<AlbedoMode>,
    /// The same as `--albedo material` (the option's former name).
    #[arg(long, hide = true)]
    pub vertex_colors: bool,
    /// Render with the η table generated into DIR by `ambient lut --out DIR` (its mapping from
    /// DIR/eta_lut.json) instead of the embedded one. The CPU reference needs no table.
    #[arg(long, value_name = "DIR")]
    pub lut: Option<PathBuf>,
    /// Render with the cone table generated into DIR by `ambient lut --kind cone --out DIR`.
    #[arg(long, value_name = "DIR")]
    pub cone_lut: Option<PathBuf>,
    /// Levels of detail: `off` (the default) draws every triangle; `auto` draws each cluster of
    /// triangles at the coarsest level whose error projects to at most a pixel and skips clusters
    /// outside the view or (single-sided) facing away. A written image is a measurement, and a
    /// one-pixel geometric bound does not bound the shading (normals and the bake change across a
    /// collapsed edge), so `auto` is asked for, never assumed; the viewer starts with `auto`.
    /// The CPU reference always uses the full mesh.
    #[arg(long, value_name = "MODE", default_value = "off")]
    pub lod: LodMode,
    /// Light the scene with an environment map (Radiance .hdr or OpenEXR, linear,
    /// equirectangular 2:1; `built-in`: the sky written in code that the viewer starts with; a
    /// file of that name is `./built-in`) instead of the uniform sky i_a: a direction (x, y, z) reads the image at
    /// u = 0.5 + atan2(z, x)/2π, row acos(y)/π from the top (the image centre faces +X). Every
    /// model and debug view renders under it; its suns (up to four small regions holding much of
    /// the light) are split off and shadowed per pixel.
    #[arg(long, value_name = "FILE")]
    pub env: Option<PathBuf>,
    /// Turn the environment by DEG about +Y by the right-hand rule (+X towards −Z).
    #[arg(long, value_name = "DEG", default_value_t = 0.0, allow_hyphen_values = true)]
    pub env_rotation: f32,
    /// Scale the environment's radiance.
    #[arg(long, value_name = "X", default_value_t = 1.0, allow_hyphen_values = true)]
    pub env_intensity: f32,
    /// The map of `--env` once read (shared by the clones of these options).
    #[arg(skip)]
    pub loaded_env: std::sync::Arc<std::sync::OnceLock<ambient_core::environment::Environment>>,
}

/// Levels of detail (`--lod`): the headless commands default to [`LodMode::Off`], the viewer to
/// [`LodMode::Auto`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum LodMode {
    /// Clusters at the coarsest level within a pixel of error, culled to the view.
    Auto,
    /// Every triangle, every frame.
    Off,
}

impl LodMode {
    /// The projected error a frame allows (`None`: no levels).
    pub fn threshold(self) -> Option<f32> {
        (self == LodMode::Auto).then_some(ambient_core::lod::DEFAULT_THRESHOLD_PX)
    }
}

/// Where the albedo comes from (`--albedo`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum AlbedoMode {
    /// The glTF material's base colour × its base-colour texture × `COLOR_0`.
    Material,
    /// White everywhere: the geometry's ambient reflection alone.
    White,
}

impl ViewArgs {
    /// Whether to use the material albedo on a scene with (`scene_has`) or without one.
    pub fn use_albedo(&self, scene_has: bool) -> bool {
        match (self.albedo, self.vertex_colors) {
            (Some(AlbedoMode::White), _) => false,
            (Some(AlbedoMode::Material), _) | (None, true) => true,
            (None, false) => scene_has,
        }
    }

    /// The options' defaults, as a command line without them gives.
    pub fn defaults() -> ViewArgs {
        #[derive(clap::Parser)]
        struct Only {
            #[command(flatten)]
            view: ViewArgs,
        }
        <Only as clap::Parser>::parse_from(["ambient"]).view
    }

    /// The material the options give.
    pub fn material(&self) -> anyhow::Result<Material> {
        let m = Material { i_a: self.ia, k_a: self.ka, k_d: self.kd, k_s: self.ks, n: self.n };
        m.validate()?;
        Ok(m)
    }

    /// The camera: as given; else the scene's own view (`view`, with this field of view); else
    /// framing `bounds`.
    pub fn camera(&self, bounds: (Vec3, Vec3), view: Option<Camera>, (w, h): (u32, u32)) -> anyhow::Result<Camera> {
        if let (None, None, Some(v)) = (self.eye, self.target, view) {
            let cam = Camera { fov_y_deg: self.fov, ..v };
            cam.validate().context("the scene's view with --fov")?;
            return Ok(cam);
        }
        let framed = Camera::frame(bounds.0, bounds.1, camera::default_view_direction(), self.fov, w as f32 / h as f32);
        let target = self.target.unwrap_or(framed.target);
        let eye = match self.eye {
            Some(e) => e,
            // A target without an eye: keep the framing distance and direction around the new target.
            None => target + (framed.eye - framed.target),
        };
        let cam = Camera { eye, target, up: self.up, fov_y_deg: self.fov };
        cam.validate().context("--eye/--target/--up/--fov")?;
        Ok(cam)
    }

    /// How `--env` lights a frame (`None` without `--env`), its rotation and intensity checked.
    pub fn env_light(&self) -> anyhow::Result<Option<EnvLight>> {
        if self.env.is_none() {
            return Ok(None);
        }
        if !self.env_rotation.is_finite() {
            bail!("--env-rotation {}: must be finite", self.env_rotation);
        }
        if !(self.env_intensity.is_finite() && self.env_intensity >= 0.0) {
            bail!("--env-intensity {}: must be finite and >= 0", self.env_intensity);
        }
        Ok(Some(EnvLight { rotation_deg: self.env_rotation.rem_euclid(360.0), intensity: self.env_intensity }))
    }

    /// The map `--env` names, read and checked once (`None` without `--env`); its warnings are
    /// logged. The commands call it before they bake, so that a bad file is named at once.
    pub fn load_environment(&self) -> anyhow::Result<Option<&ambient_core::environment::Environment>> {
        let Some(path) = &self.env else { return Ok(None) };
        self.env_light()?;
        if let Some(env) = self.loaded_env.get() {
            return Ok(Some(env));
        }
        let env = read_environment(path)?;
        Ok(Some(self.loaded_env.get_or_init(|| env)))
    }

    /// A frame of `model` for `mesh`.
    pub fn frame(&self, model: Model, mesh: &GpuMesh, size: (u32, u32)) -> anyhow::Result<Frame> {
        if !(self.exposure.is_finite() && self.exposure >= 0.0) {
            bail!("--exposure {}: must be finite and >= 0", self.exposure);
        }
        let environment = self.env_light()?;
        let camera = self.camera(mesh.bounds, mesh.default_view, size)?;
        Ok(Frame {
            camera,
            clip: camera.clip_planes(mesh.bounds.0, mesh.bounds.1),
            model,
            material: self.material()?,
            exposure: self.exposure,
            use_color: self.use_albedo(mesh.has_albedo),
            lod: self.lod.threshold(),
            environment,
        })
    }
}

/// The name of the built-in sky (`--env built-in`, the viewer's panel).
pub const BUILT_IN_SKY: &str = "built-in";

/// The map at `path`, or the built-in sky for [`BUILT_IN_SKY`]; its warnings logged.
pub fn read_environment(path: &std::path::Path) -> anyhow::Result<ambient_core::environment::Environment> {
    if path.as_os_str() == BUILT_IN_SKY {
        return Ok(ambient_core::environment::procedural_sky(256));
    }
    let (env, warnings) = ambient_scene::environment_file::load(path)?;
    for w in warnings {
        log::warn!("{w}");
    }
    Ok(env)
}

/// The bake options, shared by every subcommand that bakes.
#[derive(clap::Args, Clone, Debug)]
pub struct BakeArgs {
    /// Rays per vertex: half cosine-distributed (for V_c), half uniform (for V_u); both feed the bent normal.
    #[arg(long, default_value_t = BakeSettings::default().rays)]
    pub rays: u32,
    /// Ignore occluders farther than this (scene units). Default: unlimited.
    #[arg(long, value_name = "D")]
    pub max_distance: Option<f32>,
    /// Lift ray origins by this along the normal (scene units). Default: 1e-4 of the scene's bounding diagonal.
    #[arg(long, value_name = "E")]
    pub offset: Option<f32>,
    /// Subdivide triangles before baking until no edge is longer than this (scene units).
    #[arg(long, value_name = "L")]
    pub max_edge: Option<f32>,
    /// Bake afresh even when the cache holds this bake (the new bake still replaces the cached one).
    #[arg(long)]
    pub no_cache: bool,
    /// Bake even when the file carries a bake of its own (written by `ambient bake --gltf-out`),
    /// which render, view, figure3 and compare otherwise use as it is.
    #[arg(long)]
    pub rebake: bool,
    /// Adaptive refinement: `auto` splits the edges whose end vertices' V_c or V_u differ by more
    /// than 0.1 or whose two-cap specular share differs by more than 0.2 (also from what the
    /// interpolated caps give halfway), and long edges whose midpoint differs that much from its ends (down to 0.5 % of
    /// the scene's diagonal, 10 passes, at most 3× the vertices or 100 000 more), and bakes the
    /// new vertices; `off` bakes the mesh as it is.
    #[arg(long, value_enum, default_value_t = RefineMode::Auto)]
    pub refine: RefineMode,
    /// Read a glTF file's external URIs even where they leave its folder (absolute paths, `..`,
    /// symbolic links). Unsafe for files from untrusted sources: their URIs could name any file.
    #[arg(long)]
    pub allow_outside_uris: bool,
}

/// `--refine`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum RefineMode {
    /// Refine where the visibility changes faster than the mesh's vertices.
    Auto,
    /// Bake the mesh as it is.
    Off,
}

impl BakeArgs {
    /// The refinement these options ask for.
    pub fn refine(&self) -> Option<ambient_bake::refine::Refine> {
        (self.refine == RefineMode::Auto).then(ambient_bake::refine::Refine::default)
    }

    /// How far the scene's URIs may reach.
    pub fn load_options(&self) -> LoadOptions {
        LoadOptions { allow_outside_uris: self.allow_outside_uris }
    }

    /// The settings these options describe, checked: the one place the CLI's bake options are validated.
    pub fn settings(&self) -> anyhow::Result<ValidSettings> {
        let s = BakeSettings {
            rays: self.rays,
            max_distance: self.max_distance,
            offset: self.offset,
            max_edge: self.max_edge,
        };
        Ok(s.validate()?)
    }

    /// The bake these options ask for: through the user's cache (read unless `--no-cache`),
    /// refined unless `--refine off`, and from the file's own stored bake where `use_stored`
    /// and not `--rebake`.
    pub fn request(&self, use_stored: bool) -> anyhow::Result<BakeRequest> {
        Ok(BakeRequest {
            settings: self.settings()?,
            refine: self.refine(),
            cache_dir: ambient_bake::cache::cache_dir(),
            reuse_cache: !self.no_cache,
            use_stored: use_stored && !self.rebake,
        })
    }
}
