//! `ambient view` (and `ambient` with no arguments): the interactive viewer — a winit window, a
//! wgpu surface, the scene renderer in the 3D region and an egui side panel with the models,
//! parameters, bake settings, a background re-bake with progress and Cancel, file opening, camera,
//! frame time and screenshots.
//!
//! Loading and baking run on a worker thread (a rayon pool one thread smaller than the machine, so
//! the UI thread keeps a core); the window keeps drawing the old scene until the new one is ready.
//! With no display server the viewer says so and renders the default scene to a PNG instead.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, mpsc};
use std::time::{Duration, Instant};

use ambient_bake::bake::BakeSettings;
use ambient_bake::{Bake, Scene};
use ambient_core::camera::{self, Camera};
use ambient_core::models::{Material, Model};
use ambient_render::gpu::GpuContext;
use ambient_render::renderer::{self, Frame, GpuMesh, Renderer};
use anyhow::{Context, anyhow};
use glam::Vec3;
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop, EventLoopProxy};
use winit::keyboard::{Key, NamedKey};
use winit::window::{Window, WindowId};

use crate::cmd_bake::{self, BakeArgs};
use crate::cmd_render::gpu_vertices;

/// Width of the side panel in logical pixels.
pub const PANEL_WIDTH: f32 = 300.0;

/// `K:MODEL`.
fn parse_switch(s: &str) -> Result<(u32, Model), String> {
    let (k, m) = s.split_once(':').ok_or_else(|| format!("'{s}': expected FRAME:MODEL, e.g. 10:lambert"))?;
    let k = k.parse::<u32>().map_err(|_| format!("'{s}': the frame must be a whole number"))?;
    Ok((k, m.parse::<Model>()?))
}

/// Open the interactive viewer.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    /// The scene: a .gltf or .glb file. Default: the embedded scene.
    pub scene: Option<PathBuf>,
    /// The model shown first (default: the last one used, else phong).
    #[arg(long)]
    pub model: Option<Model>,
    /// Run this many frames once the scene is ready, then exit (for tests and benchmarks; settings
    /// are then neither read nor written).
    #[arg(long, value_name = "N")]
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
    /// Window size in logical pixels.
    #[arg(long, value_name = "WxH", value_parser = crate::cmd_render::parse_size, default_value = "1280x720")]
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

/// What persists between runs (`viewer.json` in the user's config folder).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
struct Settings {
    model: String,
    i_a: f32,
    k_a: f32,
    k_d: f32,
    k_s: f32,
    n: f32,
    exposure: f32,
    vertex_colors: bool,
    rays: u32,
    max_distance: Option<f32>,
    max_edge: Option<f32>,
}

impl Default for Settings {
    fn default() -> Self {
        let m = Material::default();
        Settings {
            model: Model::Phong.name().into(),
            i_a: m.i_a,
            k_a: m.k_a,
            k_d: m.k_d,
            k_s: m.k_s,
            n: m.n,
            exposure: 1.0,
            vertex_colors: false,
            rays: BakeSettings::default().rays,
            max_distance: None,
            max_edge: None,
        }
    }
}

fn settings_path() -> Option<PathBuf> {
    dirs::config_dir().map(|d| d.join("ambient").join("viewer.json"))
}

fn load_settings() -> Settings {
    let Some(path) = settings_path() else { return Settings::default() };
    match std::fs::read_to_string(&path) {
        Ok(text) => serde_json::from_str(&text).unwrap_or_else(|e| {
            log::warn!("{}: unreadable viewer settings, using defaults: {e}", path.display());
            Settings::default()
        }),
        Err(_) => Settings::default(),
    }
}

fn save_settings(s: &Settings) {
    let Some(path) = settings_path() else { return };
    let result = path
        .parent()
        .map_or(Ok(()), std::fs::create_dir_all)
        .and_then(|()| std::fs::write(&path, serde_json::to_string_pretty(s).unwrap_or_default()));
    if let Err(e) = result {
        log::warn!("{}: could not save the viewer settings: {e}", path.display());
    }
}

/// An orbit camera around a target.
#[derive(Clone, Copy, Debug)]
struct Orbit {
    target: Vec3,
    yaw: f32,
    pitch: f32,
    distance: f32,
    scale: f32,
}

impl Orbit {
    /// The default framing of `bounds` for an aspect ratio (the same camera `ambient render` uses).
    fn frame(bounds: (Vec3, Vec3), aspect: f32) -> Orbit {
        let dir = camera::default_view_direction();
        let cam = Camera::frame(bounds.0, bounds.1, dir, camera::DEFAULT_FOV_DEG, aspect);
        Orbit {
            target: cam.target,
            yaw: dir.x.atan2(dir.z),
            pitch: dir.y.asin(),
            distance: (cam.eye - cam.target).length(),
            scale: (bounds.1 - bounds.0).length().max(1e-6),
        }
    }

    fn camera(&self) -> Camera {
        let (sp, cp) = self.pitch.sin_cos();
        let (sy, cy) = self.yaw.sin_cos();
        let dir = Vec3::new(cp * sy, sp, cp * cy);
        Camera {
            eye: self.target + dir * self.distance,
            target: self.target,
            up: Vec3::Y,
            fov_y_deg: camera::DEFAULT_FOV_DEG,
        }
    }

    fn rotate(&mut self, dx: f32, dy: f32) {
        self.yaw -= dx * 0.01;
        self.pitch = (self.pitch + dy * 0.01).clamp(-1.55, 1.55);
    }

    fn pan(&mut self, dx: f32, dy: f32, height_px: f32) {
        let (r, u, _) = self.camera().basis();
        let per_px = 2.0 * self.distance * (0.5 * camera::DEFAULT_FOV_DEG.to_radians()).tan() / height_px.max(1.0);
        self.target += (-r * dx + u * dy) * per_px;
    }

    fn zoom(&mut self, steps: f32) {
        self.distance = (self.distance * 0.9f32.powf(steps)).clamp(1e-3 * self.scale, 100.0 * self.scale);
    }
}

/// A load-and-bake job on the worker thread.
struct Job {
    done: Arc<AtomicUsize>,
    total: Arc<AtomicUsize>,
    cancel: Arc<AtomicBool>,
    result: mpsc::Receiver<Result<Loaded, String>>,
    what: String,
}

struct Loaded {
    scene: Scene,
    bake: Bake,
    path: Option<PathBuf>,
}

/// Wakes the event loop from the worker.
#[derive(Debug)]
struct Wake;

fn start_job(path: Option<PathBuf>, settings: BakeSettings, no_cache: bool, proxy: EventLoopProxy<Wake>) -> Job {
    let done = Arc::new(AtomicUsize::new(0));
    let total = Arc::new(AtomicUsize::new(0));
    let cancel = Arc::new(AtomicBool::new(false));
    let (tx, rx) = mpsc::channel();
    let what = path.as_ref().map_or_else(|| "the default scene".to_owned(), |p| p.display().to_string());
    let (d, t, c) = (done.clone(), total.clone(), cancel.clone());
    std::thread::spawn(move || {
        background_priority();
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get().saturating_sub(1).max(1));
        let work = || -> anyhow::Result<Loaded> {
            let scene = cmd_bake::load_scene(path.as_deref(), &settings)?;
            t.store(scene.vertex_count(), Ordering::Relaxed);
            let last_wake = std::sync::Mutex::new(Instant::now());
            let progress = |done: usize, _total: usize| {
                d.store(done, Ordering::Relaxed);
                if let Ok(mut w) = last_wake.lock()
                    && w.elapsed() > Duration::from_millis(50)
                {
                    *w = Instant::now();
                    let _ = proxy.send_event(Wake);
                }
                !c.load(Ordering::Relaxed)
            };
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .start_handler(|_| background_priority())
                .build()?;
            let dir = ambient_bake::cache::cache_dir();
            let (bake, _) = pool.install(|| {
                ambient_bake::cache::bake_cached(&scene, &settings, dir.as_deref(), !no_cache, &progress)
            })?;
            Ok(Loaded { scene, bake, path })
        };
        let _ = tx.send(work().map_err(|e| format!("{e:#}")));
        let _ = proxy.send_event(Wake);
    });
    Job { done, total, cancel, result: rx, what }
}

/// Moves the calling thread to the background: Linux's `SCHED_IDLE` class, which runs only when no
/// normal thread wants the CPU (elsewhere: the lowest priority). The loading and baking threads use
/// it, so that the window's thread and the software rasteriser's threads are never made to wait for
/// the bake: a frame while a bake runs costs what it costs without one, and the bake takes the CPU
/// time the frames leave. Lowering one's own priority needs no privileges; a refusal is logged.
/// `AMBIENT_BAKE_NORMAL_PRIORITY=1` keeps the normal priority (the benchmark's baseline).
fn background_priority() {
    if std::env::var_os("AMBIENT_BAKE_NORMAL_PRIORITY").is_some_and(|v| v == "1") {
        return;
    }
    #[cfg(target_os = "linux")]
    let result = {
        use thread_priority::unix::{
            NormalThreadSchedulePolicy, ThreadSchedulePolicy, set_thread_priority_and_policy, thread_native_id,
        };
        set_thread_priority_and_policy(
            thread_native_id(),
            thread_priority::ThreadPriority::Min,
            ThreadSchedulePolicy::Normal(NormalThreadSchedulePolicy::Idle),
        )
    };
    #[cfg(not(target_os = "linux"))]
    let result = thread_priority::set_current_thread_priority(thread_priority::ThreadPriority::Min);
    if let Err(e) = result {
        log::warn!("could not lower the bake thread's priority: {e:?}");
    }
}

/// The window and everything drawn into it.
struct Gfx {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    gpu: GpuContext,
    renderer: Renderer,
    depth: wgpu::TextureView,
    egui_renderer: egui_wgpu::Renderer,
    egui_state: egui_winit::State,
    can_capture: bool,
    /// The swapchain accepts copies (for the cached panel).
    can_copy: bool,
    panel_cache: Option<PanelCache>,
}

/// The egui panel drawn once into a texture of the window's size and format.
struct PanelCache {
    texture: wgpu::Texture,
    view: wgpu::TextureView,
    /// [`ui_key`] of what it holds.
    key: u64,
}

impl PanelCache {
    fn new(device: &wgpu::Device, config: &wgpu::SurfaceConfiguration) -> PanelCache {
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("panel cache"),
            size: wgpu::Extent3d { width: config.width, height: config.height, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: config.format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = texture.create_view(&Default::default());
        PanelCache { texture, view, key: 0 }
    }
}

/// A hash of egui's triangles and the window size: equal keys draw equal panels.
fn ui_key(jobs: &[egui::ClippedPrimitive], size: [u32; 2]) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    size.hash(&mut h);
    for job in jobs {
        for v in [job.clip_rect.min.x, job.clip_rect.min.y, job.clip_rect.max.x, job.clip_rect.max.y] {
            v.to_bits().hash(&mut h);
        }
        if let egui::epaint::Primitive::Mesh(m) = &job.primitive {
            m.texture_id.hash(&mut h);
            m.indices.hash(&mut h);
            for v in &m.vertices {
                (v.pos.x.to_bits(), v.pos.y.to_bits(), v.uv.x.to_bits(), v.uv.y.to_bits(), v.color.to_array())
                    .hash(&mut h);
            }
        }
    }
    h.finish()
}

fn depth_view(device: &wgpu::Device, w: u32, h: u32) -> wgpu::TextureView {
    device
        .create_texture(&wgpu::TextureDescriptor {
            label: Some("window depth"),
            size: wgpu::Extent3d { width: w.max(1), height: h.max(1), depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: renderer::DEPTH_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        })
        .create_view(&Default::default())
}

impl Gfx {
    fn new(event_loop: &ActiveEventLoop, egui: &egui::Context, size: (u32, u32)) -> anyhow::Result<Gfx> {
        let window = Arc::new(
            event_loop
                .create_window(
                    Window::default_attributes()
                        .with_title("ambient — generalised ambient reflection")
                        .with_inner_size(winit::dpi::LogicalSize::new(size.0, size.1)),
                )
                .context("creating the window")?,
        );
        let instance = GpuContext::instance();
        let surface = instance.create_surface(window.clone()).context("creating the window's GPU surface")?;
        let gpu = GpuContext::with_instance(instance, Some(&surface))?;
        let caps = surface.get_capabilities(&gpu.adapter);
        let format = caps
            .formats
            .iter()
            .copied()
            .find(wgpu::TextureFormat::is_srgb)
            .or_else(|| caps.formats.first().copied())
            .ok_or_else(|| anyhow!("the window surface offers no format"))?;
        let can_capture = caps.usages.contains(wgpu::TextureUsages::COPY_SRC);
        let can_copy = caps.usages.contains(wgpu::TextureUsages::COPY_DST);
        let px = window.inner_size();
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                | if can_capture { wgpu::TextureUsages::COPY_SRC } else { wgpu::TextureUsages::empty() }
                | if can_copy { wgpu::TextureUsages::COPY_DST } else { wgpu::TextureUsages::empty() },
            format,
            width: px.width.max(1),
            height: px.height.max(1),
            present_mode: wgpu::PresentMode::AutoNoVsync,
            desired_maximum_frame_latency: 2,
            alpha_mode: caps.alpha_modes.first().copied().unwrap_or(wgpu::CompositeAlphaMode::Auto),
            view_formats: vec![],
            color_space: wgpu::SurfaceColorSpace::Auto,
        };
        surface.configure(&gpu.device, &config);
        let luts = ambient_render::default_lut::load_all()?;
        let renderer = Renderer::new(&gpu.device, &gpu.queue, &luts, format)?;
        let egui_renderer = egui_wgpu::Renderer::new(&gpu.device, format, egui_wgpu::RendererOptions::default());
        let egui_state = egui_winit::State::new(
            egui.clone(),
            egui::ViewportId::ROOT,
            &window,
            Some(window.scale_factor() as f32),
            None,
            Some(gpu.device.limits().max_texture_dimension_2d as usize),
        );
        log::info!("viewer on {} ({format:?})", gpu.adapter_name());
        let depth = depth_view(&gpu.device, config.width, config.height);
        Ok(Gfx {
            window,
            surface,
            config,
            gpu,
            renderer,
            depth,
            egui_renderer,
            egui_state,
            can_capture,
            can_copy,
            panel_cache: None,
        })
    }

    fn resize(&mut self, w: u32, h: u32) {
        if w == 0 || h == 0 {
            return;
        }
        self.config.width = w;
        self.config.height = h;
        self.surface.configure(&self.gpu.device, &self.config);
        self.depth = depth_view(&self.gpu.device, w, h);
        self.panel_cache = None;
    }
}

/// Button or key presses the panel produced this frame.
#[derive(Default)]
struct Actions {
    rebake: bool,
    cancel: bool,
    open: Option<PathBuf>,
    screenshot: bool,
    reset_camera: bool,
}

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
}

impl App {
    fn start(&mut self, path: Option<PathBuf>) {
        if let Some(job) = &self.job {
            job.cancel.store(true, Ordering::Relaxed);
        }
        let settings = BakeSettings {
            rays: self.settings.rays,
            max_distance: self.settings.max_distance,
            offset: self.args.bake.offset,
            max_edge: self.settings.max_edge,
        };
        if let Err(e) = settings.validate() {
            self.error = Some(e);
            return;
        }
        self.job = Some(start_job(path, settings, self.args.bake.no_cache, self.proxy.clone()));
    }

    fn material(&self) -> Material {
        let s = &self.settings;
        Material { i_a: s.i_a, k_a: s.k_a, k_d: s.k_d, k_s: s.k_s, n: s.n }
    }

    /// Picks up a finished job.
    fn poll_job(&mut self) {
        let Some(job) = &self.job else { return };
        let Ok(result) = job.result.try_recv() else { return };
        let what = job.what.clone();
        self.job = None;
        match result {
            Ok(loaded) => {
                let Some(gfx) = &self.gfx else { return };
                match GpuMesh::new(&gfx.gpu.device, &gpu_vertices(&loaded.scene, &loaded.bake), &loaded.scene.triangles)
                {
                    Ok(mesh) => {
                        let bounds = mesh.bounds;
                        let new_scene = loaded.path != self.scene_path || self.mesh.is_none();
                        self.mesh = Some((mesh, bounds));
                        if new_scene || self.orbit.is_none() {
                            self.orbit = Some(Orbit::frame(bounds, self.region[2] / self.region[3].max(1.0)));
                        }
                        self.scene_label = loaded.scene.source.clone();
                        self.scene_path = loaded.path;
                        self.status = format!(
                            "{} vertices, {} triangles, {} rays per vertex",
                            loaded.bake.stats.vertices, loaded.bake.stats.triangles, self.settings.rays
                        );
                        self.error = None;
                    }
                    Err(e) => self.error = Some(format!("{}: {e}", loaded.scene.source)),
                }
            }
            Err(e) if e.contains("cancelled") => self.status = format!("cancelled: {what}"),
            Err(e) => self.error = Some(e),
        }
    }

    fn panel(&mut self, ui: &mut egui::Ui, actions: &mut Actions) {
        ui.heading("ambient");
        ui.label(egui::RichText::new(&self.scene_label).small());
        ui.separator();
        ui.label("Model");
        for m in Model::REFLECTION {
            ui.radio_value(&mut self.model, m, m.title());
        }
        // The debug views by their short names, wrapped: the panel fits a 720-pixel window.
        ui.horizontal_wrapped(|ui| {
            ui.label(egui::RichText::new("debug:").small());
            for m in Model::ALL.into_iter().filter(|m| m.is_debug()) {
                ui.selectable_value(&mut self.model, m, m.name()).on_hover_text(m.title());
            }
        });
        ui.separator();
        let s = &mut self.settings;
        ui.add(egui::Slider::new(&mut s.i_a, 0.0..=4.0).text("i_a"));
        ui.add(egui::Slider::new(&mut s.k_a, 0.0..=1.0).text("k_a"));
        ui.add(egui::Slider::new(&mut s.k_d, 0.0..=1.0).text("k_d"));
        ui.add(egui::Slider::new(&mut s.k_s, 0.0..=1.0).text("k_s"));
        ui.add(egui::Slider::new(&mut s.n, 0.0..=1024.0).logarithmic(true).text("n (Phong)"));
        ui.add(egui::Slider::new(&mut s.exposure, 0.05..=20.0).logarithmic(true).text("exposure"));
        ui.checkbox(&mut s.vertex_colors, "vertex colours");
        ui.separator();
        ui.label("Bake");
        ui.add(egui::Slider::new(&mut s.rays, 2..=4096).logarithmic(true).text("rays"));
        optional_value(ui, "max distance", &mut s.max_distance, 1.0, 0.01);
        optional_value(ui, "subdivide to edge", &mut s.max_edge, 0.1, 0.005);
        match &self.job {
            Some(job) => {
                let (d, t) = (job.done.load(Ordering::Relaxed), job.total.load(Ordering::Relaxed));
                let f = if t > 0 { d as f32 / t as f32 } else { 0.0 };
                ui.add(egui::ProgressBar::new(f).text(format!("baking {d}/{t}")));
                if ui.button("Cancel").clicked() {
                    actions.cancel = true;
                }
            }
            None => {
                if ui.button("Re-bake").clicked() {
                    actions.rebake = true;
                }
            }
        }
        ui.separator();
        ui.label("Open a .gltf / .glb (or drop one here):");
        ui.horizontal(|ui| {
            ui.add(egui::TextEdit::singleline(&mut self.path_field).desired_width(200.0));
            if ui.button("Open").clicked() && !self.path_field.trim().is_empty() {
                actions.open = Some(PathBuf::from(self.path_field.trim()));
            }
        });
        if let Some(e) = &self.error {
            ui.colored_label(egui::Color32::from_rgb(220, 80, 60), e);
        }
        ui.separator();
        ui.horizontal(|ui| {
            if ui.button("Reset view (R)").clicked() {
                actions.reset_camera = true;
            }
            if ui.button("Screenshot (P)").clicked() {
                actions.screenshot = true;
            }
        });
        // Refreshed twice a second: a label that changes every frame would redraw the panel every frame.
        if self.shown_at.is_none_or(|t| t.elapsed() > Duration::from_millis(500)) {
            self.shown_ms = self.frame_ms;
            self.shown_at = Some(Instant::now());
        }
        if self.shown_ms > 0.0 {
            ui.label(format!("{:.1} ms per frame, {:.1} FPS", self.shown_ms, 1000.0 / self.shown_ms));
        } else {
            ui.label("measuring the frame time…");
        }
        ui.label(egui::RichText::new(&self.status).small());
        ui.label(egui::RichText::new("drag: orbit · right/middle drag: pan · wheel: zoom · Esc: quit").small());
    }

    fn redraw(&mut self, event_loop: &ActiveEventLoop) {
        self.poll_job();
        // Scripted runs cannot wait for a scene that failed to load.
        if self.args.frames.is_some()
            && self.mesh.is_none()
            && self.job.is_none()
            && let Some(e) = self.error.take()
        {
            self.exit = Some(Err(anyhow!(e)));
            event_loop.exit();
            return;
        }
        let Some(mut gfx) = self.gfx.take() else { return };
        let result = self.draw(&mut gfx);
        self.gfx = Some(gfx);
        if let Err(e) = result {
            self.exit = Some(Err(e));
            event_loop.exit();
            return;
        }
        if let Some(n) = self.args.frames
            && self.frames_ready >= n
        {
            self.report_frames();
            self.exit = Some(Ok(()));
            event_loop.exit();
        }
    }

    fn report_frames(&self) {
        let mut t = self.frame_times.clone();
        t.sort_by(f32::total_cmp);
        if t.is_empty() {
            return;
        }
        let mean = t.iter().sum::<f32>() / t.len() as f32;
        let [x, y, w, h] = self.region;
        println!("3D region: {x} {y} {w} {h}");
        println!(
            "frames: {}, model {}, mean frame time {mean:.2} ms ({:.1} FPS), median {:.2} ms, max {:.2} ms",
            t.len(),
            self.model,
            1000.0 / mean,
            t[t.len() / 2],
            t[t.len() - 1]
        );
        if !self.baking_times.is_empty() {
            let b = &self.baking_times;
            let mean = b.iter().sum::<f32>() / b.len() as f32;
            let max = b.iter().copied().fold(0.0f32, f32::max);
            println!("frames while baking: {}, mean frame time {mean:.2} ms, max {max:.2} ms", b.len());
        }
    }

    fn draw(&mut self, gfx: &mut Gfx) -> anyhow::Result<()> {
        let now = Instant::now();
        if let Some(last) = self.last_frame {
            let ms = (now - last).as_secs_f32() * 1000.0;
            self.frame_ms = if self.frame_ms == 0.0 { ms } else { 0.9 * self.frame_ms + 0.1 * ms };
            if self.mesh.is_some() && self.args.frames.is_some() && self.frames_ready > 0 {
                if self.job.is_some() {
                    self.baking_times.push(ms);
                } else {
                    self.frame_times.push(ms);
                }
            }
        }
        self.last_frame = Some(now);
        if self.args.rebake_at == Some(self.frames_ready) && self.job.is_none() && self.mesh.is_some() {
            self.args.bake.no_cache = true;
            self.start(self.scene_path.clone());
        }
        if let (Some(n), Some((k, m))) = (self.args.frames, self.args.switch_model_at)
            && self.frames_ready == k
            && k < n
        {
            self.model = m;
        }

        let raw = gfx.egui_state.take_egui_input(&gfx.window);
        let mut actions = Actions::default();
        let mut region_points = egui::Rect::NOTHING;
        let full = self.egui.clone().run_ui(raw, |ui| {
            egui::Panel::left("controls").exact_size(PANEL_WIDTH).resizable(false).show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| self.panel(ui, &mut actions));
            });
            region_points = ui.available_rect_before_wrap();
            if ui.input(|i| i.key_pressed(egui::Key::P) || i.key_pressed(egui::Key::F12))
                && !ui.ctx().egui_wants_keyboard_input()
            {
                actions.screenshot = true;
            }
            if ui.input(|i| i.key_pressed(egui::Key::R)) && !ui.ctx().egui_wants_keyboard_input() {
                actions.reset_camera = true;
            }
        });
        let egui::FullOutput { platform_output, mut textures_delta, shapes, pixels_per_point: ppp, viewport_output } =
            full;
        gfx.egui_state.handle_platform_output(&gfx.window, platform_output);
        // Texture uploads now, frees after this frame (or the next, if this one is skipped): egui
        // requires every delta to be applied.
        let textures_changed = !textures_delta.set.is_empty();
        for (id, deltas) in textures_delta.set.drain() {
            for delta in &deltas {
                gfx.egui_renderer.update_texture(&gfx.gpu.device, &gfx.gpu.queue, id, delta);
            }
        }
        self.pending_free.extend(textures_delta.free.drain());
        let (w, h) = (gfx.config.width as f32, gfx.config.height as f32);
        let x0 = (region_points.min.x * ppp).clamp(0.0, w);
        let y0 = (region_points.min.y * ppp).clamp(0.0, h);
        self.region = [
            x0,
            y0,
            ((region_points.max.x * ppp).min(w) - x0).max(1.0),
            ((region_points.max.y * ppp).min(h) - y0).max(1.0),
        ];

        if actions.cancel
            && let Some(job) = &self.job
        {
            job.cancel.store(true, Ordering::Relaxed);
        }
        if actions.rebake {
            self.start(self.scene_path.clone());
        }
        if let Some(p) = actions.open.take() {
            self.start(Some(p));
        }
        if actions.reset_camera
            && let Some((_, b)) = &self.mesh
        {
            self.orbit = Some(Orbit::frame(*b, self.region[2] / self.region[3]));
        }

        let frame = match gfx.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(f) => f,
            wgpu::CurrentSurfaceTexture::Suboptimal(f) => {
                drop(f);
                let size = gfx.window.inner_size();
                gfx.resize(size.width, size.height);
                return Ok(());
            }
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                let size = gfx.window.inner_size();
                gfx.resize(size.width, size.height);
                return Ok(());
            }
            // Minimized, covered, or a driver hiccup: skip this frame.
            _ => return Ok(()),
        };
        let view = frame.texture.create_view(&Default::default());
        let device = &gfx.gpu.device;
        let queue = &gfx.gpu.queue;
        let mut encoder = device.create_command_encoder(&Default::default());
        match (&self.mesh, &self.orbit) {
            (Some((mesh, bounds)), Some(orbit)) => {
                let cam = orbit.camera();
                let f = Frame {
                    camera: cam,
                    clip: cam.clip_planes(bounds.0, bounds.1),
                    model: self.model,
                    material: self.material(),
                    exposure: self.settings.exposure,
                    use_color: self.settings.vertex_colors,
                };
                let globals = f.globals(self.region[2] as u32, self.region[3] as u32);
                gfx.renderer.draw_in(
                    device,
                    queue,
                    &mut encoder,
                    (&view, &gfx.depth),
                    Some(self.region),
                    mesh,
                    &globals,
                    f.shading(),
                );
            }
            _ => {
                encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("clear"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: &view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                            store: wgpu::StoreOp::Store,
                        },
                    })],
                    depth_stencil_attachment: None,
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                });
            }
        }
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [gfx.config.width, gfx.config.height],
            pixels_per_point: ppp,
        };
        let jobs = self.egui.tessellate(shapes, ppp);
        let panel_px = self.region[0].round() as u32;
        // The panel is drawn into a cached texture only when its triangles change (or a texture
        // did), then copied into the frame: on lavapipe, drawing it costs ~13 ms, copying it ~0.
        let key = ui_key(&jobs, [gfx.config.width, gfx.config.height]);
        let cached = gfx.panel_cache.as_ref().is_some_and(|c| c.key == key) && !textures_changed;
        let extra = if cached {
            Vec::new()
        } else {
            let extra = gfx.egui_renderer.update_buffers(device, queue, &mut encoder, &jobs, &screen);
            let target = match &gfx.panel_cache {
                Some(c) if gfx.can_copy => c.view.clone(),
                _ if gfx.can_copy => {
                    let cache = PanelCache::new(device, &gfx.config);
                    let v = cache.view.clone();
                    gfx.panel_cache = Some(cache);
                    v
                }
                _ => view.clone(),
            };
            let load = if gfx.can_copy { wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT) } else { wgpu::LoadOp::Load };
            let mut pass = encoder
                .begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("egui"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: &target,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations { load, store: wgpu::StoreOp::Store },
                    })],
                    depth_stencil_attachment: None,
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                })
                .forget_lifetime();
            gfx.egui_renderer.render(&mut pass, &jobs, &screen);
            drop(pass);
            if let Some(c) = &mut gfx.panel_cache {
                c.key = key;
            }
            extra
        };
        if let (Some(c), true) = (&gfx.panel_cache, gfx.can_copy && panel_px > 0) {
            encoder.copy_texture_to_texture(
                c.texture.as_image_copy(),
                frame.texture.as_image_copy(),
                wgpu::Extent3d {
                    width: panel_px.min(gfx.config.width),
                    height: gfx.config.height,
                    depth_or_array_layers: 1,
                },
            );
        }

        if self.mesh.is_some() {
            self.frames_ready += 1;
        }
        let last_scripted = self.args.frames.is_some_and(|n| self.frames_ready >= n);
        let shot = if actions.screenshot {
            Some(screenshot_path())
        } else if last_scripted {
            self.args.screenshot.clone()
        } else {
            None
        };
        let readback = match &shot {
            Some(_) if gfx.can_capture => Some(copy_frame(device, &mut encoder, &frame.texture)),
            Some(_) => {
                self.error = Some("this window surface cannot be read back for screenshots".into());
                None
            }
            None => None,
        };
        queue.submit(extra.into_iter().chain([encoder.finish()]));
        if let (Some(path), Some((buffer, row))) = (shot, readback) {
            let result =
                save_frame(device, &buffer, row, (gfx.config.width, gfx.config.height), gfx.config.format, &path);
            match result {
                Ok(()) => {
                    println!("wrote {}", path.display());
                    self.status = format!("wrote {}", path.display());
                }
                Err(e) if last_scripted => return Err(e),
                Err(e) => self.error = Some(format!("{e:#}")),
            }
        }
        gfx.window.pre_present_notify();
        queue.present(frame);
        for id in self.pending_free.drain(..) {
            gfx.egui_renderer.free_texture(&id);
        }

        let repaint = viewport_output.get(&egui::ViewportId::ROOT).map_or(Duration::MAX, |v| v.repaint_delay);
        if self.args.frames.is_some() || self.job.is_some() || repaint.is_zero() {
            gfx.window.request_redraw();
        }
        Ok(())
    }
}

/// A checkbox that switches an optional positive setting on, with its value beside it.
fn optional_value(ui: &mut egui::Ui, label: &str, value: &mut Option<f32>, default: f32, speed: f64) {
    let mut on = value.is_some();
    ui.horizontal(|ui| {
        ui.checkbox(&mut on, label);
        let mut v = value.unwrap_or(default);
        if on {
            ui.add(egui::DragValue::new(&mut v).speed(speed).range(1e-4..=1e6));
        }
        *value = on.then_some(v);
    });
}

fn screenshot_path() -> PathBuf {
    let stamp = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs());
    PathBuf::from(format!("ambient-{stamp}.png"))
}

fn copy_frame(
    device: &wgpu::Device,
    encoder: &mut wgpu::CommandEncoder,
    texture: &wgpu::Texture,
) -> (wgpu::Buffer, u32) {
    let (w, h) = (texture.width(), texture.height());
    let row = (w * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("screenshot"),
        size: u64::from(row) * u64::from(h),
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    encoder.copy_texture_to_buffer(
        texture.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(row), rows_per_image: Some(h) },
        },
        wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
    );
    (buffer, row)
}

fn save_frame(
    device: &wgpu::Device,
    buffer: &wgpu::Buffer,
    row: u32,
    (w, h): (u32, u32),
    format: wgpu::TextureFormat,
    path: &Path,
) -> anyhow::Result<()> {
    let slice = buffer.slice(..);
    let (tx, rx) = mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| anyhow!("reading the frame back: {e}"))?;
    rx.recv()?.map_err(|e| anyhow!("reading the frame back: {e}"))?;
    let bgra = matches!(format, wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Bgra8UnormSrgb);
    let mut rgb = Vec::with_capacity(w as usize * h as usize * 3);
    {
        let data = slice.get_mapped_range().map_err(|e| anyhow!("reading the frame back: {e}"))?;
        for line in data.chunks_exact(row as usize) {
            for p in line[..w as usize * 4].chunks_exact(4) {
                if bgra {
                    rgb.extend([p[2], p[1], p[0]]);
                } else {
                    rgb.extend([p[0], p[1], p[2]]);
                }
            }
        }
    }
    buffer.unmap();
    let image = image::RgbImage::from_raw(w, h, rgb).context("internal error: screenshot size")?;
    crate::images::create_parent(path)?;
    image.save(path).with_context(|| format!("writing {}", path.display()))
}

fn install_fonts(ctx: &egui::Context) {
    let mut fonts = egui::FontDefinitions::empty();
    fonts.font_data.insert("ubuntu".into(), Arc::new(egui::FontData::from_static(epaint_default_fonts::UBUNTU_LIGHT)));
    fonts.font_data.insert("hack".into(), Arc::new(egui::FontData::from_static(epaint_default_fonts::HACK_REGULAR)));
    fonts.families.insert(egui::FontFamily::Proportional, vec!["ubuntu".into(), "hack".into()]);
    fonts.families.insert(egui::FontFamily::Monospace, vec!["hack".into(), "ubuntu".into()]);
    ctx.set_fonts(fonts);
}

impl ApplicationHandler<Wake> for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.gfx.is_some() {
            return;
        }
        match Gfx::new(event_loop, &self.egui, self.args.window) {
            Ok(gfx) => {
                gfx.window.request_redraw();
                self.gfx = Some(gfx);
                let path = self.args.scene.clone();
                self.start(path);
            }
            Err(e) => {
                self.exit = Some(Err(e));
                event_loop.exit();
            }
        }
    }

    fn user_event(&mut self, _: &ActiveEventLoop, _: Wake) {
        if let Some(g) = &self.gfx {
            g.window.request_redraw();
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _: WindowId, event: WindowEvent) {
        let Some(gfx) = &mut self.gfx else { return };
        let consumed = gfx.egui_state.on_window_event(&gfx.window, &event).consumed;
        gfx.window.request_redraw();
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => gfx.resize(size.width, size.height),
            WindowEvent::RedrawRequested => self.redraw(event_loop),
            WindowEvent::DroppedFile(path) => {
                self.path_field = path.display().to_string();
                self.start(Some(path));
            }
            WindowEvent::KeyboardInput { event, .. } if !consumed && event.state == ElementState::Pressed => {
                if let Some(o) = &mut self.orbit {
                    match event.logical_key {
                        Key::Named(NamedKey::ArrowLeft) => o.rotate(-20.0, 0.0),
                        Key::Named(NamedKey::ArrowRight) => o.rotate(20.0, 0.0),
                        Key::Named(NamedKey::ArrowUp) => o.rotate(0.0, 20.0),
                        Key::Named(NamedKey::ArrowDown) => o.rotate(0.0, -20.0),
                        Key::Named(NamedKey::PageUp) => o.zoom(1.0),
                        Key::Named(NamedKey::PageDown) => o.zoom(-1.0),
                        _ => {}
                    }
                }
                if event.logical_key == Key::Named(NamedKey::Escape) {
                    event_loop.exit();
                }
            }
            WindowEvent::MouseInput { state, button, .. } => match state {
                ElementState::Pressed if !consumed => self.drag = Some((button, self.cursor)),
                _ => self.drag = None,
            },
            WindowEvent::CursorMoved { position, .. } => {
                let p = (position.x, position.y);
                if let (Some((button, last)), Some(o)) = (self.drag, &mut self.orbit) {
                    let (dx, dy) = ((p.0 - last.0) as f32, (p.1 - last.1) as f32);
                    match button {
                        MouseButton::Left => o.rotate(dx, dy),
                        _ => o.pan(dx, dy, self.region[3]),
                    }
                    self.drag = Some((button, p));
                }
                self.cursor = p;
            }
            WindowEvent::MouseWheel { delta, .. } if !consumed => {
                let steps = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
                };
                if let Some(o) = &mut self.orbit {
                    o.zoom(steps);
                }
            }
            _ => {}
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        // Bake progress arrives as Wake events; otherwise wait for input.
        event_loop.set_control_flow(if self.args.frames.is_some() { ControlFlow::Poll } else { ControlFlow::Wait });
    }

    fn exiting(&mut self, _: &ActiveEventLoop) {
        if let Some(job) = &self.job {
            job.cancel.store(true, Ordering::Relaxed);
        }
        if self.persist {
            self.settings.model = self.model.name().into();
            save_settings(&self.settings);
        }
    }
}

/// Runs the viewer; without a display, renders the default view to a PNG instead.
pub fn run(args: &Args) -> anyhow::Result<()> {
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
    };
    event_loop.run_app(&mut app).context("running the window's event loop")?;
    app.exit.unwrap_or(Ok(()))
}

/// No display server: say so and render the default view headless.
fn no_display(args: &Args, why: &str) -> anyhow::Result<()> {
    eprintln!("no display server is reachable ({why}); rendering the view to a PNG instead");
    let out = args.screenshot.clone().unwrap_or_else(|| PathBuf::from("ambient-view.png"));
    let (scene, bake) = crate::cmd_render::prepare(args.scene.as_deref(), &args.bake)?;
    let gpu = crate::cmd_render::Gpu::new(&scene, &bake)?;
    let size = args.window;
    let model = args.model.unwrap_or(Model::Phong);
    let view = crate::cmd_render::ViewArgs::defaults();
    let image = gpu.render(&gpu.renderer(renderer::DISPLAY_FORMAT)?, &view.frame(model, &gpu.mesh, size)?, size)?;
    crate::images::write_png(&out, size.0, size.1, &image.pixels)?;
    println!("wrote {} ({model} on {})", out.display(), gpu.ctx.adapter_name());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Settings survive a save/load round trip; a file from an older version with fields missing
    /// loads with defaults for those fields; garbage falls back to the defaults.
    #[test]
    fn settings_round_trip_and_tolerate_old_files() {
        let s = Settings { model: "lambert".into(), n: 37.5, max_edge: Some(0.05), ..Settings::default() };
        let text = serde_json::to_string(&s).unwrap_or_default();
        assert_eq!(serde_json::from_str::<Settings>(&text).ok(), Some(s));
        let old: Settings = serde_json::from_str(r#"{"model": "phong", "k_d": 0.2}"#).unwrap_or_default();
        assert_eq!((old.k_d, old.rays), (0.2, BakeSettings::default().rays));
        assert!(serde_json::from_str::<Settings>("not json").is_err());
    }

    #[test]
    fn switch_argument_parses() {
        assert_eq!(parse_switch("10:lambert"), Ok((10, Model::Lambert)));
        assert!(parse_switch("lambert").is_err());
        assert!(parse_switch("x:phong").is_err());
        assert!(parse_switch("3:glossy").unwrap_err().contains("unknown model"));
    }

    /// The orbit camera starts at exactly the framing `ambient render` uses.
    #[test]
    fn orbit_starts_at_the_headless_framing() {
        let b = (Vec3::new(-4.0, 0.0, -4.0), Vec3::new(4.0, 0.5, 4.0));
        let cam = Orbit::frame(b, 1.5).camera();
        let framed = Camera::frame(b.0, b.1, camera::default_view_direction(), camera::DEFAULT_FOV_DEG, 1.5);
        assert!((cam.eye - framed.eye).length() < 1e-4 && (cam.target - framed.target).length() < 1e-6);
    }
}
