//! The bake written back into the input glTF (`ambient bake --gltf-out OUT.glb|OUT.gltf`).
//!
//! The input document is patched as a `serde_json::Value`, so everything the project does not
//! model — names, extras, extensions, materials, textures, samplers, animations, skins, cameras,
//! scenes, the node hierarchy — passes through untouched. What changes:
//!
//! * every triangle primitive that was baked gets the vertex attributes `_AMBIENT_VU`,
//!   `_AMBIENT_VC`, `_AMBIENT_COS_ALPHA`, `_AMBIENT_CAPS_MIX` (SCALAR float), `_AMBIENT_BENT` (VEC3
//!   float, unit, in the mesh's own space), `_AMBIENT_CAP1` and `_AMBIENT_CAP2` (VEC4 float: unit
//!   axis in the mesh's own space, cos aperture), the values of the CSV in accessor order, and a colour engines show without
//!   custom code: `COLOR_0` (or the next free `COLOR_n`) = the grey `V_c` (or `V_u`);
//! * a mesh that several nodes use is copied, so that each instance carries its own bake;
//! * all buffers become one (the `.glb`'s BIN chunk, or a sibling `.bin`), and images referenced by
//!   URI are embedded in it as buffer views, so the output stands on its own wherever it is moved;
//! * `asset.extras.ambient_bake` records the bake settings (the loader reads them back).
//!
//! Subdivided vertices (`--max-edge`) are not written: the file's own vertices get their values.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use glam::{Mat3, Mat4, Vec3};
use serde_json::{Value, json};

use crate::asset_files::{self, LoadOptions};
use crate::bake::{Bake, ValidSettings};
use crate::scene::Scene;

/// Which value the colour attribute shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColorMode {
    /// The cosine-weighted visibility `V_c`.
    VC,
    /// The unoccluded fraction `V_u`.
    VU,
    /// No colour attribute.
    None,
}

/// Why the file was not written.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The input could not be read again.
    #[error("{}: {message}", path.display())]
    Input {
        /// The input file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The output could not be written.
    #[error(transparent)]
    Write(#[from] ambient_core::atomic::WriteError),
    /// The output must end in `.glb` or `.gltf`.
    #[error("{}: --gltf-out writes a .glb or .gltf file", .0.display())]
    Extension(PathBuf),
}

/// Appends `bytes` to the consolidated buffer (4-aligned) and returns the new buffer view's index.
fn push_view(doc: &mut Value, bin: &mut Vec<u8>, bytes: &[u8], target: Option<u32>) -> usize {
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let mut view = json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len()});
    if let Some(t) = target {
        view["target"] = json!(t);
    }
    bin.extend_from_slice(bytes);
    push(doc, "bufferViews", view)
}

fn push(doc: &mut Value, key: &str, item: Value) -> usize {
    if !doc[key].is_array() {
        doc[key] = json!([]);
    }
    doc[key].as_array_mut().map_or(0, |a| {
        a.push(item);
        a.len() - 1
    })
}

/// A float vertex attribute accessor of `dims` components over `values`.
fn push_attribute(doc: &mut Value, bin: &mut Vec<u8>, values: &[f32], dims: usize) -> usize {
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    let view = push_view(doc, bin, &bytes, Some(34962));
    let ty = match dims {
        3 => "VEC3",
        4 => "VEC4",
        _ => "SCALAR",
    };
    push(doc, "accessors", json!({"bufferView": view, "componentType": 5126, "count": values.len() / dims, "type": ty}))
}

/// The MIME type of an image by its bytes (PNG, JPEG, KTX2, WebP) or, failing that, its name.
fn mime_of(bytes: &[u8], name: &str) -> &'static str {
    match bytes {
        [0x89, b'P', b'N', b'G', ..] => "image/png",
        [0xFF, 0xD8, 0xFF, ..] => "image/jpeg",
        [0xAB, b'K', b'T', b'X', ..] => "image/ktx2",
        [b'R', b'I', b'F', b'F', _, _, _, _, b'W', b'E', b'B', b'P', ..] => "image/webp",
        _ if name.ends_with(".jpg") || name.ends_with(".jpeg") => "image/jpeg",
        _ => "image/png",
    }
}

/// Writes the glTF file `input` with `bake` of `scene` (loaded from it) to `out`. Returns warnings.
pub fn export(
    input: &Path,
    options: LoadOptions,
    scene: &Scene,
    bake: &Bake,
    settings: &ValidSettings,
    out: &Path,
    color: ColorMode,
) -> Result<Vec<String>, ExportError> {
    let bytes = asset_files::read_whole(input)
        .map_err(|e| ExportError::Input { path: input.to_owned(), message: e.to_string() })?;
    let base = input.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    export_bytes(input, &bytes, Some(base), options, scene, bake, settings, out, color)
}

/// [`export`] of a document held in memory (`name` for messages; external URIs resolved against
/// `base`, refused without one).
#[allow(clippy::too_many_arguments)]
pub fn export_bytes(
    input: &Path,
    bytes: &[u8],
    base: Option<&Path>,
    options: LoadOptions,
    scene: &Scene,
    bake: &Bake,
    settings: &ValidSettings,
    out: &Path,
    color: ColorMode,
) -> Result<Vec<String>, ExportError> {
    let ext = out.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    let glb = match ext.as_deref() {
        Some("glb") => true,
        Some("gltf") => false,
        _ => return Err(ExportError::Extension(out.to_owned())),
    };
    let bad = |message: String| ExportError::Input { path: input.to_owned(), message };
    let (json_bytes, glb_bin) = if bytes.starts_with(b"glTF") {
        let g = gltf::binary::Glb::from_slice(bytes).map_err(|e| bad(e.to_string()))?;
        (g.json.into_owned(), g.bin.map(|b| b.into_owned()))
    } else {
        (bytes.to_vec(), None)
    };
    let mut doc: Value = serde_json::from_slice(&json_bytes).map_err(|e| bad(e.to_string()))?;
    let resolve = |uri: &str| match base {
        Some(b) => asset_files::resolve_uri(b, uri, options).map_err(|e| e.to_string()),
        None => Err(format!("external URI {uri:?} but no folder to resolve it")),
    };
    let mut warnings = Vec::new();

    // One buffer: the input's buffers one after the other (8-aligned), their views moved along.
    let mut bin: Vec<u8> = Vec::new();
    let buffers = doc["buffers"].as_array().cloned().unwrap_or_default();
    let mut offsets = Vec::with_capacity(buffers.len());
    for (i, b) in buffers.iter().enumerate() {
        let len = b["byteLength"].as_u64().unwrap_or(0);
        let data = match b["uri"].as_str() {
            None => glb_bin.clone().unwrap_or_default(),
            Some(uri) if uri.starts_with("data:") => {
                crate::gltf_load::decode_data_uri(uri).map_err(|e| bad(format!("buffer {i}: {e}")))?
            }
            Some(uri) => {
                let path = resolve(uri).map_err(|e| bad(format!("buffer {i}: {e}")))?;
                asset_files::read_regular(&path, len).map_err(|e| bad(format!("buffer {i}: {e}")))?
            }
        };
        while !bin.len().is_multiple_of(8) {
            bin.push(0);
        }
        offsets.push(bin.len() as u64);
        bin.extend_from_slice(&data[..(len as usize).min(data.len())]);
    }
    if let Some(views) = doc["bufferViews"].as_array_mut() {
        for v in views {
            let b = v["buffer"].as_u64().unwrap_or(0) as usize;
            let off = v["byteOffset"].as_u64().unwrap_or(0) + offsets.get(b).copied().unwrap_or(0);
            v["buffer"] = json!(0);
            v["byteOffset"] = json!(off);
        }
    }

    // Images by URI are embedded.
    let images = doc["images"].as_array().cloned().unwrap_or_default();
    for (i, img) in images.iter().enumerate() {
        let Some(uri) = img["uri"].as_str() else { continue };
        let data = if uri.starts_with("data:") {
            crate::gltf_load::decode_data_uri(uri).map_err(|e| e.to_string())
        } else {
            resolve(uri).and_then(|p| asset_files::read_whole(&p).map_err(|e| e.to_string()))
        };
        match data {
            Ok(data) => {
                let mime = img["mimeType"].as_str().map_or_else(|| mime_of(&data, uri).to_owned(), str::to_owned);
                let view = push_view(&mut doc, &mut bin, &data, None);
                let image = &mut doc["images"][i];
                if let Some(o) = image.as_object_mut() {
                    o.remove("uri");
                }
                image["bufferView"] = json!(view);
                image["mimeType"] = json!(mime);
            }
            Err(e) => warnings.push(format!("image {i} ({uri}) was not embedded: {e}")),
        }
    }

    // Each instance its own mesh: the first node that uses a mesh keeps it, later ones get copies.
    let mut mesh_of_node: HashMap<usize, usize> = HashMap::new();
    let mut kept: HashMap<usize, usize> = HashMap::new();
    for inst in &scene.instances {
        if mesh_of_node.contains_key(&inst.node) {
            continue;
        }
        let m = match kept.get(&inst.mesh) {
            None => {
                kept.insert(inst.mesh, inst.node);
                inst.mesh
            }
            Some(_) => {
                let copy = doc["meshes"][inst.mesh].clone();
                let m = push(&mut doc, "meshes", copy);
                doc["nodes"][inst.node]["mesh"] = json!(m);
                m
            }
        };
        mesh_of_node.insert(inst.node, m);
        let morphed = doc["meshes"][m].get("weights").is_some()
            || doc["meshes"][m]["primitives"].as_array().is_some_and(|p| p.iter().any(|p| p.get("targets").is_some()));
        if doc["nodes"][inst.node].get("skin").is_some() || morphed {
            warnings.push(format!("node {}: skinned or morphed mesh {} baked in its rest pose", inst.node, inst.mesh));
        }
    }

    for inst in &scene.instances {
        let Some(&m) = mesh_of_node.get(&inst.node) else { continue };
        let first = inst.first_vertex as usize;
        let count = inst.source_vertex_count as usize;
        let Some(vs) = bake.vertices.get(first..first + count) else { continue };
        let world = Mat4::from_cols_array(&inst.world);
        // Normals map by the inverse transpose, so a world direction maps back by the transpose.
        let back = Mat3::from_mat4(world).transpose();
        let vu: Vec<f32> = vs.iter().map(|v| v.v_u).collect();
        let vc: Vec<f32> = vs.iter().map(|v| v.v_c).collect();
        let ca: Vec<f32> = vs.iter().map(|v| v.cos_alpha).collect();
        let mix: Vec<f32> = vs.iter().map(|v| v.mix).collect();
        let to_mesh = |d: [f32; 3]| {
            let b = Vec3::from(d);
            (back * b).try_normalize().unwrap_or(b).to_array()
        };
        let bent: Vec<f32> = vs.iter().flat_map(|v| to_mesh(v.bent)).collect();
        let cap = |k: usize| -> Vec<f32> {
            vs.iter()
                .flat_map(|v| {
                    let [x, y, z] = to_mesh([v.caps[k][0], v.caps[k][1], v.caps[k][2]]);
                    [x, y, z, v.caps[k][3]]
                })
                .collect()
        };
        let a_vu = push_attribute(&mut doc, &mut bin, &vu, 1);
        let a_vc = push_attribute(&mut doc, &mut bin, &vc, 1);
        let a_ca = push_attribute(&mut doc, &mut bin, &ca, 1);
        let a_mix = push_attribute(&mut doc, &mut bin, &mix, 1);
        let a_b = push_attribute(&mut doc, &mut bin, &bent, 3);
        let a_c1 = push_attribute(&mut doc, &mut bin, &cap(0), 4);
        let a_c2 = push_attribute(&mut doc, &mut bin, &cap(1), 4);
        let grey = match color {
            ColorMode::VC => Some(&vc),
            ColorMode::VU => Some(&vu),
            ColorMode::None => None,
        };
        let a_col = grey.map(|g| {
            let rgb: Vec<f32> = g.iter().flat_map(|v| [*v, *v, *v]).collect();
            push_attribute(&mut doc, &mut bin, &rgb, 3)
        });
        let attrs = &mut doc["meshes"][m]["primitives"][inst.primitive]["attributes"];
        attrs["_AMBIENT_VU"] = json!(a_vu);
        attrs["_AMBIENT_VC"] = json!(a_vc);
        attrs["_AMBIENT_COS_ALPHA"] = json!(a_ca);
        attrs["_AMBIENT_BENT"] = json!(a_b);
        attrs["_AMBIENT_CAPS_MIX"] = json!(a_mix);
        attrs["_AMBIENT_CAP1"] = json!(a_c1);
        attrs["_AMBIENT_CAP2"] = json!(a_c2);
        if let Some(a) = a_col {
            let k = (0..).find(|k| attrs.get(format!("COLOR_{k}")).is_none()).unwrap_or(0);
            attrs[format!("COLOR_{k}")] = json!(a);
        }
    }

    let s = **settings;
    doc["asset"]["extras"]["ambient_bake"] = json!({
        "rays": s.rays,
        "max_distance": s.max_distance,
        "offset": settings.resolved_offset(scene),
        "max_edge": s.max_edge,
    });
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let mut buffer = json!({"byteLength": bin.len()});
    let bin_path = out.with_extension("bin");
    if !glb {
        let name = bin_path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        buffer["uri"] = json!(name);
    }
    doc["buffers"] = if bin.is_empty() { json!([]) } else { json!([buffer]) };
    if bin.is_empty()
        && let Some(o) = doc.as_object_mut()
    {
        o.remove("buffers");
    }
    if glb {
        let js = serde_json::to_vec(&doc).map_err(|e| bad(e.to_string()))?;
        ambient_core::atomic::write(out, &crate::gltf_write::glb_container(js, bin))?;
    } else {
        ambient_core::atomic::write(&bin_path, &bin)?;
        let mut js = serde_json::to_vec_pretty(&doc).map_err(|e| bad(e.to_string()))?;
        js.push(b'\n');
        ambient_core::atomic::write(out, &js)?;
    }
    Ok(warnings)
}
