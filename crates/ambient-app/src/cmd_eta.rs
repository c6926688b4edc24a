//! `ambient eta`: η(θ, n) at every pair of the given θ and n lists.

use anyhow::bail;
use std::io::Write;

use crate::value_lists::{Values, parse_values};

/// Print η(θ, n) for every (θ, n) pair (θ varies fastest).
#[derive(clap::Args)]
pub struct Args {
    /// Viewing angles in degrees, 0..=90: a number, a comma list, or start:stop:step.
    #[arg(long, value_parser = parse_values, allow_hyphen_values = true)]
    theta: Values,
    /// Phong exponents, real, >= 0: a number, a comma list, or start:stop:step.
    #[arg(long, value_parser = parse_values, allow_hyphen_values = true)]
    n: Values,
    /// Print CSV: the header `theta_deg,n,eta` and one row per pair, η to 17 significant digits.
    #[arg(long)]
    csv: bool,
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let (thetas, ns) = (&args.theta.0, &args.n.0);
    if let Some(t) = thetas.iter().find(|t| !(0.0..=90.0).contains(*t)) {
        bail!("--theta {t}: the viewing angle must be between 0 and 90 degrees");
    }
    if let Some(n) = ns.iter().find(|n| **n < 0.0) {
        bail!("--n {n}: the Phong exponent must be >= 0");
    }
    // Each list is capped where it is parsed; their product bounds the output.
    const MAX_PAIRS: usize = 10_000_000;
    if thetas.len().saturating_mul(ns.len()) > MAX_PAIRS {
        bail!("--theta and --n give {} pairs; at most {MAX_PAIRS} in one run", thetas.len() as u128 * ns.len() as u128);
    }
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    if args.csv {
        writeln!(out, "theta_deg,n,eta")?;
    } else {
        writeln!(out, "{:>10} {:>12} {:>24} {:>24}", "theta_deg", "n", "eta", "(n+1)*eta")?;
    }
    for &n in ns {
        for &t in thetas {
            let e = ambient_core::eta::eta(t.to_radians(), n);
            if args.csv {
                writeln!(out, "{t},{n},{e:.16e}")?;
            } else {
                writeln!(out, "{t:>10} {n:>12} {e:>24.16e} {:>24.16}", (n + 1.0) * e)?;
            }
        }
    }
    out.flush()?;
    Ok(())
}
