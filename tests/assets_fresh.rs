//! Generated files committed under `assets/` must match what the generators produce now.

#![allow(clippy::unwrap_used)] // Test helpers, like the tests, fail loudly on unexpected errors.

use std::path::Path;

#[test]
fn eta_lut_is_fresh() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets");
    if let Err(why) = ambient_core::lut_files::check_fresh(&dir, ambient_core::lut::LutSpec::default()) {
        panic!("assets/eta_lut.* are stale:\n{why}\nrun `cargo xtask lut` and commit");
    }
}

#[test]
fn cone_lut_is_fresh() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets");
    if let Err(why) = ambient_core::cone_lut::check_fresh(&dir, ambient_core::cone_lut::ConeLutSpec::default()) {
        panic!("assets/cone_lut.* are stale:\n{why}\nrun `cargo xtask lut` and commit");
    }
}

#[test]
fn procedural_scenes_are_fresh_and_load() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenes");
    for spec in ambient_scene::scenes::SCENES {
        let path = dir.join(format!("{}.glb", spec.name));
        let committed =
            std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}; run `cargo xtask scenes`", path.display()));
        assert!(committed == spec.glb(), "{} is stale: run `cargo xtask scenes` and commit", path.display());
        let scene = ambient_scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
        assert!(scene.warnings.is_empty(), "{}: {:?}", spec.name, scene.warnings);
        // Each bakes; the lone sphere is convex, so it sees the whole hemisphere everywhere.
        let settings = ambient_bake::BakeSettings { rays: 8, ..Default::default() }.validate().unwrap();
        let bake = ambient_bake::bake(&scene, &settings, &|_, _| true).unwrap();
        assert!(bake.vertices.iter().all(|v| (0.0..=1.0).contains(&v.v_u) && (0.0..=1.0).contains(&v.v_c)));
        if spec.name == "sphere" {
            assert!(bake.vertices.iter().all(|v| v.v_u == 1.0 && v.v_c == 1.0), "the sphere occludes itself");
        }
    }
    // The embedded default is the committed file.
    assert!(ambient_scene::scenes::DEFAULT_GLB == std::fs::read(dir.join("airliner.glb")).unwrap().as_slice());
}
