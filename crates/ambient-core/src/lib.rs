//! The math of generalised ambient reflection (Zhang & Gao): η(θ, n) for every real Phong exponent,
//! the corrected Lambert constant, the model formulas, the η lookup table with its files, the cone
//! model beyond the paper with its 3D table, the model ids and material
//! parameters shared by the GPU and CPU renderers, and the pinhole camera they both use.
//! No GPU dependency: the renderer and the bake build on this crate, never the other way round.
//!
//! Entry points: [`eta::eta`] (η for any real exponent), [`models`] (the model formulas and ids,
//! [`models::Material`]), [`lut`] / [`cone_lut`] (the tables and their files), [`cone`] (the cone
//! integrals), [`camera::Camera`], [`baked::BakedVertex`] (what a bake stores per vertex),
//! [`atomic`] (atomic file writes) and [`budget`] (the memory budget). The derivations are in the
//! repository's `docs/design.md`.
//!
//! ```
//! use ambient_core::eta::eta;
//! // Head-on, the lobe is whole: η(0, n) = 1/(n+1); at grazing half of it: 1/(2(n+1)).
//! let n = 10.5;
//! assert!((eta(0.0, n) - 1.0 / (n + 1.0)).abs() < 1e-12);
//! assert!((eta(std::f64::consts::FRAC_PI_2, n) - 0.5 / (n + 1.0)).abs() < 1e-12);
//! // The convex Lambert term is π i_a k_d (the paper's eq. (6) prints 2π).
//! let m = ambient_core::models::Material::default();
//! assert!(m.validate().is_ok());
//! ```

/// `FromStr` / `Display` with the same kebab-case names as the metadata's serde names.
// Defined before the modules, so that every table module can use it.
macro_rules! kebab_from_str {
    ($t:ty, $($name:literal => $v:expr),+) => {
        impl $t {
            /// Every name `FromStr` accepts, in declaration order.
            pub const NAMES: &'static [&'static str] = &[$($name),+];
        }
        impl std::str::FromStr for $t {
            type Err = $crate::UnknownName;
            fn from_str(s: &str) -> Result<Self, $crate::UnknownName> {
                match s {
                    $($name => Ok($v),)+
                    _ => Err($crate::UnknownName { value: s.to_owned(), expected: Self::NAMES }),
                }
            }
        }
        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                let names = [$(($v, $name)),+];
                let name = names.iter().find(|(v, _)| v == self).map_or("?", |(_, n)| *n);
                f.write_str(name)
            }
        }
    };
}

/// A name that `FromStr` of one of this crate's enums does not know.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown value '{value}'; expected one of: {}", expected.join(", "))]
pub struct UnknownName {
    /// What was given.
    pub value: String,
    /// The names that are accepted.
    pub expected: &'static [&'static str],
}

pub mod atomic;
pub mod baked;
pub mod budget;
pub mod camera;
pub mod caps;
pub mod cone;
pub mod cone_lut;
pub mod environment;
pub mod eta;
pub mod extent;
pub mod image_metrics;
pub mod lobe_map;
pub mod lod;
pub mod lut;
pub mod lut_files;
pub mod lut_set;
pub mod lut_work;
pub mod models;
pub mod progress;
pub mod reference;
pub mod repeats;
pub mod sh;
pub mod sun;
pub mod surface;
pub mod texture_files;
