//! A glTF file reads nothing outside its own folder unless asked to: traversal URIs in several
//! forms, absolute paths, symbolic links that leave the folder and URI schemes are refused with an
//! error naming the URI; special files (FIFOs, devices) are refused without being read, so nothing
//! hangs or allocates without bound. `LoadOptions::allow_outside_uris` reads the same files.

use std::path::Path;
use std::time::{Duration, Instant};

use ambient_scene::{LoadOptions, load, load_with};

/// One triangle's positions (three VEC3 f32), the buffer every case points at.
fn triangle_bytes() -> Vec<u8> {
    [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0].iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// A .gltf whose one buffer has `uri`.
fn gltf_with_uri(uri: &str) -> String {
    let uri = serde_json::to_string(uri).expect("json string");
    format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],
        "accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}}],
        "bufferViews":[{{"buffer":0,"byteLength":36}}],
        "buffers":[{{"byteLength":36,"uri":{uri}}}]}}"#
    )
}

/// `root/asset/scene.gltf` pointing at `uri`, with `root/secret.bin` (outside) and
/// `root/asset/inside.bin` (inside) both holding the triangle.
fn layout(uri: &str) -> (tempfile::TempDir, std::path::PathBuf) {
    let root = tempfile::tempdir().expect("tempdir");
    let asset = root.path().join("asset");
    std::fs::create_dir_all(asset.join("sub")).expect("mkdir");
    std::fs::write(root.path().join("secret.bin"), triangle_bytes()).expect("write");
    std::fs::write(asset.join("inside.bin"), triangle_bytes()).expect("write");
    let scene = asset.join("scene.gltf");
    std::fs::write(&scene, gltf_with_uri(uri)).expect("write");
    (root, scene)
}

fn refused(scene: &Path, what: &str) -> String {
    let e = load(scene).err().unwrap_or_else(|| panic!("{what}: loaded"));
    let msg = e.to_string();
    assert!(msg.contains("buffer 0") && msg.contains(scene.to_str().unwrap_or("?")), "{what}: {msg}");
    msg
}

#[test]
fn a_uri_inside_the_folder_loads() {
    for uri in ["inside.bin", "./inside.bin", "sub/../inside.bin", "%69nside.bin"] {
        let (_root, scene) = layout(uri);
        let s = load(&scene).unwrap_or_else(|e| panic!("{uri}: {e}"));
        assert_eq!(s.vertex_count(), 3, "{uri}");
    }
}

#[test]
fn traversal_and_absolute_uris_are_refused_unless_allowed() {
    let (root, _) = layout("inside.bin");
    let absolute = root.path().join("secret.bin").display().to_string();
    for uri in ["../secret.bin", "%2e%2e/secret.bin", "%2E%2E%2Fsecret.bin", "sub/../../secret.bin", absolute.as_str()]
    {
        let (_root, scene) = layout(uri);
        let msg = refused(&scene, uri);
        assert!(msg.contains("outside") || msg.contains("absolute"), "{uri}: {msg}");
        let allowed = LoadOptions { allow_outside_uris: true };
        let s = load_with(&scene, allowed).unwrap_or_else(|e| panic!("{uri} with allow_outside_uris: {e}"));
        assert_eq!(s.vertex_count(), 3);
    }
    for uri in ["file:///etc/passwd", "http://example.com/a.bin"] {
        let (_root, scene) = layout(uri);
        let msg = refused(&scene, uri);
        assert!(msg.contains("not a relative file path"), "{msg}");
    }
}

#[cfg(unix)]
#[test]
fn symbolic_links_out_of_the_folder_are_refused() {
    let (root, scene) = layout("link.bin");
    std::os::unix::fs::symlink(root.path().join("secret.bin"), scene.with_file_name("link.bin")).expect("symlink");
    let msg = refused(&scene, "symlink");
    assert!(msg.contains("outside"), "{msg}");
    // A link that stays inside is fine.
    let (_root2, scene2) = layout("alias.bin");
    std::os::unix::fs::symlink(scene2.with_file_name("inside.bin"), scene2.with_file_name("alias.bin"))
        .expect("symlink");
    assert_eq!(load(&scene2).expect("inside link").vertex_count(), 3);
}

/// Device files and FIFOs, as a buffer or as the scene itself, are refused at once: nothing blocks on
/// a FIFO without a writer and nothing reads /dev/zero until memory runs out.
#[cfg(unix)]
#[test]
fn special_files_are_refused_without_reading() {
    let start = Instant::now();
    let (_root, scene) = layout("zero.bin");
    std::os::unix::fs::symlink("/dev/zero", scene.with_file_name("zero.bin")).expect("symlink");
    let msg = load_with(&scene, LoadOptions { allow_outside_uris: true }).expect_err("refused").to_string();
    assert!(msg.contains("not a regular file"), "{msg}");

    let (_root, scene) = layout("fifo.bin");
    let fifo = scene.with_file_name("fifo.bin");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status().map(|s| s.success()).unwrap_or(false);
    if made {
        let msg = refused(&scene, "fifo buffer");
        assert!(msg.contains("not a regular file"), "{msg}");
        let msg = load(&fifo).expect_err("a FIFO as the scene").to_string();
        assert!(msg.contains("not a regular file"), "{msg}");
    } else {
        eprintln!("mkfifo unavailable: the FIFO cases were not run");
    }
    let msg = load(Path::new("/dev/null")).expect_err("a device as the scene").to_string();
    assert!(msg.contains("not a regular file"), "{msg}");
    assert!(start.elapsed() < Duration::from_secs(10), "took {:?}", start.elapsed());
}

/// A buffer whose byteLength claims more than the file holds is refused before anything is allocated.
#[test]
fn a_byte_length_beyond_the_file_is_refused() {
    let (_root, scene) = layout("inside.bin");
    let text = std::fs::read_to_string(&scene)
        .expect("read")
        .replace(r#""byteLength":36,"uri""#, r#""byteLength":1000000000000,"uri""#);
    std::fs::write(&scene, text).expect("write");
    let msg = refused(&scene, "huge byteLength");
    assert!(msg.contains("short"), "{msg}");
}
