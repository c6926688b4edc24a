//! The viewer's frame time in a real window under Xvfb on lavapipe, panel shown, 1280×720, the
//! default scene, for every model; then turning the sky (the built-in one, or the map
//! `AMBIENT_BENCH_ENV` names) 3° a frame against it still; then the frame time while a fresh bake
//! runs in the background, with the bake threads at normal priority
//! (`AMBIENT_BAKE_NORMAL_PRIORITY=1`, the baseline) and in the background class the viewer puts
//! them in (`SCHED_IDLE`), in the same run; and Phong with
//! glibc's default allocator settings (`AMBIENT_DEFAULT_MALLOC=1`) against the viewer's.
//! Each row is one `ambient view --frames N` process; the viewer measures its own frame-to-frame
//! times once the scene is ready (so the first frame's pipeline compile is included in none).
//!
//! `cargo bench -p ambient-app --bench viewer` (needs `Xvfb`, which `.ci/setup` installs).

#![allow(clippy::unwrap_used)] // A benchmark fails loudly.

mod xvfb;

use std::process::Command;

use ambient_core::models::Model;

fn main() {
    let (mut xvfb, n) = xvfb::start();
    let cache = tempfile::tempdir().unwrap();
    let config = tempfile::tempdir().unwrap();
    let view_env = |extra: &[&str], env: &[(&str, &str)]| -> String {
        let o = Command::new(env!("CARGO_BIN_EXE_ambient"))
            .args(["view", "--window", "1280x720"])
            .args(extra)
            .envs(env.iter().copied())
            .env("DISPLAY", format!(":{n}"))
            .env("AMBIENT_CACHE_DIR", cache.path())
            .env("XDG_CONFIG_HOME", config.path())
            .env("RUST_LOG", "warn")
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&o.stdout).into_owned();
        assert!(o.status.success(), "{text}{}", String::from_utf8_lossy(&o.stderr));
        text
    };
    let view = |extra: &[&str]| view_env(extra, &[]);
    let field = xvfb::field;
    view(&["--frames", "2"]); // fills the bake cache
    println!("viewer, default scene, 1280x720 window with the panel, Xvfb + lavapipe, 90 frames per model");
    println!();
    println!("| model | mean frame time (ms) | FPS | median (ms) | max (ms) |");
    println!("|---|---|---|---|---|");
    for m in Model::ALL {
        let out = view(&["--frames", "90", "--model", m.name()]);
        let line = out.lines().find(|l| l.starts_with("frames:")).unwrap();
        let mean = field(line, "mean frame time ");
        println!(
            "| {} | {mean:.1} | {:.1} | {:.1} | {:.1} |",
            m.name(),
            1000.0 / mean,
            field(line, "median "),
            field(line, "max ")
        );
    }
    // Turning the sky: the panel's rotation slider changes every frame (drawn again where it
    // changed), the SH re-projected, and under a map with suns their shadow maps drawn again.
    println!();
    println!("| turning the sky 3° a frame, 90 frames | mean frame time (ms) | FPS | median (ms) | still: mean (ms) |");
    println!("|---|---|---|---|---|");
    let map = std::env::var("AMBIENT_BENCH_ENV").unwrap_or_else(|_| "built-in".into());
    for m in [Model::Lambert, Model::Phong] {
        let run = |spin: &str| {
            let out = view(&["--frames", "90", "--model", m.name(), "--env", &map, "--spin-env", spin]);
            out.lines().find(|l| l.starts_with("frames:")).unwrap().to_owned()
        };
        let (turning, still) = (run("3"), run("0"));
        let mean = field(&turning, "mean frame time ");
        println!(
            "| {} under {map} | {mean:.1} | {:.1} | {:.1} | {:.1} |",
            m.name(),
            1000.0 / mean,
            field(&turning, "median "),
            field(&still, "mean frame time ")
        );
    }
    // The allocator setting (`ambient_render::allocator`) against glibc's default: three rounds,
    // alternating, so that drift of the machine's speed hits both alike.
    println!();
    println!("| phong, 90 frames, 3 alternating rounds | mean frame time per round (ms) | median (ms) | FPS |");
    println!("|---|---|---|---|");
    let variants = [
        ("glibc's default trim threshold", &[("AMBIENT_DEFAULT_MALLOC", "1")][..]),
        ("the viewer's 512 MiB trim threshold", &[][..]),
    ];
    let mut means = [Vec::new(), Vec::new()];
    for _ in 0..3 {
        for (k, (_, env)) in variants.iter().enumerate() {
            let out = view_env(&["--frames", "90", "--model", "phong"], env);
            let line = out.lines().find(|l| l.starts_with("frames:")).unwrap();
            means[k].push(field(line, "mean frame time "));
        }
    }
    for ((label, _), m) in variants.iter().zip(&mut means) {
        let rounds: Vec<String> = m.iter().map(|v| format!("{v:.1}")).collect();
        m.sort_by(f64::total_cmp);
        println!("| {label} | {} | {:.1} | {:.1} |", rounds.join(", "), m[1], 1000.0 / m[1]);
    }
    println!();
    println!("| phong, a fresh 1024-ray bake starts at frame 5 | frames | mean (ms) | max (ms) |");
    println!("|---|---|---|---|");
    for (label, env) in [
        ("bake at normal priority", &[("AMBIENT_BAKE_NORMAL_PRIORITY", "1")][..]),
        ("bake in the background class (the viewer's)", &[][..]),
    ] {
        let out = view_env(&["--frames", "150", "--model", "phong", "--rebake-at", "5", "--rays", "1024"], env);
        let idle = out.lines().find(|l| l.starts_with("frames:")).unwrap();
        if let Some(b) = out.lines().find(|l| l.starts_with("frames while baking:")) {
            println!(
                "| {label}: during the bake | {} | {:.1} | {:.1} |",
                field(b, "baking: ").trunc(),
                field(b, "mean frame time "),
                field(b, "max ")
            );
        }
        println!(
            "| {label}: before and after | {} | {:.1} | {:.1} |",
            field(idle, "frames: ").trunc(),
            field(idle, "mean frame time "),
            field(idle, "max ")
        );
    }
    let _ = xvfb.kill();
    let _ = xvfb.wait();
}
