//! The math of generalised ambient reflection (Zhang & Gao): η(θ, n) for every real Phong exponent,
//! the corrected Lambert constant, the model formulas, the η lookup table with its files, the cone
//! model beyond the paper with its 3D table, the model ids and material
//! parameters shared by the GPU and CPU renderers, and the pinhole camera they both use.
//! No GPU dependency: the renderer and the bake build on this crate, never the other way round.

pub mod camera;
pub mod cone;
pub mod cone_lut;
pub mod eta;
pub mod lut;
pub mod lut_files;
pub mod models;
pub mod reference;
