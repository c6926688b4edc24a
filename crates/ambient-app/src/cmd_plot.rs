//! `ambient plot-eta`: the paper's Fig. 1, η against θ for several Phong exponents.

use std::path::PathBuf;

use anyhow::{Context, anyhow};
use plotters::prelude::*;

/// Plot η(θ, n) and (n+1)·η(θ, n) against θ for several n.
#[derive(clap::Args)]
pub struct Args {
    /// Output PNG file.
    #[arg(long, default_value = "fig1.png")]
    out: PathBuf,
    /// Exponents to draw (comma list).
    #[arg(long, value_delimiter = ',', default_values_t = [0.0, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0])]
    n: Vec<f64>,
    /// Image width in pixels.
    #[arg(long, default_value_t = 1400)]
    width: u32,
    /// Image height in pixels.
    #[arg(long, default_value_t = 560)]
    height: u32,
}

pub const FONT: &str = "sans-serif";

pub fn register_font() -> anyhow::Result<()> {
    plotters::style::register_font(FONT, FontStyle::Normal, epaint_default_fonts::UBUNTU_LIGHT)
        .map_err(|_| anyhow!("the embedded font could not be loaded"))
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    ambient_core::atomic::check_destination(&args.out)?;
    if let Some(n) = args.n.iter().find(|n| !(n.is_finite() && **n >= 0.0)) {
        anyhow::bail!("--n {n}: exponents must be finite and >= 0");
    }
    if args.width < 200 || args.height < 150 || args.width > 16384 || args.height > 16384 {
        anyhow::bail!(
            "--width {} --height {}: the figure needs 200x150 to 16384x16384 pixels",
            args.width,
            args.height
        );
    }
    if args.n.len() > 64 {
        anyhow::bail!("--n: at most 64 exponents in one figure, not {}", args.n.len());
    }
    register_font()?;
    draw(args).with_context(|| format!("drawing {}", args.out.display()))?;
    status!("wrote {}", args.out.display());
    Ok(())
}

fn draw(args: &Args) -> anyhow::Result<()> {
    let mut pixels = vec![0u8; args.width as usize * args.height as usize * 3];
    draw_into(args, &mut pixels)?;
    let image = image::RgbImage::from_raw(args.width, args.height, pixels)
        .ok_or_else(|| anyhow!("internal error: plot buffer has the wrong size"))?;
    crate::images::save_png(&args.out, &image)?;
    Ok(())
}

fn draw_into(args: &Args, pixels: &mut [u8]) -> anyhow::Result<()> {
    let root = BitMapBackend::with_buffer(pixels, (args.width, args.height)).into_drawing_area();
    root.fill(&WHITE)?;
    let (left, right) = root.split_horizontally(args.width / 2);
    let thetas: Vec<f64> = (0..=180).map(|i| f64::from(i) * 0.5).collect();
    let panels = [
        Panel {
            title: "η(θ, n): specular ambient term, eq. (16)",
            y_label: "η",
            y_range: 0.0..1.0,
            legend: SeriesLabelPosition::UpperRight,
            f: eta_deg,
        },
        Panel {
            title: "(n+1)·η(θ, n): the quantity the LUT stores",
            y_label: "(n+1)·η",
            y_range: 0.45..1.02,
            legend: SeriesLabelPosition::LowerLeft,
            f: g_deg,
        },
    ];
    for (area, Panel { title, y_label, y_range, legend, f }) in [left, right].into_iter().zip(panels) {
        let mut chart = ChartBuilder::on(&area)
            .caption(title, (FONT, 22))
            .margin(12)
            .x_label_area_size(42)
            .y_label_area_size(56)
            .build_cartesian_2d(0.0..90.0, y_range)?;
        chart.configure_mesh().x_desc("viewing angle θ (degrees)").y_desc(y_label).label_style((FONT, 15)).draw()?;
        for (k, &n) in args.n.iter().enumerate() {
            let color = Palette99::pick(k).to_rgba();
            chart
                .draw_series(LineSeries::new(thetas.iter().map(|&t| (t, f(t, n))), color.stroke_width(2)))?
                .label(format!("n = {n}"))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2)));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FONT, 15))
            .position(legend)
            .draw()?;
    }
    root.present()?;
    Ok(())
}

/// One chart of the figure.
struct Panel {
    title: &'static str,
    y_label: &'static str,
    y_range: std::ops::Range<f64>,
    legend: SeriesLabelPosition,
    f: fn(f64, f64) -> f64,
}

fn eta_deg(theta_deg: f64, n: f64) -> f64 {
    ambient_core::eta::eta(theta_deg.to_radians(), n)
}

fn g_deg(theta_deg: f64, n: f64) -> f64 {
    ambient_core::eta::g(theta_deg.to_radians(), n)
}
