//! The material albedo end to end (GPU): textures sampled as the glTF specification says, checked
//! pixel by pixel against a bilinear lookup written out here; the GPU against the CPU ground truth
//! on a textured asset; back faces culled by `doubleSided`; cut-away texels by `MASK`.

#![allow(clippy::unwrap_used)]

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use ambient_core::camera::Camera;
use glam::Vec3;
use serde_json::{Value, json};

/// One triangle-list primitive: positions, TEXCOORD_0 and TEXCOORD_1 per vertex, indices.
struct Prim {
    positions: Vec<[f32; 3]>,
    uv0: Vec<[f32; 2]>,
    uv1: Option<Vec<[f32; 2]>>,
    indices: Vec<u32>,
    material: Option<usize>,
}

/// Writes `name.gltf` (+ `.bin`) with `prims` (one node each) and the given materials, textures,
/// samplers and images (which the caller writes as files next to it).
fn write_gltf(dir: &Path, name: &str, prims: &[Prim], extra: Value) -> PathBuf {
    let mut bin: Vec<u8> = Vec::new();
    let (mut views, mut accessors, mut meshes, mut nodes) = (vec![], vec![], vec![], vec![]);
    let mut push = |bytes: Vec<u8>, acc: Value, views: &mut Vec<Value>, accessors: &mut Vec<Value>| {
        views.push(json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len()}));
        bin.extend(bytes);
        let mut acc = acc;
        acc["bufferView"] = json!(views.len() - 1);
        accessors.push(acc);
        accessors.len() - 1
    };
    for (i, p) in prims.iter().enumerate() {
        let f = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
        let flat: Vec<f32> = p.positions.iter().flatten().copied().collect();
        let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
        for q in &p.positions {
            for k in 0..3 {
                lo[k] = lo[k].min(q[k]);
                hi[k] = hi[k].max(q[k]);
            }
        }
        let n = p.positions.len();
        let pa = push(
            f(&flat),
            json!({"componentType": 5126, "count": n, "type": "VEC3", "min": lo, "max": hi}),
            &mut views,
            &mut accessors,
        );
        let uv = |u: &[[f32; 2]]| u.iter().flatten().copied().collect::<Vec<f32>>();
        let ua = push(
            f(&uv(&p.uv0)),
            json!({"componentType": 5126, "count": n, "type": "VEC2"}),
            &mut views,
            &mut accessors,
        );
        let mut attributes = json!({"POSITION": pa, "TEXCOORD_0": ua});
        if let Some(uv1) = &p.uv1 {
            let ub = push(
                f(&uv(uv1)),
                json!({"componentType": 5126, "count": n, "type": "VEC2"}),
                &mut views,
                &mut accessors,
            );
            attributes["TEXCOORD_1"] = json!(ub);
        }
        let ia = push(
            p.indices.iter().flat_map(|x| x.to_le_bytes()).collect(),
            json!({"componentType": 5125, "count": p.indices.len(), "type": "SCALAR"}),
            &mut views,
            &mut accessors,
        );
        let mut prim = json!({"attributes": attributes, "indices": ia});
        if let Some(m) = p.material {
            prim["material"] = json!(m);
        }
        meshes.push(json!({"primitives": [prim]}));
        nodes.push(json!({"mesh": i}));
    }
    std::fs::write(dir.join(format!("{name}.bin")), &bin).unwrap();
    let mut root = json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": (0..prims.len()).collect::<Vec<_>>()}],
        "nodes": nodes,
        "meshes": meshes,
        "buffers": [{"uri": format!("{name}.bin"), "byteLength": bin.len()}],
        "bufferViews": views,
        "accessors": accessors,
    });
    for (k, v) in extra.as_object().unwrap() {
        root[k] = v.clone();
    }
    let path = dir.join(format!("{name}.gltf"));
    std::fs::write(&path, serde_json::to_vec_pretty(&root).unwrap()).unwrap();
    path
}

fn write_png(dir: &Path, name: &str, w: u32, h: u32, rgba: &[u8]) {
    image::RgbaImage::from_raw(w, h, rgba.to_vec()).unwrap().save(dir.join(name)).unwrap();
}

/// The quad `[−1, 1]²` at z = 0 facing +z, with texture coordinates `uv` at its corners
/// (bottom-left, bottom-right, top-right, top-left).
fn quad(uv: [[f32; 2]; 4], uv1: Option<[[f32; 2]; 4]>, material: Option<usize>) -> Prim {
    Prim {
        positions: vec![[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]],
        uv0: uv.to_vec(),
        uv1: uv1.map(|u| u.to_vec()),
        indices: vec![0, 1, 2, 0, 2, 3],
        material,
    }
}

fn ambient(args: &[&str], cache: &Path) -> std::process::Output {
    let o = Command::new(env!("CARGO_BIN_EXE_ambient")).args(args).env("AMBIENT_CACHE_DIR", cache).output().unwrap();
    assert!(o.status.success(), "ambient {args:?} failed:\n{}", String::from_utf8_lossy(&o.stderr));
    o
}

/// `ambient compare --models lambert` with `k_d = 1/π`, `i_a = 1` (the GPU image is `albedo · V_c`)
/// on `path` with `extra` options: the PSNR against the CPU reference.
fn lambert_psnr(path: &Path, extra: &[&str], cache: &Path) -> f64 {
    let json_out = path.with_extension("compare.json");
    let mut args = vec!["compare", path.to_str().unwrap(), "--models", "lambert", "--ia", "1", "--kd", "0.3183099"];
    args.extend(["--ka", "0", "--ks", "0", "--json", json_out.to_str().unwrap()]);
    args.extend(extra);
    ambient(&args, cache);
    let v: Value = serde_json::from_slice(&std::fs::read(&json_out).unwrap()).unwrap();
    v["models"]["lambert"]["psnr"].as_f64().unwrap()
}

fn srgb_decode(v: u8) -> f32 {
    let c = f32::from(v) / 255.0;
    if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }
}

/// The glTF wrap of integer texel `i` in a row of 2: 10497 repeat, 33071 clamp, 33648 mirrored.
fn wrap2(mode: u32, i: i64) -> usize {
    match mode {
        33071 => i.clamp(0, 1) as usize,
        // Mirrored with period 4: 0 1 1 0 | 0 1 1 0.
        33648 => [0, 1, 1, 0][i.rem_euclid(4) as usize],
        _ => i.rem_euclid(2) as usize,
    }
}

/// Bilinear lookup of a 2×2 texture (linear texels `t[row][col]`) at `(u, v)`.
fn bilinear2(t: &[[[f32; 3]; 2]; 2], (ws, wt): (u32, u32), u: f32, v: f32) -> [f32; 3] {
    let (x, y) = (f64::from(u) * 2.0 - 0.5, f64::from(v) * 2.0 - 0.5);
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
    let mut out = [0.0; 3];
    for (dy, wy) in [(0, 1.0 - fy), (1, fy)] {
        for (dx, wx) in [(0, 1.0 - fx), (1, fx)] {
            let texel = t[wrap2(wt, y0 as i64 + dy)][wrap2(ws, x0 as i64 + dx)];
            for k in 0..3 {
                out[k] += wx * wy * texel[k];
            }
        }
    }
    out
}

/// A 2×2 texture on a quad whose coordinates run from −0.5 to 1.5, so that every wrap mode shows:
/// each covered pixel of the `albedo` view (linear EXR) is the bilinear lookup at the pixel centre's
/// coordinate. Tolerance 0.01: the rasteriser filters 8-bit sRGB texels with 8-bit sub-texel weights
/// (≤ 1/256 of the largest texel difference, 1), and the 4-byte EXR halves nothing (32-bit floats).
/// Also `KHR_texture_transform` (offset, rotation, scale and its texCoord override to TEXCOORD_1).
#[test]
fn textured_quad_matches_a_bilinear_lookup_in_every_wrap_mode() {
    if !common::gpu_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let rgba: [u8; 16] = [230, 20, 20, 255, 20, 200, 40, 255, 30, 40, 220, 255, 250, 250, 250, 255];
    write_png(dir.path(), "t.png", 2, 2, &rgba);
    let lin = |k: usize| [srgb_decode(rgba[4 * k]), srgb_decode(rgba[4 * k + 1]), srgb_decode(rgba[4 * k + 2])];
    let texels = [[lin(0), lin(1)], [lin(2), lin(3)]];
    // Bottom-left, bottom-right, top-right, top-left: v grows downwards, as images do.
    let uv = [[-0.5, 1.5], [1.5, 1.5], [1.5, -0.5], [-0.5, -0.5]];
    let (rot, off, scale) = (0.3f32, [0.25f32, -0.1f32], [1.5f32, 0.75f32]);
    let cases: Vec<(&str, (u32, u32), Option<Value>)> = vec![
        ("repeat", (10497, 10497), None),
        ("clamp-mirror", (33071, 33648), None),
        ("mirror-clamp", (33648, 33071), None),
        (
            "transform",
            (10497, 10497),
            Some(json!({"KHR_texture_transform": {"offset": off, "rotation": rot, "scale": scale, "texCoord": 1}})),
        ),
    ];
    let cache = tempfile::tempdir().unwrap();
    let (w, h) = (96u32, 96u32);
    let camera = Camera { eye: Vec3::new(0.0, 0.0, 3.0), target: Vec3::ZERO, up: Vec3::Y, fov_y_deg: 45.0 };
    for (name, wraps, transform) in cases {
        let mut info = json!({"index": 0});
        if let Some(t) = &transform {
            info["extensions"] = t.clone();
        }
        // With the transform the coordinates come from TEXCOORD_1; TEXCOORD_0 is zero to prove it.
        let prim = if transform.is_some() { quad([[0.0; 2]; 4], Some(uv), Some(0)) } else { quad(uv, None, Some(0)) };
        let extra = json!({
            "materials": [{"pbrMetallicRoughness": {"baseColorTexture": info}, "doubleSided": true}],
            "textures": [{"source": 0, "sampler": 0}],
            "samplers": [{"magFilter": 9729, "minFilter": 9729, "wrapS": wraps.0, "wrapT": wraps.1}],
            "images": [{"uri": "t.png"}],
            "extensionsUsed": ["KHR_texture_transform"],
        });
        let path = write_gltf(dir.path(), name, &[prim], extra);
        let out = dir.path().join(format!("{name}.exr"));
        ambient(
            &[
                "render",
                path.to_str().unwrap(),
                "--model",
                "albedo",
                "--eye",
                "0,0,3",
                "--target",
                "0,0,0",
                "--fov",
                "45",
                "--size",
                &format!("{w}x{h}"),
                "--rays",
                "16",
                "--out",
                out.to_str().unwrap(),
            ],
            cache.path(),
        );
        let (_, _, pixels) = common::read_exr(&out);
        let (mut checked, mut worst) = (0, 0.0f32);
        for i in 0..h {
            for j in 0..w {
                let (o, d) = camera.ray(f64::from(j) + 0.5, f64::from(i) + 0.5, w, h);
                let t = -o.z / d.z;
                let p = o + d * t;
                // Pixels whose footprint might leave the quad are not checked.
                if p.x.abs() > 0.95 || p.y.abs() > 0.95 {
                    continue;
                }
                let (s, r) = ((p.x + 1.0) / 2.0, (1.0 - p.y) / 2.0);
                let (mut u, mut v) = (-0.5 + 2.0 * s, -0.5 + 2.0 * r);
                if transform.is_some() {
                    // uv' = T · R · S · uv, R = [cos sin; −sin cos] (the extension's reference code).
                    let (sn, cs) = rot.sin_cos();
                    let (su, sv) = (u * scale[0], v * scale[1]);
                    (u, v) = (cs * su + sn * sv + off[0], -sn * su + cs * sv + off[1]);
                }
                let want = bilinear2(&texels, wraps, u, v);
                let got = pixels[(i * w + j) as usize];
                for k in 0..3 {
                    worst = worst.max((got[k] - want[k]).abs());
                }
                checked += 1;
            }
        }
        assert!(checked > 4000, "{name}: only {checked} pixels checked");
        eprintln!("{name}: {checked} pixels, largest difference {worst:.4}");
        assert!(worst < 0.01, "{name}: a pixel is {worst} from the bilinear lookup");
    }
}

/// A single-sided quad seen from behind is culled (nothing drawn, alpha 0), a double-sided one is
/// drawn; the CPU reference agrees in both cases.
#[test]
fn back_faces_are_culled_unless_double_sided() {
    if !common::gpu_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let cache = tempfile::tempdir().unwrap();
    for double_sided in [false, true] {
        let name = format!("ds{double_sided}");
        let extra = json!({"materials": [{"doubleSided": double_sided}]});
        let path = write_gltf(dir.path(), &name, &[quad([[0.0; 2]; 4], None, Some(0))], extra);
        let path = path.to_str().unwrap();
        let common_args = ["--eye", "0,0,-3", "--target", "0,0,0", "--size", "32x32", "--rays", "16"];
        let gpu = dir.path().join(format!("{name}.exr"));
        let cpu = dir.path().join(format!("{name}.ref.exr"));
        let mut args = vec!["render", path, "--model", "lambert", "--out", gpu.to_str().unwrap()];
        args.extend(common_args);
        ambient(&args, cache.path());
        let mut args = vec!["reference", path, "--model", "lambert", "--spp", "4", "--out", cpu.to_str().unwrap()];
        args.extend(common_args);
        ambient(&args, cache.path());
        for file in [&gpu, &cpu] {
            let (_, _, px) = common::read_exr(file);
            let covered = px.iter().filter(|p| p[3] > 0.5).count();
            if double_sided {
                assert!(covered > 200, "{}: double-sided quad covers only {covered} pixels", file.display());
            } else {
                assert_eq!(covered, 0, "{}: a culled back face covers pixels", file.display());
            }
        }
    }
}

/// A textured asset (a checker-textured floor seen at a grazing angle, so mipmaps matter, and a
/// vertex-coloured, factor-tinted quad standing on it): the GPU `lambert` image with the material
/// albedo against the CPU reference, which samples the same texture independently (bilinear, level 0,
/// supersampled). PSNR ≥ 30 dB: where V_c = 1 the two agree up to texture filtering (mipmaps vs
/// supersampling) and 256-spp noise; measured 3x.x dB (docs/verification.md).
#[test]
fn gpu_albedo_agrees_with_the_cpu_reference_on_a_textured_asset() {
    if !common::gpu_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let cache = tempfile::tempdir().unwrap();
    // 32×32 checker of 4×4-texel squares, two colours.
    let mut rgba = Vec::new();
    for y in 0..32 {
        for x in 0..32 {
            let c: [u8; 4] = if (x / 4 + y / 4) % 2 == 0 { [200, 180, 60, 255] } else { [40, 90, 160, 255] };
            rgba.extend(c);
        }
    }
    write_png(dir.path(), "checker.png", 32, 32, &rgba);
    let floor = Prim {
        positions: vec![[-2.0, 0.0, 2.0], [2.0, 0.0, 2.0], [2.0, 0.0, -2.0], [-2.0, 0.0, -2.0]],
        uv0: vec![[0.0, 2.0], [2.0, 2.0], [2.0, 0.0], [0.0, 0.0]],
        uv1: None,
        indices: vec![0, 1, 2, 0, 2, 3],
        material: Some(0),
    };
    let wall = Prim {
        positions: vec![[-0.8, 0.0, 0.0], [0.8, 0.0, 0.0], [0.8, 1.2, 0.0], [-0.8, 1.2, 0.0]],
        uv0: vec![[0.0; 2]; 4],
        uv1: None,
        indices: vec![0, 1, 2, 0, 2, 3],
        material: Some(1),
    };
    let extra = json!({
        "materials": [
            {"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}},
            {"pbrMetallicRoughness": {"baseColorFactor": [0.9, 0.3, 0.2, 1.0]}, "doubleSided": true},
        ],
        "textures": [{"source": 0}],
        "images": [{"uri": "checker.png"}],
    });
    let path = write_gltf(dir.path(), "asset", &[floor, wall], extra);
    let psnr = lambert_psnr(&path, &["--size", "160x90", "--max-edge", "0.1"], cache.path());
    eprintln!("textured asset: GPU vs CPU reference {psnr:.1} dB");
    assert!(psnr >= 30.0, "GPU vs CPU reference on the textured asset: {psnr:.1} dB");
}

/// Decoded images count against the memory budget: past it an image is a warning naming it (and the
/// budget), its material keeps its factor, and the bake goes on.
#[test]
fn an_image_over_the_memory_budget_is_a_warning() {
    let dir = tempfile::tempdir().unwrap();
    let big: Vec<u8> = (0..1024 * 1024).flat_map(|i| [(i % 251) as u8, 9, 9, 255]).collect();
    write_png(dir.path(), "big.png", 1024, 1024, &big);
    let extra = json!({
        "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}],
        "textures": [{"source": 0}],
        "images": [{"uri": "big.png"}],
    });
    let path = write_gltf(dir.path(), "big", &[quad([[0.0; 2]; 4], None, Some(0))], extra);
    let cache = dir.path().join("cache");
    let o = Command::new(env!("CARGO_BIN_EXE_ambient"))
        .args(["--memory-limit", "2M", "bake", path.to_str().unwrap(), "--rays", "8"])
        .env("AMBIENT_CACHE_DIR", &cache)
        .output()
        .unwrap();
    let log = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{log}");
    assert!(log.contains("big.png") && log.contains("memory"), "the warning names the image and the budget: {log}");
}

/// `BLEND`: a half-transparent red pane in front of a checker-free white wall is blended over it on
/// the GPU as the CPU reference composites it (front to back by alpha), and `MASK` cuts the same
/// holes in both: `compare` finds them equal to its noise (PSNR ≥ 30 dB; the pane's own occlusion of
/// the wall is per vertex on the GPU, exact in the reference).
#[test]
fn blended_and_masked_surfaces_agree_with_the_reference() {
    if !common::gpu_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // 2×2 texture: alpha 255 | 0 on top, 0 | 255 below (for the MASK pane).
    write_png(dir.path(), "holes.png", 2, 2, &[255, 255, 255, 255, 0, 0, 0, 0, 0, 0, 0, 0, 255, 255, 255, 255]);
    let wall = quad([[0.0; 2]; 4], None, Some(0));
    let mut pane = quad([[0.0; 2]; 4], None, Some(1));
    let mut masked = quad([[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]], None, Some(2));
    for (p, x, z) in [(&mut pane, -0.5f32, 0.6f32), (&mut masked, 0.5, 0.3)] {
        for v in &mut p.positions {
            *v = [x + 0.4 * v[0], 0.4 * v[1], z];
        }
    }
    let extra = json!({
        "materials": [
            {"pbrMetallicRoughness": {"baseColorFactor": [0.9, 0.9, 0.9, 1.0]}},
            {"pbrMetallicRoughness": {"baseColorFactor": [0.9, 0.1, 0.1, 0.5]}, "alphaMode": "BLEND", "doubleSided": true},
            {"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}, "alphaMode": "MASK", "doubleSided": true},
        ],
        "textures": [{"source": 0, "sampler": 0}],
        "samplers": [{"magFilter": 9728, "minFilter": 9728}],
        "images": [{"uri": "holes.png"}],
    });
    let path = write_gltf(dir.path(), "blend", &[wall, pane, masked], extra);
    let cache = tempfile::tempdir().unwrap();
    let view = ["--eye", "0,0,3", "--target", "0,0,0", "--size", "96x96", "--max-edge", "0.05"];
    let psnr = lambert_psnr(&path, &view, cache.path());
    eprintln!("BLEND and MASK: GPU vs CPU reference {psnr:.1} dB");
    assert!(psnr >= 30.0, "GPU vs CPU reference with BLEND and MASK surfaces: {psnr:.1} dB");
}
