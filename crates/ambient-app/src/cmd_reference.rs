//! `ambient reference` (the CPU ground truth) and `ambient compare` (GPU models against it).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use ambient_bake::ValidSettings;
use ambient_bake::reference::{self, ReferenceImage, ReferenceSettings};
use ambient_bake::trace::{BuildQuality, Tracer};
use ambient_core::image_metrics::Error;
use ambient_core::models::Model;
use ambient_render::renderer;
use ambient_scene::Scene;
use anyhow::{anyhow, bail};

use crate::images;
use crate::options::{BakeArgs, ViewArgs};
use crate::pipeline::{self, UploadedScene};

/// Default size of reference renders.
const DEFAULT_SIZE: (u32, u32) = (480, 270);

/// Render the ground truth on the CPU: the exact ambient integral per pixel by Monte Carlo.
#[derive(clap::Args)]
pub struct Args {
    /// The scene: a .gltf or .glb file. Default: the embedded scene.
    scene: Option<PathBuf>,
    /// traditional, lambert, phong, v-u or v-c (a cone variant renders the exact integral it
    /// approximates: lambert-cone that of lambert, phong-cone and phong-lagarde that of phong).
    #[arg(long, default_value = "phong", value_parser = crate::name_lists::names::<Model>(&Model::NAMES))]
    model: Model,
    /// Samples per pixel (each one primary ray and one or two visibility rays).
    #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u32).range(1..=65536))]
    spp: u32,
    /// Seed of the deterministic sample sequence.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output file: .png (displayed) or .exr (linear radiance).
    #[arg(long, value_name = "FILE")]
    out: PathBuf,
    #[command(flatten)]
    view: ViewArgs,
    /// The bake options: the offset and maximum distance define "unblocked"; --max-edge the surface.
    #[command(flatten)]
    bake: BakeArgs,
}

/// A scene and its BVH for the reference.
pub struct Ground {
    scene: Scene,
    tracer: Tracer,
    settings: ValidSettings,
    /// The environment of `--env`, read on first use.
    env: std::sync::OnceLock<Option<std::sync::Arc<reference::EnvReference>>>,
}

impl Ground {
    /// Loads (and subdivides) the scene and builds its BVH.
    pub fn new(scene: Option<&Path>, bake: &BakeArgs) -> anyhow::Result<Ground> {
        let settings = bake.settings()?;
        let scene = pipeline::load_scene(scene, &settings, bake.load_options())?;
        scene.validate().map_err(|e| anyhow!("{}: {e}", scene.source))?;
        let tracer = Tracer::new(&scene.positions, &scene.triangles, BuildQuality::High);
        Ok(Ground { scene, tracer, settings, env: Default::default() })
    }

    /// The environment `view` names, read once.
    fn environment(&self, view: &ViewArgs) -> anyhow::Result<Option<std::sync::Arc<reference::EnvReference>>> {
        if let Some(env) = self.env.get() {
            return Ok(env.clone());
        }
        let env = match (view.load_environment()?, view.env_light()?) {
            (Some(map), Some(light)) => Some(std::sync::Arc::new(reference::EnvReference::new(
                map.clone(),
                f64::from(light.rotation_deg),
                f64::from(light.intensity),
            ))),
            _ => None,
        };
        Ok(self.env.get_or_init(|| env).clone())
    }

    /// Renders `model`.
    pub fn render(
        &self,
        view: &ViewArgs,
        model: Model,
        size: (u32, u32),
        spp: u32,
        seed: u64,
    ) -> anyhow::Result<ReferenceImage> {
        let bounds = self.scene.bounds().ok_or_else(|| anyhow!("{}: the scene is empty", self.scene.source))?;
        let camera = view.camera((bounds.min, bounds.max), self.scene.view, size)?;
        let start = Instant::now();
        let image = reference::render(
            &self.scene,
            &self.tracer,
            &camera,
            size,
            model,
            &view.material()?,
            &self.settings,
            &ReferenceSettings {
                spp,
                use_color: view.use_albedo(self.scene.has_albedo()),
                seed,
                env: self.environment(view)?,
            },
        )?;
        let secs = start.elapsed().as_secs_f64();
        log::info!(
            "reference {model}: {}x{} at {spp} spp, {:.1} Mrays in {secs:.1} s ({:.2} Mrays/s)",
            size.0,
            size.1,
            image.rays as f64 / 1e6,
            image.rays as f64 / 1e6 / secs.max(1e-9)
        );
        Ok(image)
    }
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let kind = images::kind(&args.out)?;
    args.view.load_environment()?;
    let ground = Ground::new(args.scene.as_deref(), &args.bake)?;
    let size = args.view.size.unwrap_or(DEFAULT_SIZE);
    let image = ground.render(&args.view, args.model, size, args.spp, args.seed)?;
    write(&args.out, kind, &image, args.view.exposure, args.model)?;
    let noise = image.std_error.iter().map(|&e| f64::from(e)).sum::<f64>() / image.std_error.len().max(1) as f64;
    status!("wrote {} (mean standard error per pixel {noise:.2e})", args.out.display());
    Ok(())
}

fn write(path: &Path, kind: images::Kind, image: &ReferenceImage, exposure: f32, model: Model) -> anyhow::Result<()> {
    match kind {
        images::Kind::Exr => images::write_exr(path, image.width, image.height, &image.pixels),
        images::Kind::Png => {
            let shown: Vec<[f32; 4]> =
                image.pixels.iter().map(|&p| images::display(p, exposure, model.is_debug())).collect();
            images::write_png(path, image.width, image.height, &shown)
        }
    }
}

/// Render each model on the GPU and the ground truth on the CPU; report RMSE and PSNR per model.
#[derive(clap::Args, Clone)]
pub struct CompareArgs {
    /// The scene: a .gltf or .glb file. Default: the embedded scene.
    scene: Option<PathBuf>,
    /// The models to compare (comma list).
    #[arg(long, value_delimiter = ',', default_values_t = Model::REFLECTION, value_parser = crate::name_lists::names::<Model>(&Model::NAMES))]
    models: Vec<Model>,
    /// Phong exponents to compare at (comma list); default: the one of --n. Models without a
    /// specular term are rendered once and reported at every exponent.
    #[arg(long, value_delimiter = ',')]
    exponents: Vec<f32>,
    /// Samples per pixel of the reference.
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(1..=65536))]
    spp: u32,
    /// GPU samples per pixel along each axis (ordered-grid supersampling), so that silhouettes are
    /// filtered like the reference's jittered samples; 1 compares raw single-sample renders.
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..=8))]
    gpu_supersampling: u32,
    /// Seed of the reference's sample sequence.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Write the table as JSON: {"models": {"lambert": {"rmse": …, "psnr": …}, …} (at the first
    /// exponent), "exponents": [{"n": …, "models": {…}}, …], …}.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Write per model (and exponent) the GPU and reference EXRs and a PNG of |GPU − reference|
    /// into this folder.
    #[arg(long, value_name = "DIR")]
    images: Option<PathBuf>,
    /// Write one PNG of the per-pixel error |GPU − reference| of every model at the first
    /// exponent, side by side and labelled (the heat map of --images: black 0, white ≥ 0.1).
    #[arg(long, value_name = "FILE")]
    error_figure: Option<PathBuf>,
    /// Which terms are scored: `all` (the material as given), `specular` (--ka 0 --kd 0: the
    /// specular term alone, and only the models that have one), `diffuse` (--ks 0).
    #[arg(long, value_enum, default_value_t = Terms::All)]
    terms: Terms,
    #[command(flatten)]
    view: ViewArgs,
    #[command(flatten)]
    bake: BakeArgs,
}

/// The terms `compare` scores.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Terms {
    /// Every term of the material.
    All,
    /// The specular term alone (`k_a = k_d = 0`), for the models that have one.
    Specular,
    /// The diffuse and ambient terms alone (`k_s = 0`).
    Diffuse,
}

pub fn run_compare(args: &CompareArgs) -> anyhow::Result<()> {
    let (args, exponents) = restricted(args)?;
    let args = &args;
    args.view.load_environment()?;
    let size = args.view.size.unwrap_or(DEFAULT_SIZE);
    args.view.material()?;
    // The device first: without one, say so before baking.
    let ctx = ambient_render::gpu::GpuContext::headless()?;
    let ground = Ground::new(args.scene.as_deref(), &args.bake)?;
    // The GPU draws the refined mesh; the reference traces the surfaces as loaded (the same ones).
    let (refined, bake) = pipeline::bake(ground.scene.clone(), &args.bake.request(true)?)?;
    let gpu = UploadedScene::with_context(ctx, &refined, &bake, args.view.lod)?;
    let renderer = gpu.renderer(renderer::LINEAR_FORMAT, &args.view)?;
    print_header(args, size);
    let mut study = Study::new(args, &ground, &gpu, &renderer, size);
    let mut by_exponent = Vec::new();
    for (index, &n) in exponents.iter().enumerate() {
        let mut table = BTreeMap::new();
        for &model in &args.models {
            let e = study.score(index, n, model)?;
            // A model without a specular term is reported once, at the first exponent (the JSON
            // repeats it at every one).
            if index == 0 || model.has_specular() {
                print_row(model, n, &e);
            }
            table.insert(model.name().to_owned(), e);
        }
        by_exponent.push((n, table));
    }
    if let Some(path) = &args.error_figure {
        let image = crate::cmd_render::labelled_panels(&study.figure, size)?;
        study.batch.add(path, &images::encode_png(path, &image)?)?;
    }
    if let Some(path) = &args.json {
        let json = study_json(&ground.scene.source, &gpu.ctx.adapter_name(), (size, args.spp), &by_exponent)?;
        study.batch.add(path, json.as_bytes())?;
    }
    let written = std::mem::take(&mut study.batch).commit()?;
    let in_images = |p: &Path| args.images.as_deref().is_some_and(|d| p.starts_with(d));
    let images_written = written.iter().filter(|p| in_images(p)).count();
    if let Some(dir) = args.images.as_ref().filter(|_| images_written > 0) {
        status!("wrote {images_written} images into {}", dir.display());
    }
    for p in written.iter().filter(|p| !in_images(p)) {
        status!("wrote {}", p.display());
    }
    Ok(())
}

/// The arguments as `--terms` restricts them (the material's other terms zeroed, the models
/// without the term left out) and the exponents to score at, each checked.
fn restricted(args: &CompareArgs) -> anyhow::Result<(CompareArgs, Vec<f32>)> {
    if let Some(m) = args.models.iter().find(|m| !reference::supports(**m)) {
        bail!("--models: {m} has no reference (use the reflection models, v-u or v-c)");
    }
    let mut view = args.view.clone();
    let mut models = args.models.clone();
    match args.terms {
        Terms::All => {}
        Terms::Specular => {
            (view.ka, view.kd) = (0.0, 0.0);
            models.retain(|m| m.has_specular());
            if models.is_empty() {
                let specular: Vec<&str> =
                    Model::REFLECTION.into_iter().filter(|m| m.has_specular()).map(Model::name).collect();
                bail!("--terms specular: none of --models has a specular term ({})", specular.join(", "));
            }
        }
        Terms::Diffuse => view.ks = 0.0,
    }
    let args = CompareArgs { models, view, ..args.clone() };
    let exponents = if args.exponents.is_empty() { vec![args.view.n] } else { args.exponents.clone() };
    if let Some(n) = exponents.iter().find(|n| !(n.is_finite() && **n >= 0.0)) {
        bail!("--exponents: {n} must be finite and >= 0");
    }
    if let Some(path) = &args.error_figure
        && images::kind(path)? != images::Kind::Png
    {
        bail!("{}: --error-figure writes a .png", path.display());
    }
    if let Some(json) = &args.json {
        ambient_core::atomic::check_destination(json)?;
    }
    if let Some(dir) = &args.images {
        ambient_core::atomic::check_folder_destination(dir)?;
    }
    Ok((args, exponents))
}

/// The table's header line.
fn print_header(args: &CompareArgs, size: (u32, u32)) {
    println!(
        "{:<14} {:>7} {:>10} {:>9} {:>11} {:>10} {:>10}  (reference: {} spp, {}x{}; GPU: {}x{} samples per pixel)",
        "model",
        "n",
        "RMSE",
        "PSNR dB",
        "bias",
        "ref noise",
        "RMSE-noise",
        args.spp,
        size.0,
        size.1,
        args.gpu_supersampling,
        args.gpu_supersampling
    );
}

/// One row of the table.
fn print_row(model: Model, n: f32, e: &Error) {
    println!(
        "{:<14} {:>7} {:>10.5} {:>9.2} {:>+11.5} {:>10.5} {:>10.5}",
        model.name(),
        if model.has_specular() { n.to_string() } else { "-".to_owned() },
        e.rmse,
        e.psnr,
        e.mean_difference,
        e.reference_noise,
        e.rmse_without_noise
    );
}

/// The study's JSON: the first exponent's table under `models`, every exponent's under `exponents`.
fn study_json(
    scene: &str,
    adapter: &str,
    (size, spp): ((u32, u32), u32),
    by_exponent: &[(f32, BTreeMap<String, Error>)],
) -> anyhow::Result<String> {
    let json = serde_json::json!({
        "scene": scene,
        "size": [size.0, size.1],
        "spp": spp,
        "adapter": adapter,
        "models": by_exponent[0].1,
        "exponents": by_exponent
            .iter()
            .map(|(n, t)| serde_json::json!({"n": n, "models": t}))
            .collect::<Vec<_>>(),
    });
    Ok(serde_json::to_string_pretty(&json)? + "\n")
}

/// What one `compare` run renders and scores, with what it keeps so that nothing is rendered
/// twice: the reference images by (ground-truth model, exponent where it matters), and the errors
/// of the models that do not depend on `n`.
struct Study<'a> {
    args: &'a CompareArgs,
    ground: &'a Ground,
    gpu: &'a UploadedScene,
    renderer: &'a ambient_render::renderer::Renderer,
    size: (u32, u32),
    truths: BTreeMap<(String, u32), ReferenceImage>,
    fixed: BTreeMap<String, Error>,
    /// The error figure's panels (the first exponent's).
    figure: Vec<(String, Vec<[f32; 4]>)>,
    /// Every output of the run (`--images`, `--error-figure`, `--json`), staged and written
    /// together at its end: a failed one leaves every file as it was.
    batch: ambient_core::atomic::Batch,
}

impl<'a> Study<'a> {
    fn new(
        args: &'a CompareArgs,
        ground: &'a Ground,
        gpu: &'a UploadedScene,
        renderer: &'a ambient_render::renderer::Renderer,
        size: (u32, u32),
    ) -> Self {
        Study {
            args,
            ground,
            gpu,
            renderer,
            size,
            truths: BTreeMap::new(),
            fixed: BTreeMap::new(),
            figure: Vec::new(),
            batch: Default::default(),
        }
    }

    /// `model`'s error at exponent `n` (the `index`-th), rendering what is not kept yet and
    /// writing the images and figure panels the options ask for.
    fn score(&mut self, index: usize, n: f32, model: Model) -> anyhow::Result<Error> {
        if let (false, Some(e)) = (model.has_specular(), self.fixed.get(model.name())) {
            return Ok(*e);
        }
        let (args, size) = (self.args, self.size);
        let view = ViewArgs { n, ..args.view.clone() };
        let frame = view.frame(model, &self.gpu.mesh, size)?;
        let image = self.gpu.render_supersampled(self.renderer, &frame, size, args.gpu_supersampling)?;
        let truth_model = model.ground_truth();
        let key = (truth_model.name().to_owned(), if model.has_specular() { n.to_bits() } else { 0 });
        if !self.truths.contains_key(&key) {
            let truth = self.ground.render(&view, truth_model, size, args.spp, args.seed)?;
            self.truths.insert(key.clone(), truth);
        }
        let truth = &self.truths[&key];
        let e = ambient_core::image_metrics::error(&image.pixels, &truth.pixels, &truth.std_error);
        if index == 0 && args.error_figure.is_some() {
            let label = format!("{} (n = {n}): RMSE {:.4}", model.name(), e.rmse_without_noise);
            self.figure.push((label, heat_map(&image.pixels, &truth.pixels)));
        }
        if let Some(dir) = &args.images {
            let name = if model.has_specular() { format!("{}-n{n}", model.name()) } else { model.name().to_owned() };
            let batch = &mut self.batch;
            images::stage_exr(batch, &dir.join(format!("{name}-gpu.exr")), size.0, size.1, &image.pixels)?;
            images::stage_exr(batch, &dir.join(format!("{name}-reference.exr")), size.0, size.1, &truth.pixels)?;
            let error = heat_map(&image.pixels, &truth.pixels);
            images::stage_png(batch, &dir.join(format!("{name}-error.png")), size.0, size.1, &error)?;
        }
        if !model.has_specular() {
            self.fixed.insert(model.name().to_owned(), e);
        }
        Ok(e)
    }
}

/// |GPU − reference| as a heat map: black 0, white ≥ 0.1 (10% of a unit radiance), through red and yellow.
fn heat_map(a: &[[f32; 4]], b: &[[f32; 4]]) -> Vec<[f32; 4]> {
    a.iter()
        .zip(b)
        .map(|(p, q)| {
            let t = 3.0 * ((0..3).map(|k| (p[k] - q[k]).abs()).fold(0.0f32, f32::max) / 0.1).min(1.0);
            [t.min(1.0), (t - 1.0).clamp(0.0, 1.0), (t - 2.0).clamp(0.0, 1.0), 1.0]
        })
        .collect()
}
