//! The frame benchmarks' shared scene: the ~100k-triangle torus knot the frame-time goal is
//! measured on, baked, as GPU vertices, and the framed camera every shader is drawn with.

use ambient_bake::bake::{BakeSettings, bake};
use ambient_core::camera::{self, Camera};
use ambient_core::models::{Material, Model};
use ambient_render::renderer::{self, Frame, GpuVertex};
use ambient_scene::{Scene, shapes};
use glam::Vec3;

/// The knot, its GPU vertices (32 rays per vertex: the frame time does not depend on the ray count).
pub fn knot() -> (Scene, Vec<GpuVertex>) {
    let mut scene = Scene { source: "torus knot 100k".into(), ..Default::default() };
    shapes::torus_knot(2, 3, 1.0, 0.12, 1000, 50).add_to(&mut scene, (0, 0, 0));
    let baked =
        bake(&scene, &BakeSettings { rays: 32, ..Default::default() }.validate().unwrap(), &|_, _| true).expect("bake");
    let vertices = renderer::interleave(&scene.positions, &scene.normals, &scene.albedo(), &scene.uvs, &baked.vertices);
    (scene, vertices)
}

/// The frame of `model` with the camera framing `bounds` at `size`, default material, no colours.
pub fn frame(bounds: (Vec3, Vec3), size: (u32, u32), model: Model) -> Frame {
    let (lo, hi) = bounds;
    let cam =
        Camera::frame(lo, hi, camera::default_view_direction(), camera::DEFAULT_FOV_DEG, size.0 as f32 / size.1 as f32);
    Frame {
        camera: cam,
        clip: cam.clip_planes(lo, hi),
        model,
        material: Material::default(),
        exposure: 1.0,
        use_color: false,
        lod: None,
        environment: None,
    }
}

/// The median of `times` (sorted in place), in milliseconds: what every frame benchmark reports.
pub fn median_ms(times: &mut [std::time::Duration]) -> f64 {
    times.sort();
    times[times.len() / 2].as_secs_f64() * 1e3
}
