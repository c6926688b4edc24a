//! What the material albedo costs per frame: each reflection model drawn with `--albedo material`
//! — a base-colour factor alone; a 512² sRGB texture with mipmaps, sampled per pixel; the texture
//! and vertex colours — against the same model with `--albedo white`, on the ~100k-triangle torus
//! knot at 1280×720, same mesh, same single-sided material (so all cull alike), in one run with
//! the shaders interleaved.
//!
//! `cargo bench -p ambient-app --bench albedo` prints a table; `-- --quick` measures fewer frames.

#![allow(clippy::unwrap_used)] // A benchmark fails loudly.

mod common;

use std::time::{Duration, Instant};

use ambient_core::models::Model;
use ambient_core::surface::{Image, Sampler, SurfaceMaterial, TextureRef};
use ambient_render::gpu::GpuContext;
use ambient_render::readback::Offscreen;
use ambient_render::renderer::{self, Frame, GpuMesh, Renderer};
use ambient_render::surfaces::GpuSurfaces;

fn main() {
    ambient_render::allocator::tune_for_software_rendering();
    let quick = std::env::args().any(|a| a == "--quick");
    let (rounds, per_round) = if quick { (4, 3) } else { (12, 5) };
    let size = (1280, 720);
    let ctx = GpuContext::headless().unwrap();
    let (scene, mut vertices) = common::knot();
    // Texture coordinates along and around the tube (the knot's grid is 1001 × 51 vertices).
    for (k, v) in vertices.iter_mut().enumerate() {
        let (i, j) = (k % 1001, k / 1001);
        v.uv = [8.0 * i as f32 / 1000.0, j as f32 / 50.0, 0.0, 0.0];
        v.color = [0.9, 0.8, 0.7, 1.0];
    }
    let texels: Vec<u8> = (0..512 * 512)
        .flat_map(|p| {
            let (x, y) = (p % 512, p / 512);
            [(x * 255 / 511) as u8, (y * 255 / 511) as u8, if (x / 32 + y / 32) % 2 == 0 { 200 } else { 60 }, 255]
        })
        .collect();
    let images = [Image { name: "bench".into(), width: 512, height: 512, rgba: texels }];
    let texture = TextureRef {
        image: 0,
        sampler: Sampler::default(),
        tex_coord: 0,
        transform: ambient_core::surface::IDENTITY_TRANSFORM,
    };
    let material = SurfaceMaterial { texture: Some(texture), ..Default::default() };
    let ids = vec![0u32; scene.triangles.len()];
    let textured = |vertex_colors: bool| {
        let surfaces = GpuSurfaces::new(
            &ctx.device,
            &ctx.queue,
            std::slice::from_ref(&material),
            &images,
            &SurfaceMaterial::default(),
        );
        let mut m = GpuMesh::with_surfaces(&ctx.device, &vertices, &scene.triangles, &ids, surfaces).unwrap();
        m.vertex_colors = vertex_colors;
        m
    };
    let (mesh, with_colors) = (textured(false), textured(true));
    let factor = SurfaceMaterial { base_color: [0.9, 0.8, 0.7, 1.0], ..Default::default() };
    let plain = GpuSurfaces::new(&ctx.device, &ctx.queue, &[factor], &[], &SurfaceMaterial::default());
    let mut untextured = GpuMesh::with_surfaces(&ctx.device, &vertices, &scene.triangles, &ids, plain).unwrap();
    untextured.vertex_colors = false;
    let luts = ambient_render::default_lut::load_all().unwrap();
    let r = Renderer::new(&ctx.device, &ctx.queue, &luts, renderer::DISPLAY_FORMAT).unwrap();
    let target = Offscreen::new(&ctx.device, size.0, size.1, renderer::DISPLAY_FORMAT).unwrap();
    let time = |frame: &Frame, mesh: &GpuMesh| {
        let globals = r.globals(frame, size.0, size.1);
        let start = Instant::now();
        let mut encoder = ctx.device.create_command_encoder(&Default::default());
        r.draw(&ctx.device, &ctx.queue, &mut encoder, target.target(), mesh, &globals, frame.shading(), None);
        ctx.queue.submit([encoder.finish()]);
        ctx.device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
        start.elapsed()
    };
    // Per model: white; a factor alone; the texture; the texture and vertex colours.
    let mut rows: Vec<(Model, &GpuMesh, Frame)> = Vec::new();
    for m in Model::REFLECTION {
        let f = common::frame(mesh.bounds, size, m);
        rows.push((m, &mesh, f));
        rows.push((m, &untextured, Frame { use_color: true, ..f }));
        rows.push((m, &mesh, Frame { use_color: true, ..f }));
        rows.push((m, &with_colors, Frame { use_color: true, ..f }));
    }
    for (_, mesh, f) in &rows {
        for _ in 0..3 {
            time(f, mesh);
        }
    }
    let mut times: Vec<Vec<Duration>> = vec![Vec::new(); rows.len()];
    for _ in 0..rounds {
        for (k, (_, mesh, f)) in rows.iter().enumerate() {
            for _ in 0..per_round {
                times[k].push(time(f, mesh));
            }
        }
    }
    let medians: Vec<f64> = times.iter_mut().map(|t| common::median_ms(t)).collect();
    println!("adapter: {}", ctx.adapter_name());
    println!(
        "scene: {} ({} triangles) with a 512² texture, {}x{}, median of {} frames per row, interleaved",
        scene.source,
        mesh.triangle_count(),
        size.0,
        size.1,
        rounds * per_round
    );
    println!();
    println!("| model | white (ms) | factor | texture | texture × COLOR_0 |");
    println!("|---|---|---|---|---|");
    for (k, row) in rows.chunks(4).enumerate() {
        let w = medians[4 * k];
        let r = |i: usize| format!("{:.2} ms, {:.3}×", medians[4 * k + i], medians[4 * k + i] / w);
        println!("| {} | {w:.2} | {} | {} | {} |", row[0].0, r(1), r(2), r(3));
    }
}
