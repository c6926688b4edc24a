//! Scene loading and the per-vertex unblocked-cone bake.
//!
//! [`gltf_load`] turns a glTF 2.0 file into a world-space [`Scene`]; [`subdivide`] optionally refines it;
//! [`bake`] casts rays from every vertex against one BVH of the whole scene and stores `V_u`, `V_c`, the
//! bent normal and the aperture; [`cache`] keeps bakes on disk keyed by the scene content and the settings;
//! [`reference`] renders the exact integrals on the CPU (the ground truth). Loading is safe for
//! untrusted files: URIs stay inside the asset's folder ([`LoadOptions`]), reads are bounded, and
//! every defect is a [`SceneError`] naming the file.
//!
//! ```
//! use ambient_bake::{BakeSettings, bake, shapes};
//! // A sphere alone is convex: nothing above any point is blocked.
//! let mut scene = ambient_bake::Scene::default();
//! shapes::sphere(glam::Vec3::ZERO, 1.0, 24, 12).add_to(&mut scene, (0, 0, 0));
//! let settings = BakeSettings { rays: 32, ..Default::default() }.validate().expect("valid settings");
//! let baked = bake(&scene, &settings, &|_, _| true).expect("baked");
//! assert!(baked.vertices.iter().all(|v| v.v_u == 1.0 && v.v_c == 1.0));
//! ```

pub mod airliner;
pub mod alpha;
pub mod asset_files;
pub mod gltf_export;
pub mod gltf_load;
pub mod gltf_write;
pub mod occlusion_scenes;
pub mod scene;
pub mod scenes;

pub use gltf_load::{LoadOptions, SceneError, load, load_slice, load_with};
pub use scene::{Bounds, PrimitiveInstance, Scene};
pub mod bake;
pub mod cache;
pub mod lod;
pub mod reference;
pub mod refine;
pub mod robust;
pub mod sampling;
pub mod specular_fit;
pub mod subdivide;
pub mod textured;
pub mod trace;

pub use bake::{Bake, BakeError, BakeSettings, BakeStats, BakedVertex, SettingsError, ValidSettings, bake};
pub use subdivide::subdivide;
pub mod shapes;
