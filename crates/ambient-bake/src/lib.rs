//! The per-vertex unblocked-cone bake, its cache, refinement, and the CPU ground truth.
//!
//! [`bake`] casts rays from every vertex of an [`ambient_scene::Scene`] against one BVH of the
//! whole scene ([`trace`]; alpha-tested occluders in [`alpha`]) and stores `V_u`, `V_c`, the bent
//! normal, the aperture and the two-cap model's fit ([`specular_fit`]); [`cache`] keeps bakes on
//! disk keyed by the scene content and the settings; [`refine`] splits edges where the visibility
//! changes faster than the vertices; [`reference`] renders the exact integrals on the CPU (the
//! ground truth); [`bake_scene`] puts the stored bake, the cache and refinement together as the
//! program uses them. The settings a bake takes are the scene crate's ([`ValidSettings`]).
//!
//! ```
//! use ambient_bake::{BakeSettings, bake};
//! // A sphere alone is convex: nothing above any point is blocked.
//! let mut scene = ambient_scene::Scene::default();
//! ambient_scene::shapes::sphere(glam::Vec3::ZERO, 1.0, 24, 12).add_to(&mut scene, (0, 0, 0));
//! let settings = BakeSettings { rays: 32, ..Default::default() }.validate().expect("valid settings");
//! let baked = bake(&scene, &settings, &|_, _| true).expect("baked");
//! assert!(baked.vertices.iter().all(|v| v.v_u == 1.0 && v.v_c == 1.0));
//! ```

pub mod alpha;
pub mod bake;
pub mod cache;
pub mod reference;
pub mod refine;
pub mod sampling;
pub mod scene_bake;
pub mod specular_fit;
pub mod specular_pool;
pub mod trace;

pub use bake::{Bake, BakeError, BakeSettings, BakeStats, BakedVertex, SettingsError, ValidSettings, bake};
pub use scene_bake::{BakeRequest, SceneBake, bake_scene};
