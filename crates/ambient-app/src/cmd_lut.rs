//! `ambient lut`: generate the η lookup texture, measure it as a shader samples it, write the files.

use std::path::PathBuf;
use std::time::Instant;

use ambient_core::lut::{EtaLut, LutSpec, MEASURED_FILTERS, NMapping, StorageFormat, ThetaMapping};
use ambient_core::lut_files;
use anyhow::Context;

/// Generate the η lookup texture `g = (n+1)·η(θ, n)`.
#[derive(clap::Args)]
pub struct Args {
    /// Output folder for eta_lut.exr, eta_lut.f32 and eta_lut.json (created if missing).
    #[arg(long, required_unless_present = "sweep")]
    out: Option<PathBuf>,
    /// Texels along θ (columns).
    #[arg(long, default_value_t = LutSpec::default().width)]
    width: u32,
    /// Texels along n (rows).
    #[arg(long, default_value_t = LutSpec::default().height)]
    height: u32,
    /// Smallest Phong exponent (row 0).
    #[arg(long, default_value_t = LutSpec::default().n_min)]
    n_min: f64,
    /// Largest Phong exponent (last row).
    #[arg(long, default_value_t = LutSpec::default().n_max)]
    n_max: f64,
    /// Column parameterisation: linear, grazing, one-minus-cos.
    #[arg(long, default_value_t = LutSpec::default().theta_mapping)]
    theta_mapping: ThetaMapping,
    /// Row parameterisation: linear, log, sqrt.
    #[arg(long, default_value_t = LutSpec::default().n_mapping)]
    n_mapping: NMapping,
    /// Storage format of the texels: f16 or f32.
    #[arg(long, default_value_t = LutSpec::default().format)]
    format: StorageFormat,
    /// Measure every pair of parameterisations at this size and format, print a table and write
    /// nothing.
    #[arg(long)]
    sweep: bool,
}

impl Args {
    fn spec(&self) -> LutSpec {
        LutSpec {
            width: self.width,
            height: self.height,
            n_min: self.n_min,
            n_max: self.n_max,
            theta_mapping: self.theta_mapping,
            n_mapping: self.n_mapping,
            format: self.format,
        }
    }
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let spec = args.spec();
    spec.validate()?;
    if args.sweep {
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
    let Some(out) = &args.out else {
        anyhow::bail!("--out DIR is required");
    };
    let start = Instant::now();
    let (lut, meta) = lut_files::generate_with_metadata(spec)?;
    let paths =
        lut_files::write(out, &lut, &meta).with_context(|| format!("writing the LUT into {}", out.display()))?;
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
    for p in paths {
        println!("  wrote {}", p.display());
    }
    Ok(())
}
