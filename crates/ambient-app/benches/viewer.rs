//! The viewer's frame time in a real window under Xvfb on lavapipe, panel shown, 1280×720, the
//! default scene, for every model; then the frame time while a fresh bake runs in the background.
//! Each row is one `ambient view --frames N` process; the viewer measures its own frame-to-frame
//! times once the scene is ready (so the first frame's pipeline compile is included in none).
//!
//! `cargo bench -p ambient-app --bench viewer` (needs `Xvfb`, which `.ci/setup` installs).

#![allow(clippy::unwrap_used)] // A benchmark fails loudly.

use std::process::{Command, Stdio};

use ambient_core::models::Model;

fn main() {
    // Xvfb picks a free display and reports it on stdout (`-displayfd 1`).
    let mut xvfb = Command::new("Xvfb")
        .args(["-displayfd", "1", "-screen", "0", "1920x1080x24", "-nolisten", "tcp"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("Xvfb (apt-get install xvfb)");
    let mut line = String::new();
    std::io::BufRead::read_line(&mut std::io::BufReader::new(xvfb.stdout.take().unwrap()), &mut line).unwrap();
    let n: u32 = line.trim().parse().unwrap();
    let cache = tempfile::tempdir().unwrap();
    let config = tempfile::tempdir().unwrap();
    let view = |extra: &[&str]| -> String {
        let o = Command::new(env!("CARGO_BIN_EXE_ambient"))
            .args(["view", "--window", "1280x720"])
            .args(extra)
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
    let field = |line: &str, after: &str| -> f64 {
        let rest = &line[line.find(after).unwrap() + after.len()..];
        rest.split_whitespace().next().unwrap().trim_end_matches([',', ')']).parse().unwrap()
    };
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
    println!();
    let out = view(&["--frames", "150", "--model", "phong", "--rebake-at", "5", "--rays", "1024"]);
    let idle = out.lines().find(|l| l.starts_with("frames:")).unwrap();
    println!("| phong, a fresh 1024-ray bake of the scene starts at frame 5 | frames | mean (ms) | max (ms) |");
    println!("|---|---|---|---|");
    if let Some(b) = out.lines().find(|l| l.starts_with("frames while baking:")) {
        println!(
            "| during the bake | {} | {:.1} | {:.1} |",
            field(b, "baking: ").trunc(),
            field(b, "mean frame time "),
            field(b, "max ")
        );
    }
    println!(
        "| before and after | {} | {:.1} | {:.1} |",
        field(idle, "frames: ").trunc(),
        field(idle, "mean frame time "),
        field(idle, "max ")
    );
    let _ = xvfb.kill();
    let _ = xvfb.wait();
}
