//! Materials, textures and images: every way the loader reads a base-colour texture, the
//! texture-coordinate forms of `KHR_mesh_quantization`, and each image it cannot use — a warning
//! naming the image, the factor kept, the geometry loaded.

#![allow(clippy::unwrap_used)]

use std::path::Path;

use ambient_core::surface::{AlphaMode, Filter, Wrap};
use ambient_scene::gltf_write::{GltfBuilder, component};
use ambient_scene::{Scene, load, load_slice};
use base64::Engine as _;
use serde_json::{Value, json};

const QUAD: [[f32; 3]; 4] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, -1.0], [0.0, 0.0, -1.0]];

fn png(rgba: &[u8], w: u32, h: u32) -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    image::RgbaImage::from_raw(w, h, rgba.to_vec()).unwrap().write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

fn jpeg(w: u32, h: u32) -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    image::RgbImage::from_pixel(w, h, image::Rgb([200, 100, 50])).write_to(&mut out, image::ImageFormat::Jpeg).unwrap();
    out.into_inner()
}

fn data_uri(mime: &str, bytes: &[u8]) -> String {
    format!("data:{mime};base64,{}", base64::engine::general_purpose::STANDARD.encode(bytes))
}

/// A quad with float TEXCOORD_0 whose material has `texture` (the `baseColorTexture` JSON) and
/// `images`, `samplers` as given.
fn textured(texture: Value, images: Value, samplers: Value, material_extra: Value) -> GltfBuilder {
    let mut b = GltfBuilder::default();
    let pos = b.vec3(&QUAD);
    let uv: Vec<u8> = [0.0f32, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0].iter().flat_map(|v| v.to_le_bytes()).collect();
    let uv = b.view(&uv, None);
    let uv = b.accessor(Some(uv), component::F32, 4, "VEC2", json!({}));
    let idx = b.indices(&[0, 1, 2, 0, 2, 3], component::U16);
    let mut material =
        json!({"pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.5, 0.5, 1.0], "baseColorTexture": texture}});
    for (k, v) in material_extra.as_object().unwrap() {
        material[k] = v.clone();
    }
    b.json["materials"] = json!([material]);
    b.json["textures"] = json!([{"source": 0, "sampler": 0}]);
    b.json["images"] = images;
    b.json["samplers"] = samplers;
    let m = b.mesh(vec![json!({"attributes": {"POSITION": pos, "TEXCOORD_0": uv}, "indices": idx, "material": 0})]);
    let n = b.node(json!({"mesh": m}));
    b.root(n);
    b
}

/// Runs `f` under a memory limit of `bytes` (the limit is the process's: tests that set it take
/// turns).
fn with_limit<T>(bytes: u64, f: impl FnOnce() -> T) -> T {
    static TURN: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _turn = TURN.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    ambient_core::budget::set_limit(bytes);
    let r = f();
    ambient_core::budget::set_limit(0);
    r
}

fn load_bytes(bytes: &[u8], dir: Option<&Path>) -> Scene {
    load_slice(bytes, Path::new("test.gltf"), dir).unwrap()
}

#[test]
fn png_and_jpeg_from_data_uris_buffer_views_and_files() {
    let red = png(&[255, 0, 0, 255, 0, 0, 255, 128], 2, 1);
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("t.png"), &red).unwrap();
    std::fs::write(dir.path().join("t.jpg"), jpeg(4, 4)).unwrap();
    let sampler = json!([{"wrapS": 33071, "wrapT": 33648, "magFilter": 9728, "minFilter": 9985}]);
    for images in [
        json!([{"uri": data_uri("image/png", &red)}]),
        json!([{"uri": "t.png"}]),
        json!([{"uri": "t.jpg"}]),
        json!([{"uri": data_uri("application/octet-stream", &red)}]),
    ] {
        let b = textured(json!({"index": 0}), images.clone(), sampler.clone(), json!({}));
        let s = load_bytes(&b.to_gltf_embedded(), Some(dir.path()));
        assert!(s.warnings.is_empty(), "{images}: {:?}", s.warnings);
        let t = s.materials[0].texture.expect("texture");
        assert_eq!((t.sampler.wrap_s, t.sampler.wrap_t), (Wrap::ClampToEdge, Wrap::MirroredRepeat));
        assert_eq!(
            (t.sampler.mag, t.sampler.min, t.sampler.mipmap),
            (Filter::Nearest, Filter::Linear, Some(Filter::Nearest))
        );
        assert_eq!(s.materials[0].base_color, [0.5, 0.5, 0.5, 1.0]);
        assert_eq!(s.uvs[2], [1.0, 1.0, 0.0, 0.0]);
    }
    // From a buffer view, by mimeType.
    let mut b = textured(
        json!({"index": 0}),
        json!([]),
        json!([{}]),
        json!({"alphaMode": "MASK", "alphaCutoff": 0.3, "doubleSided": true}),
    );
    let view = b.view(&red, None);
    b.json["images"] = json!([{"bufferView": view, "mimeType": "image/png"}]);
    let s = load_bytes(&b.to_glb(), None);
    assert_eq!(s.images[0].rgba, vec![255, 0, 0, 255, 0, 0, 255, 128]);
    let m = &s.materials[0];
    assert_eq!((m.alpha_mode, m.alpha_cutoff, m.double_sided), (AlphaMode::Mask, 0.3, true));
    assert_eq!(s.instances[0].material, Some(0));
}

/// Every image that cannot be used: a warning that names it, the material keeps its factor and
/// loses its texture, the geometry loads.
#[test]
fn unusable_images_warn_and_fall_back_to_the_factor() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("corrupt.png"), b"\x89PNG\r\n\x1a\nthis is not a png").unwrap();
    std::fs::write(dir.path().join("t.ktx2"), b"\xABKTX 20\xBB\r\n\x1a\n....").unwrap();
    let webp = b"RIFF\x10\x00\x00\x00WEBPVP8 ";
    let cases = [
        (json!([{"uri": "missing.png"}]), "missing.png"),
        (json!([{"uri": "corrupt.png"}]), "corrupt.png"),
        (json!([{"uri": "t.ktx2", "mimeType": "image/ktx2"}]), "t.ktx2"),
        (json!([{"uri": data_uri("image/webp", webp)}]), "not a PNG or JPEG"),
        (json!([{"uri": "../outside.png"}]), "outside"),
        (json!([]), "texture 0 has no image"),
    ];
    for (images, named) in cases {
        let b = textured(json!({"index": 0}), images.clone(), json!([{}]), json!({}));
        let s = load_bytes(&b.to_gltf_embedded(), Some(dir.path()));
        assert_eq!(s.triangles.len(), 2, "{images}: the geometry loads");
        assert!(s.materials[0].texture.is_none(), "{images}: no texture");
        assert_eq!(s.materials[0].base_color, [0.5, 0.5, 0.5, 1.0]);
        assert!(
            s.warnings.iter().any(|w| w.contains(named) && (w.contains("image") || w.contains("texture"))),
            "{images}: warnings {:?} do not name {named}",
            s.warnings
        );
    }
    // A texture index that does not exist is a defect of the file, not of an image.
    let b = textured(json!({"index": 7}), json!([]), json!([{}]), json!({}));
    let e = load_slice(&b.to_gltf_embedded(), Path::new("test.gltf"), None).unwrap_err().to_string();
    assert!(e.contains("texture 7 does not exist"), "{e}");
}

/// `KHR_mesh_quantization`'s texture-coordinate forms (normalized u8 and u16, plain float) and
/// TEXCOORD_1, and `KHR_texture_transform`'s texCoord override.
#[test]
fn quantized_texture_coordinates_and_the_second_set() {
    let mut b = textured(
        json!({"index": 0, "texCoord": 0, "extensions": {"KHR_texture_transform": {"texCoord": 1, "offset": [0.5, 0.0]}}}),
        json!([{"uri": data_uri("image/png", &png(&[9; 4], 1, 1))}]),
        json!([{}]),
        json!({}),
    );
    b.json["extensionsUsed"] = json!(["KHR_mesh_quantization", "KHR_texture_transform"]);
    let u8s = b.view(&[0, 0, 255, 0, 255, 255, 0, 255], None);
    let u8s = b.accessor(Some(u8s), component::U8, 4, "VEC2", json!({"normalized": true}));
    let u16s: Vec<u8> = [0u16, 0, 32768, 0, 65535, 65535, 0, 65535].iter().flat_map(|v| v.to_le_bytes()).collect();
    let u16s = b.view(&u16s, None);
    let u16s = b.accessor(Some(u16s), component::U16, 4, "VEC2", json!({"normalized": true}));
    b.json["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = json!(u8s);
    b.json["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_1"] = json!(u16s);
    let s = load_bytes(&b.to_gltf_embedded(), None);
    assert_eq!(s.uvs[1][0], 1.0);
    assert!((s.uvs[1][2] - 32768.0 / 65535.0).abs() < 1e-6);
    assert_eq!(s.uvs[2], [1.0, 1.0, 1.0, 1.0]);
    let t = s.materials[0].texture.unwrap();
    assert_eq!(t.tex_coord, 1);
    assert_eq!(t.uv([0.0, 0.0, 0.25, 0.5]), [0.75, 0.5]);
    // load() from a file path reads the same.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("q.gltf"), b.to_gltf_embedded()).unwrap();
    assert_eq!(load(&dir.path().join("q.gltf")).unwrap().uvs, s.uvs);
}

/// `KHR_materials_pbrSpecularGlossiness` (older assets): the diffuse factor and texture are the
/// albedo, in place of the metallic-roughness base colour; a malformed extension is a warning.
#[test]
fn specular_glossiness_diffuse_is_the_base_colour() {
    let img = json!([{"uri": data_uri("image/png", &png(&[10, 20, 30, 255], 1, 1))}]);
    let mut b = textured(json!({"index": 0}), img.clone(), json!([{}]), json!({}));
    b.json["materials"][0]["extensions"] = json!({"KHR_materials_pbrSpecularGlossiness": {
        "diffuseFactor": [0.25, 0.5, 0.75, 1.0], "diffuseTexture": {"index": 0, "texCoord": 0}}});
    b.json["extensionsUsed"] = json!(["KHR_materials_pbrSpecularGlossiness"]);
    let s = load_bytes(&b.to_gltf_embedded(), None);
    assert_eq!(s.materials[0].base_color, [0.25, 0.5, 0.75, 1.0]);
    assert!(s.materials[0].texture.is_some());
    b.json["materials"][0]["extensions"]["KHR_materials_pbrSpecularGlossiness"]["diffuseFactor"] = json!("red");
    let s = load_bytes(&b.to_gltf_embedded(), None);
    assert_eq!(s.materials[0].base_color, [0.5, 0.5, 0.5, 1.0], "the metallic-roughness colour stays");
    assert!(s.warnings.iter().any(|w| w.contains("KHR_materials_pbrSpecularGlossiness")), "{:?}", s.warnings);
}

/// Many images that name one file are decoded once (5000 materials over one PNG had decoded it
/// 5000 times, 1.7 GB), and a 16-bit image is budgeted at its own depth: a 256² RGBA16 PNG (512 KiB
/// decoded, plus its 256 KiB RGBA8 copy) is refused under a budget its 8-bit size would fit.
#[test]
fn images_are_decoded_once_per_source_and_budgeted_at_their_depth() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("one.png"), png(&[10, 20, 30, 255].repeat(4), 2, 2)).unwrap();
    let mut b = textured(json!({"index": 0}), json!([]), json!([{}]), json!({}));
    b.json["images"] = json!(vec![json!({"uri": "one.png"}); 50]);
    b.json["textures"] = json!((0..50).map(|i| json!({"source": i, "sampler": 0})).collect::<Vec<_>>());
    let material = b.json["materials"][0].clone();
    b.json["materials"] = json!(
        (0..50)
            .map(|i| {
                let mut m = material.clone();
                m["pbrMetallicRoughness"]["baseColorTexture"]["index"] = json!(i);
                m
            })
            .collect::<Vec<_>>()
    );
    let s = load_bytes(&b.to_gltf_embedded(), Some(dir.path()));
    assert_eq!(s.images.len(), 1, "one decode for fifty images of one file");

    let deep = image::ImageBuffer::<image::Rgba<u16>, _>::from_pixel(256, 256, image::Rgba([1000, 2000, 3000, 65535]));
    deep.save(dir.path().join("deep.png")).unwrap();
    let b = textured(json!({"index": 0}), json!([{"uri": "deep.png"}]), json!([{}]), json!({}));
    let path = dir.path().join("deep.gltf");
    std::fs::write(&path, b.to_gltf_embedded()).unwrap();
    let s = with_limit(600 << 10, || load(&path));
    let s = s.unwrap();
    assert!(s.materials[0].texture.is_none(), "refused by the budget");
    assert!(s.warnings.iter().any(|w| w.contains("deep.png") && w.contains("memory")), "{:?}", s.warnings);
}

/// Forms the glTF specification forbids are read as given but named in a warning: a normalized
/// FLOAT texture coordinate, unnormalized bytes without `KHR_mesh_quantization`, sampler enums
/// out of range, and a texture that reads a coordinate set its primitive lacks (it had rendered
/// one texel without a word).
#[test]
fn forbidden_texture_forms_are_warned_about() {
    let dir = tempfile::tempdir().unwrap();
    let red = data_uri("image/png", &png(&[255, 0, 0, 255], 1, 1));
    let warnings = |edit: &dyn Fn(&mut GltfBuilder)| {
        let mut b = textured(json!({"index": 0}), json!([{"uri": red}]), json!([{}]), json!({}));
        edit(&mut b);
        load_bytes(&b.to_gltf_embedded(), Some(dir.path())).warnings
    };
    assert!(warnings(&|_| {}).is_empty(), "the plain file is clean");
    let uv =
        |b: &GltfBuilder| b.json["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"].as_u64().unwrap() as usize;
    type Edit<'a> = Box<dyn Fn(&mut GltfBuilder) + 'a>;
    let cases: Vec<(Edit, &str)> = vec![
        (
            Box::new(|b| {
                let a = uv(b);
                b.json["accessors"][a]["normalized"] = json!(true);
            }),
            "FLOAT and normalized",
        ),
        (
            Box::new(|b| {
                let bytes = b.view(&[0u8, 0, 1, 0, 1, 1, 0, 1], None);
                let a = b.accessor(Some(bytes), component::U8, 4, "VEC2", json!({}));
                b.json["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = json!(a);
            }),
            "KHR_mesh_quantization",
        ),
        (Box::new(|b| b.json["samplers"] = json!([{"magFilter": 12345, "wrapS": 7}])), "magFilter, wrapS are not"),
        (
            Box::new(|b| b.json["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["texCoord"] = json!(1)),
            "reads TEXCOORD_1",
        ),
    ];
    for (edit, says) in cases {
        let w = warnings(&*edit);
        assert!(w.iter().any(|w| w.contains(says)), "expected '{says}' in {w:?}");
    }
}

/// CRC-32 (ISO-HDLC, as PNG's chunks use), for a header rewritten in a test.
fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in bytes {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 == 1 { (crc >> 1) ^ 0xEDB8_8320 } else { crc >> 1 };
        }
    }
    !crc
}

/// Image headers that lie: a 693-byte JPEG whose header said 16000² was decoded to 1.7 GB of grey
/// without a word. A header claiming more texels than the file's bytes can encode is refused by
/// name before anything is allocated (JPEG: SOF0 rewritten; PNG: IHDR rewritten, its CRC kept
/// valid, so only the size bound can catch it); a JPEG cut short is decoded with a warning; a file
/// that is what it says loads without one.
#[test]
fn image_headers_that_lie_are_refused_and_truncated_jpegs_named() {
    let load_image = |mime: &str, bytes: &[u8]| {
        let b = textured(json!({"index": 0}), json!([{"uri": data_uri(mime, bytes)}]), json!([{}]), json!({}));
        load_bytes(&b.to_gltf_embedded(), None)
    };
    // A noisy 64² JPEG (so its data is not trivially short).
    let noisy = image::RgbImage::from_fn(64, 64, |x, y| image::Rgb([(x * 37 % 251) as u8, (y * 91 % 253) as u8, 7]));
    let mut out = std::io::Cursor::new(Vec::new());
    noisy.write_to(&mut out, image::ImageFormat::Jpeg).unwrap();
    let good = out.into_inner();
    let s = load_image("image/jpeg", &good);
    assert!(s.materials[0].texture.is_some() && s.warnings.is_empty(), "{:?}", s.warnings);

    let mut lying = jpeg(8, 8);
    let sof = lying.windows(2).position(|w| w == [0xFF, 0xC0]).unwrap();
    lying[sof + 5..sof + 9].copy_from_slice(&[0x3E, 0x80, 0x3E, 0x80]); // 16000 × 16000
    assert!(lying.len() < 1000);
    let s = load_image("image/jpeg", &lying);
    assert!(s.materials[0].texture.is_none(), "refused");
    assert!(s.images.is_empty(), "nothing decoded");
    assert!(s.warnings.iter().any(|w| w.contains("16000×16000") && w.contains("header lies")), "{:?}", s.warnings);

    let cut = &good[..good.len() * 2 / 3];
    let s = load_image("image/jpeg", cut);
    assert!(s.warnings.iter().any(|w| w.contains("truncated")), "{:?}", s.warnings);

    let mut png_lie = png(&[10, 20, 30, 255].repeat(4), 2, 2);
    let ihdr = png_lie.windows(4).position(|w| w == b"IHDR").unwrap();
    png_lie[ihdr + 4..ihdr + 12].copy_from_slice(&[0, 0, 0x40, 0, 0, 0, 0x40, 0]); // 16384 × 16384
    let crc = crc32(&png_lie[ihdr..ihdr + 17]);
    png_lie[ihdr + 17..ihdr + 21].copy_from_slice(&crc.to_be_bytes());
    let s = load_image("image/png", &png_lie);
    assert!(s.materials[0].texture.is_none() && s.images.is_empty(), "refused");
    assert!(s.warnings.iter().any(|w| w.contains("16384×16384") && w.contains("header lies")), "{:?}", s.warnings);
}

/// A file whose parse would pass the memory limit is refused before it is read: a 210 MB file had
/// been read whole (212 MB of resident memory) under `--memory-limit 100M` before its refusal. A
/// sparse 2 GiB file makes reading it costly and the early refusal visible in its message.
#[test]
fn a_file_past_the_limit_is_refused_before_it_is_read() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("big.gltf");
    std::fs::File::create(&path).unwrap().set_len(2 << 30).unwrap();
    let e = with_limit(100 << 20, || load(&path)).unwrap_err().to_string();
    assert!(e.contains("big.gltf") && e.contains("while it is parsed") && e.contains("more than the limit"), "{e}");
}

/// Fuzzing image headers that lie: PNG and JPEG images whose header claims random sizes up to
/// 16384² (a PNG's IHDR with a valid CRC, a JPEG's SOF0) never panic, never decode more texels than
/// their bytes can encode, and every claim past that bound is named as a lie.
#[test]
fn fuzzed_image_headers_never_decode_past_their_bytes() {
    let mut rng = fastrand::Rng::with_seed(0x11e5);
    let small_png = png(&[10, 20, 30, 255].repeat(16), 4, 4);
    let small_jpeg = jpeg(8, 8);
    let (mut lies, mut decoded) = (0, 0);
    for _ in 0..200 {
        // Sides spread in log space from 8 to 16384, so claims fall on both sides of the bound.
        let mut side = || (2f64.powf(3.0 + rng.f64() * 11.0) as u32).clamp(1, 16384);
        let (w, h) = (side(), side());
        let (mime, bytes) = if rng.bool() {
            let mut b = small_png.clone();
            let ihdr = b.windows(4).position(|x| x == b"IHDR").unwrap();
            b[ihdr + 4..ihdr + 8].copy_from_slice(&w.to_be_bytes());
            b[ihdr + 8..ihdr + 12].copy_from_slice(&h.to_be_bytes());
            let crc = crc32(&b[ihdr..ihdr + 17]);
            b[ihdr + 17..ihdr + 21].copy_from_slice(&crc.to_be_bytes());
            ("image/png", b)
        } else {
            let mut b = small_jpeg.clone();
            let sof = b.windows(2).position(|x| x == [0xFF, 0xC0]).unwrap();
            let (w, h) = (w.min(65535) as u16, h.min(65535) as u16);
            b[sof + 5..sof + 7].copy_from_slice(&h.to_be_bytes());
            b[sof + 7..sof + 9].copy_from_slice(&w.to_be_bytes());
            ("image/jpeg", b)
        };
        let bound =
            if mime == "image/png" { 8 * 1032 * bytes.len() as u64 + (1 << 16) } else { bytes.len() as u64 * 8192 };
        let b = textured(json!({"index": 0}), json!([{"uri": data_uri(mime, &bytes)}]), json!([{}]), json!({}));
        let s = load_bytes(&b.to_gltf_embedded(), None);
        for i in &s.images {
            assert!(u64::from(i.width) * u64::from(i.height) <= bound, "{mime} {w}×{h} decoded past its bytes");
            decoded += 1;
        }
        if u64::from(w) * u64::from(h) > bound {
            assert!(s.images.is_empty() && s.warnings.iter().any(|x| x.contains("header lies")), "{mime} {w}×{h}");
            lies += 1;
        }
    }
    assert!(lies > 30 && decoded > 20, "the claims exercise both sides of the bound: {lies} lies, {decoded} decoded");
}
