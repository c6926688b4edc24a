//! Randomized robustness: mutated `.glb` / `.gltf` files load as `Ok` or `Err`, never a panic.
//!
//! Seeds are fixed, so a failure reproduces; the failing input is written to the temp folder.

#![allow(clippy::unwrap_used)] // Test helpers, like the tests, fail loudly on unexpected errors.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

use ambient_scene::gltf_write::{GltfBuilder, component};
use ambient_scene::load_slice;
use serde_json::{Value, json};

/// Valid documents that together use every accessor path of the loader.
fn seeds() -> Vec<GltfBuilder> {
    let quad = [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, -1.0], [0.0, 0.0, -1.0]];
    let mut out = Vec::new();
    // Indexed u16 with normals, a material, two instances, one under a parent with TRS.
    let mut b = GltfBuilder::default();
    let p = b.vec3(&quad);
    let n = b.vec3(&[[0.0, 1.0, 0.0]; 4]);
    let i = b.indices(&[0, 1, 2, 0, 2, 3], component::U16);
    let mat = b.material([0.8, 0.7, 0.6, 1.0]);
    let m = b.mesh(vec![json!({"attributes": {"POSITION": p, "NORMAL": n}, "indices": i, "material": mat})]);
    let c = b.node(
        json!({"mesh": m, "rotation": [0.0, std::f32::consts::FRAC_1_SQRT_2, 0.0, std::f32::consts::FRAC_1_SQRT_2]}),
    );
    let parent = b.node(json!({"translation": [1.0, 0.0, 0.0], "scale": [1.0, 2.0, 1.0], "children": [c]}));
    b.root(parent);
    let top = b.node(
        json!({"mesh": m, "matrix": [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]}),
    );
    b.root(top);
    out.push(b);
    // Strip, fan, non-indexed, points; quantized i16 positions with stride; u8 colours; sparse.
    let mut b = GltfBuilder::default();
    b.json["extensionsRequired"] = json!(["KHR_mesh_quantization"]);
    b.json["extensionsUsed"] = json!(["KHR_mesh_quantization"]);
    let p = b.vec3(&quad);
    let q16 = b.vec3_i16_normalized(&quad);
    let cv = b.view(&[255, 0, 0, 255, 0, 255, 0, 255, 0, 0, 255, 255, 9, 9, 9, 9], None);
    let col = b.accessor(Some(cv), component::U8, 4, "VEC4", json!({"normalized": true}));
    let si = b.view(&[1, 0, 3, 0], None);
    let sv = b.view(&[0u8; 24], None);
    let sparse = b.accessor(None, component::F32, 4, "VEC3", json!({"min": [0, 0, 0], "max": [1, 1, 1],
        "sparse": {"count": 2, "indices": {"bufferView": si, "componentType": component::U16}, "values": {"bufferView": sv}}}));
    let i8s = b.indices(&[0, 1, 2, 3], component::U8);
    let m = b.mesh(vec![
        json!({"attributes": {"POSITION": p, "COLOR_0": col}, "mode": 5}),
        json!({"attributes": {"POSITION": q16}, "indices": i8s, "mode": 6}),
        json!({"attributes": {"POSITION": p}}),
        json!({"attributes": {"POSITION": sparse}, "indices": i8s}),
        json!({"attributes": {"POSITION": p}, "mode": 0}),
    ]);
    let n = b.node(json!({"mesh": m}));
    b.root(n);
    out.push(b);
    // Materials: a PNG in a buffer view, a sampler, TEXCOORD_0 and _1 (normalized u16), COLOR_0,
    // KHR_texture_transform, MASK, and a specular-glossiness material.
    let mut b = GltfBuilder::default();
    let p = b.vec3(&quad);
    let uv: Vec<u8> = [0u16, 0, 65535, 0, 65535, 65535, 0, 65535].iter().flat_map(|v| v.to_le_bytes()).collect();
    let uv = b.view(&uv, None);
    let uv = b.accessor(Some(uv), component::U16, 4, "VEC2", json!({"normalized": true}));
    let uvf: Vec<u8> = [0.0f32, 0.0, 2.0, 0.0, 2.0, 2.0, 0.0, 2.0].iter().flat_map(|v| v.to_le_bytes()).collect();
    let uvf = b.view(&uvf, None);
    let uvf = b.accessor(Some(uvf), component::F32, 4, "VEC2", json!({}));
    let mut png = std::io::Cursor::new(Vec::new());
    image::RgbaImage::from_raw(2, 2, vec![255, 0, 0, 255, 0, 255, 0, 0, 0, 0, 255, 128, 255, 255, 255, 255])
        .unwrap()
        .write_to(&mut png, image::ImageFormat::Png)
        .unwrap();
    let img = b.view(png.get_ref(), None);
    let i = b.indices(&[0, 1, 2, 0, 2, 3], component::U32);
    b.json["images"] = json!([{"bufferView": img, "mimeType": "image/png"}]);
    b.json["samplers"] = json!([{"wrapS": 33648, "wrapT": 33071, "magFilter": 9728, "minFilter": 9986}]);
    b.json["textures"] = json!([{"source": 0, "sampler": 0}]);
    b.json["extensionsUsed"] = json!(["KHR_texture_transform", "KHR_materials_pbrSpecularGlossiness"]);
    b.json["materials"] = json!([
        {"pbrMetallicRoughness": {"baseColorTexture": {"index": 0, "texCoord": 1,
            "extensions": {"KHR_texture_transform": {"offset": [0.5, 0.0], "rotation": 0.3, "scale": [2.0, 1.0], "texCoord": 0}}}},
         "alphaMode": "MASK", "alphaCutoff": 0.4, "doubleSided": true},
        {"extensions": {"KHR_materials_pbrSpecularGlossiness": {"diffuseFactor": [0.5, 0.5, 0.5, 1.0], "diffuseTexture": {"index": 0}}},
         "alphaMode": "BLEND"},
    ]);
    let m = b.mesh(vec![
        json!({"attributes": {"POSITION": p, "TEXCOORD_0": uv, "TEXCOORD_1": uvf}, "indices": i, "material": 0}),
        json!({"attributes": {"POSITION": p, "TEXCOORD_0": uvf}, "indices": i, "material": 1}),
    ]);
    let n = b.node(json!({"mesh": m}));
    b.root(n);
    out.push(b);
    out
}

/// Replacement values that stress every kind of field.
fn wild(rng: &mut fastrand::Rng) -> Value {
    match rng.u32(0..16) {
        0 => json!(-1),
        1 => json!(0),
        2 => json!(1),
        3 => json!(u32::MAX),
        4 => json!(u64::MAX),
        5 => json!(1e300),
        6 => json!(-3.5),
        7 => json!("x"),
        8 => Value::Null,
        9 => json!([]),
        10 => json!({}),
        11 => json!(true),
        12 => json!(rng.u32(0..8)),
        13 => json!([rng.u32(0..8)]),
        14 => json!(1 << 30),
        _ => json!("data:application/octet-stream;base64,AAAA"),
    }
}

/// Walks to a random node of the document and replaces, deletes or duplicates it.
fn edit_json(v: &mut Value, rng: &mut fastrand::Rng) {
    let descend = rng.u32(0..4) != 0;
    match v {
        Value::Object(m) if !m.is_empty() && descend => {
            let k = m.keys().nth(rng.usize(..m.len())).cloned().unwrap_or_default();
            if rng.u32(0..6) == 0 {
                m.remove(&k);
            } else if let Some(child) = m.get_mut(&k) {
                edit_json(child, rng);
            }
        }
        Value::Array(a) if !a.is_empty() && descend => {
            let i = rng.usize(..a.len());
            if rng.u32(0..8) == 0 {
                let dup = a[i].clone();
                a.push(dup);
            } else {
                edit_json(&mut a[i], rng);
            }
        }
        _ => *v = wild(rng),
    }
}

fn mutate(seed: &GltfBuilder, rng: &mut fastrand::Rng) -> (Vec<u8>, &'static str) {
    let glb = rng.bool();
    match rng.u32(0..5) {
        // JSON edits (1 to 3), rebuilt into a valid container.
        0 | 1 => {
            let mut b = seed.clone();
            for _ in 0..rng.u32(1..4) {
                edit_json(&mut b.json, rng);
            }
            if glb { (b.to_glb(), "json edit (glb)") } else { (b.to_gltf_embedded(), "json edit (gltf)") }
        }
        // Bit flips.
        2 => {
            let mut bytes = if glb { seed.to_glb() } else { seed.to_gltf_embedded() };
            for _ in 0..rng.u32(1..9) {
                let i = rng.usize(..bytes.len());
                bytes[i] ^= 1 << rng.u32(0..8);
            }
            (bytes, "bit flips")
        }
        // Truncation.
        3 => {
            let bytes = if glb { seed.to_glb() } else { seed.to_gltf_embedded() };
            let cut = rng.usize(..bytes.len());
            (bytes[..cut].to_vec(), "truncation")
        }
        // Binary buffer damage under valid JSON: shortened, or random bytes (NaN floats, huge indices).
        _ => {
            let mut b = seed.clone();
            if rng.bool() {
                let keep = rng.usize(..b.bin.len());
                b.bin.truncate(keep);
            } else {
                for _ in 0..rng.u32(1..16) {
                    let i = rng.usize(..b.bin.len());
                    b.bin[i] = rng.u8(..);
                }
            }
            if glb { (b.to_glb(), "buffer damage (glb)") } else { (b.to_gltf_embedded(), "buffer damage (gltf)") }
        }
    }
}

/// The standard panic message, for panics of the test's own code.
fn hook_default() -> Box<dyn Fn(&std::panic::PanicHookInfo<'_>) + Sync + Send> {
    Box::new(|info| eprintln!("{info}"))
}

#[test]
fn mutated_files_never_panic() {
    const ITERATIONS: usize = 100_000;
    let seeds = seeds();
    for s in &seeds {
        load_slice(&s.to_glb(), Path::new("seed.glb"), None).expect("seeds are valid");
    }
    let mut rng = fastrand::Rng::with_seed(0x5eed);
    let (mut ok, mut err) = (0usize, 0usize);
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let mut failure = None;
    for it in 0..ITERATIONS {
        let seed = &seeds[it % seeds.len()];
        std::panic::set_hook(hook_default());
        let (bytes, kind) = mutate(seed, &mut rng);
        std::panic::set_hook(Box::new(|_| {}));
        match catch_unwind(AssertUnwindSafe(|| load_slice(&bytes, Path::new("fuzz.gltf"), None))) {
            Ok(Ok(_)) => ok += 1,
            Ok(Err(e)) => {
                assert!(e.to_string().starts_with("fuzz.gltf: "), "error does not name the file: {e}");
                err += 1;
            }
            Err(p) => {
                let msg =
                    p.downcast_ref::<String>().cloned().or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()));
                let path = std::env::temp_dir().join(format!("ambient-fuzz-panic-{it}.bin"));
                let _ = std::fs::write(&path, &bytes);
                failure =
                    Some(format!("iteration {it} ({kind}) panicked: {msg:?}; input written to {}", path.display()));
                break;
            }
        }
    }
    std::panic::set_hook(hook);
    if let Some(f) = failure {
        panic!("{f}");
    }
    eprintln!("{ITERATIONS} mutated files: {ok} loaded, {err} refused with an error, 0 panics");
    // Both outcomes must be common, or the mutations are not exercising the loader.
    assert!(ok > ITERATIONS / 20 && err > ITERATIONS / 5, "ok {ok}, err {err}");
}

/// Floats that stress f32 arithmetic and the BVH: huge, tiny, the edges of the finite range.
fn extreme(rng: &mut fastrand::Rng) -> f32 {
    let v = match rng.u32(0..12) {
        0 => 1e20,
        1 => 3e11,
        2 => 1e18,
        3 => 1e33,
        4 => f32::MAX,
        5 => f32::MIN_POSITIVE,
        6 => 1e-30,
        7 => 1.4e-45,
        8 => 1e38,
        9 => 0.0,
        10 => 65504.0,
        _ => rng.f32() * 10f32.powi(rng.i32(-40..39)),
    };
    if rng.bool() { -v } else { v }
}

/// Puts extreme numbers where geometry comes from: node transforms (TRS and matrices), accessor
/// bounds, and raw position floats in the binary buffer.
fn mutate_numbers(seed: &GltfBuilder, rng: &mut fastrand::Rng) -> Vec<u8> {
    let mut b = seed.clone();
    for _ in 0..rng.u32(1..4) {
        match rng.u32(0..6) {
            4 | 5 => {
                // A whole instance far away (a far part: warned about or refused, naming it), or
                // up to 50 copies of one in the same place (repeated triangles).
                let meshes: Vec<Value> = b.json["nodes"]
                    .as_array()
                    .map_or(Vec::new(), |n| n.iter().filter_map(|n| n.get("mesh").cloned()).collect());
                if let (Some(mesh), Some(roots)) =
                    (meshes.first().cloned(), b.json["scenes"][0]["nodes"].as_array().cloned())
                {
                    let far = rng.u32(0..2) == 0;
                    let copies = if far { 1 } else { rng.usize(2..50) };
                    let offset = if far { 10f32.powi(rng.i32(1..12)) } else { 0.0 };
                    let mut roots = roots;
                    for _ in 0..copies {
                        let n = b.json["nodes"].as_array().map_or(0, Vec::len);
                        if let Some(a) = b.json["nodes"].as_array_mut() {
                            a.push(json!({"mesh": mesh, "translation": [offset, 0.0, 0.0]}));
                        }
                        roots.push(json!(n));
                    }
                    b.json["scenes"][0]["nodes"] = json!(roots);
                }
            }
            0 => {
                let nodes = b.json["nodes"].as_array().map_or(0, Vec::len);
                if nodes > 0 {
                    let n = &mut b.json["nodes"][rng.usize(..nodes)];
                    match rng.u32(0..3) {
                        0 => n["scale"] = json!([extreme(rng), extreme(rng).abs().max(1e-30), 1.0]),
                        1 => n["translation"] = json!([extreme(rng), extreme(rng), extreme(rng)]),
                        _ => {
                            let mut m = [1.0f32, 0., 0., 0., 0., 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1.];
                            m[rng.usize(..16)] = extreme(rng);
                            if let Some(obj) = n.as_object_mut() {
                                obj.remove("translation");
                                obj.remove("rotation");
                                obj.remove("scale");
                            }
                            n["matrix"] = json!(m);
                        }
                    }
                }
            }
            1 => {
                let accessors = b.json["accessors"].as_array().map_or(0, Vec::len);
                if accessors > 0 {
                    let a = &mut b.json["accessors"][rng.usize(..accessors)];
                    a["min"] = json!([extreme(rng), extreme(rng), extreme(rng)]);
                    a["max"] = json!([extreme(rng), extreme(rng), extreme(rng)]);
                }
            }
            _ => {
                // Float slots of the buffer (positions and normals live at 4-byte alignment).
                let slots = b.bin.len() / 4;
                if slots > 0 {
                    let i = 4 * rng.usize(..slots);
                    b.bin[i..i + 4].copy_from_slice(&extreme(rng).to_le_bytes());
                }
            }
        }
    }
    if rng.bool() { b.to_glb() } else { b.to_gltf_embedded() }
}

/// Numeric extremes in positions and transforms, whole instances moved far away and instances
/// repeated in place: every file either loads and bakes — finite
/// results, within a per-case time bound — or is refused with an error naming it; nothing panics.
/// `AMBIENT_FUZZ_CASES` sets the count (CI runs the default slice; 10⁴ and more by hand).
#[test]
fn numeric_extremes_load_and_bake_in_bounded_time() {
    let cases: usize = std::env::var("AMBIENT_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(10_000);
    let seeds = seeds();
    let settings = ambient_bake::BakeSettings { rays: 16, ..Default::default() }.validate().unwrap();
    let mut rng = fastrand::Rng::with_seed(0xe77e);
    let (mut baked, mut refused, mut slowest) = (0usize, 0usize, std::time::Duration::ZERO);
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let mut failure = None;
    for it in 0..cases {
        let bytes = mutate_numbers(&seeds[it % seeds.len()], &mut rng);
        let start = std::time::Instant::now();
        let run = catch_unwind(AssertUnwindSafe(|| {
            let scene = load_slice(&bytes, Path::new("fuzz.gltf"), None)?;
            let bake = ambient_bake::bake(&scene, &settings, &|_, _| true).map_err(|e| e.to_string());
            Ok::<_, ambient_scene::SceneError>(bake)
        }));
        let took = start.elapsed();
        slowest = slowest.max(took);
        let problem = match run {
            Ok(Ok(Ok(bake))) => {
                baked += 1;
                let sane = |v: &&ambient_bake::BakedVertex| {
                    (0.0..=1.0).contains(&v.v_u) && (0.0..=1.0).contains(&v.v_c) && v.bent.iter().all(|c| c.is_finite())
                };
                let bad = bake.vertices.iter().find(|v| !sane(v));
                bad.map(|v| format!("non-finite or out-of-range bake {v:?}"))
            }
            Ok(Ok(Err(e))) => Some(format!("the bake of a loaded scene failed: {e}")),
            Ok(Err(e)) if e.to_string().starts_with("fuzz.gltf: ") => {
                refused += 1;
                None
            }
            Ok(Err(e)) => Some(format!("error does not name the file: {e}")),
            Err(p) => Some(format!(
                "panicked: {:?}",
                p.downcast_ref::<String>().cloned().or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
            )),
        };
        let problem = problem.or_else(|| (took.as_secs_f64() > 2.0).then(|| format!("took {took:?}")));
        if let Some(p) = problem {
            let path = std::env::temp_dir().join(format!("ambient-fuzz-numeric-{it}.bin"));
            let _ = std::fs::write(&path, &bytes);
            failure = Some(format!("case {it}: {p}; input written to {}", path.display()));
            break;
        }
    }
    std::panic::set_hook(hook);
    if let Some(f) = failure {
        panic!("{f}");
    }
    eprintln!("{cases} numeric-extreme files: {baked} baked, {refused} refused, 0 panics, slowest {slowest:?}");
    assert!(baked > cases / 10 && refused > cases / 20, "baked {baked}, refused {refused}");
}
