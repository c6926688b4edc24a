//! `ambient`: generalised ambient reflection (Zhang & Gao) — scene bakes, η tables, plots and lookup textures.

mod cmd_bake;
mod cmd_eta;
mod cmd_lut;
mod cmd_plot;
mod cmd_reference;
mod cmd_render;
mod images;
mod spec;
mod viewer;

use clap::{Parser, Subcommand};

/// Generalised ambient reflection for Lambertian and Phong surfaces (Zhang & Gao): the ambient
/// term computed as an integral over the unblocked directions instead of a constant.
#[derive(Parser)]
#[command(name = "ambient", version, about, long_about = None)]
struct Cli {
    /// Without a subcommand: the viewer on the embedded default scene.
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// The interactive viewer: live model toggle and parameters, background re-bake.
    View(viewer::Args),
    /// Render a baked scene headless on the GPU with one model or debug view (.png or .exr).
    Render(cmd_render::Args),
    /// The paper's Fig. 3: the same view in the three models side by side, labelled.
    Figure3(cmd_render::FigureArgs),
    /// Render the ground truth on the CPU: the exact ambient integral per pixel by Monte Carlo.
    Reference(cmd_reference::Args),
    /// Render each model on the GPU and the ground truth on the CPU; report RMSE and PSNR.
    Compare(cmd_reference::CompareArgs),
    /// Bake the per-vertex unblocked-cone data (V_u, V_c, bent normal, aperture) of a glTF scene.
    Bake(cmd_bake::Args),
    /// Print η(θ, n), the convex Phong ambient term of eq. (16), for every (θ, n) pair.
    Eta(cmd_eta::Args),
    /// Generate the η lookup texture (EXR + raw f32 + JSON metadata) and measure its error.
    Lut(cmd_lut::Args),
    /// Plot η against θ for several exponents (the paper's Fig. 1) as a PNG.
    PlotEta(cmd_plot::Args),
}

fn main() -> std::process::ExitCode {
    // Before any thread exists (see the module's measurements).
    let tuned = ambient_render::allocator::tune_for_software_rendering();
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("info")).init();
    if !tuned {
        log::debug!("glibc's trim threshold was not set (not glibc, or refused)");
    }
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            // `{:#}` prints the whole context chain on one line: what was being done, then why.
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    let Some(command) = cli.command else { return viewer::run(&viewer::Args::defaults()) };
    match command {
        Command::View(args) => viewer::run(&args),
        Command::Render(args) => cmd_render::run(&args),
        Command::Figure3(args) => cmd_render::run_figure(&args),
        Command::Reference(args) => cmd_reference::run(&args),
        Command::Compare(args) => cmd_reference::run_compare(&args),
        Command::Bake(args) => cmd_bake::run(&args),
        Command::Eta(args) => cmd_eta::run(&args),
        Command::Lut(args) => cmd_lut::run(&args),
        Command::PlotEta(args) => cmd_plot::run(&args),
    }
}
