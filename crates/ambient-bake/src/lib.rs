//! Scene loading and the per-vertex unblocked-cone bake.
//!
//! [`gltf_load`] turns a glTF 2.0 file into a world-space [`Scene`]; [`subdivide`] optionally refines it;
//! [`bake`] casts rays from every vertex against one BVH of the whole scene and stores `V_u`, `V_c`, the
//! bent normal and the aperture; [`cache`] keeps bakes on disk keyed by the scene content and the settings.

pub mod asset_files;
pub mod gltf_load;
pub mod gltf_write;
pub mod scene;
pub mod scenes;

pub use gltf_load::{LoadOptions, SceneError, load, load_slice, load_with};
pub use scene::{Bounds, PrimitiveInstance, Scene};
pub mod bake;
pub mod cache;
pub mod reference;
pub mod robust;
pub mod sampling;
pub mod subdivide;
pub mod trace;

pub use bake::{Bake, BakeError, BakeSettings, BakeStats, BakedVertex, SettingsError, ValidSettings, bake};
pub use subdivide::subdivide;
pub mod shapes;
