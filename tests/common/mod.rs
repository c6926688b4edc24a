//! Helpers shared by the GPU end-to-end tests (`mod common;` in each test file).

#![allow(clippy::unwrap_used, dead_code)] // Test helpers fail loudly; not every test file uses every helper.

use std::path::{Path, PathBuf};

/// The workspace root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Whether a GPU adapter is there; without one the test is skipped loudly, unless `CI=true`,
/// where it fails.
pub fn gpu_available() -> bool {
    match ambient_render::gpu::GpuContext::headless() {
        Ok(_) => true,
        Err(e) if std::env::var("CI").as_deref() == Ok("true") => panic!("CI=true but no GPU: {e}"),
        Err(e) => {
            eprintln!("\n!!!!!!!! SKIPPING GPU TEST: {e} !!!!!!!!\n");
            false
        }
    }
}

/// (width, height, RGBA pixels) of an EXR.
pub fn read_exr(path: &Path) -> (usize, usize, Vec<[f32; 4]>) {
    use exr::prelude::*;
    let image = read_first_rgba_layer_from_file(
        path,
        |size, _| (size.width(), vec![[0.0f32; 4]; size.area()]),
        |(w, data): &mut (usize, Vec<[f32; 4]>), p: Vec2<usize>, (r, g, b, a): (f32, f32, f32, f32)| {
            data[p.y() * *w + p.x()] = [r, g, b, a];
        },
    )
    .unwrap();
    let size = image.layer_data.size;
    (size.width(), size.height(), image.layer_data.channel_data.pixels.1)
}

/// Runs the `ambient` binary with `args`, its cache in `cache` and warnings only; panics with the
/// output when it fails, else returns stdout and stderr together.
pub fn ambient(cache: &Path, args: &[&str]) -> String {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_ambient"))
        .args(args)
        .env("AMBIENT_CACHE_DIR", cache)
        .env("RUST_LOG", "warn")
        .output()
        .expect("run ambient");
    let text = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(o.status.success(), "ambient {args:?} failed:\n{text}");
    text
}

/// The Khronos glTF-Validator's report of `file` (`.ci/validate-gltf.mjs`), `None` where
/// `.ci/setup` has not installed it — never under `CI=true`, where that fails.
pub fn gltf_validator(file: &Path) -> Option<serde_json::Value> {
    let installed = root().join(".ci/node/node_modules/gltf-validator").is_dir();
    if !installed {
        assert!(std::env::var("CI").as_deref() != Ok("true"), "CI=true but .ci/setup did not install gltf-validator");
        return None;
    }
    let o = std::process::Command::new("node").arg(root().join(".ci/validate-gltf.mjs")).arg(file).output().unwrap();
    Some(serde_json::from_slice(&o.stdout).unwrap_or_else(|_| panic!("{}", String::from_utf8_lossy(&o.stderr))))
}
