//! `ambient render` and `ambient figure3`: headless GPU renders of a baked scene.

use std::path::{Path, PathBuf};

use ambient_bake::{Bake, Scene};
use ambient_core::camera::{self, Camera};
use ambient_core::lod::LodMesh;
use ambient_core::models::{Material, Model};
use ambient_render::gpu::GpuContext;
use ambient_render::readback::{self, Image};
use ambient_render::renderer::{self, Frame, GpuMesh, GpuVertex, Renderer};
use anyhow::{Context, anyhow, bail};
use glam::Vec3;

use crate::cmd_bake::{self, BakeArgs};
use crate::images;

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

    /// A frame of `model` for `mesh`.
    pub fn frame(&self, model: Model, mesh: &GpuMesh, size: (u32, u32)) -> anyhow::Result<Frame> {
        if !(self.exposure.is_finite() && self.exposure >= 0.0) {
            bail!("--exposure {}: must be finite and >= 0", self.exposure);
        }
        let camera = self.camera(mesh.bounds, mesh.default_view, size)?;
        Ok(Frame {
            camera,
            clip: camera.clip_planes(mesh.bounds.0, mesh.bounds.1),
            model,
            material: self.material()?,
            exposure: self.exposure,
            use_color: self.use_albedo(mesh.has_albedo),
            lod: self.lod.threshold(),
        })
    }
}

/// The GPU vertices of a baked scene.
pub fn gpu_vertices(scene: &Scene, bake: &Bake) -> Vec<GpuVertex> {
    renderer::interleave(&scene.positions, &scene.normals, &scene.colors, &scene.uvs, &bake.vertices)
}

/// The triangles' surfaces (materials; the default material after the scene's own).
fn surfaces_of(scene: &Scene) -> Vec<u32> {
    let default = scene.materials.len() as u32;
    let per_instance: Vec<u32> = scene.instances.iter().map(|i| i.material.unwrap_or(default)).collect();
    scene.triangle_instances().iter().map(|&i| per_instance[i as usize]).collect()
}

/// The levels of detail of a baked scene: built once and cached beside the bakes
/// (`ambient_bake::lod`).
pub fn build_lod(scene: &Scene, bake: &Bake) -> LodMesh {
    let surface_of = surfaces_of(scene);
    let input = ambient_bake::lod::LodInput {
        positions: &scene.positions,
        normals: &scene.normals,
        uvs: &scene.uvs,
        baked: &bake.vertices,
        triangles: &scene.triangles,
        surface_of: &surface_of,
    };
    let started = std::time::Instant::now();
    let levels = ambient_bake::lod::build_cached(&input, ambient_bake::cache::cache_dir().as_deref());
    log::info!(
        "levels of detail: {} clusters, {} indices in all levels ({:.2} s)",
        levels.clusters.len(),
        levels.indices.len(),
        started.elapsed().as_secs_f32()
    );
    levels
}

/// Uploads a baked scene with its materials (textures, samplers, alpha modes, culling) and, given
/// `lod` ([`build_lod`]), its levels of detail.
pub fn upload_scene(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    scene: &Scene,
    bake: &Bake,
    lod: Option<LodMesh>,
) -> Result<GpuMesh, renderer::MeshError> {
    let surfaces = || {
        ambient_render::surfaces::GpuSurfaces::new(
            device,
            queue,
            &scene.materials,
            &scene.images,
            &ambient_core::surface::SurfaceMaterial::default(),
        )
    };
    let surface_of = surfaces_of(scene);
    let vertices = gpu_vertices(scene, bake);
    let plain = || GpuMesh::with_surfaces(device, &vertices, &scene.triangles, &surface_of, surfaces());
    let mut mesh = match lod {
        Some(levels) => match GpuMesh::with_lod(device, &vertices, levels, surfaces()) {
            Err(renderer::MeshError::TooLargeForLod(v, i)) => {
                log::warn!(
                    "{}: {v} vertices, {i} indices pass the device's buffer limit for levels of detail; \
                     drawing every triangle",
                    scene.source
                );
                plain()?
            }
            other => other?,
        },
        None => plain()?,
    };
    mesh.has_albedo = scene.has_albedo();
    mesh.default_view = scene.view;
    mesh.vertex_colors = scene.colors.iter().any(|c| *c != [1.0; 4]);
    Ok(mesh)
}

/// A scene, baked and uploaded, with the device and a renderer per target format.
pub struct UploadedScene {
    /// The device.
    pub ctx: GpuContext,
    /// The mesh.
    pub mesh: GpuMesh,
}

impl UploadedScene {
    /// Opens the device and uploads the baked scene.
    pub fn new(scene: &Scene, bake: &Bake, lod: LodMode) -> anyhow::Result<UploadedScene> {
        Self::with_context(GpuContext::headless()?, scene, bake, lod)
    }

    /// Uploads the baked scene to an open device.
    pub fn with_context(ctx: GpuContext, scene: &Scene, bake: &Bake, lod: LodMode) -> anyhow::Result<UploadedScene> {
        let levels = (lod == LodMode::Auto).then(|| build_lod(scene, bake));
        let mesh =
            upload_scene(&ctx.device, &ctx.queue, scene, bake, levels).map_err(|e| anyhow!("{}: {e}", scene.source))?;
        Ok(UploadedScene { ctx, mesh })
    }

    /// A renderer for `format` with the tables `view` names (the embedded ones by default).
    pub fn renderer(&self, format: wgpu::TextureFormat, view: &ViewArgs) -> anyhow::Result<Renderer> {
        let luts = ambient_render::default_lut::load_with(view.lut.as_deref(), view.cone_lut.as_deref())?;
        Ok(Renderer::new(&self.ctx.device, &self.ctx.queue, &luts, format)?)
    }

    /// Renders `frame` at `factor`² samples per pixel (an ordered grid: the image rendered `factor`
    /// times larger, averaged over `factor × factor` blocks), so silhouettes are box-filtered like
    /// the reference's jittered samples. Alpha becomes the covered fraction.
    pub fn render_supersampled(
        &self,
        renderer: &Renderer,
        frame: &Frame,
        size: (u32, u32),
        factor: u32,
    ) -> anyhow::Result<Image> {
        let big = self.render(renderer, frame, (size.0 * factor, size.1 * factor))?;
        let (w, h, f) = (size.0 as usize, size.1 as usize, factor as usize);
        let mut pixels = vec![[0.0f32; 4]; w * h];
        for (i, row) in pixels.chunks_exact_mut(w).enumerate() {
            for (j, out) in row.iter_mut().enumerate() {
                for y in 0..f {
                    for x in 0..f {
                        let p = big.pixels[(i * f + y) * w * f + j * f + x];
                        for k in 0..4 {
                            out[k] += p[k];
                        }
                    }
                }
                *out = out.map(|v| v / (f * f) as f32);
            }
        }
        Ok(Image { width: size.0, height: size.1, pixels })
    }

    /// Renders `frame` at `size` into `format` and reads it back.
    pub fn render(&self, renderer: &Renderer, frame: &Frame, size: (u32, u32)) -> anyhow::Result<Image> {
        let bytes = u64::from(size.0) * u64::from(size.1) * 16;
        ambient_core::budget::check(&format!("a {}x{} image", size.0, size.1), bytes)?;
        if self.mesh.has_lod() {
            let globals = renderer.globals(frame, size.0, size.1);
            if let Some(view) = frame.lod_view(&globals, size.1) {
                log::info!(
                    "levels of detail: drawing {} of {} triangles",
                    self.mesh.triangles_drawn(&view),
                    self.mesh.triangle_count()
                );
            }
        }
        Ok(readback::render_image(&self.ctx.device, &self.ctx.queue, renderer, &self.mesh, frame, size, None)?)
    }
}

/// Loads and bakes the scene the options name.
pub fn prepare(scene: Option<&Path>, bake: &BakeArgs) -> anyhow::Result<(Scene, Bake)> {
    let scene = cmd_bake::load_scene(scene, &bake.settings()?, bake.load_options())?;
    cmd_bake::bake_scene(scene, bake)
}

/// Render a baked scene headless with one model or debug view.
#[derive(clap::Args)]
pub struct Args {
    /// The scene: a .gltf or .glb file. Default: the embedded scene (assets/scenes/airliner.glb).
    scene: Option<PathBuf>,
    /// The model or debug view: traditional, lambert, phong, v-u, v-c, bent-normal, aperture, eta, n-dot-v.
    #[arg(long, default_value = "phong", value_parser = crate::name_lists::names::<Model>(&Model::NAMES))]
    model: Model,
    /// Output file: .png (the displayed sRGB image) or .exr (linear radiance before exposure).
    #[arg(long, value_name = "FILE")]
    out: PathBuf,
    #[command(flatten)]
    view: ViewArgs,
    #[command(flatten)]
    bake: BakeArgs,
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let kind = images::kind(&args.out)?;
    args.view.material()?;
    // The device first: without one, say so before baking.
    let ctx = GpuContext::headless()?;
    let (scene, bake) = prepare(args.scene.as_deref(), &args.bake)?;
    let gpu = UploadedScene::with_context(ctx, &scene, &bake, args.view.lod)?;
    let size = args.view.size.unwrap_or((1280, 720));
    let frame = args.view.frame(args.model, &gpu.mesh, size)?;
    let format = match kind {
        images::Kind::Png => renderer::DISPLAY_FORMAT,
        images::Kind::Exr => renderer::LINEAR_FORMAT,
    };
    let image = gpu.render(&gpu.renderer(format, &args.view)?, &frame, size)?;
    match kind {
        images::Kind::Png => images::write_png(&args.out, image.width, image.height, &image.pixels)?,
        images::Kind::Exr => images::write_exr(&args.out, image.width, image.height, &image.pixels)?,
    }
    status!("wrote {} ({} on {})", args.out.display(), args.model, gpu.ctx.adapter_name());
    Ok(())
}

/// The paper's Fig. 3: the same view in the three models side by side, labelled.
#[derive(clap::Args)]
pub struct FigureArgs {
    /// The scene: a .gltf or .glb file. Default: the embedded scene.
    scene: Option<PathBuf>,
    /// Output PNG.
    #[arg(long, value_name = "FILE", default_value = "fig3.png")]
    out: PathBuf,
    #[command(flatten)]
    view: ViewArgs,
    #[command(flatten)]
    bake: BakeArgs,
}

/// Height of the label band above each panel.
const LABEL_BAND: u32 = 40;

pub fn run_figure(args: &FigureArgs) -> anyhow::Result<()> {
    if images::kind(&args.out)? != images::Kind::Png {
        bail!("{}: figure3 writes a .png", args.out.display());
    }
    args.view.material()?;
    // The device first: without one, say so before baking.
    let ctx = GpuContext::headless()?;
    let (scene, bake) = prepare(args.scene.as_deref(), &args.bake)?;
    let gpu = UploadedScene::with_context(ctx, &scene, &bake, args.view.lod)?;
    let renderer = gpu.renderer(renderer::DISPLAY_FORMAT, &args.view)?;
    let (w, h) = args.view.size.unwrap_or((640, 480));
    let m = args.view.material()?;
    let mut panels = Vec::new();
    for model in Model::PAPER {
        let image = gpu.render(&renderer, &args.view.frame(model, &gpu.mesh, (w, h))?, (w, h))?;
        let label = match model {
            Model::Traditional => format!("{}: k_a·2π·i_a·V_u (k_a = {})", model.title(), m.k_a),
            Model::Lambert => format!("{}: k_d·π·i_a·V_c (k_d = {})", model.title(), m.k_d),
            _ => format!("{}: + k_s·2π·i_a·η(θ, n) (k_s = {}, n = {})", model.title(), m.k_s, m.n),
        };
        panels.push((label, image.pixels));
    }
    let image = labelled_panels(&panels, (w, h))?;
    images::save_png(&args.out, &image)?;
    status!("wrote {}", args.out.display());
    Ok(())
}

/// Panels of `w × h` display pixels (values in [0, 1]) side by side, each under its label: one
/// RGB image for figures.
pub fn labelled_panels(panels: &[(String, Vec<[f32; 4]>)], (w, h): (u32, u32)) -> anyhow::Result<image::RgbImage> {
    let count = u32::try_from(panels.len()).context("too many panels")?;
    let (fw, fh) = (count * w, h + LABEL_BAND);
    let mut rgb = vec![255u8; fw as usize * fh as usize * 3];
    for (k, (_, pixels)) in panels.iter().enumerate() {
        for i in 0..h as usize {
            for j in 0..w as usize {
                let p = pixels[i * w as usize + j];
                let o = ((i + LABEL_BAND as usize) * fw as usize + k * w as usize + j) * 3;
                for c in 0..3 {
                    rgb[o + c] = (p[c].clamp(0.0, 1.0) * 255.0).round() as u8;
                }
            }
        }
    }
    crate::cmd_plot::register_font()?;
    {
        use plotters::prelude::*;
        let root = BitMapBackend::with_buffer(&mut rgb, (fw, fh)).into_drawing_area();
        for (k, (label, _)) in panels.iter().enumerate() {
            let size = (f64::from(w) / 34.0).clamp(10.0, 22.0);
            root.draw(&Text::new(
                label.as_str(),
                (k as i32 * w as i32 + 8, (LABEL_BAND as i32 - size as i32) / 2),
                (crate::cmd_plot::FONT, size).into_font().color(&BLACK),
            ))
            .map_err(|e| anyhow!("drawing the labels: {e}"))?;
        }
        root.present().map_err(|e| anyhow!("drawing the labels: {e}"))?;
    }
    image::RgbImage::from_raw(fw, fh, rgb).context("internal error: figure buffer size")
}
