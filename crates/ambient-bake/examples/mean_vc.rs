//! Bakes a glTF file and prints its mean cosine-weighted visibility `V_c`:
//! `cargo run -p ambient-bake --example mean_vc [SCENE.gltf|.glb]` (default: the embedded scene).

use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path: Option<PathBuf> = std::env::args().skip(1).find(|a| !a.starts_with('-')).map(PathBuf::from);
    let scene = match &path {
        Some(p) => ambient_scene::load(p)?,
        None => ambient_scene::scenes::default_scene()?,
    };
    // Settings are checked once, where they enter; the bake takes only checked ones.
    let settings = ambient_bake::BakeSettings { rays: 64, ..Default::default() }.validate()?;
    let bake = ambient_bake::bake(&scene, &settings, &|_, _| true)?;
    let mean = bake.vertices.iter().map(|v| f64::from(v.v_c)).sum::<f64>() / bake.vertices.len() as f64;
    println!("{}: {} vertices, mean V_c {mean:.4}", scene.source, bake.vertices.len());
    Ok(())
}
