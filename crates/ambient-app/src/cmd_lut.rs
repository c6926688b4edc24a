//! `ambient lut`: generate the η lookup texture (`--kind eta`, 2D) or the cone table of the
//! `phong-cone` model (`--kind cone`, 3D), measure it as a shader samples it, write the files.

use std::path::{Path, PathBuf};
use std::time::Instant;

use ambient_core::atomic::Batch;
use ambient_core::cone_lut::{self, AlphaMapping, ConeLut, ConeLutSpec, DeltaMapping};
use ambient_core::lut::{EtaLut, LutSpec, MEASURED_FILTERS, NMapping, StorageFormat, ThetaMapping};
use ambient_core::lut_files;
use ambient_core::lut_work;
use ambient_core::texture_files::{self, Extent3};
use anyhow::Context;

/// Which table to generate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Kind {
    /// The η table `g = (n+1)·η(θ, n)` of the `phong` model (2D: θ × n).
    Eta,
    /// The cone table `g_c = (n+1)·S(δ, α, n)` of the `phong-cone` model (3D: δ − α × α × n).
    Cone,
}

/// Generate a lookup texture: the η table (`g = (n+1)·η(θ, n)`) or the cone table.
#[derive(clap::Args)]
pub struct Args {
    /// eta (eta_lut.*) or cone (cone_lut.*).
    #[arg(long, value_enum, default_value_t = Kind::Eta)]
    kind: Kind,
    /// Output folder for the .exr, .f32 and .json files (created if missing).
    #[arg(long, required_unless_present = "sweep")]
    out: Option<PathBuf>,
    /// Texels along θ (eta; default 128) or along d = δ − α (cone; default 128).
    #[arg(long)]
    width: Option<u32>,
    /// Texels along n (eta; default 128) or along α (cone; default 64).
    #[arg(long)]
    height: Option<u32>,
    /// cone: texels along n (default 32).
    #[arg(long)]
    depth: Option<u32>,
    /// cone: mapping of d = δ − α: linear or sqrt (packed towards the cap's rim).
    #[arg(long, default_value_t = ConeLutSpec::default().delta_mapping, value_parser = crate::name_lists::names::<DeltaMapping>(DeltaMapping::NAMES))]
    delta_mapping: DeltaMapping,
    /// cone: mapping of the aperture α: linear or sqrt.
    #[arg(long, default_value_t = ConeLutSpec::default().alpha_mapping, value_parser = crate::name_lists::names::<AlphaMapping>(AlphaMapping::NAMES))]
    alpha_mapping: AlphaMapping,
    /// Smallest Phong exponent (row 0).
    #[arg(long, default_value_t = LutSpec::default().n_min)]
    n_min: f64,
    /// Largest Phong exponent (last row).
    #[arg(long, default_value_t = LutSpec::default().n_max)]
    n_max: f64,
    /// Column parameterisation: linear, grazing, one-minus-cos.
    #[arg(long, default_value_t = LutSpec::default().theta_mapping, value_parser = crate::name_lists::names::<ThetaMapping>(ThetaMapping::NAMES))]
    theta_mapping: ThetaMapping,
    /// Row parameterisation: linear, log, sqrt.
    #[arg(long, default_value_t = LutSpec::default().n_mapping, value_parser = crate::name_lists::names::<NMapping>(NMapping::NAMES))]
    n_mapping: NMapping,
    /// Storage format of the texels: f16 or f32.
    #[arg(long, default_value_t = LutSpec::default().format, value_parser = crate::name_lists::names::<StorageFormat>(StorageFormat::NAMES))]
    format: StorageFormat,
    /// Measure every pair of parameterisations at this size and format, print a table and write
    /// nothing.
    #[arg(long)]
    sweep: bool,
    /// Also write the table as source code: a C header (FILE.h) or a WGSL module (FILE.wgsl), the
    /// texels as an array with the mapping's constants beside it.
    #[arg(long, value_name = "FILE")]
    header: Option<PathBuf>,
}

/// The engine formats beside the three table files: `BASE.ktx2`, `BASE.dds` (R16 float; 3D when
/// `size.depth > 1`) and, when asked, the source-code header.
fn engine_files(
    batch: &mut Batch,
    out: &Path,
    base: &str,
    size: Extent3,
    values: &[f32],
    header: Option<&Path>,
    constants: &[(&str, f64, &str)],
) -> anyhow::Result<()> {
    let ktx2 = out.join(format!("{base}.ktx2"));
    let dds = out.join(format!("{base}.dds"));
    batch.add(&ktx2, &texture_files::ktx2_bytes(size, values))?;
    batch.add(&dds, &texture_files::dds_bytes(&dds, size, values)?)?;
    if let Some(h) = header {
        let lang = if h.extension().is_some_and(|e| e == "wgsl") { "wgsl" } else { "h" };
        batch.add(h, texture_files::source(lang, base, size, values, constants).as_bytes())?;
    }
    Ok(())
}

impl Args {
    fn spec(&self) -> LutSpec {
        LutSpec {
            width: self.width.unwrap_or(LutSpec::default().width),
            height: self.height.unwrap_or(LutSpec::default().height),
            n_min: self.n_min,
            n_max: self.n_max,
            theta_mapping: self.theta_mapping,
            n_mapping: self.n_mapping,
            format: self.format,
        }
    }

    /// The output folder (clap requires it unless `--sweep`).
    fn out(&self) -> anyhow::Result<&Path> {
        self.out.as_deref().context("--out DIR is required")
    }

    fn cone_spec(&self) -> ConeLutSpec {
        let d = ConeLutSpec::default();
        ConeLutSpec {
            width: self.width.unwrap_or(d.width),
            height: self.height.unwrap_or(d.height),
            depth: self.depth.unwrap_or(d.depth),
            n_min: self.n_min,
            n_max: self.n_max,
            delta_mapping: self.delta_mapping,
            alpha_mapping: self.alpha_mapping,
            n_mapping: self.n_mapping,
            format: self.format,
        }
    }
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    // Every destination checked before any work, and the set written together or not at all.
    if let Some(h) = &args.header
        && !h.extension().is_some_and(|e| e == "h" || e == "wgsl")
    {
        anyhow::bail!("{}: --header writes a .h (C) or .wgsl file", h.display());
    }
    if let Some(h) = &args.header {
        ambient_core::atomic::check_destination(h)?;
    }
    if let (Some(out), false) = (&args.out, args.sweep) {
        ambient_core::atomic::check_folder_destination(out)?;
    }
    let mut batch = Batch::default();
    match args.kind {
        Kind::Eta => run_eta(args, &mut batch)?,
        Kind::Cone => run_cone(args, &mut batch)?,
    }
    for p in batch.commit()? {
        status!("wrote {}", p.display());
    }
    Ok(())
}

/// Stages the cone table's files in `batch` (or prints the sweep).
fn run_cone(args: &Args, batch: &mut Batch) -> anyhow::Result<()> {
    let spec = args.cone_spec();
    spec.validate()?;
    if args.sweep {
        let one = lut_work::cone(&spec);
        let combos = (DeltaMapping::ALL.len() * AlphaMapping::ALL.len()) as u64;
        let what = format!("a sweep of the cone table {}x{}x{}", spec.width, spec.height, spec.depth);
        let _progress = afford(&what, lut_work::Work { evaluations: one.evaluations * combos, ..one })?;
        println!(
            "{}x{}x{} {:?}, n in [{}, {}] ({} mapping): max |error| of (n+1)*S as sampled (8-bit weights)",
            spec.width, spec.height, spec.depth, spec.format, spec.n_min, spec.n_max, spec.n_mapping
        );
        println!(
            "{:<14} {:<14} {:>12} {:>12} {:>16} {:>12}",
            "delta-mapping", "alpha-mapping", "max (all)", "rms (all)", "max (α >= 15°)", "rms (α>=15°)"
        );
        for delta_mapping in DeltaMapping::ALL {
            for alpha_mapping in AlphaMapping::ALL {
                let lut = ConeLut::generate(ConeLutSpec { delta_mapping, alpha_mapping, ..spec })?;
                let e = lut.measure(&MEASURED_FILTERS[1..]);
                println!(
                    "{:<14} {:<14} {:>12.3e} {:>12.3e} {:>16.3e} {:>12.3e}",
                    delta_mapping.to_string(),
                    alpha_mapping.to_string(),
                    e[0].max_abs_error,
                    e[0].rms_abs_error,
                    e[1].max_abs_error,
                    e[1].rms_abs_error
                );
            }
        }
        return Ok(());
    }
    let out = args.out()?;
    let start = Instant::now();
    let _progress =
        afford(&format!("the cone table {}x{}x{}", spec.width, spec.height, spec.depth), lut_work::cone(&spec))?;
    let (lut, meta) = cone_lut::generate_with_metadata(spec)?;
    cone_lut::write(batch, out, &lut, &meta).with_context(|| format!("writing the cone LUT into {}", out.display()))?;
    let constants = [
        ("delta_mapping", f64::from(spec.delta_mapping.shader_id()), "first axis: d = delta - alpha, mapping id"),
        ("alpha_mapping", f64::from(spec.alpha_mapping.shader_id()), "second axis: alpha, mapping id"),
        ("n_mapping", f64::from(spec.n_mapping.shader_id()), "third axis: n, mapping id"),
        ("n_min", spec.n_min, "exponent of layer 0"),
        ("n_max", spec.n_max, "exponent of the last layer"),
    ];
    let size = Extent3 { width: spec.width, height: spec.height, depth: spec.depth };
    engine_files(batch, out, "cone_lut", size, &lut.values, args.header.as_deref(), &constants)?;
    println!(
        "cone LUT {}x{}x{} ({:?}, delta-mapping {}, alpha-mapping {}, n-mapping {}, n in [{}, {}]) in {:.1?}",
        spec.width,
        spec.height,
        spec.depth,
        spec.format,
        spec.delta_mapping,
        spec.alpha_mapping,
        spec.n_mapping,
        spec.n_min,
        spec.n_max,
        start.elapsed()
    );
    for e in &meta.errors {
        println!(
            "  {} ({}): max_abs_error {:.3e} at delta {:.2} deg, alpha {:.2} deg, n {:.2}; rms {:.3e} over {} points",
            e.filter,
            e.region,
            e.max_abs_error,
            e.max_at_delta_deg,
            e.max_at_alpha_deg,
            e.max_at_n,
            e.rms_abs_error,
            e.points
        );
    }
    Ok(())
}

/// Stages the η table's files in `batch` (or prints the sweep).
fn run_eta(args: &Args, batch: &mut Batch) -> anyhow::Result<()> {
    let spec = args.spec();
    spec.validate()?;
    if args.sweep {
        let one = lut_work::eta(&spec);
        let combos = (ThetaMapping::ALL.len() * NMapping::ALL.len()) as u64;
        let what = format!("a sweep of the η table {}x{}", spec.width, spec.height);
        let _progress = afford(&what, lut_work::Work { evaluations: one.evaluations * combos, ..one })?;
        println!(
            "{}x{} {:?}, n in [{}, {}]: max |error| of (n+1)*eta as sampled",
            spec.width, spec.height, spec.format, spec.n_min, spec.n_max
        );
        println!(
            "{:<14} {:<8} {:>14} {:>14} {:>12} {:>10}",
            "theta-mapping", "n-mapping", "max (exact w)", "max (8-bit w)", "at theta", "at n"
        );
        for theta_mapping in ThetaMapping::ALL {
            for n_mapping in NMapping::ALL {
                let lut = EtaLut::generate(LutSpec { theta_mapping, n_mapping, ..spec })?;
                let [exact, gpu] =
                    <[_; 2]>::try_from(lut.measure(&MEASURED_FILTERS)).map_err(|_| anyhow::anyhow!("two filters"))?;
                println!(
                    "{:<14} {:<8} {:>14.3e} {:>14.3e} {:>12.3} {:>10.3}",
                    theta_mapping.to_string(),
                    n_mapping.to_string(),
                    exact.max_abs_error,
                    gpu.max_abs_error,
                    gpu.max_at_theta_deg,
                    gpu.max_at_n
                );
            }
        }
        return Ok(());
    }
    let out = args.out()?;
    let start = Instant::now();
    let _progress = afford(&format!("the η table {}x{}", spec.width, spec.height), lut_work::eta(&spec))?;
    let (lut, meta) = lut_files::generate_with_metadata(spec)?;
    lut_files::write(batch, out, &lut, &meta).with_context(|| format!("writing the LUT into {}", out.display()))?;
    let constants = [
        ("theta_mapping", f64::from(spec.theta_mapping.shader_id()), "column mapping id (eta_lut.json: theta_mapping)"),
        ("n_mapping", f64::from(spec.n_mapping.shader_id()), "row mapping id (eta_lut.json: n_mapping)"),
        ("n_min", spec.n_min, "exponent of row 0"),
        ("n_max", spec.n_max, "exponent of the last row"),
    ];
    let size = Extent3 { width: spec.width, height: spec.height, depth: 1 };
    engine_files(batch, out, "eta_lut", size, &lut.values, args.header.as_deref(), &constants)?;
    println!(
        "η LUT {}x{} ({:?}, theta-mapping {}, n-mapping {}, n in [{}, {}]) in {:.1?}",
        spec.width,
        spec.height,
        spec.format,
        spec.theta_mapping,
        spec.n_mapping,
        spec.n_min,
        spec.n_max,
        start.elapsed()
    );
    for e in &meta.errors {
        println!(
            "  {}: max_abs_error {:.3e} at theta {:.3} deg, n {:.3}; rms_abs_error {:.3e} over {} points",
            e.filter, e.max_abs_error, e.max_at_theta_deg, e.max_at_n, e.rms_abs_error, e.points
        );
    }
    Ok(())
}

/// Longest a table may take by its estimate ([`lut_work::Work::seconds`]): a side of 4096 would
/// take hours. Past it the command is refused, naming the estimate.
const MAX_SECONDS: f64 = 3600.0;

/// Refuses a table whose memory passes `--memory-limit` or whose estimated time passes
/// [`MAX_SECONDS`]; for one estimated at over ten seconds, prints the estimate and returns a
/// progress line that reports the evaluations done every two seconds until it is dropped.
fn afford(what: &str, work: lut_work::Work) -> anyhow::Result<Option<Progress>> {
    ambient_core::budget::check(&format!("{what} and its error measurement"), work.bytes)?;
    let seconds = work.seconds(rayon::current_num_threads());
    anyhow::ensure!(
        seconds <= MAX_SECONDS,
        "{what}: about {:.1} h on this machine ({} evaluations at {:.1} µs each); at most {:.0} min — choose \
         smaller --width/--height/--depth",
        seconds / 3600.0,
        work.evaluations,
        work.seconds_each * 1e6,
        MAX_SECONDS / 60.0
    );
    if seconds < 10.0 {
        return Ok(None);
    }
    eprintln!("{what}: about {seconds:.0} s ({} evaluations)", work.evaluations);
    Ok(Some(Progress::start(what.to_owned(), work.evaluations)))
}

/// A thread that prints the evaluations done (`lut_work::evaluated`) every two seconds.
struct Progress {
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Progress {
    fn start(what: String, total: u64) -> Progress {
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let flag = stop.clone();
        let first = lut_work::evaluated();
        let thread = std::thread::spawn(move || {
            let mut last = Instant::now();
            while !flag.load(std::sync::atomic::Ordering::Relaxed) {
                std::thread::sleep(std::time::Duration::from_millis(100));
                if last.elapsed().as_secs_f32() >= 2.0 {
                    last = Instant::now();
                    let done = lut_work::evaluated() - first;
                    eprintln!("{what}: {:.0}% ({done} of {total} evaluations)", 100.0 * done as f64 / total as f64);
                }
            }
        });
        Progress { stop, thread: Some(thread) }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.stop.store(true, std::sync::atomic::Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
