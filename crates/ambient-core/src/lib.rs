//! The math of generalised ambient reflection (Zhang & Gao): η(θ, n) for every real Phong exponent,
//! the corrected Lambert constant, the model formulas, the η lookup table with its files, the cone
//! model beyond the paper with its 3D table, the model ids and material
//! parameters shared by the GPU and CPU renderers, and the pinhole camera they both use.
//! No GPU dependency: the renderer and the bake build on this crate, never the other way round.

/// `FromStr` / `Display` with the same kebab-case names as the metadata's serde names.
// Defined before the modules, so that every table module can use it.
macro_rules! kebab_from_str {
    ($t:ty, $($name:literal => $v:expr),+) => {
        impl std::str::FromStr for $t {
            type Err = String;
            fn from_str(s: &str) -> Result<Self, String> {
                match s {
                    $($name => Ok($v),)+
                    _ => Err(format!("unknown value '{s}'; expected one of: {}", [$($name),+].join(", "))),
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

pub mod camera;
pub mod cone;
pub mod cone_lut;
pub mod eta;
pub mod lut;
pub mod lut_files;
pub mod models;
pub mod reference;
