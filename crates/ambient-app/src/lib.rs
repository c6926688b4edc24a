//! The `ambient` program as a library: [`main`] runs it, [`command`] describes its command line (for
//! `cargo xtask completions` and `cargo xtask man`). Not a library for other programs: those use
//! `ambient-core`, `ambient-bake` and `ambient-render`.

use std::sync::atomic::{AtomicBool, Ordering};

/// Set by `-q`: status lines are not printed.
static QUIET: AtomicBool = AtomicBool::new(false);

/// Whether `-q` was given.
fn quiet() -> bool {
    QUIET.load(Ordering::Relaxed)
}

/// A status line ("wrote …"): standard error, so that standard output carries only data; silenced by `-q`.
macro_rules! status {
    ($($t:tt)*) => {
        if !$crate::quiet() {
            eprintln!($($t)*);
        }
    };
}

mod cmd_bake;
mod cmd_eta;
mod cmd_lut;
mod cmd_plot;
mod cmd_reference;
mod cmd_render;
mod images;
mod name_lists;
mod npz;
mod options;
mod pipeline;
mod value_lists;
mod viewer;

use clap::{CommandFactory, Parser, Subcommand};

/// Ambient reflection as the paper computes it: the integral of the Lambert and Phong models over
/// the unblocked directions above each point (Zhang & Gao), baked per vertex from glTF scenes,
/// rendered on the GPU and checked against a CPU ground truth.
#[derive(Parser)]
#[command(name = "ambient", version, long_about = None)]
struct Cli {
    /// Without a subcommand: the viewer on the embedded default scene.
    #[command(subcommand)]
    command: Option<Command>,
    /// Print no status lines ("wrote …") and only errors in the log.
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    quiet: bool,
    /// More log detail (-v: debug, -vv: trace).
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    verbose: u8,
    /// Refuse work whose estimated memory passes SIZE (bytes, or with K, M, G, T). Default: half
    /// of the physical memory, or $AMBIENT_MEMORY_LIMIT.
    #[arg(long, global = true, value_name = "SIZE", value_parser = parse_memory)]
    memory_limit: Option<u64>,
}

fn parse_memory(s: &str) -> Result<u64, String> {
    ambient_core::budget::parse_size(s).ok_or_else(|| format!("'{s}': expected a size such as 4096, 512M or 8G"))
}

/// The command line, for generating completions and the man page.
pub fn command() -> clap::Command {
    Cli::command()
}

#[derive(Subcommand)]
enum Command {
    /// The interactive viewer: live model toggle and parameters, background re-bake.
    View(viewer::Args),
    /// Render a baked scene headless on the GPU with one model or debug view (.png or .exr).
    Render(cmd_render::Args),
    /// The paper's Fig. 3: the same view in the three models side by side, labelled.
    Figure3(cmd_render::FigureArgs),
    /// The scene in `lambert` under the uniform sky, and in `lambert` and `lambert-ao` under an
    /// environment map (default: the built-in sky), side by side, labelled.
    FigureSky(cmd_render::FigureArgs),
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

/// Runs the program with the process's arguments.
pub fn main() -> std::process::ExitCode {
    // Before any thread exists (see the module's measurements).
    let tuned = ambient_render::allocator::tune_for_software_rendering();
    let cli = Cli::parse();
    QUIET.store(cli.quiet, Ordering::Relaxed);
    // The limit: --memory-limit, else $AMBIENT_MEMORY_LIMIT; one that does not parse is refused,
    // not ignored (ignoring it would leave the work unbounded).
    let limit = match (cli.memory_limit, std::env::var("AMBIENT_MEMORY_LIMIT")) {
        (Some(l), _) => Some(l),
        (None, Ok(v)) => match parse_memory(&v) {
            Ok(l) => Some(l),
            Err(e) => {
                eprintln!("error: $AMBIENT_MEMORY_LIMIT {e}");
                return std::process::ExitCode::FAILURE;
            }
        },
        (None, Err(_)) => None,
    };
    if let Some(limit) = limit {
        ambient_core::budget::set_limit(limit);
    }
    let level = match (cli.quiet, cli.verbose) {
        (true, _) => "error",
        (false, 0) => "info",
        (false, 1) => "debug",
        (false, _) => "trace",
    };
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or(level)).init();
    if !tuned {
        log::debug!("glibc's trim threshold was not set (not glibc, or refused)");
    }
    match run(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", error_text(&e));
            std::process::ExitCode::FAILURE
        }
    }
}

/// The whole chain of an error on one line, what was being done and then why, each cause once:
/// an error whose message already ends with its cause's (`writing X: Not a directory`) does not
/// repeat it.
fn error_text(e: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in e.chain() {
        let part = cause.to_string();
        if !text.ends_with(&part) {
            if !text.is_empty() {
                text.push_str(": ");
            }
            text.push_str(&part);
        }
    }
    text
}

fn run(cli: Cli) -> anyhow::Result<()> {
    let Some(command) = cli.command else { return viewer::run(&viewer::Args::defaults()) };
    match command {
        Command::View(args) => viewer::run(&args),
        Command::Render(args) => cmd_render::run(&args),
        Command::Figure3(args) => cmd_render::run_figure(&args),
        Command::FigureSky(args) => cmd_render::run_figure_sky(&args),
        Command::Reference(args) => cmd_reference::run(&args),
        Command::Compare(args) => cmd_reference::run_compare(&args),
        Command::Bake(args) => cmd_bake::run(&args),
        Command::Eta(args) => cmd_eta::run(&args),
        Command::Lut(args) => cmd_lut::run(&args),
        Command::PlotEta(args) => cmd_plot::run(&args),
    }
}
