//! Frame time of the renderer on this machine's GPU (lavapipe here and in CI), in one run: every
//! model and debug view against the flat-colour shader (same vertex stage, same attributes, same
//! target) and against the lit baseline (the interpolated position and normal, per-pixel
//! normalisation and `N·V`, a constant ambient term: what a lit renderer pays before its ambient
//! model), on a ~100k-triangle torus knot at 1280×720, every model also under an
//! environment map (the built-in sky), plus the cold start of one headless
//! screenshot (`ambient render`, a fresh process each time).
//!
//! `cargo bench -p ambient-app --bench frame` prints a table; `-- --quick` measures fewer frames,
//! `-- --no-cold-start` skips the screenshot timing, `-- --alternate N` times N rounds of one frame per
//! shader (the finest interleaving, for comparing close variants), `AMBIENT_BENCH_MODELS=a,b` limits the models,
//! `AMBIENT_BENCH_SIZE=WxH` changes the target size (to tell per-pixel from per-triangle costs),
//! `AMBIENT_BENCH_ENV=FILE` lights the `… under a map` rows with that map; the `… turning` rows
//! turn it by 3° every frame.
//! A frame is: record the pass, submit, wait for the GPU (so lavapipe's work is inside the time).

#![allow(clippy::unwrap_used)] // A benchmark fails loudly.

mod common;

use std::process::Command;
use std::time::{Duration, Instant};

use ambient_core::models::Model;
use ambient_render::gpu::GpuContext;
use ambient_render::readback::Offscreen;
use ambient_render::renderer::{self, Frame, GpuMesh, Renderer, Shading};

/// The target size: 1280×720, or `AMBIENT_BENCH_SIZE=WxH`.
fn size() -> (u32, u32) {
    std::env::var("AMBIENT_BENCH_SIZE")
        .ok()
        .and_then(|v| {
            let (w, h) = v.split_once('x')?;
            Some((w.parse().ok()?, h.parse().ok()?))
        })
        .unwrap_or((1280, 720))
}

/// Times one frame of `shading`: record, submit, wait.
fn time_frame(
    ctx: &GpuContext,
    target: &Offscreen,
    r: &Renderer,
    mesh: &GpuMesh,
    frame: &Frame,
    shading: Shading,
    size: (u32, u32),
) -> Duration {
    let globals = r.globals(frame, size.0, size.1);
    let start = Instant::now();
    let mut encoder = ctx.device.create_command_encoder(&Default::default());
    r.draw(&ctx.device, &ctx.queue, &mut encoder, target.target(), mesh, &globals, shading, None);
    ctx.queue.submit([encoder.finish()]);
    ctx.device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
    start.elapsed()
}

fn main() {
    // As the `ambient` binary does, so the frames are timed as the program runs them.
    ambient_render::allocator::tune_for_software_rendering();
    let quick = std::env::args().any(|a| a == "--quick");
    // Rounds of a few frames of every shader in turn, so that drift of the machine's speed over
    // the run hits every shader alike; the median over all frames of a shader is reported.
    // `-- --alternate N`: N rounds of one frame per shader, for A/B runs of close variants.
    let alternate = std::env::args().skip_while(|a| a != "--alternate").nth(1).and_then(|n| n.parse().ok());
    let (rounds, per_round) = match alternate {
        Some(n) => (n, 1),
        None if quick => (4, 3),
        None => (12, 5),
    };
    let size = size();
    let ctx = GpuContext::headless().unwrap();
    let (scene, vertices) = common::knot();
    let mesh = GpuMesh::new(&ctx.device, &vertices, &scene.triangles).unwrap();
    let luts = ambient_render::default_lut::load_all().unwrap();
    let mut r = Renderer::new(&ctx.device, &ctx.queue, &luts, renderer::DISPLAY_FORMAT).unwrap();
    // Every model is timed under an environment map too (the built-in sky, or the map
    // AMBIENT_BENCH_ENV names — one with a sun draws its shadow map once, then reads it — turned).
    let map = match std::env::var_os("AMBIENT_BENCH_ENV") {
        Some(path) => ambient_scene::environment_file::load(std::path::Path::new(&path)).unwrap().0,
        None => ambient_core::environment::procedural_sky(256),
    };
    r.set_environment(&ctx.device, &ctx.queue, Some(&map));
    let lit_by_map = renderer::EnvLight { rotation_deg: 30.0, intensity: 1.0 };
    let target = Offscreen::new(&ctx.device, size.0, size.1, renderer::DISPLAY_FORMAT).unwrap();
    let frame_of = |model| common::frame(mesh.bounds, size, model);

    println!("adapter: {}", ctx.adapter_name());
    println!(
        "scene: {} ({} triangles, {} vertices), {}x{}, median of {} frames per shader, interleaved",
        scene.source,
        mesh.triangle_count(),
        scene.vertex_count(),
        size.0,
        size.1,
        rounds * per_round
    );
    println!();
    println!("| shader | frame time (ms) | FPS | ratio to flat | ratio to lit |");
    println!("|---|---|---|---|---|");
    let mut shaders: Vec<(String, Frame, Shading)> = vec![
        ("flat colour".into(), frame_of(Model::Phong), Shading::Flat),
        ("lit baseline (position, normal, N·V, constant ambient)".into(), frame_of(Model::Phong), Shading::Lit),
    ];
    // AMBIENT_BENCH_MODELS=phong,lambert limits the table to those models (the flat shader always runs).
    let only: Option<Vec<String>> =
        std::env::var("AMBIENT_BENCH_MODELS").ok().map(|v| v.split(',').map(str::to_owned).collect());
    let wanted = |m: &Model| only.as_ref().is_none_or(|o| o.iter().any(|n| n == m.name()));
    shaders.extend(
        Model::ALL.iter().filter(|m| wanted(m)).map(|&m| (m.name().to_owned(), frame_of(m), frame_of(m).shading())),
    );
    shaders.extend(Model::REFLECTION.iter().filter(|m| wanted(m)).map(|&m| {
        let f = Frame { environment: Some(lit_by_map), ..frame_of(m) };
        (format!("{} under a map", m.name()), f, f.shading())
    }));
    // Warm-up: compiles every pipeline.
    for (_, frame, shading) in &shaders {
        for _ in 0..3 {
            time_frame(&ctx, &target, &r, &mesh, frame, *shading, size);
        }
    }
    let mut times: Vec<Vec<Duration>> = vec![Vec::new(); shaders.len()];
    for _ in 0..rounds {
        for (k, (_, frame, shading)) in shaders.iter().enumerate() {
            for _ in 0..per_round {
                times[k].push(time_frame(&ctx, &target, &r, &mesh, frame, *shading, size));
            }
        }
    }
    let medians: Vec<f64> = times.iter_mut().map(|t| common::median_ms(t)).collect();
    let (flat, lit) = (medians[0], medians[1]);
    for ((name, _, _), &t) in shaders.iter().zip(&medians) {
        println!("| {name} | {t:.2} | {:.1} | {:.2} | {:.2} |", 1e3 / t, t / flat, t / lit);
    }
    // The map turned by 3° every frame, as the viewer's slider turns it: each frame re-projects
    // the SH and redraws the suns' shadow maps. Timed after the table, so that no row above has
    // its shadow maps redrawn by a turn between its frames; the lit baseline again, alternated.
    let mut turning: Vec<(String, Frame, Shading)> = vec![shaders[1].clone()];
    turning.extend([Model::Lambert, Model::LambertAo].iter().filter(|m| wanted(m)).map(|&m| {
        let f = Frame { environment: Some(lit_by_map), ..frame_of(m) };
        (format!("{} under a map, turning 3° a frame", m.name()), f, f.shading())
    }));
    let mut times: Vec<Vec<Duration>> = vec![Vec::new(); turning.len()];
    let mut turn = 0u32;
    for _ in 0..rounds {
        for (k, (_, frame, shading)) in turning.iter().enumerate() {
            for _ in 0..per_round {
                let mut frame = *frame;
                if let Some(e) = frame.environment.as_mut() {
                    turn += 1;
                    e.rotation_deg = 30.0 + 3.0 * turn as f32;
                }
                times[k].push(time_frame(&ctx, &target, &r, &mesh, &frame, *shading, size));
            }
        }
    }
    let medians: Vec<f64> = times.iter_mut().map(|t| common::median_ms(t)).collect();
    println!();
    println!("| shader, the map turning | frame time (ms) | FPS | ratio to lit |");
    println!("|---|---|---|---|");
    for ((name, _, _), &t) in turning.iter().zip(&medians) {
        println!("| {name} | {t:.2} | {:.1} | {:.2} |", 1e3 / t, t / medians[0]);
    }

    if std::env::args().any(|a| a == "--no-cold-start") {
        return;
    }
    // Cold start: a fresh `ambient render` process (device, LUT, scene, cached bake, one frame, PNG).
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("shot.png");
    let run = |extra: &[&str]| {
        let start = Instant::now();
        let o = Command::new(env!("CARGO_BIN_EXE_ambient"))
            .args(["render", "--model", "phong", "--size", "1280x720", "--out"])
            .arg(&out)
            .args(extra)
            .env("AMBIENT_CACHE_DIR", dir.path())
            .env("RUST_LOG", "warn")
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        start.elapsed()
    };
    let with_bake = run(&[]);
    let mut cached: Vec<Duration> = (0..5).map(|_| run(&[])).collect();
    cached.sort();
    println!();
    println!("| headless screenshot, default scene, 1280x720 phong (new process) | seconds |");
    println!("|---|---|");
    println!("| first run (bakes 256 rays/vertex, fills the cache) | {:.2} |", with_bake.as_secs_f64());
    println!("| later runs (cached bake), median of 5 | {:.2} |", cached[2].as_secs_f64());
}
