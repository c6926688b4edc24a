//! The refined mesh written back (`ambient bake --gltf-out … --gltf-geometry refined`, the
//! default): where refinement (`--refine auto`) or subdivision (`--max-edge`) added vertices, a
//! primitive is written with them, so the file carries what the bake's refinement bought.
//!
//! Every attribute the primitive has is read back from its own accessor (decoded as the loader
//! decodes it, quantized and sparse ones included) and extended by the vertices the scene added,
//! each the mean of the two vertices whose edge it split ([`PrimitiveInstance::midpoints`]):
//! positions and texture coordinates exactly where the original triangle had them, normals and
//! tangents renormalised (a tangent keeps its handedness `w`), colours and morph targets'
//! displacements averaged (a displacement is linear along the edge). The triangles are the
//! scene's, cut as refinement cut them — each split edge split in every triangle that has it, so
//! no crack opens — wound back where the node's transform mirrors. A skinned primitive (`JOINTS_n`,
//! `WEIGHTS_n`, or a node with a skin) keeps its own vertices, with a warning naming it: joint
//! indices do not average.
//!
//! The accessors the refined primitives no longer use, and the buffer views nothing reads any more
//! (theirs, and an earlier bake's), are removed and the buffer re-packed, unless the document uses an extension that could refer to them
//! in a way this module does not know (then they stay, unused: still a valid file).

use std::collections::{BTreeSet, HashMap, HashSet};

use glam::Mat3;
use serde_json::{Value, json};

use crate::gltf_doc::{push, push_floats, push_view};
use crate::gltf_load::DocumentAccessors;
use crate::scene::{PrimitiveInstance, Scene};
use crate::stored;

/// What [`write_geometry`] did: the instances written refined, and the accessors they left unused.
#[derive(Debug, Default)]
pub(crate) struct Refined {
    /// Indices into [`Scene::instances`].
    pub(crate) instances: HashSet<usize>,
    /// Accessors the refined primitives had and no longer have.
    replaced: BTreeSet<usize>,
}

/// Writes each instance's refined vertices and triangles into its primitive of `doc` (one mesh per
/// instance: `mesh_of_node`), their attributes interpolated. The bake's own attributes are not
/// touched (the caller writes them, for every vertex of an instance written here).
pub(crate) fn write_geometry(
    doc: &mut Value,
    bin: &mut Vec<u8>,
    scene: &Scene,
    mesh_of_node: &HashMap<usize, usize>,
    warnings: &mut Vec<String>,
) -> Refined {
    let mut done = Refined::default();
    if scene.instances.iter().all(|i| i.vertex_count == i.source_vertex_count) {
        return done;
    }
    let root: gltf::json::Root = match serde_json::from_value(doc.clone()) {
        Ok(r) => r,
        Err(e) => {
            warnings.push(format!("the refined mesh was not written (the document did not parse again: {e})"));
            return done;
        }
    };
    let reader = DocumentAccessors::new(&root, vec![bin.clone()]);
    for (k, inst) in scene.instances.iter().enumerate() {
        let Some(&m) = mesh_of_node.get(&inst.node) else { continue };
        if inst.vertex_count == inst.source_vertex_count {
            continue;
        }
        let what = format!("node {} mesh {} primitive {}", inst.node, inst.mesh, inst.primitive);
        let prim = &doc["meshes"][m]["primitives"][inst.primitive];
        let skinned = doc["nodes"][inst.node].get("skin").is_some()
            || attribute_names(prim).iter().any(|n| n.starts_with("JOINTS_") || n.starts_with("WEIGHTS_"));
        if skinned {
            warnings.push(format!(
                "{what}: skinned, so written with its own {} vertices, not the {} refinement made (joint indices do not \
                 average); --gltf-geometry original writes every primitive so",
                inst.source_vertex_count, inst.vertex_count
            ));
            continue;
        }
        match refined_primitive(doc, bin, &reader, scene, (inst, m)) {
            Ok(old) => {
                done.instances.insert(k);
                done.replaced.extend(old);
            }
            Err(e) => warnings.push(format!("{what}: written with its own vertices, not the refined ones: {e}")),
        }
    }
    done
}

/// The attribute names of a primitive but the bake's own (`_AMBIENT_*` and its marked grey).
fn attribute_names(prim: &Value) -> Vec<String> {
    let grey = prim["extras"][stored::COLOR_KEY].as_str();
    prim["attributes"]
        .as_object()
        .map(|a| a.keys().filter(|n| !stored::ALL.contains(&n.as_str()) && Some(n.as_str()) != grey).cloned().collect())
        .unwrap_or_default()
}

/// Why a primitive keeps its own vertices: an attribute that cannot be read back or extended.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
struct NotRefined(String);

/// `inst`'s primitive rewritten with its refined vertices; returns the accessors it no longer uses.
fn refined_primitive(
    doc: &mut Value,
    bin: &mut Vec<u8>,
    reader: &DocumentAccessors,
    scene: &Scene,
    (inst, m): (&PrimitiveInstance, usize),
) -> Result<Vec<usize>, NotRefined> {
    let prim = doc["meshes"][m]["primitives"][inst.primitive].clone();
    let source = inst.source_vertex_count as usize;
    let extend = |name: &str, accessor: &Value, role: Role| -> Result<(Vec<f32>, usize), NotRefined> {
        let index = accessor.as_u64().ok_or_else(|| NotRefined(format!("{name} names no accessor")))? as usize;
        let (values, dims) = reader.floats(index).map_err(|e| NotRefined(format!("{name}: {e}")))?;
        if values.len() != source * dims {
            return Err(NotRefined(format!("{name} has {} elements, POSITION {source}", values.len() / dims)));
        }
        Ok((interpolate(values, dims, &inst.midpoints, role), dims))
    };
    let mut old = Vec::new();
    let mut attributes = serde_json::Map::new();
    for name in attribute_names(&prim) {
        let role = match name.as_str() {
            "NORMAL" => Role::Direction,
            "TANGENT" => Role::Tangent,
            _ => Role::Value,
        };
        let (values, dims) = extend(&name, &prim["attributes"][&name], role)?;
        attributes.insert(name.clone(), json!(push_floats(doc, bin, (&values, dims), None, name == "POSITION")));
        old.extend(prim["attributes"][&name].as_u64().map(|a| a as usize));
    }
    let mut targets = Vec::new();
    for target in prim["targets"].as_array().into_iter().flatten() {
        let mut t = serde_json::Map::new();
        for (name, accessor) in target.as_object().into_iter().flatten() {
            let (values, dims) = extend(&format!("morph target {name}"), accessor, Role::Value)?;
            t.insert(name.clone(), json!(push_floats(doc, bin, (&values, dims), None, name == "POSITION")));
            old.extend(accessor.as_u64().map(|a| a as usize));
        }
        targets.push(Value::Object(t));
    }
    let mirrored = Mat3::from_mat4(glam::Mat4::from_cols_array(&inst.world)).determinant() < 0.0;
    let t0 = inst.first_triangle as usize;
    let indices: Vec<u8> = scene.triangles[t0..t0 + inst.triangle_count as usize]
        .iter()
        .flat_map(|t| {
            let [a, b, c] = t.map(|i| i - inst.first_vertex);
            if mirrored { [a, c, b] } else { [a, b, c] }
        })
        .flat_map(u32::to_le_bytes)
        .collect();
    let view = push_view(doc, bin, &indices, Some(34963));
    let count = indices.len() / 4;
    let a_indices =
        push(doc, "accessors", json!({"bufferView": view, "componentType": 5125, "count": count, "type": "SCALAR"}));
    old.extend(prim["indices"].as_u64().map(|a| a as usize));
    let p = &mut doc["meshes"][m]["primitives"][inst.primitive];
    for (name, a) in attributes {
        p["attributes"][&name] = a;
    }
    p["indices"] = json!(a_indices);
    if !targets.is_empty() {
        p["targets"] = Value::Array(targets);
    }
    if let Some(o) = p.as_object_mut() {
        o.remove("mode");
    }
    Ok(old)
}

/// How an attribute's value at a midpoint follows from its ends'.
#[derive(Clone, Copy)]
enum Role {
    /// The mean.
    Value,
    /// The mean, renormalised.
    Direction,
    /// The mean of `xyz` renormalised, `w` (the handedness) the first end's.
    Tangent,
}

/// `values` (`dims` per vertex) extended by one vertex per entry of `midpoints`.
fn interpolate(values: Vec<f64>, dims: usize, midpoints: &[[u32; 2]], role: Role) -> Vec<f32> {
    let mut out: Vec<f32> = values.into_iter().map(|v| v as f32).collect();
    for &[a, b] in midpoints {
        let (a, b) = (a as usize * dims, b as usize * dims);
        // At most four components (DocumentAccessors::floats).
        let mut v: [f32; 4] = std::array::from_fn(|c| if c < dims { 0.5 * (out[a + c] + out[b + c]) } else { 0.0 });
        if matches!(role, Role::Direction | Role::Tangent) && dims >= 3 {
            let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            if len > 0.0 {
                v[..3].iter_mut().for_each(|x| *x /= len);
            } else {
                v[..3].copy_from_slice(&out[a..a + 3]);
            }
        }
        if matches!(role, Role::Tangent) && dims == 4 {
            v[3] = out[a + 3];
        }
        out.extend_from_slice(&v[..dims]);
    }
    out
}

/// Extensions known not to name accessors or buffer views, or whose references
/// [`for_each_accessor`] visits: a document that uses only these can be re-packed.
fn repackable(doc: &Value) -> bool {
    const KNOWN: [&str; 9] = [
        "KHR_texture_transform",
        "KHR_mesh_quantization",
        "KHR_lights_punctual",
        "KHR_texture_basisu",
        "KHR_xmp_json_ld",
        "EXT_texture_webp",
        "EXT_texture_avif",
        "EXT_mesh_gpu_instancing",
        "KHR_materials_variants",
    ];
    doc["extensionsUsed"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(Value::as_str)
        .all(|e| KNOWN.contains(&e) || e.starts_with("KHR_materials_"))
}

/// Every reference to an accessor in `doc`: primitives' attributes, indices and morph targets,
/// skins' inverse bind matrices, animation samplers, GPU instancing's attributes.
fn for_each_accessor(doc: &mut Value, mut f: impl FnMut(&mut Value)) {
    let each_value = |o: &mut Value, f: &mut dyn FnMut(&mut Value)| {
        for (_, v) in o.as_object_mut().into_iter().flatten() {
            f(v);
        }
    };
    for mesh in items_mut(doc, "meshes") {
        for prim in items_mut(mesh, "primitives") {
            if let Some(a) = prim.get_mut("attributes") {
                each_value(a, &mut f);
            }
            if prim.get("indices").is_some() {
                f(&mut prim["indices"]);
            }
            for t in items_mut(prim, "targets") {
                each_value(t, &mut f);
            }
        }
    }
    for skin in items_mut(doc, "skins") {
        if skin.get("inverseBindMatrices").is_some() {
            f(&mut skin["inverseBindMatrices"]);
        }
    }
    for anim in items_mut(doc, "animations") {
        for s in items_mut(anim, "samplers") {
            f(&mut s["input"]);
            f(&mut s["output"]);
        }
    }
    for node in items_mut(doc, "nodes") {
        if let Some(inst) = node.pointer_mut("/extensions/EXT_mesh_gpu_instancing/attributes") {
            each_value(inst, &mut f);
        }
    }
}

/// Removes the accessors `refined` replaced that nothing uses any more, then every buffer view
/// nothing reads (those of the removed accessors, and those of an earlier bake's attributes, whose
/// accessors a re-bake points at new views), and re-packs `bin` (the views kept, in order).
/// Nothing is removed where the document uses an extension [`repackable`] does not know.
pub(crate) fn remove_unused(doc: &mut Value, bin: &mut Vec<u8>, refined: &Refined) {
    if !repackable(doc) {
        return;
    }
    let mut used = HashSet::new();
    for_each_accessor(doc, |v| {
        used.extend(v.as_u64().map(|a| a as usize));
    });
    let gone: BTreeSet<usize> = refined.replaced.iter().copied().filter(|a| !used.contains(a)).collect();
    if !gone.is_empty()
        && let Some(accessors) = doc["accessors"].as_array().cloned()
    {
        let mut renumber = vec![None; accessors.len()];
        let mut kept = Vec::new();
        for (k, a) in accessors.into_iter().enumerate() {
            if !gone.contains(&k) {
                renumber[k] = Some(kept.len());
                kept.push(a);
            }
        }
        for_each_accessor(doc, |v| {
            if let Some(n) = v.as_u64().and_then(|a| renumber.get(a as usize).copied().flatten()) {
                *v = json!(n);
            }
        });
        doc["accessors"] = Value::Array(kept);
    }
    remove_views(doc, bin);
}

/// Removes the buffer views no accessor or image reads, re-packing `bin`.
fn remove_views(doc: &mut Value, bin: &mut Vec<u8>) {
    let mut read = HashSet::new();
    for a in doc["accessors"].as_array().into_iter().flatten() {
        read.extend(a["bufferView"].as_u64());
        read.extend(a.pointer("/sparse/indices/bufferView").and_then(Value::as_u64));
        read.extend(a.pointer("/sparse/values/bufferView").and_then(Value::as_u64));
    }
    for i in doc["images"].as_array().into_iter().flatten() {
        read.extend(i["bufferView"].as_u64());
    }
    let Some(views) = doc["bufferViews"].as_array().cloned() else { return };
    let mut renumber = vec![None; views.len()];
    let (mut kept, mut packed) = (Vec::new(), Vec::with_capacity(bin.len()));
    for (k, mut v) in views.into_iter().enumerate() {
        if !read.contains(&(k as u64)) {
            continue;
        }
        let (start, len) =
            (v["byteOffset"].as_u64().unwrap_or(0) as usize, v["byteLength"].as_u64().unwrap_or(0) as usize);
        let Some(bytes) = bin.get(start..start + len) else { return };
        while !packed.len().is_multiple_of(4) {
            packed.push(0);
        }
        v["byteOffset"] = json!(packed.len());
        packed.extend_from_slice(bytes);
        renumber[k] = Some(kept.len());
        kept.push(v);
    }
    let fix = |v: Option<&mut Value>| {
        if let Some(v) = v
            && let Some(n) = v.as_u64().and_then(|k| renumber.get(k as usize).copied().flatten())
        {
            *v = json!(n);
        }
    };
    for a in items_mut(doc, "accessors") {
        fix(a.get_mut("bufferView"));
        fix(a.pointer_mut("/sparse/indices/bufferView"));
        fix(a.pointer_mut("/sparse/values/bufferView"));
    }
    for i in items_mut(doc, "images") {
        fix(i.get_mut("bufferView"));
    }
    doc["bufferViews"] = Value::Array(kept);
    *bin = packed;
}

/// The items of the array `v[key]`, none where there is no such array (indexing a
/// `serde_json::Value` mutably would add the key as `null`).
fn items_mut<'v>(v: &'v mut Value, key: &str) -> impl Iterator<Item = &'v mut Value> {
    v.get_mut(key).and_then(Value::as_array_mut).into_iter().flatten()
}
