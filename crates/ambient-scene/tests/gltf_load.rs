//! glTF loading: every layout the loader claims to read, and clear errors for broken files.

#![allow(clippy::unwrap_used)] // Test helpers, like the tests, fail loudly on unexpected errors.

use std::path::Path;

use ambient_scene::gltf_write::{GltfBuilder, component};
use ambient_scene::{Scene, load, load_slice};
use glam::{Mat4, Quat, Vec3};
use serde_json::json;

const QUAD: [[f32; 3]; 4] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, -1.0], [0.0, 0.0, -1.0]];
const QUAD_TRIS: [u32; 6] = [0, 1, 2, 0, 2, 3];

fn quad_builder(index_type: u32) -> GltfBuilder {
    let mut b = GltfBuilder::default();
    let pos = b.vec3(&QUAD);
    let idx = b.indices(&QUAD_TRIS, index_type);
    let m = b.mesh(vec![json!({"attributes": {"POSITION": pos}, "indices": idx})]);
    let n = b.node(json!({"mesh": m}));
    b.root(n);
    b
}

fn load_bytes(bytes: &[u8]) -> Result<Scene, ambient_scene::SceneError> {
    load_slice(bytes, Path::new("test.gltf"), None)
}

fn close(a: Vec3, b: Vec3) -> bool {
    (a - b).length() < 1e-5
}

#[test]
fn glb_embedded_and_external_buffers_give_the_same_scene() {
    let b = quad_builder(component::U16);
    let glb = load_slice(&b.to_glb(), Path::new("q.glb"), None).unwrap();
    let embedded = load_bytes(&b.to_gltf_embedded()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("quad data.bin"), &b.bin).unwrap();
    std::fs::write(dir.path().join("q.gltf"), serde_json::to_vec(&b.document(Some("quad%20data.bin"))).unwrap())
        .unwrap();
    let external = load(&dir.path().join("q.gltf")).unwrap();
    for s in [&embedded, &external] {
        assert_eq!(s.positions, glb.positions);
        assert_eq!(s.triangles, glb.triangles);
    }
    assert_eq!(glb.triangles, vec![[0, 1, 2], [0, 2, 3]]);
    // Missing normals are generated: the quad is counter-clockwise seen from +Y.
    assert!(glb.normals.iter().all(|n| close(*n, Vec3::Y)));
    assert!(glb.warnings.is_empty(), "{:?}", glb.warnings);
}

#[test]
fn every_index_type_and_non_indexed_primitives() {
    let reference = load_bytes(&quad_builder(component::U32).to_gltf_embedded()).unwrap();
    for t in [component::U8, component::U16] {
        assert_eq!(load_bytes(&quad_builder(t).to_gltf_embedded()).unwrap().triangles, reference.triangles);
    }
    let mut b = GltfBuilder::default();
    let soup: Vec<[f32; 3]> = QUAD_TRIS.iter().map(|&i| QUAD[i as usize]).collect();
    let pos = b.vec3(&soup);
    let m = b.mesh(vec![json!({"attributes": {"POSITION": pos}})]);
    let n = b.node(json!({"mesh": m}));
    b.root(n);
    let s = load_bytes(&b.to_gltf_embedded()).unwrap();
    assert_eq!(s.triangles, vec![[0, 1, 2], [3, 4, 5]]);
    assert!(s.normals.iter().all(|n| close(*n, Vec3::Y)), "non-indexed: flat normals");
}

#[test]
fn strips_and_fans_follow_the_spec_order_and_points_and_lines_are_skipped() {
    // A strip 0-1-2-3 over the quad's corners in zig-zag order, a fan over the corners in order.
    let mut b = GltfBuilder::default();
    let zig = [QUAD[0], QUAD[1], QUAD[3], QUAD[2]];
    let pz = b.vec3(&zig);
    let pf = b.vec3(&QUAD);
    let m = b.mesh(vec![
        json!({"attributes": {"POSITION": pz}, "mode": 5}),
        json!({"attributes": {"POSITION": pf}, "mode": 6}),
        json!({"attributes": {"POSITION": pf}, "mode": 0}),
        json!({"attributes": {"POSITION": pf}, "mode": 1}),
    ]);
    let n = b.node(json!({"mesh": m}));
    b.root(n);
    let s = load_bytes(&b.to_gltf_embedded()).unwrap();
    assert_eq!(s.instances.len(), 2);
    // Strip: {v_i, v_{i+1+i%2}, v_{i+2−i%2}}; fan: {v_{i+1}, v_{i+2}, v_0}.
    assert_eq!(s.triangles[..2], [[0, 1, 2], [1, 3, 2]]);
    assert_eq!(s.triangles[2..], [[5, 6, 4], [6, 7, 4]]);
    for t in &s.triangles {
        let [a, b, c] = t.map(|i| s.positions[i as usize]);
        assert!((b - a).cross(c - a).y > 0.0, "strip/fan winding flipped: {t:?}");
    }
    assert_eq!(s.warnings.len(), 2, "{:?}", s.warnings);
    assert!(s.warnings.iter().all(|w| w.contains("skipped")));
}

#[test]
fn node_hierarchy_trs_matrix_instancing_and_mirroring() {
    let mut b = quad_builder(component::U16);
    // quad_builder's node 0 is a root with the mesh. Add a parent with translation (1, 2, 3) whose child
    // rotates 90° about +Y and scales by 2, and a node with a matrix that mirrors x.
    let q = Quat::from_rotation_y(std::f32::consts::FRAC_PI_2);
    let child = b.node(json!({"mesh": 0, "rotation": q.to_array(), "scale": [2.0, 2.0, 2.0]}));
    let parent = b.node(json!({"translation": [1.0, 2.0, 3.0], "children": [child]}));
    b.root(parent);
    let mirror = Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0));
    let m = b.node(json!({"mesh": 0, "matrix": mirror.to_cols_array()}));
    b.root(m);
    let s = load_bytes(&b.to_gltf_embedded()).unwrap();
    assert_eq!(s.instances.len(), 3, "one mesh, three instances");
    assert_eq!((s.instances[1].node, s.instances[2].node), (child, m));
    // Rotation by 90° about +Y maps (x, y, z) to (z, y, −x); then ×2, then + (1, 2, 3).
    let inst = &s.instances[1];
    for (k, p) in QUAD.iter().enumerate() {
        let expected = Vec3::new(1.0 + 2.0 * p[2], 2.0 + 2.0 * p[1], 3.0 - 2.0 * p[0]);
        assert!(close(s.positions[inst.first_vertex as usize + k], expected), "vertex {k}");
    }
    // Mirrored: positions have x negated, the winding is swapped so the quad still faces +Y.
    let inst = &s.instances[2];
    for (k, q) in QUAD.iter().enumerate() {
        let p = s.positions[inst.first_vertex as usize + k];
        assert!(close(p, Vec3::new(-q[0], q[1], q[2])));
        assert!(close(s.normals[inst.first_vertex as usize + k], Vec3::Y));
    }
    for t in &s.triangles[inst.first_triangle as usize..] {
        let [a, b, c] = t.map(|i| s.positions[i as usize]);
        assert!((b - a).cross(c - a).y > 0.0, "mirrored instance lost its winding");
    }
}

#[test]
fn given_normals_are_transformed_by_the_inverse_transpose() {
    // A plane tilted 45° (normal (−1, 1, 0)/√2) under a non-uniform scale of x by 2: the transformed
    // plane's normal is (−1/2, 1, 0) normalized (inverse transpose), not (−2, 1, 0).
    let mut b = GltfBuilder::default();
    let p = b.vec3(&[[0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [1.0, 1.0, -1.0]]);
    let n = b.vec3(&[[-0.70710677, 0.70710677, 0.0]; 3]);
    let m = b.mesh(vec![json!({"attributes": {"POSITION": p, "NORMAL": n}})]);
    let node = b.node(json!({"mesh": m, "scale": [2.0, 1.0, 1.0]}));
    b.root(node);
    let s = load_bytes(&b.to_gltf_embedded()).unwrap();
    let expected = Vec3::new(-0.5, 1.0, 0.0).normalize();
    assert!(s.normals.iter().all(|n| close(*n, expected)), "{:?}", s.normals);
    // The geometric normal of the scaled triangle agrees.
    let [a, bb, c] = s.triangles[0].map(|i| s.positions[i as usize]);
    assert!(close((bb - a).cross(c - a).normalize(), expected));
}

#[test]
fn sparse_accessors_substitute_values() {
    let mut b = GltfBuilder::default();
    // Base positions are the quad with vertex 2 wrong; sparse moves vertex 2 to its place.
    let mut wrong = QUAD;
    wrong[2] = [9.0, 9.0, 9.0];
    let base = b.vec3(&wrong);
    let idx_view = b.view(&[2u8], None);
    let val_bytes: Vec<u8> = QUAD[2].iter().flat_map(|x| x.to_le_bytes()).collect();
    let val_view = b.view(&val_bytes, None);
    let base_view = b.json["accessors"][base]["bufferView"].clone();
    let sparse = json!({"count": 1, "indices": {"bufferView": idx_view, "componentType": component::U8},
                        "values": {"bufferView": val_view}});
    let pos = b.accessor(
        base_view.as_u64().map(|v| v as usize),
        component::F32,
        4,
        "VEC3",
        json!({"min": [0.0, 0.0, -1.0], "max": [1.0, 0.0, 0.0], "sparse": sparse.clone()}),
    );
    // A sparse accessor without a buffer view: zeros plus substitutions (a displacement of vertex 2 only).
    let only = b.accessor(
        None,
        component::F32,
        4,
        "VEC3",
        json!({"min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 1.0], "sparse": sparse}),
    );
    let idx = b.indices(&QUAD_TRIS, component::U8);
    let m = b.mesh(vec![
        json!({"attributes": {"POSITION": pos}, "indices": idx}),
        json!({"attributes": {"POSITION": only}, "indices": idx}),
    ]);
    let n = b.node(json!({"mesh": m}));
    b.root(n);
    let s = load_bytes(&b.to_gltf_embedded()).unwrap();
    let p: Vec<[f32; 3]> = s.positions[..4].iter().map(|p| p.to_array()).collect();
    assert_eq!(p, QUAD);
    let q: Vec<[f32; 3]> = s.positions[4..].iter().map(|p| p.to_array()).collect();
    assert_eq!(q, [[0.0; 3], [0.0; 3], QUAD[2], [0.0; 3]]);
    // The second primitive has degenerate triangles (three vertices at the origin): skipped with a warning.
    assert!(s.warnings.iter().any(|w| w.contains("degenerate")));
}

#[test]
fn mesh_quantization_normalized_and_integer_attributes() {
    let mut b = GltfBuilder::default();
    b.json["extensionsUsed"] = json!(["KHR_mesh_quantization"]);
    b.json["extensionsRequired"] = json!(["KHR_mesh_quantization"]);
    // i16 normalized positions (stride 8: VEC3 padded to 4-byte alignment), scaled back by the node.
    let p16 = b.vec3_i16_normalized(&QUAD);
    // i8 normalized normals (stride 4), all +Y.
    let n8 = b.view(&[0, 127, 0, 0, 0, 127, 0, 0, 0, 127, 0, 0, 0, 127, 0, 0], Some(4));
    let n8 = b.accessor(Some(n8), component::I8, 4, "VEC3", json!({"normalized": true}));
    // u8 integer (not normalized) positions: the quad scaled by 10.
    let u8s: Vec<u8> = QUAD.iter().flat_map(|p| [p[0] as u8 * 10, p[1] as u8, 0u8, 0u8]).collect();
    let vu8 = b.view(&u8s, Some(4));
    let pu8 = b.accessor(Some(vu8), component::U8, 4, "VEC3", json!({"min": [0, 0, 0], "max": [10, 0, 0]}));
    // u8 normalized colours.
    let cols = b.view(&[255, 0, 0, 255, 0, 255, 0, 255, 0, 0, 255, 255, 255, 255, 255, 0], None);
    let cols = b.accessor(Some(cols), component::U8, 4, "VEC4", json!({"normalized": true}));
    let idx = b.indices(&QUAD_TRIS, component::U16);
    let mat = b.material([0.5, 0.25, 1.0, 1.0]);
    let m = b.mesh(vec![
        json!({"attributes": {"POSITION": p16, "NORMAL": n8, "COLOR_0": cols}, "indices": idx, "material": mat}),
        json!({"attributes": {"POSITION": pu8}, "indices": idx}),
    ]);
    let n = b.node(json!({"mesh": m}));
    b.root(n);
    let s = load_bytes(&b.to_gltf_embedded()).unwrap();
    for (k, q) in QUAD.iter().enumerate() {
        assert!(close(s.positions[k], Vec3::from(*q)), "i16 position {k}: {}", s.positions[k]);
        assert!(close(s.normals[k], Vec3::Y));
        assert!(close(s.positions[4 + k], Vec3::new(q[0] * 10.0, 0.0, 0.0)));
    }
    assert_eq!(s.colors[0], [1.0, 0.0, 0.0, 1.0]);
    assert_eq!(s.colors[3], [1.0, 1.0, 1.0, 0.0]);
    assert_eq!(s.instances[0].base_color, [0.5, 0.25, 1.0, 1.0]);
    assert_eq!(s.colors[4], [1.0; 4], "no COLOR_0: white");
}

#[test]
fn required_extensions_warn_or_refuse() {
    let mut b = quad_builder(component::U16);
    b.json["extensionsRequired"] = json!(["KHR_materials_unlit"]);
    let s = load_bytes(&b.to_gltf_embedded()).unwrap();
    assert!(s.warnings.iter().any(|w| w.contains("KHR_materials_unlit")));
    b.json["extensionsRequired"] = json!(["KHR_draco_mesh_compression"]);
    let e = load_bytes(&b.to_gltf_embedded()).unwrap_err().to_string();
    assert!(e.contains("test.gltf") && e.contains("KHR_draco_mesh_compression"), "{e}");
}

/// Each broken file gives an error naming the file and the problem.
#[test]
fn broken_files_give_clear_errors() {
    let good = quad_builder(component::U16);
    let mut cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("malformed JSON", b"{\"asset\": {\"version\": \"2.0\"".to_vec(), "malformed glTF JSON"),
        ("not glTF at all", b"hello".to_vec(), "malformed glTF JSON"),
        ("truncated GLB", good.to_glb()[..40].to_vec(), "GLB"),
    ];
    let mut edit = |name: &'static str, f: &dyn Fn(&mut serde_json::Value), expect: &'static str| {
        let mut doc = serde_json::from_slice::<serde_json::Value>(&good.to_gltf_embedded()).unwrap();
        f(&mut doc);
        cases.push((name, serde_json::to_vec(&doc).unwrap(), expect));
    };
    edit("short buffer", &|d| d["buffers"][0]["byteLength"] = json!(1000), "short");
    edit("view past buffer", &|d| d["bufferViews"][0]["byteLength"] = json!(4000), "buffer view");
    edit("accessor past its view", &|d| d["accessors"][1]["count"] = json!(60), "needs");
    edit(
        "accessor missing",
        &|d| d["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = json!(17),
        "accessor 17 does not exist",
    );
    edit("mesh missing", &|d| d["nodes"][0]["mesh"] = json!(5), "mesh 5 does not exist");
    edit("external buffer, no folder", &|d| d["buffers"][0]["uri"] = json!("missing.bin"), "missing.bin");
    edit("bad base64", &|d| d["buffers"][0]["uri"] = json!("data:application/octet-stream;base64,@@@"), "base64");
    edit("cycle", &|d| d["nodes"][0]["children"] = json!([0]), "cycle");
    edit(
        "two parents",
        &|d| {
            d["nodes"] = json!([{"mesh": 0, "children": [1, 1]}, {"mesh": 0}]);
        },
        "two parents",
    );
    edit("empty scene", &|d| d["scenes"][0]["nodes"] = json!([]), "no triangles");
    edit("bad default scene", &|d| d["scene"] = json!(3), "default scene 3");
    edit("lines only", &|d| d["meshes"][0]["primitives"][0]["mode"] = json!(1), "no triangles");
    edit("no POSITION", &|d| d["meshes"][0]["primitives"][0]["attributes"] = json!({}), "POSITION");
    edit("bad stride", &|d| d["bufferViews"][0]["byteStride"] = json!(4), "byteStride");
    edit("float indices", &|d| d["accessors"][1]["componentType"] = json!(component::F32), "unsigned");
    let mut with_index = good.clone();
    let idx = with_index.indices(&[0, 1, 7], component::U16);
    with_index.json["meshes"][0]["primitives"][0]["indices"] = json!(idx);
    cases.push(("index past the vertices", with_index.to_gltf_embedded(), "index 7 is out of range"));
    let mut nan = GltfBuilder::default();
    let pos = nan.vec3(&[[0.0, 0.0, 0.0], [f32::NAN, 0.0, 0.0], [0.0, 0.0, 1.0]]);
    let m = nan.mesh(vec![json!({"attributes": {"POSITION": pos}})]);
    let n = nan.node(json!({"mesh": m}));
    nan.root(n);
    cases.push(("NaN position", nan.to_glb(), "POSITION 1 is not finite"));
    for (name, bytes, expect) in cases {
        let e = load_bytes(&bytes).map(|_| ()).expect_err(name).to_string();
        assert!(e.starts_with("test.gltf: "), "{name}: error does not name the file: {e}");
        assert!(e.contains(expect), "{name}: {e:?} does not say {expect:?}");
    }
    let missing = load(Path::new("no/such/scene.glb")).unwrap_err().to_string();
    assert!(missing.contains("no/such/scene.glb") && missing.contains("cannot read"), "{missing}");
    // An external buffer that is not there names the buffer file.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("q.gltf"), serde_json::to_vec(&good.document(Some("gone.bin"))).unwrap()).unwrap();
    let e = load(&dir.path().join("q.gltf")).unwrap_err().to_string();
    assert!(e.contains("q.gltf") && e.contains("gone.bin"), "{e}");
}

/// `asset.extras.ambient_view` gives the scene's own view; a malformed or degenerate one is a warning.
#[test]
fn a_files_own_view_is_read_and_a_bad_one_warned_about() {
    let mut b = quad_builder(component::U16);
    b.json["asset"]["extras"] = json!({"ambient_view": {"eye": [1.0, 2.0, 3.0], "target": [0.0, 0.5, 0.0]}});
    let s = load_bytes(&b.to_gltf_embedded()).unwrap();
    let v = s.view.expect("the view");
    assert_eq!((v.eye, v.target, v.up), (Vec3::new(1.0, 2.0, 3.0), Vec3::new(0.0, 0.5, 0.0), Vec3::Y));
    for bad in [
        json!({"eye": [1.0, 2.0], "target": [0.0, 0.0, 0.0]}),
        json!({"eye": [1.0, 1.0, 1.0], "target": [1.0, 1.0, 1.0]}),
    ] {
        b.json["asset"]["extras"] = json!({ "ambient_view": bad });
        let s = load_bytes(&b.to_gltf_embedded()).unwrap();
        assert!(s.view.is_none());
        assert!(s.warnings.iter().any(|w| w.contains("ambient_view")), "{:?}", s.warnings);
    }
}

/// A mesh placed again where another node placed it (the same world transform) is left out and
/// named; the same mesh elsewhere, or another mesh at the same place, is kept.
#[test]
fn a_mesh_placed_twice_at_one_place_is_loaded_once() {
    let mut b = quad_builder(component::U16);
    let again = b.node(json!({"mesh": 0}));
    b.root(again);
    let parent = b.node(json!({"translation": [0.0, 0.0, 0.0], "children": []}));
    let child = b.node(json!({"mesh": 0}));
    b.json["nodes"][parent]["children"] = json!([child]);
    b.root(parent);
    let moved = b.node(json!({"mesh": 0, "translation": [0.0, 1.0, 0.0]}));
    b.root(moved);
    let pos = b.vec3(&QUAD);
    let other = b.mesh(vec![json!({"attributes": {"POSITION": pos}})]);
    let other_node = b.node(json!({"mesh": other}));
    b.root(other_node);
    let s = load_bytes(&b.to_gltf_embedded()).unwrap();
    let nodes: Vec<usize> = s.instances.iter().map(|i| i.node).collect();
    assert_eq!(nodes, [0, moved, other_node], "the copies at node 0's place are left out");
    let said =
        format!("2 nodes place a mesh exactly where another node places it (node {again} repeats node 0's mesh 0)");
    assert!(s.warnings.iter().any(|w| w.contains(&said)), "{:?}", s.warnings);
}
