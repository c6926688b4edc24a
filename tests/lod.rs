//! Levels of detail on the GPU: `--lod auto` against `--lod off` on the scenes (PSNR and coverage at
//! the default framing, the goal of the LOD work), both against the CPU ground truth (`compare`),
//! and the cluster culling exact: drawing every original cluster with frustum and back-face cone
//! culling gives the image drawing every triangle gives.

#![allow(clippy::unwrap_used)] // Tests fail loudly.

mod common;

use std::path::Path;

use ambient_bake::bake::{BakeSettings, bake};
use ambient_core::camera::{self, Camera};
use ambient_core::image_metrics;
use ambient_core::models::{Material, Model};
use ambient_core::surface::SurfaceMaterial;
use ambient_render::readback;
use ambient_render::renderer::{self, Frame, GpuMesh, Renderer};
use ambient_render::surfaces::GpuSurfaces;
use ambient_scene::{Scene, shapes};
use common::{ambient, gpu_available, read_exr, root};
use glam::Vec3;

/// PSNR of the displayed images and coverage overlap of two renders
/// (`ambient_core::image_metrics`, the library's).
fn psnr_and_overlap(a: &[[f32; 4]], b: &[[f32; 4]]) -> (f64, f64) {
    (image_metrics::display_psnr(a, b), image_metrics::coverage_overlap(a, b))
}

fn render(cache: &Path, scene: &Path, model: &str, lod: &str, out: &Path) -> Vec<[f32; 4]> {
    ambient(
        cache,
        &["render", scene.to_str().unwrap(), "--model", model, "--lod", lod, "--out", out.to_str().unwrap()],
    );
    read_exr(out).2
}

/// At the default framing (1280×720), the levels of detail stay within 35 dB of every triangle
/// and cover the same pixels (≥ 99 %): the error threshold is one pixel, so the silhouette moves
/// by at most about one pixel and the baked attributes, weighed in the simplification, by little.
#[test]
fn levels_of_detail_look_like_every_triangle() {
    if !gpu_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    for (scene, model) in
        [("airliner", "phong"), ("torus-knot", "phong-caps"), ("canopy", "lambert-cone"), ("textured", "lambert")]
    {
        let path = root().join("assets/scenes").join(format!("{scene}.glb"));
        let auto = render(dir.path(), &path, model, "auto", &dir.path().join("auto.exr"));
        let off = render(dir.path(), &path, model, "off", &dir.path().join("off.exr"));
        let (psnr, overlap) = psnr_and_overlap(&auto, &off);
        eprintln!("{scene} {model}: {psnr:.1} dB, coverage overlap {:.3} %", 100.0 * overlap);
        assert!(psnr >= 35.0, "{scene}: {psnr:.1} dB");
        assert!(overlap >= 0.99, "{scene}: coverage overlap {overlap}");
    }
}

/// Against the CPU ground truth (exact per-pixel visibility), the levels of detail cost little:
/// `compare` scores `lambert` on the default scene with and without them within 1 dB.
#[test]
fn the_ground_truth_agrees_with_and_without_levels() {
    if !gpu_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let score = |lod: &str| {
        let json = dir.path().join(format!("{lod}.json"));
        ambient(
            dir.path(),
            &[
                "compare",
                "--models",
                "lambert",
                "--spp",
                "64",
                "--size",
                "480x270",
                "--lod",
                lod,
                "--json",
                json.to_str().unwrap(),
            ],
        );
        let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        v["models"]["lambert"]["psnr"].as_f64().unwrap()
    };
    let (auto, off) = (score("auto"), score("off"));
    eprintln!("lambert against the reference: {auto:.2} dB with levels, {off:.2} dB without");
    assert!((auto - off).abs() <= 1.0, "{auto:.2} dB with levels, {off:.2} dB without");
}

/// Culling is exact: with a threshold no simplification meets, only original clusters are drawn,
/// those outside the frustum or wholly facing away left out; on a single-sided knot seen from
/// several sides that is the image of every triangle, pixel for pixel up to one level of 255 at
/// rare pixels: the clusters' index buffer orders the triangles (and may rotate their vertices)
/// otherwise than the original one, so depth ties and the interpolation's rounding can come out
/// differently, and a value on an 8-bit rounding boundary can move by one level (measured: 1
/// pixel of 76 800, with η from the horizon fit's per-vertex expansion, whose quadratic adds up
/// larger terms than the table's fetch; 0 with the table). A visible triangle culled leaves a hole or
/// shows what is behind it: far more than a level, at every pixel it covered.
#[test]
fn cluster_culling_changes_no_pixel() {
    if !gpu_available() {
        return;
    }
    let ctx = ambient_render::gpu::GpuContext::headless().unwrap();
    let (device, queue) = (&ctx.device, &ctx.queue);
    let mut scene = Scene { source: "knot".into(), ..Default::default() };
    shapes::torus_knot(2, 3, 1.0, 0.25, 400, 40).add_to(&mut scene, (0, 0, 0));
    let b = bake(&scene, &BakeSettings { rays: 16, ..Default::default() }.validate().unwrap(), &|_, _| true).unwrap();
    let vertices = renderer::interleave(&scene.positions, &scene.normals, &scene.albedo(), &scene.uvs, &b.vertices);
    let surface_of = vec![0u32; scene.triangles.len()];
    let lod = ambient_scene::lod::build(&ambient_scene::lod::LodInput {
        positions: &scene.positions,
        normals: &scene.normals,
        uvs: &scene.uvs,
        baked: &b.vertices,
        triangles: &scene.triangles,
        surface_of: &surface_of,
    });
    let single_sided = SurfaceMaterial { double_sided: false, ..Default::default() };
    let surfaces = || GpuSurfaces::new(device, queue, &[], &[], &single_sided);
    let with = GpuMesh::with_lod(device, &vertices, lod, surfaces()).unwrap();
    let without = GpuMesh::with_surfaces(device, &vertices, &scene.triangles, &surface_of, surfaces()).unwrap();
    let luts = ambient_render::default_lut::load_all().unwrap();
    let r = Renderer::new(device, queue, &luts, renderer::DISPLAY_FORMAT).unwrap();
    let size = (320, 240);
    let mut culled_some = false;
    for dir in [Vec3::new(0.3, 0.8, 0.5), Vec3::new(-1.0, 0.1, 0.2), Vec3::new(0.0, -1.0, 0.1)] {
        let (lo, hi) = with.bounds;
        // Close in, so that part of the knot is outside the frustum.
        let mut cam = Camera::frame(lo, hi, dir.normalize(), camera::DEFAULT_FOV_DEG, 320.0 / 240.0);
        cam.eye = cam.target + (cam.eye - cam.target) * 0.6;
        let frame = Frame {
            camera: cam,
            clip: cam.clip_planes(lo, hi),
            model: Model::Phong,
            material: Material::default(),
            exposure: 1.0,
            use_color: false,
            lod: Some(-1.0),
            environment: None,
        };
        let a = readback::render_image(device, queue, &r, &with, &frame, size, None).unwrap();
        let bimg =
            readback::render_image(device, queue, &r, &without, &Frame { lod: None, ..frame }, size, None).unwrap();
        let g = r.globals(&frame, size.0, size.1);
        let drawn = with.triangles_drawn(&frame.lod_view(&g, size.1).unwrap());
        culled_some |= drawn < scene.triangles.len();
        assert!(drawn > 0);
        let differ = a.pixels.iter().zip(&bimg.pixels).filter(|(p, q)| p != q).count();
        let worst = a.pixels.iter().zip(&bimg.pixels).flat_map(|(p, q)| p.iter().zip(q).map(|(x, y)| (x - y).abs()));
        let worst = worst.fold(0.0f32, f32::max);
        assert!(
            worst <= 1.5 / 255.0 && differ * 1000 <= a.pixels.len(),
            "{differ} pixels differ (largest by {:.1} levels) seen along {dir} ({drawn} of {} triangles)",
            worst * 255.0,
            scene.triangles.len()
        );
    }
    assert!(culled_some, "no view culled a cluster: the test would not see a wrong cull");
}
