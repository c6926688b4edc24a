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
        "VEC3" => 3,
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
    let o = ambient(
        &cache,
        &[
            "bake",
            input.to_str().unwrap(),
            "--rays",
            "32",
            // The file's own vertices carry the bake; refinement's extra vertices are not written.
            "--refine",
            "off",
            "--gltf-out",
            out.to_str().unwrap(),
            "--csv",
            csv.to_str().unwrap(),
        ],
    );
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
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../.ci/validate-gltf.mjs");
    let installed = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../.ci/node/node_modules/gltf-validator").is_dir();
    if !installed {
        assert!(std::env::var("CI").as_deref() != Ok("true"), "CI=true but .ci/setup did not install gltf-validator");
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
        let o = Command::new("node").arg(&script).arg(file).output().unwrap();
        let report: Value =
            serde_json::from_slice(&o.stdout).unwrap_or_else(|_| panic!("{}", String::from_utf8_lossy(&o.stderr)));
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
    let (first, _) = read_glb(&out);
    let (second, _) = read_glb(&again);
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
    ];
    for (name, doc, bin) in damaged {
        let path = dir.path().join(format!("{name}.glb"));
        std::fs::write(&path, ambient_scene::gltf_write::glb_container(serde_json::to_vec(&doc).unwrap(), bin))
            .unwrap();
        let scene = ambient_scene::load(&path).unwrap();
        assert!(scene.stored_bake.is_none(), "{name}: the damaged bake is not used");
        let says = if name == "normalized" { "_AMBIENT_VU" } else { "_AMBIENT_BENT" };
        assert!(
            scene.warnings.iter().any(|w| w.contains(says) && w.contains("baked afresh")),
            "{name}: {:?}",
            scene.warnings
        );
        let again = dir.path().join(format!("{name}-again.glb"));
        let o = ambient(
            &cache,
            &[
                "bake",
                path.to_str().unwrap(),
                "--rebake",
                "--rays",
                "16",
                "--refine",
                "off",
                "--gltf-out",
                again.to_str().unwrap(),
            ],
        );
        assert!(o.status.success(), "{name}: {}", String::from_utf8_lossy(&o.stderr));
        assert!(ambient_scene::load(&again).unwrap().stored_bake.is_some(), "{name}: the rebake replaced it");
    }
}
