//! `ambient render` and `ambient figure3`: headless GPU renders of a baked scene.

use std::path::PathBuf;

use ambient_core::models::Model;
use ambient_render::gpu::GpuContext;
use ambient_render::renderer;
use anyhow::{Context, anyhow, bail};

use crate::images;
use crate::options::{BakeArgs, ViewArgs};
use crate::pipeline::{UploadedScene, prepare};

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
    // A bad map is reported before the device is opened and the scene baked.
    args.view.load_environment()?;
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
    if args.view.env.is_some() {
        bail!("figure3 shows the paper's three models under its uniform sky; --env is not taken here");
    }
    crate::pipeline::check_figure(Model::PAPER.len() as u64, args.view.size.unwrap_or((640, 480)))?;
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

/// The sky figure: `lambert` under the uniform sky, then `lambert` and `lambert-ao` under the map
/// of `--env` (default: the built-in sky) scaled to the mean radiance `i_a`.
pub fn run_figure_sky(args: &FigureArgs) -> anyhow::Result<()> {
    if images::kind(&args.out)? != images::Kind::Png {
        bail!("{}: figure-sky writes a .png", args.out.display());
    }
    let mut view = args.view.clone();
    view.env.get_or_insert_with(|| PathBuf::from(crate::options::BUILT_IN_SKY));
    view.material()?;
    crate::pipeline::check_figure(3, view.size.unwrap_or((640, 480)))?;
    // The map scaled so that its mean radiance is i_a: the three panels get the same light in all.
    let (sky, mean) = match view.load_environment()? {
        Some(e) => (e.name.clone(), e.mean()),
        None => (String::new(), [1.0; 3]),
    };
    let luminance = 0.2126 * mean[0] + 0.7152 * mean[1] + 0.0722 * mean[2];
    if luminance > 0.0 {
        view.env_intensity *= view.ia / luminance;
    }
    let ctx = GpuContext::headless()?;
    let (scene, bake) = prepare(args.scene.as_deref(), &args.bake)?;
    let gpu = UploadedScene::with_context(ctx, &scene, &bake, view.lod)?;
    let renderer = gpu.renderer(renderer::DISPLAY_FORMAT, &view)?;
    let (w, h) = view.size.unwrap_or((640, 480));
    let mut panels = Vec::new();
    for (model, lit) in [(Model::Lambert, false), (Model::Lambert, true), (Model::LambertAo, true)] {
        let mut frame = view.frame(model, &gpu.mesh, (w, h))?;
        let label = if lit {
            format!("{}, {sky} (mean i_a)", model.title())
        } else {
            frame.environment = None;
            format!("{}, uniform sky i_a = {}", model.title(), view.ia)
        };
        panels.push((label, gpu.render(&renderer, &frame, (w, h))?.pixels));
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
