//! Scenes for ambient: what the bake and the renderers take, and the files they come from and go to.
//!
//! [`gltf_load`] turns a glTF 2.0 file into a world-space [`Scene`] (safe for untrusted files: URIs
//! stay inside the asset's folder, [`LoadOptions`]; reads are bounded; every defect is a
//! [`SceneError`] naming the file); [`subdivide`] splits its edges; [`lod`] builds its levels of
//! detail; [`gltf_export`] writes a bake back into the file in the format of [`stored`], which the
//! loader reads back; [`settings`] holds the settings a bake is made with; [`gltf_write`],
//! [`shapes`] and [`scenes`] make the procedural scenes, the embedded default among them.
//!
//! ```
//! let scene = ambient_scene::scenes::default_scene().expect("the embedded scene loads");
//! assert!(scene.validate().is_ok() && scene.vertex_count() > 0);
//! // A sphere of 24 segments and 12 stacks: a closed mesh.
//! let mut sphere = ambient_scene::Scene::default();
//! ambient_scene::shapes::sphere(glam::Vec3::ZERO, 1.0, 24, 12).add_to(&mut sphere, (0, 0, 0));
//! assert!(sphere.validate().is_ok());
//! ```

pub mod airliner;
pub mod asset_files;
pub mod environment_file;
pub mod gltf_doc;
pub mod gltf_export;
pub mod gltf_load;
pub mod gltf_refined;
pub mod gltf_write;
pub mod lod;
pub mod occlusion_scenes;
pub mod robust;
pub mod scene;
pub mod scenes;
pub mod settings;
pub mod shapes;
pub mod stored;
pub mod subdivide;
pub mod textured;

pub use gltf_load::{LoadOptions, SceneError, load, load_slice, load_with};
pub use scene::{Bounds, PrimitiveInstance, Scene};
pub use settings::{BakeSettings, SettingsError, ValidSettings};
pub use subdivide::subdivide;
