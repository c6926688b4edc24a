//! What generating a table costs, known before any work: the evaluations of the exact function
//! (the texels and the error measurement's points, [`crate::lut::EtaLut::measure`] and
//! [`crate::cone_lut::ConeLut::measure`]), the bytes they need at once, and a time estimate from a
//! timed sample of the table's own evaluations. [`evaluated`] (from [`crate::progress`]) counts
//! the evaluations done so far in this process, for a progress line.

use std::time::Instant;

use crate::cone_lut::ConeLutSpec;
use crate::lut::LutSpec;
pub use crate::progress::evaluated;

/// A table's cost.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Work {
    /// Evaluations of the exact function: texels plus measured points.
    pub evaluations: u64,
    /// Peak bytes: the texels, their encoded files, the measured points with their exact values
    /// and one filter's errors.
    pub bytes: u64,
    /// Mean seconds of one evaluation, timed on a sample spread over the table.
    pub seconds_each: f64,
}

impl Work {
    /// The estimated wall time on `threads` threads.
    pub fn seconds(&self, threads: usize) -> f64 {
        self.evaluations as f64 * self.seconds_each / threads.max(1) as f64
    }
}

/// Mean time of `f` over a spread of `k` points, at least one.
fn timed(points: impl Iterator<Item = (f64, f64, f64)>, f: impl Fn(f64, f64, f64) -> f64) -> f64 {
    let start = Instant::now();
    let (mut count, mut sink) = (0u32, 0.0);
    for (a, b, c) in points {
        sink += f(a, b, c);
        count += 1;
    }
    std::hint::black_box(sink);
    start.elapsed().as_secs_f64() / f64::from(count.max(1))
}

/// Eight samples along an axis of `len` texels.
fn spread(len: u32) -> impl Iterator<Item = u32> + Clone {
    (0..8u32).map(move |k| k * (len - 1) / 7)
}

/// The η table's cost ([`crate::lut::EtaLut::generate`] and its measurement: five points per
/// interval along each axis, plus the ends).
pub fn eta(spec: &LutSpec) -> Work {
    let (w, h) = (u64::from(spec.width), u64::from(spec.height));
    let points = (5 * (w - 1) + 2) * (5 * (h - 1) + 2);
    let sample = spread(spec.width).flat_map(|j| spread(spec.height).map(move |i| (j, i)));
    let seconds_each =
        timed(sample.map(|(j, i)| (spec.column_theta(j), spec.row_n(i), 0.0)), |t, n, _| crate::eta::g(t, n));
    Work { evaluations: w * h + points, bytes: 20 * w * h + 16 * points, seconds_each }
}

/// The cone table's cost ([`crate::cone_lut::ConeLut::generate`] and its measurement: at most two
/// points per cell).
pub fn cone(spec: &ConeLutSpec) -> Work {
    let texels = u64::from(spec.width) * u64::from(spec.height) * u64::from(spec.depth);
    let points = 2 * u64::from(spec.width - 1) * u64::from(spec.height - 1) * u64::from(spec.depth - 1);
    let sample = spread(spec.width)
        .flat_map(|j| spread(spec.height).map(move |i| (j, i)))
        .flat_map(|(j, i)| spread(spec.depth).step_by(2).map(move |k| (j, i, k)));
    let seconds_each =
        timed(sample.map(|(j, i, k)| (spec.column_d(j), spec.row_alpha(i), spec.layer_n(k))), ConeLutSpec::texel_value);
    Work { evaluations: texels + points, bytes: 20 * texels + 40 * points, seconds_each }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The counts are those the generators make: the η table's measurement reports its points,
    /// and the counter advances by at least the texels and points of a generation (other tests
    /// may generate tables at the same time).
    #[test]
    fn the_counts_are_the_generators_own() {
        let spec = LutSpec { width: 9, height: 7, ..LutSpec::default() };
        let work = eta(&spec);
        let before = evaluated();
        let (_, meta) = crate::lut_files::generate_with_metadata(spec).unwrap();
        let points = meta.errors[0].points as u64;
        assert_eq!(work.evaluations, 9 * 7 + points);
        assert!(evaluated() - before >= work.evaluations, "the counter saw every evaluation");
        assert!(work.seconds_each > 0.0 && work.seconds_each < 1.0);
    }
}
