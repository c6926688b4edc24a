//! What alpha-tested occluders cost the bake: a floor (128² quads) under twelve leafy panels
//! (32² quads each) whose 64² texture cuts away half the texels in a checker (`MASK`), baked whole
//! at 256 rays per vertex, against the same scene with the panels `OPAQUE` — the same rays, in one
//! run, alternating, three bakes of each; Mrays/s of the best. `cargo bench -p ambient-bake --bench alpha`.

#![allow(clippy::unwrap_used)] // A benchmark fails loudly.

use ambient_bake::{BakeSettings, bake};
use ambient_core::surface::{AlphaMode, Filter, IDENTITY_TRANSFORM, Image, Sampler, SurfaceMaterial, TextureRef};
use ambient_scene::{Scene, shapes};
use glam::Vec3;

fn scene(mode: AlphaMode) -> Scene {
    let mut s = Scene::default();
    shapes::plane(Vec3::ZERO, 8.0, 128).add_to(&mut s, (0, 0, 0));
    let texels: Vec<u8> = (0..64 * 64)
        .flat_map(|p| [90, 160, 60, if ((p % 64) / 4 + (p / 64) / 4) % 2 == 0 { 255 } else { 0 }])
        .collect();
    s.images.push(Image { name: "leaves".into(), width: 64, height: 64, rgba: texels });
    let sampler = Sampler { mag: Filter::Nearest, min: Filter::Nearest, mipmap: None, ..Sampler::default() };
    s.materials.push(SurfaceMaterial {
        texture: Some(TextureRef { image: 0, sampler, tex_coord: 0, transform: IDENTITY_TRANSFORM }),
        alpha_mode: mode,
        double_sided: true,
        ..Default::default()
    });
    for k in 0..12 {
        let (x, z) = ((k % 4) as f32 * 1.8 - 2.7, (k / 4) as f32 * 2.2 - 2.2);
        let panel =
            shapes::Mesh::grid(32, 32, false, |u, v| Vec3::new(x - 0.7 + 1.4 * u, 0.3 + 1.2 * v, z + 0.3 * (u - 0.5)));
        let n = panel.positions.len();
        let uvs: Vec<[f32; 4]> = (0..n).map(|i| [(i % 33) as f32 / 32.0, (i / 33) as f32 / 32.0, 0.0, 0.0]).collect();
        s.push_instance_uv(
            (1 + k, 1 + k, 0),
            panel.positions,
            Some(panel.normals),
            None,
            Some(uvs),
            panel.triangles,
            [1.0; 4],
        );
        if let Some(last) = s.instances.last_mut() {
            last.material = Some(0);
        }
    }
    s.validate().unwrap();
    s
}

fn main() {
    let settings = BakeSettings { rays: 256, ..Default::default() }.validate().unwrap();
    let (opaque, masked) = (scene(AlphaMode::Opaque), scene(AlphaMode::Mask));
    let (mut best_o, mut best_m) = (0.0f64, 0.0f64);
    for _ in 0..3 {
        best_o = best_o.max(bake(&opaque, &settings, &|_, _| true).unwrap().stats.mrays_per_s());
        best_m = best_m.max(bake(&masked, &settings, &|_, _| true).unwrap().stats.mrays_per_s());
    }
    println!(
        "scene: {} vertices, {} triangles, 256 rays per vertex, {} threads",
        opaque.vertex_count(),
        opaque.triangles.len(),
        rayon::current_num_threads()
    );
    println!("| panels | Mrays/s |");
    println!("|---|---|");
    println!("| opaque | {best_o:.2} |");
    println!("| MASK (half cut away) | {best_m:.2} ({:.2}× opaque) |", best_m / best_o);
}
