//! Rendering past the device's buffer limits: a mesh larger than one vertex buffer is drawn in
//! chunks, and an image larger than one readback buffer (or texture) is rendered in tiles. The same
//! frame on a device with a tiny `max_buffer_size` (8 KiB: 186 vertices a chunk, a handful of rows
//! a tile) must equal the frame drawn whole on a normal device.

#[allow(dead_code)] // the compute-dispatch helper serves the probe tests, not this one
mod common;

use ambient_core::camera::{self, Camera};
use ambient_core::models::{Material, Model};
use ambient_render::readback;
use ambient_render::renderer::{self, Frame, GpuMesh, GpuVertex, Renderer};

/// A bumpy 30 × 30 heightfield with visibility varying across it.
fn mesh() -> (Vec<GpuVertex>, Vec<[u32; 3]>) {
    let n = 30u32;
    let mut v = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let (x, z) = (i as f32 / (n - 1) as f32 * 2.0 - 1.0, j as f32 / (n - 1) as f32 * 2.0 - 1.0);
            let y = 0.2 * (3.0 * x).sin() * (2.0 * z).cos();
            let vis = 0.5 + 0.5 * (5.0 * x * z).sin();
            v.push(GpuVertex {
                position: [x, y, z],
                normal: [0.0, 1.0, 0.0],
                color: [1.0; 4],
                bent: [0.0, 1.0, 0.0],
                visibility: [vis, vis * vis, 1.0 - vis, 2.0 * vis],
                uv: [0.0; 4],
                caps: [[0.0, 1.0, 0.0, 1.0 - vis], [0.0, 1.0, 0.0, vis]],
                ..Default::default()
            });
        }
    }
    let mut t = Vec::new();
    for j in 0..n - 1 {
        for i in 0..n - 1 {
            let a = j * n + i;
            t.push([a, a + n, a + 1]);
            t.push([a + 1, a + n, a + n + 1]);
        }
    }
    (v, t)
}

fn render(device: &wgpu::Device, queue: &wgpu::Queue, model: Model) -> (Vec<[f32; 4]>, usize) {
    let (v, t) = mesh();
    let mesh = GpuMesh::new(device, &v, &t).expect("mesh");
    let luts = ambient_render::default_lut::load_all().expect("luts");
    let r = Renderer::new(device, queue, &luts, renderer::DISPLAY_FORMAT).expect("renderer");
    let size = (96, 64);
    let cam = Camera::frame(mesh.bounds.0, mesh.bounds.1, camera::default_view_direction(), 40.0, 1.5);
    let frame = Frame {
        camera: cam,
        clip: cam.clip_planes(mesh.bounds.0, mesh.bounds.1),
        model,
        material: Material::default(),
        exposure: 1.0,
        use_color: false,
        lod: None,
        environment: None,
    };
    let image = readback::render_image(device, queue, &r, &mesh, &frame, size, None).expect("render");
    (image.pixels, mesh.chunk_count())
}

#[test]
fn chunked_and_tiled_frames_equal_the_whole_frame() {
    let Some(ctx) = common::device_or_skip() else { return };
    let limits = wgpu::Limits { max_buffer_size: 8192, ..Default::default() };
    let (small, small_queue) = pollster::block_on(
        ctx.adapter.request_device(&wgpu::DeviceDescriptor { required_limits: limits, ..Default::default() }),
    )
    .expect("a device with a small buffer limit");
    for model in [Model::VU, Model::Phong] {
        let (whole, one) = render(&ctx.device, &ctx.queue, model);
        let (split, chunks) = render(&small, &small_queue, model);
        assert_eq!(one, 1);
        assert!(chunks >= 5, "{chunks} chunks");
        let covered = whole.iter().filter(|p| p[3] > 0.0).count();
        assert!(covered > 1000, "{covered} covered pixels");
        let differ = whole
            .iter()
            .zip(&split)
            .filter(|(a, b)| a.iter().zip(b.iter()).any(|(x, y)| (x - y).abs() > 1.5 / 255.0))
            .count();
        common::log_uncaptured(&format!("{model}: {chunks} chunks, {differ} of {} pixels differ", whole.len()));
        // Tile seams and chunk order may flip a few silhouette pixels; nothing else may change.
        assert!(differ * 200 <= whole.len(), "{model}: {differ} pixels differ");
    }
}
