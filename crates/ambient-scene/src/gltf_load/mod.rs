//! glTF 2.0 (`.gltf` with external or data-URI buffers, `.glb`) to a world-space [`Scene`].
//!
//! The JSON is parsed by the `gltf` crate's serde types, but every index, buffer range and value is
//! checked here before it is used (the crate's own validation indexes unchecked in places and refuses
//! `KHR_mesh_quantization`), so no input makes the loader panic: it returns a [`SceneError`] naming the
//! file and the problem, or skips a defect with a warning where that is safe (degenerate triangles,
//! points and lines, zero normals, extensions that do not change geometry).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use glam::{Mat3, Mat4, Quat, Vec3};
use gltf::json;
use json::mesh::{Mode, Semantic};
use json::validation::Checked;

use crate::asset_files;
pub use crate::asset_files::LoadOptions;
use crate::scene::Scene;

// First: its macro serves the rooms below.
#[macro_use]
mod loader;

/// A scene that could not be loaded: the file and what is wrong with it.
#[derive(Debug, thiserror::Error)]
#[error("{}: {problem}", path.display())]
pub struct SceneError {
    /// The file (or name) of the scene.
    pub path: PathBuf,
    /// What is wrong.
    pub problem: LoadProblem,
}

/// What stopped a load.
#[derive(Debug, thiserror::Error)]
pub enum LoadProblem {
    /// The file could not be read, or is not a regular file.
    #[error(transparent)]
    File(asset_files::AssetFileError),
    /// A `.glb` whose container is broken.
    #[error("not a valid GLB container: {0}")]
    Container(String),
    /// The JSON does not parse as glTF.
    #[error("malformed glTF JSON: {0}")]
    Json(#[source] serde_json::Error),
    /// A defect in the file's content.
    #[error(transparent)]
    Malformed(#[from] Malformed),
    /// Parts of the scene lie too far apart for one bake ([`crate::robust::far_parts`]).
    #[error("{0}")]
    FarPart(String),
    /// The loaded scene breaks an invariant (a loader bug, or a file the checks let through).
    #[error(transparent)]
    Scene(#[from] crate::scene::SceneInvariant),
}

/// Extensions that change how geometry is stored and that this loader decodes.
const GEOMETRY_EXTENSIONS_SUPPORTED: &[&str] = &["KHR_mesh_quantization"];
/// Extensions that change how geometry is stored and that this loader cannot decode.
const GEOMETRY_EXTENSIONS_UNSUPPORTED: &[&str] =
    &["KHR_draco_mesh_compression", "EXT_meshopt_compression", "KHR_meshopt_compression", "EXT_mesh_gpu_instancing"];

/// Largest number of triangles one scene may expand to (instancing included): 2^27 ≈ 134 million, about
/// 5 GB of bake input — far beyond what a per-vertex bake is for, and a bound on what a hostile file can
/// make the loader allocate.
const MAX_TRIANGLES: u64 = 1 << 27;

/// Loads a `.gltf` or `.glb` file; external URIs must resolve to regular files inside its folder.
pub fn load(path: &Path) -> Result<Scene, SceneError> {
    load_with(path, LoadOptions::default())
}

/// [`load`] with explicit options.
pub fn load_with(path: &Path, options: LoadOptions) -> Result<Scene, SceneError> {
    // The parse holds at least three times the file (`parse_estimate`): a file past that is
    // refused before it is read (a 210 MB file had been read whole under a 100 MB limit).
    if let Ok(meta) = std::fs::metadata(path)
        && meta.is_file()
    {
        let what = format!("holding {} while it is parsed", path.display());
        ambient_core::budget::check(&what, 3 * meta.len())
            .map_err(|e| SceneError { path: path.to_owned(), problem: LoadProblem::Malformed(malformed!("{e}")) })?;
    }
    let bytes = asset_files::read_whole(path)
        .map_err(|e| SceneError { path: path.to_owned(), problem: LoadProblem::File(e) })?;
    let base = match path.parent() {
        Some(p) if p.as_os_str().is_empty() => Path::new("."),
        Some(p) => p,
        None => Path::new("."),
    };
    load_slice_with(&bytes, path, Some(base), options)
}

/// Bytes a file of `file` bytes whose JSON is `json` holds at once while its JSON is parsed: the
/// file, its strings (a data URI's text, then its decoded bytes) and about 400 bytes for every
/// JSON object (each a typed struct; measured: 10⁶ one-field nodes in 18 MB of JSON peaked at
/// 367 MB). Checked before the parse, so that a file of millions of tiny objects is refused by
/// its estimate rather than after it has been allocated.
fn parse_estimate(file: usize, json: &[u8]) -> u64 {
    let objects = json.iter().filter(|&&b| b == b'{').count() as u64;
    3 * file as u64 + 400 * objects
}

/// Loads a scene from bytes (`.glb` or glTF JSON). `name` is used in messages; external buffer URIs
/// are resolved against `base_dir` (and must stay inside it), and refused when it is `None`.
pub fn load_slice(bytes: &[u8], name: &Path, base_dir: Option<&Path>) -> Result<Scene, SceneError> {
    load_slice_with(bytes, name, base_dir, LoadOptions::default())
}

/// [`load_slice`] with explicit options.
pub fn load_slice_with(
    bytes: &[u8],
    name: &Path,
    base_dir: Option<&Path>,
    options: LoadOptions,
) -> Result<Scene, SceneError> {
    let err = |problem: LoadProblem| SceneError { path: name.to_owned(), problem };
    let (json_bytes, bin): (std::borrow::Cow<[u8]>, _) = if bytes.starts_with(b"glTF") {
        let glb = gltf::binary::Glb::from_slice(bytes).map_err(|e| err(LoadProblem::Container(e.to_string())))?;
        (glb.json, glb.bin.map(|b| b.into_owned()))
    } else {
        (bytes.into(), None)
    };
    ambient_core::budget::check(&format!("reading {}", name.display()), parse_estimate(bytes.len(), &json_bytes))
        .map_err(|e| err(LoadProblem::Malformed(malformed!("{e}"))))?;
    let root: json::Root = serde_json::from_slice(&json_bytes).map_err(|e| err(LoadProblem::Json(e)))?;
    // Extensions the typed root drops that the materials read (KHR_materials_pbrSpecularGlossiness):
    // only parsed again when the file mentions one.
    let raw_materials = if json_bytes.windows(SPEC_GLOSS.len()).any(|w| w == SPEC_GLOSS.as_bytes()) {
        serde_json::from_slice::<serde_json::Value>(&json_bytes).ok().and_then(|v| v.get("materials").cloned())
    } else {
        None
    };
    let mut loader = Loader {
        root: &root,
        raw_materials,
        base_dir,
        options,
        bin,
        buffers: Vec::new(),
        scene: Scene::default(),
        stored: Vec::new(),
    };
    loader.scene.source = name.display().to_string();
    loader.run().map_err(|e| err(e.into()))?;
    let stored = std::mem::take(&mut loader.stored);
    let mut scene = loader.scene;
    scene.validate().map_err(|e| err(e.into()))?;
    // A bake stored in the file counts only when every instance carries one.
    if !stored.is_empty() && stored.iter().all(Option::is_some) {
        let vertices: Vec<ambient_core::baked::BakedVertex> = stored.into_iter().flatten().flatten().collect();
        let settings = root
            .asset
            .extras
            .as_ref()
            .and_then(|e| crate::stored::RecordedSettings::from_extras(&serde_json::from_str(e.get()).ok()?));
        if vertices.len() == scene.vertex_count() {
            scene.stored_bake = Some(crate::scene::StoredBake { vertices, settings });
        }
    } else if stored.iter().any(Option::is_some) {
        scene.warn("only some primitives carry a stored bake; it is ignored".into());
    }
    scene.view = read_view(&root, &mut scene);
    crate::robust::warn_about_strays(&mut scene);
    check_far_parts(&root, &mut scene).map_err(err)?;
    Ok(scene)
}

/// A part far apart from the rest ([`crate::robust::far_parts`]): a warning past
/// `FAR_PART_WARN`, refused, naming its node, past `FAR_PART_REFUSE`.
fn check_far_parts(root: &json::Root, scene: &mut Scene) -> Result<(), LoadProblem> {
    use crate::robust::{FAR_PART_REFUSE, FAR_PART_WARN, far_parts};
    let Some(far) = far_parts(scene).filter(|f| f.ratio >= FAR_PART_WARN) else { return Ok(()) };
    let inst = &scene.instances[far.instance];
    let name = root.nodes.get(inst.node).and_then(|n| n.name.as_ref()).map_or(String::new(), |n| format!(" ({n:?})"));
    let others = match far.instances {
        1 => String::new(),
        n => format!(" with {} more primitives beside it", n - 1),
    };
    let what = format!(
        "node {}{name} (mesh {} primitive {}){others} lies {:.3e} away from the rest of the scene, {:.0}x the size of \
         the larger side",
        inst.node, inst.mesh, inst.primitive, far.gap, far.ratio
    );
    if far.ratio >= FAR_PART_REFUSE {
        return Err(LoadProblem::FarPart(format!(
            "{what}: the bake's precision is relative to the whole extent and cannot hold both (at most \
             {FAR_PART_REFUSE:.0}x); move that node closer or bake the parts as separate files"
        )));
    }
    scene.warn(format!(
        "{what}: the bake's ray offset and precision follow the whole extent, so fine detail loses occlusion"
    ));
    Ok(())
}

/// `asset.extras.ambient_view` (`{"eye": [x, y, z], "target": [x, y, z], "up": [x, y, z]}`, `up`
/// optional): the view a file written by `cargo xtask scenes` asks to be shown from. A malformed one
/// is a warning.
fn read_view(root: &json::Root, scene: &mut Scene) -> Option<ambient_core::camera::Camera> {
    let extras: serde_json::Value = serde_json::from_str(root.asset.extras.as_ref()?.get()).ok()?;
    let view = extras.get("ambient_view")?;
    let vec3 = |k: &str| -> Option<glam::Vec3> {
        let a = view.get(k)?.as_array()?;
        let v: Vec<f32> = a.iter().filter_map(|x| x.as_f64().map(|x| x as f32)).collect();
        (v.len() == 3).then(|| glam::Vec3::new(v[0], v[1], v[2]))
    };
    let camera = match (vec3("eye"), vec3("target")) {
        (Some(eye), Some(target)) => ambient_core::camera::Camera {
            eye,
            target,
            up: vec3("up").unwrap_or(glam::Vec3::Y),
            fov_y_deg: ambient_core::camera::DEFAULT_FOV_DEG,
        },
        _ => {
            scene.warn("asset.extras.ambient_view needs \"eye\" and \"target\" as three numbers each; ignored".into());
            return None;
        }
    };
    match camera.validate() {
        Ok(()) => Some(camera),
        Err(e) => {
            scene.warn(format!("asset.extras.ambient_view: {e}; ignored"));
            None
        }
    }
}

/// A primitive's custom attributes (`_NAME`) by their names, underscore included.
fn attr_custom(prim: &json::mesh::Primitive) -> HashMap<String, usize> {
    prim.attributes
        .iter()
        .filter_map(|(k, v)| match k {
            // The crate strips the leading underscore of an application-specific name.
            Checked::Valid(Semantic::Extras(name)) => Some((format!("_{name}"), v.value())),
            _ => None,
        })
        .collect()
}

// After the macro: the accessor decoding and the materials use it.
mod accessors;
mod materials;
mod nodes;
mod stored;
pub(crate) use accessors::DocumentAccessors;
pub use loader::Malformed;
pub(crate) use loader::decode_data_uri;
use loader::{Loader, Res, SPEC_GLOSS};
pub use materials::MAX_IMAGE_SIDE;

impl Loader<'_> {
    fn run(&mut self) -> Res<()> {
        self.check_extensions()?;
        self.load_buffers()?;
        self.load_materials()?;
        self.place_nodes()?;
        if self.scene.triangles.is_empty() {
            return Err("the scene contains no triangles".into());
        }
        Ok(())
    }

    fn check_extensions(&mut self) -> Res<()> {
        for ext in &self.root.extensions_required {
            if GEOMETRY_EXTENSIONS_UNSUPPORTED.contains(&ext.as_str()) {
                return Err(malformed!("required extension {ext} stores geometry in a way this loader cannot decode"));
            }
            if !GEOMETRY_EXTENSIONS_SUPPORTED.contains(&ext.as_str()) {
                self.scene.warn(format!("required extension {ext} does not affect geometry; ignored"));
            }
        }
        Ok(())
    }

    fn load_buffers(&mut self) -> Res<()> {
        for (i, buffer) in self.root.buffers.iter().enumerate() {
            let want = buffer.byte_length.0;
            let data = match &buffer.uri {
                None if i == 0 => self.bin.take().ok_or("buffer 0 has no URI and the file has no GLB BIN chunk")?,
                None => return Err(malformed!("buffer {i} has no URI (only buffer 0 may use the GLB BIN chunk)")),
                Some(uri) if uri.starts_with("data:") => {
                    decode_data_uri(uri).map_err(|m| malformed!("buffer {i}: {m}"))?
                }
                Some(uri) => {
                    let base = self
                        .base_dir
                        .ok_or(malformed!("buffer {i}: external URI {uri:?} but no directory to resolve it"))?;
                    let path =
                        asset_files::resolve_uri(base, uri, self.options).map_err(|m| malformed!("buffer {i}: {m}"))?;
                    asset_files::read_regular(&path, want).map_err(|m| malformed!("buffer {i}: {m}"))?
                }
            };
            if (data.len() as u64) < want {
                return Err(malformed!("buffer {i} is short: byteLength {want} but {} bytes available", data.len()));
            }
            // A GLB chunk pads to four bytes; past that, bytes beyond byteLength are not the buffer's.
            if data.len() as u64 > want + 3 {
                self.scene.warn(format!(
                    "buffer {i} holds {} bytes but its byteLength is {want}; the {} bytes after it are ignored",
                    data.len(),
                    data.len() as u64 - want
                ));
            }
            self.buffers.push(data);
        }
        Ok(())
    }

    /// A primitive's two texture-coordinate sets as `(u0, v0, u1, v1)` per vertex (`None`: it has
    /// neither), each checked against the vertex count and for finite values.
    fn read_uvs(&mut self, attr: &dyn Fn(Semantic) -> Option<usize>, count: usize) -> Res<Option<Vec<[f32; 4]>>> {
        let mut uv_sets = [None, None];
        for (k, set) in uv_sets.iter_mut().enumerate() {
            if let Some(a) = attr(Semantic::TexCoords(k as u32)) {
                if let Some(problem) = self.texcoord_form(a) {
                    self.scene.warn(format!("TEXCOORD_{k} (accessor {a}) {problem}"));
                }
                let (v, _) = self.read_accessor(a, &[2]).map_err(|m| malformed!("TEXCOORD_{k}: {m}"))?;
                if v.len() != 2 * count {
                    return Err(malformed!("TEXCOORD_{k} has {} elements but POSITION has {count}", v.len() / 2));
                }
                if v.iter().any(|c| !c.is_finite()) {
                    return Err(malformed!("TEXCOORD_{k} has a value that is not finite"));
                }
                *set = Some(v);
            }
        }
        Ok((uv_sets[0].is_some() || uv_sets[1].is_some()).then(|| {
            let get = |k: usize, i: usize, c: usize| uv_sets[k].as_ref().map_or(0.0, |v| v[2 * i + c]);
            (0..count).map(|i| [get(0, i, 0), get(0, i, 1), get(1, i, 0), get(1, i, 1)]).collect::<Vec<_>>()
        }))
    }

    /// What the glTF specification forbids in a texture-coordinate accessor's form (§3.7.2.1:
    /// float, or normalized unsigned byte or short; `KHR_mesh_quantization` adds the signed and
    /// unnormalized integers): read as given, with a warning.
    fn texcoord_form(&self, accessor: usize) -> Option<String> {
        use json::accessor::ComponentType as C;
        let acc = self.root.accessors.get(accessor)?;
        let Checked::Valid(json::accessor::GenericComponentType(ctype)) = acc.component_type else { return None };
        let quantized = self.root.extensions_used.iter().any(|e| e == "KHR_mesh_quantization");
        match (ctype, acc.normalized) {
            (C::F32, true) => Some("is FLOAT and normalized, which glTF forbids; read as plain floats".into()),
            (C::U32, _) => Some("is UNSIGNED_INT, which glTF does not allow for texture coordinates".into()),
            (C::U8 | C::U16 | C::I8 | C::I16, false) if !quantized => Some(
                "holds unnormalized integers, which glTF allows only under KHR_mesh_quantization (not in \
                 extensionsUsed); read as given"
                    .into(),
            ),
            (C::I8 | C::I16, true) if !quantized => {
                Some("holds signed integers, which glTF allows only under KHR_mesh_quantization; read as given".into())
            }
            _ => None,
        }
    }

    /// Refuses a scene past [`MAX_TRIANGLES`] or the memory budget once `count` more vertices and
    /// `total` triangles in all are in: about 110 bytes a vertex (scene arrays, bake, GPU copy) and
    /// 250 a triangle (indices, BVH, its triangle copies) through the bake and the upload.
    fn check_size(&self, total: u64, count: usize) -> Res<()> {
        if total > MAX_TRIANGLES {
            return Err(malformed!("the scene expands to more than {MAX_TRIANGLES} triangles"));
        }
        let vertices = (self.scene.positions.len() + count) as u64;
        let what = format!("the scene ({total} triangles, {vertices} vertices after instancing)");
        ambient_core::budget::check(&what, vertices * 110 + total * 250).map_err(|e| malformed!("{e}"))
    }

    /// A primitive's base-colour factor (white without a material), checked for finite values.
    fn base_color_factor(&self, prim: &json::mesh::Primitive) -> Res<[f32; 4]> {
        let Some(m) = prim.material else { return Ok([1.0; 4]) };
        let mat =
            self.root.materials.get(m.value()).ok_or_else(|| malformed!("material {} does not exist", m.value()))?;
        let f = mat.pbr_metallic_roughness.base_color_factor.0;
        if !f.iter().all(|c| c.is_finite()) {
            return Err(malformed!("material {}: base colour factor is not finite", m.value()));
        }
        Ok(f)
    }

    fn add_mesh(&mut self, node: usize, mesh_index: usize, world: Mat4, total: &mut u64) -> Res<()> {
        let mesh =
            self.root.meshes.get(mesh_index).ok_or(malformed!("node {node}: mesh {mesh_index} does not exist"))?;
        let normal_matrix = Mat3::from_mat4(world).inverse().transpose();
        let mirrored = Mat3::from_mat4(world).determinant() < 0.0;
        for (pi, prim) in mesh.primitives.iter().enumerate() {
            let at = |m: Malformed| malformed!("mesh {mesh_index} primitive {pi}: {m}");
            let mode = match prim.mode {
                Checked::Valid(m) => m,
                Checked::Invalid => return Err(at("invalid primitive mode".into())),
            };
            if matches!(mode, Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip) {
                self.scene.warn(at(malformed!("mode {mode:?} has no surface; skipped")).0);
                continue;
            }
            let attr = |s: Semantic| prim.attributes.get(&Checked::Valid(s)).map(|a| a.value());
            let pos_index = attr(Semantic::Positions).ok_or_else(|| at("no POSITION attribute".into()))?;
            let positions = self.read_vec(pos_index, 3).map_err(|m| at(malformed!("POSITION: {m}")))?;
            let count = positions.len();
            if let Some(i) = positions.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
                return Err(at(malformed!("POSITION {i} is not finite ({:?})", positions[i])));
            }
            let normals = match attr(Semantic::Normals) {
                Some(a) => Some(self.read_vec(a, 3).map_err(|m| at(malformed!("NORMAL: {m}")))?),
                None => None,
            };
            // A baked file's grey (`ambient bake --gltf-out`) is for engines to show, not the
            // surface's colour: the file renders as its source did.
            let bake_grey = prim.extras.as_ref().and_then(|e| {
                let v: serde_json::Value = serde_json::from_str(e.get()).ok()?;
                v.get(crate::stored::COLOR_KEY)?.as_str().map(str::to_owned)
            });
            let colors = match attr(Semantic::Colors(0)) {
                Some(a) if bake_grey.as_deref() != Some("COLOR_0") => {
                    Some(self.read_colors(a).map_err(|m| at(malformed!("COLOR_0: {m}")))?)
                }
                _ => None,
            };
            let uvs = self.read_uvs(&attr, count).map_err(at)?;
            let texture_set =
                prim.material.and_then(|m| self.scene.materials.get(m.value())?.texture.map(|t| t.tex_coord));
            if let Some(set) = texture_set.filter(|&set| attr(Semantic::TexCoords(set)).is_none()) {
                let problem = format!(
                    "its material's texture reads TEXCOORD_{set}, which it does not have (read as 0: one texel)"
                );
                self.scene.warn(at(malformed!("{problem}")).0);
            }
            for (what, len) in [("NORMAL", normals.as_ref().map(Vec::len)), ("COLOR_0", colors.as_ref().map(Vec::len))]
            {
                if let Some(len) = len.filter(|&l| l != count) {
                    return Err(at(malformed!("{what} has {len} elements but POSITION has {count}")));
                }
            }
            let stored = self.read_stored_bake(&attr_custom(prim), count, normal_matrix).map_err(at)?;
            let indices: Vec<u32> = match prim.indices {
                Some(a) => self.read_indices(a.value()).map_err(|m| at(malformed!("indices: {m}")))?,
                None => (0..count as u32).collect(),
            };
            if let Some(&bad) = indices.iter().find(|&&i| i as usize >= count) {
                return Err(at(malformed!("index {bad} is out of range for {count} vertices")));
            }
            let world_pos: Vec<Vec3> = positions.iter().map(|p| world.transform_point3(Vec3::from(*p))).collect();
            // f32 world coordinates beyond this cannot hold the geometry (their spacing passes 1e11)
            // nor the camera and distance arithmetic built on them.
            let limit = ambient_core::camera::MAX_COORDINATE;
            if let Some(i) = world_pos.iter().position(|p| !(p.is_finite() && p.abs().max_element() <= limit)) {
                return Err(at(malformed!(
                    "vertex {i} lies at ({:e}, {:e}, {:e}) in the world (node {node}'s transform applied), beyond \
                     the {limit:e} that f32 coordinates can work with",
                    world_pos[i].x,
                    world_pos[i].y,
                    world_pos[i].z
                )));
            }
            let (triangles, skipped) = surface_triangles(mode, &indices, &world_pos, mirrored);
            if skipped > 0 {
                self.scene.warn(at(malformed!("{skipped} degenerate triangles skipped")).0);
            }
            *total += triangles.len() as u64;
            self.check_size(*total, count)?;
            let normals = normals.map(|ns| ns.iter().map(|n| normal_matrix * Vec3::from(*n)).collect());
            let base_color = self.base_color_factor(prim).map_err(at)?;
            self.scene.push_instance_uv((node, mesh_index, pi), world_pos, normals, colors, uvs, triangles, base_color);
            self.stored.push(stored);
            if let Some(inst) = self.scene.instances.last_mut() {
                inst.world = world.to_cols_array();
                inst.material = prim.material.map(|m| m.value() as u32);
            }
        }
        Ok(())
    }
}

/// Triangles of a primitive from its index list, as the glTF specification orders them.
fn assemble(mode: Mode, idx: &[u32]) -> Vec<[u32; 3]> {
    match mode {
        Mode::Triangles => idx.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        Mode::TriangleStrip => (0..idx.len().saturating_sub(2))
            .map(|i| if i % 2 == 0 { [idx[i], idx[i + 1], idx[i + 2]] } else { [idx[i], idx[i + 2], idx[i + 1]] })
            .collect(),
        Mode::TriangleFan => (1..idx.len().saturating_sub(1)).map(|i| [idx[i], idx[i + 1], idx[0]]).collect(),
        _ => Vec::new(),
    }
}

/// The triangles of a primitive's `indices` in `mode`, without the degenerate ones (repeated
/// corners, zero area in the world), wound counter-clockwise in the world where the transform
/// mirrors; and how many were left out.
fn surface_triangles(mode: Mode, indices: &[u32], world_pos: &[Vec3], mirrored: bool) -> (Vec<[u32; 3]>, usize) {
    let mut triangles = assemble(mode, indices);
    let before = triangles.len();
    triangles.retain(|t| {
        let [a, b, c] = t.map(|i| world_pos[i as usize]);
        t[0] != t[1] && t[1] != t[2] && t[0] != t[2] && (b - a).cross(c - a).length_squared() > 0.0
    });
    if mirrored {
        // A mirroring transform flips the handedness: swap two corners so front faces stay counter-clockwise.
        for t in &mut triangles {
            t.swap(1, 2);
        }
    }
    let skipped = before - triangles.len();
    (triangles, skipped)
}

/// The node's local transform: its matrix, else translation · rotation · scale.
pub(crate) fn node_matrix(node: &json::Node) -> Res<Mat4> {
    if let Some(m) = node.matrix {
        return Ok(Mat4::from_cols_array(&m));
    }
    let t = node.translation.map_or(Vec3::ZERO, Vec3::from);
    let s = node.scale.map_or(Vec3::ONE, Vec3::from);
    let r = match node.rotation {
        Some(q) => {
            let q = Quat::from_array(q.0);
            if !q.is_finite() || q.length_squared() == 0.0 {
                return Err("rotation is not a unit quaternion".into());
            }
            q.normalize()
        }
        None => Quat::IDENTITY,
    };
    Ok(Mat4::from_scale_rotation_translation(s, r, t))
}
