//! The procedural scenes: generated deterministically, written as `.glb` into `assets/scenes/` by
//! `cargo xtask scenes` (a test checks the committed files are fresh), the default one embedded in
//! the binary so that every subcommand works without a file argument.

use glam::Vec3;

use crate::gltf_write::GltfBuilder;
use crate::scene::Scene;
use crate::shapes::{self, Mesh};

pub use crate::shapes::Part;

/// A procedural scene.
pub struct SceneSpec {
    /// File stem under `assets/scenes/`.
    pub name: &'static str,
    /// One line for listings.
    pub description: &'static str,
    build: fn() -> Vec<Part>,
    /// A scene that writes its own file (textures and materials beyond a base colour).
    file: Option<fn() -> Vec<u8>>,
    /// The view it is shown from by default, `(eye, target)`, written as `asset.extras.ambient_view`
    /// (`None`: the standard framing of its bounds).
    view: Option<([f32; 3], [f32; 3])>,
}

impl SceneSpec {
    /// The scene's named meshes with their base colours (`None`: no material).
    pub fn meshes(&self) -> Vec<Part> {
        (self.build)()
    }

    /// The scene as `.glb` bytes (deterministic: same bytes on every run and machine). Each base
    /// colour becomes one material, shared by the parts that have it.
    pub fn glb(&self) -> Vec<u8> {
        if let Some(file) = self.file {
            return file();
        }
        let mut b = GltfBuilder::default();
        let mut materials: Vec<([f32; 4], usize)> = Vec::new();
        for (name, mesh, color) in self.meshes() {
            let material = color.map(|c| match materials.iter().find(|(k, _)| *k == c) {
                Some(&(_, m)) => m,
                None => {
                    let m = b.material(c);
                    materials.push((c, m));
                    m
                }
            });
            b.add_mesh(&mesh, name, material);
        }
        if let Some((eye, target)) = self.view {
            b.json["asset"]["extras"] = serde_json::json!({"ambient_view": {"eye": eye, "target": target}});
        }
        b.to_glb()
    }
}

/// Parts without materials.
fn plain(parts: Vec<(&'static str, Mesh)>) -> Vec<Part> {
    parts.into_iter().map(|(n, m)| (n, m, None)).collect()
}

/// The floor of every scene: 8 × 8 at `y = 0`, 128 × 128 quads (edge 1/16) so contact shadows resolve.
fn floor() -> Mesh {
    shapes::plane(Vec3::ZERO, 8.0, 128)
}

/// Every procedural scene; the first is the default.
pub const SCENES: &[SceneSpec] = &[
    SceneSpec {
        name: "airliner",
        description: "the paper's Fig. 3: a four-engine wide-body airliner (747 proportions) on a platform",
        build: crate::airliner::scene_parts,
        file: None,
        // Low, from ahead of the right wing: the upper deck, the nacelles and the gear, and the
        // platform darkening under wings and fuselage — what the figure is for.
        view: Some(([3.9, 1.25, 4.4], [-0.05, 0.3, 0.0])),
    },
    SceneSpec {
        name: "platform",
        description: "a plane with a platform: a 2 × 0.5 × 2 box standing on the floor",
        build: || {
            plain(vec![
                ("floor", floor()),
                ("platform", shapes::grid_box(Vec3::new(0.0, 0.25, 0.0), Vec3::new(1.0, 0.25, 1.0), 32)),
            ])
        },
        file: None,
        view: None,
    },
    SceneSpec {
        name: "well",
        description: "a cylindrical well of radius 0.5 and depth 1 in the ground",
        build: || plain(vec![("well", shapes::well(0.5, 1.0, 4.0, 128, 24))]),
        file: None,
        view: None,
    },
    SceneSpec {
        name: "bowl",
        description: "a concave hemispherical bowl (radius 1) resting on the floor",
        build: || plain(vec![("floor", floor()), ("bowl", shapes::bowl(1.0, 0.08, 96, 24))]),
        file: None,
        view: None,
    },
    SceneSpec {
        name: "torus-knot",
        description: "a (2, 3) torus knot hovering 0.25 above the floor",
        build: || {
            let knot = shapes::torus_knot(2, 3, 1.2, 0.22, 384, 24);
            let low = knot.positions.iter().map(|p| p.y).fold(f32::INFINITY, f32::min);
            plain(vec![("floor", floor()), ("torus-knot", knot.translated(Vec3::new(0.0, 0.25 - low, 0.0)))])
        },
        file: None,
        view: None,
    },
    SceneSpec {
        name: "textured",
        description: "a checker floor, a textured crate, a fence cut out by its texture's alpha, a vertex-coloured sphere",
        build: Vec::new,
        file: Some(crate::textured::glb),
        view: None,
    },
    SceneSpec {
        name: "canopy",
        description: "specular occlusion: a slab hovering 0.6 above the floor (sky on every side under it)",
        build: crate::occlusion_scenes::canopy,
        file: None,
        view: Some(([2.6, 1.3, 2.8], [0.0, 0.2, 0.0])),
    },
    SceneSpec {
        name: "slot",
        description: "specular occlusion: two parallel walls 0.6 apart (the sky a band between them)",
        build: crate::occlusion_scenes::slot,
        file: None,
        view: Some(([1.6, 2.0, 2.6], [0.0, 0.2, 0.3])),
    },
    SceneSpec {
        name: "corner",
        description: "specular occlusion: two walls meeting at a right angle",
        build: crate::occlusion_scenes::corner,
        file: None,
        view: Some(([2.4, 1.6, 2.4], [0.3, 0.3, 0.3])),
    },
    SceneSpec {
        name: "openings",
        description: "specular occlusion: a closed room lit through two skylights, seen from inside",
        build: crate::occlusion_scenes::openings,
        file: None,
        view: Some(([0.7, 0.85, 0.8], [-0.3, 0.0, -0.4])),
    },
    SceneSpec {
        name: "ring",
        description: "specular occlusion: 270° of a ring wall around a floor point, open towards +x",
        build: crate::occlusion_scenes::ring,
        file: None,
        view: Some(([2.6, 2.0, 1.0], [0.0, 0.1, 0.0])),
    },
    SceneSpec {
        name: "cave",
        description: "specular occlusion: a tunnel closed at the back (a cave mouth)",
        build: crate::occlusion_scenes::cave,
        file: None,
        view: Some(([1.0, 0.9, 2.2], [0.0, 0.2, -0.6])),
    },
    SceneSpec {
        name: "stairs",
        description: "specular occlusion: six steps (each a corner and a ledge)",
        build: crate::occlusion_scenes::stairs,
        file: None,
        view: Some(([2.2, 1.6, 1.8], [0.0, 0.4, -0.8])),
    },
    SceneSpec {
        name: "sphere",
        description: "a unit sphere alone: convex, so V_u = V_c = 1 everywhere",
        build: || plain(vec![("sphere", shapes::sphere(Vec3::ZERO, 1.0, 96, 48))]),
        file: None,
        view: None,
    },
];

/// The default scene's name.
pub const DEFAULT_SCENE: &str = "airliner";

/// The default scene as embedded in the binary.
pub const DEFAULT_GLB: &[u8] = include_bytes!("../../../assets/scenes/airliner.glb");

/// The embedded default scene, loaded.
pub fn default_scene() -> Result<Scene, crate::SceneError> {
    crate::load_slice(DEFAULT_GLB, std::path::Path::new("default scene (airliner)"), None)
}

/// The spec of a scene by name.
pub fn find(name: &str) -> Option<&'static SceneSpec> {
    SCENES.iter().find(|s| s.name == name)
}
