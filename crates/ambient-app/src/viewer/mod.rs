//! `ambient view` (and `ambient` with no arguments): the interactive viewer — a winit window, a
//! wgpu surface, the scene renderer in the 3D region and an egui side panel with the models,
//! parameters, bake settings, a background re-bake with progress and Cancel, file opening, camera,
//! frame time and screenshots.
//!
//! Loading and baking run on a worker thread (a rayon pool one thread smaller than the machine, so
//! the UI thread keeps a core); the window keeps drawing the old scene until the new one is ready.
//! With no display server the viewer says so and renders the default scene to a PNG instead.
//!
//! The rooms: `shell` (winit's application handler: init, resize, input, render), `frame` (one
//! frame in named steps), `panel` (the egui side panel), `orbit` (the camera), `settings` (what
//! persists), `jobs` (background loading and baking), `gfx` (window, surface, renderer, panel
//! cache), `script` (scripted runs for tests and benchmarks), `screenshot`.

use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::time::Instant;

use ambient_bake::bake::BakeSettings;
use ambient_core::models::Model;
use ambient_render::renderer::{self, GpuMesh};
use anyhow::Context;
use glam::Vec3;
use winit::event::MouseButton;
use winit::event_loop::{EventLoop, EventLoopProxy};

use crate::options::{BakeArgs, LodMode, ViewArgs};
use crate::pipeline;

mod frame;
mod gfx;
mod jobs;
mod orbit;
mod panel;
mod screenshot;
mod script;
mod settings;
mod shell;

use gfx::{Gfx, install_fonts};
use jobs::{Job, Outcome, Wake, start_job};
use orbit::Orbit;
use settings::{Settings, load_settings};

/// Width of the side panel in logical pixels.
pub const PANEL_WIDTH: f32 = 300.0;

/// `K:MODEL`.
fn parse_switch(s: &str) -> Result<(u32, Model), String> {
    let (k, m) = s.split_once(':').ok_or_else(|| format!("'{s}': expected FRAME:MODEL, e.g. 10:lambert"))?;
    let k = k.parse::<u32>().map_err(|_| format!("'{s}': the frame must be a whole number"))?;
    Ok((k, m.parse::<Model>().map_err(|e| e.to_string())?))
}

/// Open the interactive viewer.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    /// The scene: a .gltf or .glb file. Default: the embedded scene.
    pub scene: Option<PathBuf>,
    /// The model shown first (default: the last one used, else phong).
    #[arg(long, value_parser = crate::name_lists::names::<Model>(&Model::NAMES))]
    pub model: Option<Model>,
    /// Run this many frames once the scene is ready, then exit (for tests and benchmarks; settings
    /// are then neither read nor written); the last waits for a bake in flight. At least 1: a
    /// screenshot of no frame would show no scene.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    pub frames: Option<u32>,
    /// With --frames: write the last frame, panel included, to this PNG.
    #[arg(long, value_name = "FILE", requires = "frames")]
    pub screenshot: Option<PathBuf>,
    /// With --frames: switch to MODEL at frame K.
    #[arg(long, value_name = "K:MODEL", value_parser = parse_switch, requires = "frames")]
    pub switch_model_at: Option<(u32, Model)>,
    /// With --frames: start a fresh re-bake (bypassing the cache) at frame K, to measure the frame
    /// time while a bake runs.
    #[arg(long, value_name = "K", requires = "frames")]
    pub rebake_at: Option<u32>,
    /// With --frames: turn the sky by DEG every frame (to measure the frame time while the
    /// environment rotates).
    #[arg(long, value_name = "DEG", requires = "frames", allow_hyphen_values = true)]
    pub spin_env: Option<f32>,
    /// Render with the η table generated into DIR (`ambient lut --out DIR`).
    #[arg(long, value_name = "DIR")]
    pub lut: Option<PathBuf>,
    /// Render with the cone table generated into DIR (`ambient lut --kind cone --out DIR`).
    #[arg(long, value_name = "DIR")]
    pub cone_lut: Option<PathBuf>,
    /// Levels of detail at the start (the panel switches them): `auto` or `off` (every triangle).
    #[arg(long, value_name = "MODE", default_value = "auto")]
    pub lod: LodMode,
    /// Light the scene with this environment map (.hdr or .exr; `built-in`: the sky written in
    /// code) instead of the uniform sky; the panel switches it.
    #[arg(long, value_name = "FILE")]
    pub env: Option<PathBuf>,
    /// The environment's rotation about +Y in degrees.
    #[arg(long, value_name = "DEG", allow_hyphen_values = true)]
    pub env_rotation: Option<f32>,
    /// The environment's intensity.
    #[arg(long, value_name = "X", allow_hyphen_values = true)]
    pub env_intensity: Option<f32>,
    /// Window size in logical pixels.
    #[arg(long, value_name = "WxH", value_parser = crate::options::parse_size, default_value = "1280x720")]
    pub window: (u32, u32),
    #[command(flatten)]
    pub bake: BakeArgs,
}

impl Args {
    /// The options of a plain `ambient view`.
    pub fn defaults() -> Args {
        #[derive(clap::Parser)]
        struct Only {
            #[command(flatten)]
            view: Args,
        }
        <Only as clap::Parser>::parse_from(["ambient"]).view
    }
}

/// The viewer's state: options, remembered settings, the scene on the GPU, the job in progress,
/// the camera, input, and frame-time bookkeeping.
struct App {
    args: Args,
    persist: bool,
    settings: Settings,
    model: Model,
    egui: egui::Context,
    gfx: Option<Gfx>,
    proxy: EventLoopProxy<Wake>,
    mesh: Option<(GpuMesh, (Vec3, Vec3))>,
    scene_label: String,
    scene_path: Option<PathBuf>,
    path_field: String,
    /// The panel's environment-map path field.
    sky_field: String,
    /// The sky the renderer holds now ([`Settings::sky`] once loaded).
    sky_shown: String,
    /// The map of `--env`, read before the window opened, until it is uploaded.
    preloaded_sky: Option<(String, ambient_core::environment::Environment)>,
    job: Option<Job>,
    error: Option<String>,
    status: String,
    orbit: Option<Orbit>,
    /// The 3D region in physical pixels `(x, y, w, h)`.
    region: [f32; 4],
    drag: Option<(MouseButton, (f64, f64))>,
    cursor: (f64, f64),
    last_frame: Option<Instant>,
    frame_ms: f32,
    frames_ready: u32,
    frame_times: Vec<f32>,
    exit: Option<anyhow::Result<()>>,
    pending_free: Vec<egui::TextureId>,
    shown_ms: f32,
    shown_at: Option<Instant>,
    baking_times: Vec<f32>,
    /// The panel on screen is older than what it would show now (drawn again within
    /// `frame::PANEL_REFRESH`).
    panel_stale: bool,
    /// Frames in a row the surface gave no image for (`frame::MAX_SKIPPED` ends a scripted run).
    skipped_frames: u32,
}

/// Runs the viewer; without a display, renders the default view to a PNG instead.
pub fn run(args: &Args) -> anyhow::Result<()> {
    if let Some(r) = args.env_rotation.filter(|r| !r.is_finite()) {
        anyhow::bail!("--env-rotation {r}: must be finite");
    }
    if let Some(k) = args.env_intensity.filter(|k| !(k.is_finite() && *k >= 0.0)) {
        anyhow::bail!("--env-intensity {k}: must be finite and >= 0");
    }
    if let Some(shot) = &args.screenshot {
        ambient_core::atomic::check_destination(shot)?;
    }
    // The map of --env is read now, so that a bad file ends the command before a window opens.
    let preloaded_sky = match &args.env {
        Some(p) => Some((p.display().to_string(), crate::options::read_environment(p)?)),
        None => None,
    };
    let event_loop = match EventLoop::<Wake>::with_user_event().build() {
        Ok(l) => l,
        Err(e) => return no_display(args, &e.to_string()),
    };
    let persist = args.frames.is_none();
    let mut settings = if persist { load_settings() } else { Settings::default() };
    // Command-line bake options override the remembered ones when given; scripted runs use them alone.
    if !persist || args.bake.rays != BakeSettings::default().rays {
        settings.rays = args.bake.rays;
    }
    if !persist || args.bake.max_distance.is_some() {
        settings.max_distance = args.bake.max_distance;
    }
    if !persist || args.bake.max_edge.is_some() {
        settings.max_edge = args.bake.max_edge;
    }
    if !persist || args.lod != LodMode::Auto {
        settings.lod_off = args.lod == LodMode::Off;
    }
    if !persist || args.env.is_some() {
        settings.sky = args.env.as_ref().map_or(settings::UNIFORM.into(), |p| p.display().to_string());
    }
    if let Some(r) = args.env_rotation.or((!persist).then_some(0.0)) {
        settings.env_rotation = r;
    }
    if let Some(k) = args.env_intensity.or((!persist).then_some(1.0)) {
        settings.env_intensity = k;
    }
    let model = args.model.or_else(|| Model::from_name(&settings.model)).unwrap_or(Model::Phong);
    let egui = egui::Context::default();
    install_fonts(&egui);
    let mut app = App {
        args: args.clone(),
        persist,
        settings,
        model,
        egui,
        gfx: None,
        proxy: event_loop.create_proxy(),
        mesh: None,
        scene_label: "loading…".into(),
        scene_path: None,
        path_field: args.scene.as_ref().map(|p| p.display().to_string()).unwrap_or_default(),
        sky_field: args.env.as_ref().map(|p| p.display().to_string()).unwrap_or_default(),
        sky_shown: settings::UNIFORM.into(),
        preloaded_sky,
        job: None,
        error: None,
        status: String::new(),
        orbit: None,
        region: [0.0, 0.0, 1.0, 1.0],
        drag: None,
        cursor: (0.0, 0.0),
        last_frame: None,
        frame_ms: 0.0,
        frames_ready: 0,
        frame_times: Vec::new(),
        exit: None,
        pending_free: Vec::new(),
        shown_ms: 0.0,
        shown_at: None,
        baking_times: Vec::new(),
        panel_stale: false,
        skipped_frames: 0,
    };
    event_loop.run_app(&mut app).context("running the window's event loop")?;
    app.exit.unwrap_or(Ok(()))
}

/// No display server: say so and render the default view headless.
fn no_display(args: &Args, why: &str) -> anyhow::Result<()> {
    eprintln!("no display server is reachable ({why}); rendering the view to a PNG instead");
    let out = args.screenshot.clone().unwrap_or_else(|| PathBuf::from("ambient-view.png"));
    let (scene, bake) = pipeline::prepare(args.scene.as_deref(), &args.bake)?;
    let gpu = pipeline::UploadedScene::new(&scene, &bake, args.lod)?;
    let size = args.window;
    let model = args.model.unwrap_or(Model::Phong);
    let view = ViewArgs::defaults();
    let view = ViewArgs { lut: args.lut.clone(), cone_lut: args.cone_lut.clone(), lod: args.lod, ..view };
    let image =
        gpu.render(&gpu.renderer(renderer::DISPLAY_FORMAT, &view)?, &view.frame(model, &gpu.mesh, size)?, size)?;
    crate::images::write_png(&out, size.0, size.1, &image.pixels)?;
    status!("wrote {} ({model} on {})", out.display(), gpu.ctx.adapter_name());
    Ok(())
}

impl App {
    /// Starts loading and baking `path` (`None`: the embedded scene), cancelling a job in progress.
    /// `rebake`: bake even when the file carries a bake (the Re-bake button); a newly opened file's
    /// own bake is used as it is.
    pub(super) fn start(&mut self, path: Option<PathBuf>, rebake: bool) {
        if let Some(job) = &self.job {
            job.cancel.store(true, Ordering::Relaxed);
        }
        let settings = BakeSettings {
            rays: self.settings.rays,
            max_distance: self.settings.max_distance,
            offset: self.args.bake.offset,
            max_edge: self.settings.max_edge,
        };
        let settings = match settings.validate() {
            Ok(s) => s,
            Err(e) => {
                self.error = Some(e.to_string());
                return;
            }
        };
        let request = ambient_bake::BakeRequest {
            settings,
            refine: self.args.bake.refine(),
            cache_dir: ambient_bake::cache::cache_dir(),
            reuse_cache: !self.args.bake.no_cache,
            use_stored: !(rebake || self.args.bake.rebake),
        };
        self.job = Some(start_job(path, request, self.args.bake.load_options(), self.proxy.clone()));
    }

    /// Uploads the sky the settings ask for when it is not the one shown: an unreadable map is an
    /// error in the panel, and the sky falls back to the uniform one.
    pub(super) fn sync_sky(&mut self, gfx: &mut Gfx) {
        if self.settings.sky == self.sky_shown {
            return;
        }
        let sky = self.settings.sky.clone();
        let env = match self.preloaded_sky.take() {
            _ if sky == settings::UNIFORM => Ok(None),
            Some((name, env)) if name == sky => Ok(Some(env)),
            _ => crate::options::read_environment(std::path::Path::new(&sky)).map(Some),
        };
        match env {
            Ok(env) => {
                gfx.renderer.set_environment(&gfx.gpu.device, &gfx.gpu.queue, env.as_ref());
                self.sky_shown = sky;
            }
            Err(e) => {
                self.error = Some(format!("{e:#}"));
                self.settings.sky = self.sky_shown.clone();
            }
        }
    }

    /// How the sky lights a frame: `None` under the uniform sky.
    pub(super) fn env_light(&self) -> Option<renderer::EnvLight> {
        (self.sky_shown != settings::UNIFORM).then_some(renderer::EnvLight {
            rotation_deg: self.settings.env_rotation,
            intensity: self.settings.env_intensity,
        })
    }

    /// Picks up a finished job.
    pub(super) fn poll_job(&mut self) {
        let Some(job) = &self.job else { return };
        let Ok(result) = job.result.try_recv() else { return };
        let what = job.what.clone();
        self.job = None;
        match result {
            Outcome::Loaded(loaded) => {
                let Some(gfx) = &self.gfx else { return };
                let loaded = *loaded;
                match pipeline::upload_scene(
                    &gfx.gpu.device,
                    &gfx.gpu.queue,
                    &loaded.scene,
                    &loaded.bake,
                    Some(loaded.lod),
                ) {
                    Ok(mesh) => {
                        let (bounds, view) = (mesh.bounds, mesh.default_view);
                        let new_scene = loaded.path != self.scene_path || self.mesh.is_none();
                        self.mesh = Some((mesh, bounds));
                        if new_scene || self.orbit.is_none() {
                            self.orbit = Some(Orbit::start(view, bounds, self.region[2] / self.region[3].max(1.0)));
                        }
                        self.scene_label = loaded.scene.source.clone();
                        self.scene_path = loaded.path;
                        self.status = format!(
                            "{} vertices, {} triangles, {} rays per vertex",
                            loaded.scene.vertex_count(),
                            loaded.scene.triangles.len(),
                            self.settings.rays
                        );
                        log::info!("{}: {}", self.scene_label, self.status);
                        self.error = None;
                    }
                    Err(e) => self.error = Some(format!("{}: {e}", loaded.scene.source)),
                }
            }
            Outcome::Cancelled => self.status = format!("cancelled: {what}"),
            Outcome::Failed(e) => self.error = Some(e),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn switch_argument_parses() {
        assert_eq!(parse_switch("10:lambert"), Ok((10, Model::Lambert)));
        assert!(parse_switch("lambert").is_err());
        assert!(parse_switch("x:phong").is_err());
        assert!(parse_switch("3:glossy").unwrap_err().contains("unknown value 'glossy'"));
    }
}
