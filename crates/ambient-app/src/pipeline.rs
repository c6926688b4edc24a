//! The service layer the commands and the viewer share: load a scene, bake it, upload it.
//! [`load_scene`] reads a file (or the embedded scene) and subdivides it as the settings ask;
//! [`bake`] runs [`ambient_bake::bake_scene`] (the stored bake, the cache, refinement) with a
//! terminal progress bar and reports on the log where the bake came from; [`prepare`] is the two;
//! [`build_lod`], [`upload_scene`] and [`UploadedScene`] put a baked scene on the GPU.

use std::path::Path;

use ambient_bake::cache::CacheOutcome;
use ambient_bake::scene_bake::{SceneBake, Source};
use ambient_bake::{Bake, BakeRequest};
use ambient_core::lod::LodMesh;
use ambient_render::gpu::GpuContext;
use ambient_render::readback::{self, Image};
use ambient_render::renderer::{self, Frame, GpuMesh, GpuVertex, Renderer};
use ambient_scene::settings::ValidSettings;
use ambient_scene::{LoadOptions, Scene};
use anyhow::anyhow;

use crate::options::{BakeArgs, LodMode, ViewArgs};

/// Loads `path` (`None`: the embedded default scene) and subdivides it as the settings ask.
pub fn load_scene(path: Option<&Path>, settings: &ValidSettings, options: LoadOptions) -> anyhow::Result<Scene> {
    let scene = match path {
        Some(p) => ambient_scene::load_with(p, options)?,
        None => ambient_scene::scenes::default_scene()?,
    };
    match settings.max_edge {
        Some(l) => ambient_scene::subdivide(&scene, l).map_err(|e| anyhow!("{}: {e}", scene.source)),
        None => Ok(scene),
    }
}

/// Bakes `scene` as `request` asks, with a terminal progress bar, and reports on the log where
/// the bake came from. Returns the scene the bake belongs to (refined where the request refines
/// and the bake is not the file's own).
pub fn bake(scene: Scene, request: &BakeRequest) -> anyhow::Result<(Scene, Bake)> {
    let bar = indicatif::ProgressBar::new(scene.vertex_count() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("baking {bar:40} {pos}/{len} vertices, {per_sec}, ETA {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let progress = |done: usize, _total: usize| {
        bar.set_position(done as u64);
        true
    };
    let done = ambient_bake::bake_scene(scene, request, &progress);
    bar.finish_and_clear();
    let done = done?;
    report(&done, request);
    Ok((done.scene, done.bake))
}

/// What [`bake`] says on the log about a finished bake.
fn report(done: &SceneBake, request: &BakeRequest) {
    if let Some(stats) = done.refined.filter(|s| s.passes > 0) {
        log::info!(
            "refined {} → {} vertices in {} passes ({} baked now, the rest cached)",
            stats.vertices_before,
            stats.vertices_after,
            stats.passes,
            stats.baked
        );
    }
    match &done.source {
        Source::Stored { matches: true, .. } => log::info!("{}: using the bake stored in the file", done.scene.source),
        Source::Stored { recorded, .. } => log::info!(
            "{}: using the bake stored in the file (made with {}); --rebake bakes with the settings given",
            done.scene.source,
            recorded.map_or_else(|| "unrecorded settings".to_owned(), |s| s.to_string())
        ),
        Source::Baked(CacheOutcome::Hit(path)) => log::info!("reused the cached bake {}", path.display()),
        Source::Baked(CacheOutcome::Baked { reason, stored }) => {
            log::info!(
                "baked {} vertices with {} rays each in {:.2} s ({:.2} Mrays/s)",
                done.bake.stats.vertices,
                request.settings.rays,
                done.bake.stats.trace.as_secs_f64(),
                done.bake.stats.mrays_per_s()
            );
            match (reason, stored) {
                (Some(r), Some(_)) => log::warn!("the cached bake was not usable and was replaced: {r}"),
                (Some(r), None) => log::warn!("the cached bake was not usable (and could not be replaced): {r}"),
                _ => {}
            }
            if let Some(p) = stored {
                log::debug!("cached as {}", p.display());
            }
        }
    }
}

/// Loads and bakes the scene the options name (the file's own stored bake unless `--rebake`).
pub fn prepare(scene: Option<&Path>, args: &BakeArgs) -> anyhow::Result<(Scene, Bake)> {
    let request = args.request(true)?;
    let scene = load_scene(scene, &request.settings, args.load_options())?;
    bake(scene, &request)
}

/// What a render holds at once per pixel (the target and its depth in lavapipe's host memory, the
/// readback's staging buffer, the image read back): a 16384×8192 render peaked at 29.4 bytes a
/// pixel over the scene (the estimate had been 16, and let it pass a limit by 1.9×).
pub const RENDER_BYTES_PER_PIXEL: u64 = 32;

/// Refuses a figure of `panels` panels of `size` whose memory passes the limit: every panel kept
/// (16 bytes a pixel) and the figure's RGB and its PNG (6), beside one panel's render.
pub fn check_figure(panels: u64, size: (u32, u32)) -> anyhow::Result<()> {
    let pixels = u64::from(size.0) * u64::from(size.1);
    let what = format!("a figure of {panels} panels of {}x{}", size.0, size.1);
    Ok(ambient_core::budget::check(&what, pixels * (panels * 22 + RENDER_BYTES_PER_PIXEL))?)
}

/// The GPU vertices of a baked scene.
pub fn gpu_vertices(scene: &Scene, bake: &Bake) -> Vec<GpuVertex> {
    renderer::interleave(&scene.positions, &scene.normals, &scene.colors, &scene.uvs, &bake.vertices)
}

/// The triangles to draw (`Scene::drawn_triangles`: repeats left out) and their surfaces
/// (materials; the default material after the scene's own).
fn drawn(scene: &Scene) -> (Vec<[u32; 3]>, Vec<u32>) {
    let default = scene.materials.len() as u32;
    let per_instance: Vec<u32> = scene.instances.iter().map(|i| i.material.unwrap_or(default)).collect();
    let keep = scene.drawn_triangles();
    let instance_of = scene.triangle_instances();
    (0..scene.triangles.len())
        .filter(|&t| keep[t])
        .map(|t| (scene.triangles[t], per_instance[instance_of[t] as usize]))
        .unzip()
}

/// The levels of detail of a baked scene: built once and cached beside the bakes
/// (`ambient_scene::lod`).
pub fn build_lod(scene: &Scene, bake: &Bake) -> LodMesh {
    let (triangles, surface_of) = drawn(scene);
    let input = ambient_scene::lod::LodInput {
        positions: &scene.positions,
        normals: &scene.normals,
        uvs: &scene.uvs,
        baked: &bake.vertices,
        triangles: &triangles,
        surface_of: &surface_of,
    };
    let started = std::time::Instant::now();
    let levels = ambient_scene::lod::build_cached(&input, ambient_bake::cache::cache_dir().as_deref());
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
    let vertices = gpu_vertices(scene, bake);
    let plain = || {
        let (triangles, surface_of) = drawn(scene);
        GpuMesh::with_surfaces(device, &vertices, &triangles, &surface_of, surfaces())
    };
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

    /// A renderer for `format` with the tables `view` names (the embedded ones by default) and the
    /// environment map of `--env`.
    pub fn renderer(&self, format: wgpu::TextureFormat, view: &ViewArgs) -> anyhow::Result<Renderer> {
        let luts = ambient_render::default_lut::load_with(view.lut.as_deref(), view.cone_lut.as_deref())?;
        let mut renderer = Renderer::new(&self.ctx.device, &self.ctx.queue, &luts, format)?;
        if let Some(env) = view.load_environment()? {
            renderer.set_environment(&self.ctx.device, &self.ctx.queue, Some(env));
        }
        Ok(renderer)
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
        let pixels = ambient_core::image_metrics::box_filter(&big.pixels, size, factor);
        Ok(Image { width: size.0, height: size.1, pixels })
    }

    /// Renders `frame` at `size` into `format` and reads it back.
    pub fn render(&self, renderer: &Renderer, frame: &Frame, size: (u32, u32)) -> anyhow::Result<Image> {
        let bytes = u64::from(size.0) * u64::from(size.1) * RENDER_BYTES_PER_PIXEL;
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
