//! The seventh link of the trace chain: the run-time choice of the bundle walk's build — compiled
//! for AVX-512 with the [`Wide`] lane tests, for AVX2 with the [`Avx2`] ones, or portable — with
//! the `unsafe` calls of the `#[target_feature]` walks after their features were detected. It uses
//! the links before it.

#[cfg(target_arch = "x86_64")]
use super::avx2::{Avx2, has_avx512};
use super::build::Tracer;
use super::lanes::Portable;
#[cfg(target_arch = "x86_64")]
use super::lanes::{Lanes, Wide};
#[cfg(target_arch = "x86_64")]
use super::rays::Grouped;
use super::rays::{Bundle, Mask};

impl Tracer {
    /// [`Tracer::occluded_bundle_with`] with the walk compiled for AVX-512 (and BMI, POPCNT) where
    /// the processor has it ([`has_avx512`]), with the [`Wide`] lane tests, else for AVX2 with the [`Avx2`] ones,
    /// else portably; the rays grouped as each form asks. Every lane computes what the portable form
    /// computes, so the answers are the same (tested bit for bit). docs/performance.md gives the
    /// paired gains.
    pub(super) fn occluded_bundle_dispatch(&self, b: &Bundle, tmax: f32, near: f32) -> Mask {
        #[cfg(target_arch = "x86_64")]
        if has_avx512() {
            return self.occluded_bundle_by(Wide::GROUPED, b, tmax, near, |g| {
                #[allow(unsafe_code)]
                // SAFETY: the processor has every feature the function is compiled for (checked just above).
                unsafe {
                    self.occluded_grouped_avx512(g, tmax, near)
                }
            });
        }
        #[cfg(target_arch = "x86_64")]
        if let Some(avx2) = Avx2::detect() {
            return self.occluded_bundle_by(Avx2::GROUPED, b, tmax, near, |g| {
                #[allow(unsafe_code)]
                // SAFETY: the processor has every feature the function is compiled for: an `Avx2`
                // exists only where it does (its type doc).
                unsafe {
                    self.occluded_grouped_avx2(avx2, g, tmax, near)
                }
            });
        }
        self.occluded_bundle_with(Portable, b, tmax, near)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512vl,avx512bw,avx512dq,bmi1,bmi2,lzcnt,popcnt")]
    fn occluded_grouped_avx512(&self, g: &Grouped, tmax: f32, near: f32) -> Mask {
        self.occluded_grouped(Wide, g, tmax, near)
    }

    /// The same with AVX2 (and BMI, POPCNT) and the [`Avx2`] lane tests: for the processors without
    /// AVX-512.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,bmi1,bmi2,lzcnt,popcnt")]
    fn occluded_grouped_avx2(&self, avx2: Avx2, g: &Grouped, tmax: f32, near: f32) -> Mask {
        self.occluded_grouped(avx2, g, tmax, near)
    }
}
