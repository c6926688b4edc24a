//! `ambient bake --gltf-out`: the input scene comes back with the bake as vertex attributes, and
//! nothing else lost. The input is built here to hold what real assets hold — a mesh instanced by
//! two nodes, a primitive with its own `COLOR_0`, an external buffer and an external PNG texture
//! with a sampler, a camera, an animation, names, extras and an extension — and the output is
//! checked field by field, against the CSV of the same bake, and by the Khronos glTF-Validator.

#![allow(clippy::unwrap_used)] // Test helpers, like the tests, fail loudly on unexpected errors.

mod common;

use std::path::Path;
use std::process::Command;

use ambient_scene::gltf_write::{GltfBuilder, component};
use ambient_scene::shapes;
use glam::{Mat3, Quat, Vec3};
use serde_json::{Value, json};

fn ambient(cache: &Path, args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ambient"))
        .args(args)
        .env("AMBIENT_CACHE_DIR", cache)
        .output()
        .expect("run ambient")
}

/// The test asset, as `dir/asset/scene.gltf` with `scene.bin` and `tex.png` beside it.
fn write_asset(dir: &Path) -> std::path::PathBuf {
    let asset = dir.join("asset");
    std::fs::create_dir_all(&asset).unwrap();
    let mut b = GltfBuilder::default();
    let floor = shapes::plane(Vec3::ZERO, 6.0, 8);
    let f = b.add_mesh(&floor, "floor", None);
    // The floor's primitive gets its own vertex colours.
    let colors: Vec<u8> = (0..floor.positions.len()).flat_map(|i| [200, (i % 255) as u8, 90, 255]).collect();
    let cv = b.view(&colors, None);
    let col = b.accessor(Some(cv), component::U8, floor.positions.len(), "VEC4", json!({"normalized": true}));
    b.json["meshes"][0]["primitives"][0]["attributes"]["COLOR_0"] = json!(col);
    // A cube, used by two nodes; the second one rotated, scaled and moved.
    let cube = shapes::cuboid(Vec3::new(0.0, 0.5, 0.0), Vec3::splat(0.5));
    let c1 = b.add_mesh(&cube, "cube", None);
    let cube_mesh = b.json["nodes"][c1]["mesh"].clone();
    let q = Quat::from_rotation_y(0.7);
    let c2 = b.node(json!({"mesh": cube_mesh, "name": "cube copy", "translation": [1.5, 0.0, 0.5],
        "rotation": [q.x, q.y, q.z, q.w], "scale": [0.7, 1.3, 0.7], "extras": {"tag": "second"}}));
    b.root(c2);
    // Material with an external texture and a sampler; an extension; a camera; an animation.
    b.json["images"] = json!([{"uri": "tex.png", "name": "checker"}]);
    b.json["samplers"] = json!([{"magFilter": 9728, "wrapS": 33648}]);
    b.json["textures"] = json!([{"source": 0, "sampler": 0}]);
    b.json["materials"] = json!([{"name": "painted", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}},
        "emissiveFactor": [1.0, 1.0, 1.0], "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 2.0}}}]);
    b.json["meshes"][1]["primitives"][0]["material"] = json!(0);
    let uv: Vec<u8> = (0..cube.positions.len())
        .flat_map(|i| [(i % 2) as f32, (i / 2 % 2) as f32])
        .flat_map(f32::to_le_bytes)
        .collect();
    let uv_view = b.view(&uv, None);
    let uv_acc = b.accessor(Some(uv_view), component::F32, cube.positions.len(), "VEC2", json!({}));
    b.json["meshes"][1]["primitives"][0]["attributes"]["TEXCOORD_0"] = json!(uv_acc);
    b.json["extensionsUsed"] = json!(["KHR_materials_emissive_strength"]);
    b.json["cameras"] = json!([{"type": "perspective", "perspective": {"yfov": 0.7, "znear": 0.1}}]);
    let cam = b.node(json!({"camera": 0, "translation": [0.0, 2.0, 8.0], "name": "eye"}));
    b.root(cam);
    let times: Vec<u8> = [0.0f32, 1.0].iter().flat_map(|v| v.to_le_bytes()).collect();
    let tv = b.view(&times, None);
    let input = b.accessor(Some(tv), component::F32, 2, "SCALAR", json!({"min": [0.0], "max": [1.0]}));
    let moves: Vec<u8> = [0.0f32, 0.0, 0.0, 0.0, 1.0, 0.0].iter().flat_map(|v| v.to_le_bytes()).collect();
    let mv = b.view(&moves, None);
    let output = b.accessor(Some(mv), component::F32, 2, "VEC3", json!({}));
    b.json["animations"] = json!([{"name": "lift", "samplers": [{"input": input, "output": output}],
        "channels": [{"sampler": 0, "target": {"node": c1, "path": "translation"}}]}]);
    b.json["extras"] = json!({"author": "hostile test"});
    b.json["nodes"][f]["name"] = json!("floor node");
    let png = image::RgbImage::from_fn(4, 4, |x, y| {
        if (x + y) % 2 == 0 { image::Rgb([250, 250, 250]) } else { image::Rgb([20, 20, 20]) }
    });
    png.save(asset.join("tex.png")).unwrap();
    std::fs::write(asset.join("scene.bin"), &b.bin).unwrap();
    let path = asset.join("scene.gltf");
    std::fs::write(&path, serde_json::to_vec_pretty(&b.document(Some("scene.bin"))).unwrap()).unwrap();
    path
}

fn read_glb(path: &Path) -> (Value, Vec<u8>) {
    let bytes = std::fs::read(path).unwrap();
    let g = gltf::binary::Glb::from_slice(&bytes).unwrap();
    (serde_json::from_slice(&g.json).unwrap(), g.bin.unwrap().into_owned())
}

/// The floats of a float accessor.
fn floats(doc: &Value, bin: &[u8], accessor: u64) -> Vec<f32> {
    let a = &doc["accessors"][accessor as usize];
    let v = &doc["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
    let start = (v["byteOffset"].as_u64().unwrap_or(0) + a["byteOffset"].as_u64().unwrap_or(0)) as usize;
    let dims = match a["type"].as_str().unwrap() {
        "VEC2" => 2,
        "VEC3" => 3,
        "VEC4" => 4,
        _ => 1,
    };
    let n = a["count"].as_u64().unwrap() as usize * dims;
    bin[start..start + 4 * n].chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
}

#[test]
fn the_bake_goes_back_into_the_gltf_and_nothing_is_lost() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let input = write_asset(dir.path());
    let (out, csv) = (dir.path().join("out/baked.glb"), dir.path().join("baked.csv"));
    // The file's own vertices carry the bake: nothing refined.
    let (input_s, out_s, csv_s) = (input.to_str().unwrap(), out.to_str().unwrap(), csv.to_str().unwrap());
    let o = ambient(&cache, &["bake", input_s, "--rays", "32", "--refine", "off", "--gltf-out", out_s, "--csv", csv_s]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let src: Value = serde_json::from_slice(&std::fs::read(&input).unwrap()).unwrap();
    let (doc, bin) = read_glb(&out);

    // Everything else survives.
    for key in ["materials", "textures", "images", "samplers", "cameras", "animations", "scenes", "nodes"] {
        assert_eq!(doc[key].as_array().map(Vec::len), src[key].as_array().map(Vec::len), "{key}");
    }
    assert_eq!(doc["extras"], src["extras"]);
    assert_eq!(doc["extensionsUsed"], src["extensionsUsed"]);
    assert_eq!(doc["materials"][0], src["materials"][0]);
    assert_eq!(doc["animations"][0]["channels"], src["animations"][0]["channels"]);
    for (a, b) in doc["nodes"].as_array().unwrap().iter().zip(src["nodes"].as_array().unwrap()) {
        for k in ["name", "translation", "rotation", "scale", "camera", "extras", "children"] {
            assert_eq!(a.get(k), b.get(k), "node field {k}");
        }
    }
    // The external image is embedded, the buffers are one.
    let img = &doc["images"][0];
    assert!(img.get("uri").is_none() && img["mimeType"] == "image/png" && img["bufferView"].is_u64(), "{img}");
    assert_eq!(doc["buffers"].as_array().unwrap().len(), 1);
    // Each instance its own mesh.
    let meshes: Vec<u64> = doc["nodes"].as_array().unwrap().iter().filter_map(|n| n["mesh"].as_u64()).collect();
    assert_eq!(meshes.len(), 3);
    assert!(meshes[0] != meshes[1] && meshes[1] != meshes[2] && meshes[0] != meshes[2], "{meshes:?}");

    // The attribute values are the CSV's, vertex for vertex; the bent normal in the mesh's space.
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut rows = text.lines();
    let header: Vec<&str> = rows.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let mut checked = 0;
    for line in rows {
        let f: Vec<&str> = line.split(',').collect();
        let (node, vertex) = (f[col("node")].parse::<usize>().unwrap(), f[col("vertex")].parse::<usize>().unwrap());
        let mesh = doc["nodes"][node]["mesh"].as_u64().unwrap() as usize;
        let attrs = &doc["meshes"][mesh]["primitives"][0]["attributes"];
        for (attr, name) in [
            ("_AMBIENT_VU", "v_u"),
            ("_AMBIENT_VC", "v_c"),
            ("_AMBIENT_COS_ALPHA", "cos_alpha"),
            ("_AMBIENT_CAPS_MIX", "mix"),
        ] {
            let v = floats(&doc, &bin, attrs[attr].as_u64().unwrap())[vertex];
            assert_eq!(v, f[col(name)].parse::<f32>().unwrap(), "node {node} vertex {vertex} {attr}");
        }
        let b = floats(&doc, &bin, attrs["_AMBIENT_BENT"].as_u64().unwrap());
        let local = Vec3::new(b[3 * vertex], b[3 * vertex + 1], b[3 * vertex + 2]);
        let world =
            Vec3::new(f[col("bx")].parse().unwrap(), f[col("by")].parse().unwrap(), f[col("bz")].parse().unwrap());
        // Back to world as normals go: by the inverse transpose of the node's 3×3.
        let n = &doc["nodes"][node];
        let m = match (n.get("rotation"), n.get("scale")) {
            (Some(r), Some(s)) => {
                let r = Quat::from_xyzw(
                    r[0].as_f64().unwrap() as f32,
                    r[1].as_f64().unwrap() as f32,
                    r[2].as_f64().unwrap() as f32,
                    r[3].as_f64().unwrap() as f32,
                );
                Mat3::from_quat(r)
                    * Mat3::from_diagonal(Vec3::new(
                        s[0].as_f64().unwrap() as f32,
                        s[1].as_f64().unwrap() as f32,
                        s[2].as_f64().unwrap() as f32,
                    ))
            }
            _ => Mat3::IDENTITY,
        };
        let back = (m.inverse().transpose() * local).normalize();
        assert!(
            (local.length() - 1.0).abs() < 1e-5 && (back - world).length() < 1e-4,
            "node {node} vertex {vertex}: {back} vs {world}"
        );
        checked += 1;
    }
    assert!(checked > 100, "{checked} rows");
    // The colour: COLOR_0 where there was none, the next free one beside the floor's own.
    let floor = &doc["meshes"][meshes[0] as usize]["primitives"][0]["attributes"];
    assert!(floor.get("COLOR_0").is_some() && floor.get("COLOR_1").is_some(), "{floor}");
    assert_eq!(
        floats(&doc, &bin, floor["COLOR_1"].as_u64().unwrap())[0],
        floats(&doc, &bin, floor["_AMBIENT_VC"].as_u64().unwrap())[0]
    );
    let cube = &doc["meshes"][meshes[1] as usize]["primitives"][0]["attributes"];
    assert!(cube.get("COLOR_0").is_some() && cube.get("COLOR_1").is_none(), "{cube}");
    // The geometry is the input's: the output loads to the same positions.
    let a = ambient_scene::load(&input).unwrap();
    let b = ambient_scene::load(&out).unwrap();
    assert_eq!(a.positions, b.positions);

    // The Khronos validator: no errors and no warnings (the input has none).
    if common::gltf_validator(&input).is_none() {
        eprintln!("\n!!!!!!!! SKIPPING the glTF-Validator: run .ci/setup to install it !!!!!!!!\n");
        return;
    }
    let gltf_out = dir.path().join("out2/baked.gltf");
    let o = ambient(
        &cache,
        &["bake", input.to_str().unwrap(), "--rays", "32", "--refine", "off", "--gltf-out", gltf_out.to_str().unwrap()],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for file in [&input, &out, &gltf_out] {
        let report = common::gltf_validator(file).unwrap();
        eprintln!("{}: {report}", file.display());
        assert_eq!(
            (report["errors"].as_u64(), report["warnings"].as_u64()),
            (Some(0), Some(0)),
            "{}: {report}",
            file.display()
        );
    }
}

/// Round trip: a file written by `--gltf-out` is a first-class input. The loader reads the four
/// attributes back (bent normals to world space again), `render` uses them instead of baking —
/// the same image as the bake that wrote them — and `--rebake` bakes afresh.
#[test]
fn a_baked_file_renders_from_its_own_bake() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let input = write_asset(dir.path());
    let out = dir.path().join("baked.glb");
    let o = ambient(
        &cache,
        &["bake", input.to_str().unwrap(), "--rays", "32", "--refine", "off", "--gltf-out", out.to_str().unwrap()],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let fresh = ambient_bake::bake(
        &ambient_scene::load(&input).unwrap(),
        &ambient_bake::BakeSettings { rays: 32, ..Default::default() }.validate().unwrap(),
        &|_, _| true,
    )
    .unwrap();
    let stored = ambient_scene::load(&out).unwrap().stored_bake.expect("the stored bake is read back");
    assert_eq!(stored.settings.map(|s| s.rays), Some(32));
    assert_eq!(stored.vertices.len(), fresh.vertices.len());
    for (s, f) in stored.vertices.iter().zip(&fresh.vertices) {
        assert_eq!((s.v_u, s.v_c, s.cos_alpha), (f.v_u, f.v_c, f.cos_alpha));
        assert!((Vec3::from(s.bent) - Vec3::from(f.bent)).length() < 1e-5, "{s:?} vs {f:?}");
    }
    if !common::gpu_available() {
        return;
    }
    let render = |scene: &Path, extra: &[&str], name: &str| {
        let png = dir.path().join(name);
        let mut args = vec![
            "render",
            scene.to_str().unwrap(),
            "--model",
            "v-c",
            "--size",
            "96x64",
            "--rays",
            "32",
            "--refine",
            "off",
            "--out",
            png.to_str().unwrap(),
        ];
        args.extend(extra);
        let o = Command::new(env!("CARGO_BIN_EXE_ambient"))
            .args(&args)
            .env("AMBIENT_CACHE_DIR", &cache)
            .env("RUST_LOG", "info")
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        (image::open(&png).unwrap().to_rgb8(), String::from_utf8_lossy(&o.stderr).into_owned())
    };
    let (baked_here, _) = render(&input, &[], "input.png");
    let (from_file, log) = render(&out, &[], "stored.png");
    assert!(log.contains("using the bake stored in the file"), "{log}");
    assert!(baked_here == from_file, "the stored bake renders differently from the bake that wrote it");
    let (_, log) = render(&out, &["--rebake"], "rebaked.png");
    assert!(!log.contains("using the bake stored"), "{log}");
}

/// Every accessor a document holds is referenced: by a primitive's attributes, its indices or its
/// targets, a skin, an animation sampler, or a sparse accessor's index or value view (none here).
fn unreferenced_accessors(doc: &Value) -> Vec<usize> {
    let mut used = std::collections::BTreeSet::new();
    for mesh in doc["meshes"].as_array().into_iter().flatten() {
        for prim in mesh["primitives"].as_array().into_iter().flatten() {
            used.extend(prim["attributes"].as_object().into_iter().flatten().filter_map(|(_, v)| v.as_u64()));
            used.extend(prim["indices"].as_u64());
            for t in prim["targets"].as_array().into_iter().flatten() {
                used.extend(t.as_object().into_iter().flatten().filter_map(|(_, v)| v.as_u64()));
            }
        }
    }
    for anim in doc["animations"].as_array().into_iter().flatten() {
        for s in anim["samplers"].as_array().into_iter().flatten() {
            used.extend(s["input"].as_u64().into_iter().chain(s["output"].as_u64()));
        }
    }
    let n = doc["accessors"].as_array().map_or(0, Vec::len);
    (0..n).filter(|k| !used.contains(&(*k as u64))).collect()
}

/// A file this program wrote renders as its source did, the albedo included (the bake's grey
/// `COLOR_0` is for engines, not the surface's colour), and re-baking it replaces its bake: the
/// same attributes, the grey in the same `COLOR_n`, no accessor left unused.
#[test]
fn a_baked_file_renders_as_its_source_and_a_rebake_replaces_its_bake() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let input = write_asset(dir.path());
    let (out, again) = (dir.path().join("baked.glb"), dir.path().join("rebaked.glb"));
    let bake = |from: &Path, to: &Path| {
        let o = ambient(
            &cache,
            &["bake", from.to_str().unwrap(), "--rays", "32", "--refine", "off", "--gltf-out", to.to_str().unwrap()],
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    bake(&input, &out);
    bake(&out, &again);
    let (first, first_bin) = read_glb(&out);
    let (second, second_bin) = read_glb(&again);
    // Nor are the earlier bake's bytes kept: the same views, the same buffer.
    assert_eq!(first["bufferViews"].as_array().map(Vec::len), second["bufferViews"].as_array().map(Vec::len));
    assert_eq!(first_bin.len(), second_bin.len());
    for doc in [&first, &second] {
        assert_eq!(unreferenced_accessors(doc), Vec::<usize>::new(), "unused accessors");
        // The cube had no colour: the grey is its COLOR_0, marked; the floor keeps its own COLOR_0.
        let cube = &doc["meshes"][1]["primitives"][0];
        assert!(cube["attributes"].get("COLOR_1").is_none(), "{cube}");
        assert_eq!(cube["extras"]["ambient_bake_color"], "COLOR_0", "{cube}");
        let floor = &doc["meshes"][0]["primitives"][0];
        assert!(floor["attributes"].get("COLOR_2").is_none(), "{floor}");
        assert_eq!(floor["extras"]["ambient_bake_color"], "COLOR_1", "{floor}");
    }
    assert_eq!(first["accessors"].as_array().map(Vec::len), second["accessors"].as_array().map(Vec::len));
    assert_eq!(first["meshes"], second["meshes"], "a re-bake changes which attributes a primitive has");
    // The albedo: the loader leaves the grey out.
    let source = ambient_scene::load(&input).unwrap();
    let baked = ambient_scene::load(&out).unwrap();
    assert_eq!(source.colors, baked.colors, "the bake's grey became the surface's colour");
    if !common::gpu_available() {
        return;
    }
    let render = |scene: &Path, name: &str| {
        let png = dir.path().join(name);
        let args = ["render", scene.to_str().unwrap(), "--model", "lambert", "--size", "96x64", "--rays", "32"];
        let o = ambient(&cache, &[&args[..], &["--refine", "off", "--out", png.to_str().unwrap()]].concat());
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        image::open(&png).unwrap().to_rgb8()
    };
    assert!(render(&input, "source.png") == render(&out, "baked.png"), "the baked file renders otherwise");
}

/// A baked file whose stored bake breaks its format — a `_AMBIENT_VU` marked normalized, a bent
/// normal of length 0 or 10³⁰ — loads with a warning naming the attribute and is baked afresh,
/// and `bake --rebake --gltf-out` replaces the damaged bake (the load had stopped on it, so the
/// file could not be re-baked at all).
#[test]
fn a_damaged_stored_bake_is_named_and_baked_afresh() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let input = write_asset(dir.path());
    let baked = dir.path().join("baked.glb");
    let o = ambient(
        &cache,
        &["bake", input.to_str().unwrap(), "--rays", "16", "--refine", "off", "--gltf-out", baked.to_str().unwrap()],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (doc, bin) = read_glb(&baked);
    let attributes = doc["meshes"][0]["primitives"][0]["attributes"].clone();
    let accessor = |name: &str| attributes[name].as_u64().unwrap();
    let start = |a: u64| {
        let a = &doc["accessors"][a as usize];
        let v = &doc["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
        (v["byteOffset"].as_u64().unwrap_or(0) + a["byteOffset"].as_u64().unwrap_or(0)) as usize
    };
    let without = |doc: &Value, names: &[&str]| {
        let mut d = doc.clone();
        let attributes = d["meshes"][0]["primitives"][0]["attributes"].as_object_mut().unwrap();
        names.iter().for_each(|n| assert!(attributes.remove(*n).is_some(), "{n} written"));
        d
    };
    let damaged: Vec<(&str, Value, Vec<u8>)> = vec![
        (
            "normalized",
            {
                let mut d = doc.clone();
                d["accessors"][accessor("_AMBIENT_VU") as usize]["normalized"] = json!(true);
                d
            },
            bin.clone(),
        ),
        ("zero", doc.clone(), {
            let mut b = bin.clone();
            let s = start(accessor("_AMBIENT_BENT"));
            b[s..s + 12].fill(0);
            b
        }),
        ("huge", doc.clone(), {
            let mut b = bin.clone();
            let s = start(accessor("_AMBIENT_BENT"));
            b[s..s + 4].copy_from_slice(&1e30f32.to_le_bytes());
            b
        }),
        // What versions before band 4 wrote: the transfer's bands 0–3 alone.
        ("bands-0-3", without(&doc, &["_AMBIENT_SH4", "_AMBIENT_SH5", "_AMBIENT_SH6"]), bin.clone()),
    ];
    for (name, doc, bin) in damaged {
        let path = dir.path().join(format!("{name}.glb"));
        std::fs::write(&path, ambient_scene::gltf_write::glb_container(serde_json::to_vec(&doc).unwrap(), bin))
            .unwrap();
        let scene = ambient_scene::load(&path).unwrap();
        assert!(scene.stored_bake.is_none(), "{name}: the damaged bake is not used");
        let says = [("normalized", "_AMBIENT_VU"), ("bands-0-3", "_AMBIENT_SH6")].iter().find(|p| p.0 == name);
        let says = says.map_or("_AMBIENT_BENT", |p| p.1);
        assert!(
            scene.warnings.iter().any(|w| w.contains(says) && w.contains("baked afresh")),
            "{name}: {:?}",
            scene.warnings
        );
        let again = dir.path().join(format!("{name}-again.glb"));
        let (from, to) = (path.to_str().unwrap(), again.to_str().unwrap());
        let o = ambient(&cache, &["bake", from, "--rebake", "--rays", "16", "--refine", "off", "--gltf-out", to]);
        assert!(o.status.success(), "{name}: {}", String::from_utf8_lossy(&o.stderr));
        assert!(ambient_scene::load(&again).unwrap().stored_bake.is_some(), "{name}: the rebake replaced it");
    }
}

/// A coarse floor whose every attribute is a linear function of its position — `TEXCOORD_0` as
/// normalized shorts, `COLOR_0` as normalized bytes, a constant `TANGENT`, a morph target lifting
/// it by `0.05·x` — under a cube placed twice, once mirrored: refinement adds vertices where the
/// cubes stand, so each of them must come out holding what the linear functions give there.
fn write_coarse_asset(dir: &Path) -> std::path::PathBuf {
    let mut b = GltfBuilder::default();
    let floor = shapes::plane(Vec3::ZERO, 6.0, 2);
    b.add_mesh(&floor, "floor", None);
    let n = floor.positions.len();
    let uv: Vec<u8> = floor
        .positions
        .iter()
        .flat_map(|p| [(p.x / 6.0 + 0.5), (p.z / 6.0 + 0.5)].map(|t| (t * 65535.0).round() as u16))
        .flat_map(u16::to_le_bytes)
        .collect();
    let uv_view = b.view(&uv, None);
    let uv = b.accessor(Some(uv_view), component::U16, n, "VEC2", json!({"normalized": true}));
    let rgba: Vec<u8> = floor
        .positions
        .iter()
        .flat_map(|p| [(p.x / 6.0 + 0.5), (p.z / 6.0 + 0.5), 0.25, 1.0].map(|t| (t * 255.0).round() as u8))
        .collect();
    let rgba_view = b.view(&rgba, None);
    let rgba = b.accessor(Some(rgba_view), component::U8, n, "VEC4", json!({"normalized": true}));
    let tangents: Vec<u8> = (0..n).flat_map(|_| [1.0f32, 0.0, 0.0, -1.0]).flat_map(f32::to_le_bytes).collect();
    let t_view = b.view(&tangents, None);
    let tangent = b.accessor(Some(t_view), component::F32, n, "VEC4", json!({}));
    let lift: Vec<[f32; 3]> = floor.positions.iter().map(|p| [0.0, 0.05 * p.x, 0.0]).collect();
    let lifted = b.vec3(&lift);
    let prim = &mut b.json["meshes"][0]["primitives"][0];
    prim["attributes"]["TEXCOORD_0"] = json!(uv);
    prim["attributes"]["COLOR_0"] = json!(rgba);
    prim["attributes"]["TANGENT"] = json!(tangent);
    prim["targets"] = json!([{"POSITION": lifted}]);
    b.json["meshes"][0]["weights"] = json!([0.0]);
    let cube = shapes::cuboid(Vec3::new(0.0, 0.5, 0.0), Vec3::splat(0.5));
    let c1 = b.add_mesh(&cube, "cube", None);
    let cube_mesh = b.json["nodes"][c1]["mesh"].clone();
    let mirrored = b.node(json!({"mesh": cube_mesh, "name": "mirrored cube", "translation": [1.8, 0.0, 0.3],
        "scale": [-1.0, 1.0, 1.0]}));
    b.root(mirrored);
    let path = dir.join("coarse.glb");
    std::fs::write(&path, b.to_glb()).unwrap();
    path
}

/// `bake --gltf-out` writes the refined mesh by default: the vertices refinement added, each
/// attribute interpolated (checked against the linear functions the asset was made of), the
/// triangles re-cut without a crack and wound as in the source (a mirrored node included), no accessor
/// left unused, validator-clean; and the file renders as the refined bake did, where
/// `--gltf-geometry original` loses what the refinement bought.
#[test]
fn a_refined_bake_goes_out_with_its_refined_mesh() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let input = write_coarse_asset(dir.path());
    let (refined, original, csv) =
        (dir.path().join("refined.glb"), dir.path().join("original.glb"), dir.path().join("refined.csv"));
    let bake = |out: &Path, extra: &[&str]| {
        let args = ["bake", input.to_str().unwrap(), "--rays", "64", "--gltf-out", out.to_str().unwrap()];
        let o = ambient(&cache, &[&args[..], extra].concat());
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let log = bake(&refined, &["--csv", csv.to_str().unwrap()]);
    assert!(log.contains("refined "), "{log}");
    bake(&original, &["--gltf-geometry", "original"]);
    let source = ambient_scene::load(&input).unwrap();
    let out = ambient_scene::load(&refined).unwrap();
    let text = std::fs::read_to_string(&csv).unwrap();
    let rows: Vec<Vec<f32>> =
        text.lines().skip(1).map(|l| l.split(',').map(|f| f.parse::<f32>().unwrap()).collect()).collect();
    assert!(out.vertex_count() > source.vertex_count() + 20, "{} → {}", source.vertex_count(), out.vertex_count());
    assert_eq!(out.vertex_count(), rows.len(), "every vertex of the bake is written");
    // The positions and the bake are the refined scene's (columns px..pz, v_c of the CSV).
    let stored = out.stored_bake.as_ref().expect("the file carries its bake");
    for (k, row) in rows.iter().enumerate() {
        let p = Vec3::new(row[4], row[5], row[6]);
        assert!((out.positions[k] - p).length() < 1e-5, "vertex {k}: {} vs {p}", out.positions[k]);
        assert_eq!(stored.vertices[k].v_c, row[11], "vertex {k}");
    }
    // The floor's attributes at its new vertices are the linear functions there (to the inputs'
    // quantization: 1/255 for the colour, 1/65535 for the coordinates).
    let floor = &out.instances[0];
    assert!(floor.vertex_count > 9, "the floor was refined");
    for k in 0..floor.vertex_count as usize {
        let (p, uv, c) = (out.positions[k], out.uvs[k], out.colors[k]);
        let (u, v) = (p.x / 6.0 + 0.5, p.z / 6.0 + 0.5);
        assert!((uv[0] - u).abs() < 1e-4 && (uv[1] - v).abs() < 1e-4, "vertex {k} at {p}: uv {uv:?}");
        assert!((c[0] - u).abs() < 2.0 / 255.0 && (c[1] - v).abs() < 2.0 / 255.0, "vertex {k}: colour {c:?}");
    }
    let (doc, bin) = read_glb(&refined);
    let prim = &doc["meshes"][0]["primitives"][0];
    let read = |a: &Value| floats(&doc, &bin, a.as_u64().unwrap());
    let tangent = read(&prim["attributes"]["TANGENT"]);
    assert!(tangent.chunks_exact(4).all(|t| t == [1.0, 0.0, 0.0, -1.0]), "tangents keep direction and handedness");
    let (lift, position) = (read(&prim["targets"][0]["POSITION"]), read(&prim["attributes"]["POSITION"]));
    for (d, p) in lift.chunks_exact(3).zip(position.chunks_exact(3)) {
        assert!((d[1] - 0.05 * p[0]).abs() < 1e-6 && d[0] == 0.0 && d[2] == 0.0, "morph target {d:?} at {p:?}");
    }
    assert_eq!(unreferenced_accessors(&doc), Vec::<usize>::new(), "unused accessors");
    // The cubes stay closed and outward: each edge, by its ends' positions, is crossed once each
    // way, and every face looks away from its cube's centre.
    for (inst, centre) in out.instances[1..].iter().zip([Vec3::new(0.0, 0.5, 0.0), Vec3::new(1.8, 0.5, 0.3)]) {
        let tris = &out.triangles[inst.first_triangle as usize..][..inst.triangle_count as usize];
        let key = |i: u32| out.positions[i as usize].to_array().map(f32::to_bits);
        let mut edges = std::collections::HashMap::new();
        for t in tris {
            let [a, b, c] = t.map(|i| out.positions[i as usize]);
            assert!((b - a).cross(c - a).dot((a + b + c) / 3.0 - centre) > 0.0, "a face turned inwards");
            for e in 0..3 {
                *edges.entry((key(t[e]), key(t[(e + 1) % 3]))).or_insert(0) += 1;
            }
        }
        assert!(edges.iter().all(|((a, b), n)| *n == 1 && edges.get(&(*b, *a)) == Some(&1)), "a crack opened");
    }
    if let Some(report) = common::gltf_validator(&refined) {
        assert_eq!((report["errors"].as_u64(), report["warnings"].as_u64()), (Some(0), Some(0)), "{report}");
    }
    // A skinned floor keeps its own nine vertices, and the log names it.
    let (mut skinned_doc, skinned_bin) = read_glb(&input);
    let attrs = &mut skinned_doc["meshes"][0]["primitives"][0]["attributes"];
    (attrs["JOINTS_0"], attrs["WEIGHTS_0"]) = (attrs["COLOR_0"].clone(), attrs["TANGENT"].clone());
    let skinned = dir.path().join("skinned.glb");
    let glb = ambient_scene::gltf_write::glb_container(serde_json::to_vec(&skinned_doc).unwrap(), skinned_bin);
    std::fs::write(&skinned, glb).unwrap();
    let skinned_out = dir.path().join("skinned-out.glb");
    let o = ambient(
        &cache,
        &["bake", skinned.to_str().unwrap(), "--rays", "64", "--gltf-out", skinned_out.to_str().unwrap()],
    );
    let log = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success() && log.contains("mesh 0 primitive 0: skinned"), "{log}");
    let back = ambient_scene::load(&skinned_out).unwrap();
    assert_eq!((back.instances[0].vertex_count, back.instances[1].vertex_count), (9, out.instances[1].vertex_count));
    if !common::gpu_available() {
        return;
    }
    let render = |scene: &Path, extra: &[&str], name: &str| {
        let png = dir.path().join(name);
        let args = ["render", scene.to_str().unwrap(), "--model", "lambert", "--size", "128x96", "--rays", "64"];
        let o = ambient(&cache, &[&args[..], extra, &["--out", png.to_str().unwrap()]].concat());
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        image::open(&png).unwrap().to_rgb8()
    };
    let view = ["--eye", "4,3,5", "--target", "0.5,0,0"];
    let bake_image = render(&input, &view, "bake.png");
    let differ = |a: &image::RgbImage, b: &image::RgbImage| {
        a.pixels().zip(b.pixels()).filter(|(p, q)| (0..3).any(|c| p[c].abs_diff(q[c]) > 2)).count()
    };
    let from_refined = differ(&bake_image, &render(&refined, &view, "refined.png"));
    let from_original = differ(&bake_image, &render(&original, &view, "original.png"));
    eprintln!("pixels off by more than 2 levels: refined file {from_refined}, original-geometry file {from_original}");
    assert!(from_refined <= 20, "the refined file renders otherwise than its bake: {from_refined} pixels");
    assert!(from_original > 10 * from_refined.max(20), "the original geometry should lose the refinement");
}
