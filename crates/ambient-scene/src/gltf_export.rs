//! The bake written back into the input glTF (`ambient bake --gltf-out OUT.glb|OUT.gltf`).
//!
//! The input document is patched as a `serde_json::Value`, so everything the project does not
//! model — names, extras, extensions, materials, textures, samplers, animations, skins, cameras,
//! scenes, the node hierarchy — passes through untouched. What changes:
//!
//! * every triangle primitive that was baked gets the vertex attributes of [`crate::stored`] — the
//!   values of the CSV in accessor order — and a colour engines show without custom code: `COLOR_0` (or the next free `COLOR_n`) = the grey `V_c` (or `V_u`);
//! * a mesh that several nodes use is copied, so that each instance carries its own bake;
//! * all buffers become one (the `.glb`'s BIN chunk, or a sibling `.bin`), and images referenced by
//!   URI are embedded in it as buffer views, so the output stands on its own wherever it is moved;
//! * `asset.extras.ambient_bake` records the bake settings ([`RecordedSettings`]; the loader reads
//!   them back).
//!
//! With [`Geometry::Refined`] (the command's default) the vertices refinement and subdivision
//! added are written too, every attribute interpolated ([`crate::gltf_refined`]); with
//! [`Geometry::Original`] only the file's own vertices, with their values.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use glam::{Mat3, Mat4, Vec3};
use serde_json::{Value, json};

use crate::asset_files::{self, LoadOptions};
use ambient_core::atomic::Batch;
use ambient_core::baked::BakedVertex;

use crate::gltf_doc::{push, push_floats, push_view};
use crate::gltf_refined;
use crate::scene::Scene;
use crate::stored::{self, RecordedSettings};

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

/// Which vertices a primitive is written with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Geometry {
    /// The file's own: the bake of the vertices refinement or subdivision added is left out.
    Original,
    /// The scene's, refinement's and subdivision's vertices included ([`crate::gltf_refined`]).
    Refined,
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

/// What a primitive carried of an earlier bake (a file this program wrote), taken off it: the
/// accessor of each `_AMBIENT_*` attribute, and the grey colour's attribute and accessor.
struct Earlier {
    accessors: HashMap<&'static str, usize>,
    grey: Option<(String, usize)>,
}

/// Takes an earlier bake's attributes off `attrs` and its colour marker off `extras`.
fn take_earlier(attrs: &mut Value, extras: &mut Value) -> Earlier {
    let mut accessors = HashMap::new();
    let Some(map) = attrs.as_object_mut() else { return Earlier { accessors, grey: None } };
    for name in stored::ALL {
        if let Some(k) = map.remove(name).and_then(|v| v.as_u64()) {
            accessors.insert(name, k as usize);
        }
    }
    let marked = extras.as_object_mut().and_then(|e| e.remove(stored::COLOR_KEY));
    let grey = marked.and_then(|n| n.as_str().map(str::to_owned)).and_then(|n| {
        let k = map.remove(&n)?.as_u64()?;
        Some((n, k as usize))
    });
    Earlier { accessors, grey }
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

/// What [`export`] writes: a scene's bake, the settings it was made with, and the colour shown.
#[derive(Clone, Copy, Debug)]
pub struct BakeToWrite<'a> {
    /// The scene, loaded from the file written back.
    pub scene: &'a Scene,
    /// Its bake, one per scene vertex.
    pub vertices: &'a [BakedVertex],
    /// The settings the bake was made with.
    pub settings: RecordedSettings,
    /// The colour attribute.
    pub color: ColorMode,
    /// The vertices written.
    pub geometry: Geometry,
}

/// The glTF document [`export_bytes`] patches: its bytes, the name messages give it, the folder its
/// URIs resolve against (`None`: external URIs are refused), and the loader's options.
#[derive(Clone, Copy, Debug)]
pub struct Source<'a> {
    /// The file (or name) of the document.
    pub name: &'a Path,
    /// The document, `.gltf` JSON or `.glb`.
    pub bytes: &'a [u8],
    /// The folder its URIs resolve against.
    pub base: Option<&'a Path>,
    /// The loader's options (URI confinement).
    pub options: LoadOptions,
}

/// Stages in `batch` the glTF file `input` with the bake of the scene loaded from it as `out` (and
/// its `.bin` beside a `.gltf`): nothing is written until the batch is committed. Returns warnings.
pub fn export(
    input: &Path,
    options: LoadOptions,
    bake: &BakeToWrite,
    out: &Path,
    batch: &mut Batch,
) -> Result<Vec<String>, ExportError> {
    let bytes = asset_files::read_whole(input)
        .map_err(|e| ExportError::Input { path: input.to_owned(), message: e.to_string() })?;
    let base = input.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    export_bytes(&Source { name: input, bytes: &bytes, base: Some(base), options }, bake, out, batch)
}

/// [`export`] of a document held in memory.
pub fn export_bytes(
    source: &Source,
    bake: &BakeToWrite,
    out: &Path,
    batch: &mut Batch,
) -> Result<Vec<String>, ExportError> {
    let ext = out.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    let glb = match ext.as_deref() {
        Some("glb") => true,
        Some("gltf") => false,
        _ => return Err(ExportError::Extension(out.to_owned())),
    };
    let bad = |message: String| ExportError::Input { path: source.name.to_owned(), message };
    let (json_bytes, glb_bin) = if source.bytes.starts_with(b"glTF") {
        let g = gltf::binary::Glb::from_slice(source.bytes).map_err(|e| bad(e.to_string()))?;
        (g.json.into_owned(), g.bin.map(|b| b.into_owned()))
    } else {
        (source.bytes.to_vec(), None)
    };
    let mut doc: Value = serde_json::from_slice(&json_bytes).map_err(|e| bad(e.to_string()))?;
    let mut warnings = Vec::new();
    let mut bin = merge_buffers(&mut doc, source, glb_bin).map_err(|p| bad(p.0))?;
    embed_images(&mut doc, &mut bin, source, &mut warnings);
    let mesh_of_node = one_mesh_per_instance(&mut doc, bake.scene, &mut warnings);
    let refined = match bake.geometry {
        Geometry::Refined => gltf_refined::write_geometry(&mut doc, &mut bin, bake.scene, &mesh_of_node, &mut warnings),
        Geometry::Original => gltf_refined::Refined::default(),
    };
    write_attributes(&mut doc, &mut bin, bake, &mesh_of_node, &refined.instances);
    gltf_refined::remove_unused(&mut doc, &mut bin, &refined);
    doc["asset"]["extras"][stored::SETTINGS_KEY] = bake.settings.to_json();
    write_document(doc, bin, out, glb, batch).map_err(|e| match e {
        WriteFailure::Json(e) => bad(e.to_string()),
        WriteFailure::File(e) => ExportError::Write(e),
    })?;
    Ok(warnings)
}

/// What is wrong with the input document or a file it names: the message [`ExportError::Input`]
/// carries.
#[derive(Debug)]
struct Problem(String);

/// A URI of the document as a path, confined as the loader confines it.
fn resolve(source: &Source, uri: &str) -> Result<PathBuf, Problem> {
    match source.base {
        Some(b) => asset_files::resolve_uri(b, uri, source.options).map_err(|e| Problem(e.to_string())),
        None => Err(Problem(format!("external URI {uri:?} but no folder to resolve it"))),
    }
}

/// One buffer: the input's buffers one after the other (8-aligned), their views moved along.
fn merge_buffers(doc: &mut Value, source: &Source, glb_bin: Option<Vec<u8>>) -> Result<Vec<u8>, Problem> {
    let mut bin: Vec<u8> = Vec::new();
    let buffers = doc["buffers"].as_array().cloned().unwrap_or_default();
    let mut offsets = Vec::with_capacity(buffers.len());
    for (i, b) in buffers.iter().enumerate() {
        let len = b["byteLength"].as_u64().unwrap_or(0);
        let data = match b["uri"].as_str() {
            None => glb_bin.clone().unwrap_or_default(),
            Some(uri) if uri.starts_with("data:") => {
                crate::gltf_load::decode_data_uri(uri).map_err(|e| Problem(format!("buffer {i}: {e}")))?
            }
            Some(uri) => {
                let path = resolve(source, uri).map_err(|e| Problem(format!("buffer {i}: {}", e.0)))?;
                asset_files::read_regular(&path, len).map_err(|e| Problem(format!("buffer {i}: {e}")))?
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
    Ok(bin)
}

/// Images by URI embedded as buffer views; one that cannot be read is a warning and keeps its URI.
fn embed_images(doc: &mut Value, bin: &mut Vec<u8>, source: &Source, warnings: &mut Vec<String>) {
    let images = doc["images"].as_array().cloned().unwrap_or_default();
    for (i, img) in images.iter().enumerate() {
        let Some(uri) = img["uri"].as_str() else { continue };
        let data = if uri.starts_with("data:") {
            crate::gltf_load::decode_data_uri(uri).map_err(|e| e.to_string())
        } else {
            resolve(source, uri).map_err(|e| e.0).and_then(|p| asset_files::read_whole(&p).map_err(|e| e.to_string()))
        };
        match data {
            Ok(data) => {
                let mime = img["mimeType"].as_str().map_or_else(|| mime_of(&data, uri).to_owned(), str::to_owned);
                let view = push_view(doc, bin, &data, None);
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
}

/// Each instance its own mesh: the first node that uses a mesh keeps it, later ones get copies.
/// Returns the mesh of each instance's node.
fn one_mesh_per_instance(doc: &mut Value, scene: &Scene, warnings: &mut Vec<String>) -> HashMap<usize, usize> {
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
                let m = push(doc, "meshes", copy);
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
    mesh_of_node
}

/// The bake of every instance as the attributes of [`crate::stored`] on its primitive, directions
/// back in the mesh's own space, and the colour `bake.color` asks for.
fn write_attributes(
    doc: &mut Value,
    bin: &mut Vec<u8>,
    bake: &BakeToWrite,
    mesh_of_node: &HashMap<usize, usize>,
    refined: &HashSet<usize>,
) {
    for (k, inst) in bake.scene.instances.iter().enumerate() {
        let Some(&m) = mesh_of_node.get(&inst.node) else { continue };
        let first = inst.first_vertex as usize;
        // Every vertex of an instance written refined, else the file's own.
        let count = if refined.contains(&k) { inst.vertex_count } else { inst.source_vertex_count } as usize;
        let Some(vs) = bake.vertices.get(first..first + count) else { continue };
        let world = Mat4::from_cols_array(&inst.world);
        // Normals map by the inverse transpose, so a world direction maps back by the transpose.
        let back = Mat3::from_mat4(world).transpose();
        let to_mesh = |d: [f32; 3]| {
            let b = Vec3::from(d);
            (back * b).try_normalize().unwrap_or(b).to_array()
        };
        let scalar = |f: fn(&BakedVertex) -> f32| -> Vec<f32> { vs.iter().map(f).collect() };
        let (vu, vc, ca, mix) = (scalar(|v| v.v_u), scalar(|v| v.v_c), scalar(|v| v.cos_alpha), scalar(|v| v.mix));
        let bent: Vec<f32> = vs.iter().flat_map(|v| to_mesh(v.bent)).collect();
        let cap = |k: usize| -> Vec<f32> {
            vs.iter()
                .flat_map(|v| {
                    let [x, y, z] = to_mesh([v.caps[k][0], v.caps[k][1], v.caps[k][2]]);
                    [x, y, z, v.caps[k][3]]
                })
                .collect()
        };
        // The transfer stays in world axes (crate::stored).
        let sh = |range: std::ops::Range<usize>| -> Vec<f32> {
            vs.iter().flat_map(|v| v.blocked_sh[range.clone()].to_vec()).collect()
        };
        // A re-bake replaces: the earlier bake's attributes come off, their accessors are reused.
        let prim = &mut doc["meshes"][m]["primitives"][inst.primitive];
        let mut extras = prim.get("extras").cloned().unwrap_or(Value::Null);
        let earlier = take_earlier(&mut prim["attributes"], &mut extras);
        let old = |name: &str| earlier.accessors.get(name).copied();
        // The buffer's layout: the scalars, the bent normal, the caps, the transfer, then the colour.
        let a_vu = push_floats(doc, bin, (&vu, 1), old(stored::VU), false);
        let a_vc = push_floats(doc, bin, (&vc, 1), old(stored::VC), false);
        let a_ca = push_floats(doc, bin, (&ca, 1), old(stored::COS_ALPHA), false);
        let a_mix = push_floats(doc, bin, (&mix, 1), old(stored::CAPS_MIX), false);
        let a_bent = push_floats(doc, bin, (&bent, 3), old(stored::BENT), false);
        let a_c1 = push_floats(doc, bin, (&cap(0), 4), old(stored::CAP1), false);
        let a_c2 = push_floats(doc, bin, (&cap(1), 4), old(stored::CAP2), false);
        let a_sh: [_; 7] = std::array::from_fn(|k| {
            let w = stored::TRANSFER_WIDTHS[k];
            push_floats(doc, bin, (&sh(4 * k..4 * k + w), w), old(stored::TRANSFER[k]), false)
        });
        let written = [
            (stored::VU, a_vu),
            (stored::VC, a_vc),
            (stored::COS_ALPHA, a_ca),
            (stored::BENT, a_bent),
            (stored::CAPS_MIX, a_mix),
            (stored::CAP1, a_c1),
            (stored::CAP2, a_c2),
            (stored::SH0, a_sh[0]),
            (stored::SH1, a_sh[1]),
            (stored::SH2, a_sh[2]),
            (stored::SH3, a_sh[3]),
            (stored::SH4, a_sh[4]),
            (stored::SH5, a_sh[5]),
            (stored::SH6, a_sh[6]),
        ];
        let grey = match bake.color {
            ColorMode::VC => Some(&vc),
            ColorMode::VU => Some(&vu),
            ColorMode::None => None,
        };
        let color = grey.map(|g| {
            let rgb: Vec<f32> = g.iter().flat_map(|v| [*v, *v, *v]).collect();
            push_floats(doc, bin, (&rgb, 3), earlier.grey.as_ref().map(|g| g.1), false)
        });
        let prim = &mut doc["meshes"][m]["primitives"][inst.primitive];
        for (name, accessor) in written {
            prim["attributes"][name] = json!(accessor);
        }
        if let Some(a) = color {
            // The earlier grey's name where there was one, else the first free COLOR_n.
            let name = earlier.grey.as_ref().map(|g| g.0.clone()).unwrap_or_else(|| {
                let k = (0..).find(|k| prim["attributes"].get(format!("COLOR_{k}")).is_none()).unwrap_or(0);
                format!("COLOR_{k}")
            });
            prim["attributes"][&name] = json!(a);
            // Extras that are not an object (glTF allows any value) cannot carry the marker.
            if extras.is_null() || extras.is_object() {
                extras[stored::COLOR_KEY] = json!(name);
            }
        }
        if extras.as_object().is_some_and(|e| !e.is_empty()) {
            prim["extras"] = extras;
        } else if let Some(p) = prim.as_object_mut() {
            p.remove("extras");
        }
    }
}

/// Why [`write_document`] failed.
enum WriteFailure {
    Json(serde_json::Error),
    File(ambient_core::atomic::WriteError),
}

/// The patched document and its one buffer staged for `out`: a `.glb`, or a `.gltf` with the
/// buffer beside it as `.bin` (the two staged together: neither replaced unless both can be).
fn write_document(
    mut doc: Value,
    mut bin: Vec<u8>,
    out: &Path,
    glb: bool,
    batch: &mut Batch,
) -> Result<(), WriteFailure> {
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
        let js = serde_json::to_vec(&doc).map_err(WriteFailure::Json)?;
        batch.add(out, &crate::gltf_write::glb_container(js, bin)).map_err(WriteFailure::File)
    } else {
        let mut js = serde_json::to_vec_pretty(&doc).map_err(WriteFailure::Json)?;
        js.push(b'\n');
        batch.add(out, &js).map_err(WriteFailure::File)?;
        batch.add(&bin_path, &bin).map_err(WriteFailure::File)
    }
}
