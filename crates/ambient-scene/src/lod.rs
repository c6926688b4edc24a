//! The level-of-detail build: a cluster hierarchy over the scene's own vertices
//! ([`ambient_core::lod`] is the contract and the per-frame choice), and its cache.
//!
//! Per surface, meshoptimizer's `clusterlod` (the `meshopt` crate) splits the triangles into
//! clusters of at most [`CLUSTER_TRIANGLES`], groups neighbouring clusters, simplifies each group to
//! about half with the group's outer border locked (so that groups at different levels meet without
//! cracks), splits the result into new clusters, and repeats on those until nothing simplifies. Every
//! cluster indexes the same vertices, so the per-vertex bake is reused as it is. The simplifier is
//! told the vertex attributes the renderer interpolates — `V_u`, `V_c` (what the diffuse models
//! show), the normal and `TEXCOORD_0` — so that a flat floor whose occlusion varies keeps the vertices
//! that carry the variation; discontinuities of the normal and the texture coordinates (seams) are
//! kept. The errors are meshoptimizer's (world units; the attributes weighed so that a difference of
//! 1 counts as [`ATTRIBUTE_SCALE`] of the extent of the part being simplified), accumulated up the
//! hierarchy so that they are monotone.
//!
//! Written by hand: only the culling bounds (a sphere and a cone of face normals per cluster, which
//! `meshopt`'s cluster bounds compute only for clusters of at most 512 triangles and without the
//! exact sphere–cone test `ambient_core::lod` uses) and the cache file.
//!
//! The cache file (`<key>.lod` beside the bakes) is little-endian: magic `AMBLOD\0\0`, format
//! version, the 128-bit key (geometry, the attributes above, the build's constants), counts, the
//! clusters and the indices, then an XXH3-64 of everything before. A file that fails any check is
//! rebuilt with a warning.

use std::path::{Path, PathBuf};

use ambient_core::baked::BakedVertex;
use ambient_core::lod::{Cluster, ErrorBounds, LodMesh};
use glam::Vec3;
use xxhash_rust::xxh3::{Xxh3, xxh3_64};

/// Most triangles in a cluster.
pub const CLUSTER_TRIANGLES: usize = 128;
/// World units an attribute difference of 1 counts as, as a fraction of the extent of the part
/// being simplified.
pub const ATTRIBUTE_SCALE: f32 = 1.0;
/// Bumped whenever the build or the file layout changes what a key maps to.
pub const FORMAT_VERSION: u32 = 2;
const MAGIC: &[u8; 8] = b"AMBLOD\0\0";

/// What the build reads: the scene's vertices and triangles, the bake, and each triangle's surface.
pub struct LodInput<'a> {
    /// World positions.
    pub positions: &'a [Vec3],
    /// Unit normals.
    pub normals: &'a [Vec3],
    /// `TEXCOORD_0` and `_1` per vertex (may be empty).
    pub uvs: &'a [[f32; 4]],
    /// The bake, one per vertex.
    pub baked: &'a [BakedVertex],
    /// The triangles.
    pub triangles: &'a [[u32; 3]],
    /// Each triangle's surface.
    pub surface_of: &'a [u32],
}

/// Why a LOD cache file was not used.
#[derive(Debug, thiserror::Error)]
pub enum LodCacheError {
    /// It could not be read or written.
    #[error("{}: {err}", .0.display(), err = .1)]
    Io(PathBuf, std::io::Error),
    /// It is damaged or belongs to another scene.
    #[error("{}: unusable LOD file: {why}", .0.display(), why = .1)]
    Unusable(PathBuf, String),
}

const ATTRIBUTES: usize = 7;

impl LodInput<'_> {
    fn attributes(&self, v: usize) -> [f32; ATTRIBUTES] {
        let b = self.baked.get(v).copied().unwrap_or_default();
        let n = self.normals.get(v).copied().unwrap_or(Vec3::ZERO);
        let uv = self.uvs.get(v).copied().unwrap_or_default();
        [b.v_u, b.v_c, n.x, n.y, n.z, uv[0], uv[1]]
    }

    /// The cache key: every input the build reads and its constants.
    pub fn key(&self) -> u128 {
        let mut h = Xxh3::new();
        h.update(MAGIC);
        h.update(&FORMAT_VERSION.to_le_bytes());
        for c in [CLUSTER_TRIANGLES as f32, ATTRIBUTE_SCALE] {
            h.update(&c.to_le_bytes());
        }
        h.update(&(self.positions.len() as u64).to_le_bytes());
        for (v, p) in self.positions.iter().enumerate() {
            h.update(bytemuck::cast_slice(&p.to_array()));
            h.update(bytemuck::cast_slice(&self.attributes(v)));
        }
        h.update(&(self.triangles.len() as u64).to_le_bytes());
        h.update(bytemuck::cast_slice(self.triangles));
        h.update(bytemuck::cast_slice(self.surface_of));
        h.digest128()
    }
}

/// Builds the cluster hierarchy. Deterministic.
pub fn build(input: &LodInput) -> LodMesh {
    let surface = |t: usize| input.surface_of.get(t).copied().unwrap_or(0);
    let mut order: Vec<u32> = (0..input.triangles.len() as u32).collect();
    order.sort_by_key(|&t| surface(t as usize));
    let mut built = LodMesh::default();
    for run in order.chunk_by(|&a, &b| surface(a as usize) == surface(b as usize)) {
        build_surface(input, run, surface(run[0] as usize), &mut built);
    }
    // Per surface the original clusters first, so that the original triangles are one run each.
    let mut clusters = std::mem::take(&mut built.clusters);
    clusters.sort_by_key(|c| (c.surface, c.own.is_some()));
    let mut mesh = LodMesh { indices: Vec::with_capacity(built.indices.len()), clusters: Vec::new() };
    for mut c in clusters {
        let first = mesh.indices.len() as u32;
        mesh.indices.extend_from_slice(&built.indices[c.first as usize..(c.first + c.count) as usize]);
        c.first = first;
        mesh.clusters.push(c);
    }
    mesh
}

/// The hierarchy of one surface's triangles, appended to `mesh`.
fn build_surface(input: &LodInput, tris: &[u32], surface: u32, mesh: &mut LodMesh) {
    // Local vertices, so the work is proportional to the surface, not the mesh.
    let mut global: Vec<u32> = tris.iter().flat_map(|&t| input.triangles[t as usize]).collect();
    global.sort_unstable();
    global.dedup();
    let local_of = |v: u32| global.binary_search(&v).unwrap_or(0) as u32;
    let indices: Vec<u32> = tris.iter().flat_map(|&t| input.triangles[t as usize]).map(local_of).collect();
    let positions: Vec<u8> =
        global.iter().flat_map(|&v| input.positions[v as usize].to_array()).flat_map(f32::to_le_bytes).collect();
    let attributes: Vec<f32> = global.iter().flat_map(|&v| input.attributes(v as usize)).collect();
    let Ok(adapter) = meshopt::VertexDataAdapter::new(&positions, 12, 0) else { return };
    // The simplifier weighs attributes in units of the simplified part's extent (its `Sparse` mode).
    let w = ATTRIBUTE_SCALE;
    let weights = [w, w, 0.5 * w, 0.5 * w, 0.5 * w, w, w];
    let mut clod = meshopt::ClodMesh::new(&indices, &adapter);
    clod.vertex_attributes = &attributes;
    clod.vertex_attributes_stride = ATTRIBUTES * 4;
    clod.attribute_weights = &weights;
    // Normals and texture coordinates may be discontinuous (seams): those stay.
    clod.attribute_protect_mask = 0b111_1100;
    let mut config = meshopt::clod_default_config(CLUSTER_TRIANGLES);
    // The attribute error as it is: clamped to the positional error, a floor whose occlusion varies
    // would simplify as if it did not.
    config.simplify_error_clamped = false;
    let bounds = |b: &meshopt::ClodBounds| ErrorBounds {
        center: Vec3::from(b.center),
        radius: b.radius,
        error: if b.error.is_finite() && b.error < f32::MAX { b.error } else { f32::INFINITY },
    };
    let mut groups: Vec<ErrorBounds> = Vec::new();
    meshopt::clod_build(config, &clod, |group, clusters| {
        let parent = bounds(&group.simplified);
        for c in clusters {
            let own = usize::try_from(c.refined).ok().and_then(|g| groups.get(g).copied());
            let ix: Vec<u32> = c.indices.iter().map(|&i| global[i as usize]).collect();
            let (center, radius) = bounding_sphere(input.positions, &ix);
            let (cone_axis, cone_cos) = normal_cone(input.positions, &ix);
            mesh.clusters.push(Cluster {
                surface,
                first: mesh.indices.len() as u32,
                count: ix.len() as u32,
                center,
                radius,
                cone_axis,
                cone_cos,
                parent,
                own,
            });
            mesh.indices.extend_from_slice(&ix);
        }
        groups.push(parent);
        groups.len() as i32 - 1
    });
}

/// A sphere around the vertices `ix` refers to: the centre of their box and the farthest one.
fn bounding_sphere(positions: &[Vec3], ix: &[u32]) -> (Vec3, f32) {
    let (lo, hi) = ix.iter().fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &i| {
        (lo.min(positions[i as usize]), hi.max(positions[i as usize]))
    });
    let center = 0.5 * (lo + hi);
    let radius = ix.iter().map(|&i| (positions[i as usize] - center).length()).fold(0.0f32, f32::max);
    // A little slack for the rounding of the distance and of the shader's transform.
    (center, radius * (1.0 + 1e-5) + 1e-7)
}

/// A cone around the face normals of the triangles `ix` (degenerate ones skipped): the normalised
/// mean and the least cosine to it; `cos = −1` (no culling) when the mean vanishes.
fn normal_cone(positions: &[Vec3], ix: &[u32]) -> (Vec3, f32) {
    let normals: Vec<Vec3> = ix
        .chunks_exact(3)
        .filter_map(|t| {
            let [a, b, c] = [0, 1, 2].map(|k| positions[t[k] as usize]);
            (b - a).cross(c - a).try_normalize()
        })
        .collect();
    let Some(axis) = normals.iter().copied().sum::<Vec3>().try_normalize() else {
        return (Vec3::Z, -1.0);
    };
    let cos = normals.iter().map(|n| n.dot(axis)).fold(1.0f32, f32::min);
    // Rounding in the normals: shrink the cosine a little (a wider cone culls less).
    (axis, if cos > 0.0 { (cos - 1e-4).max(0.0) } else { -1.0 })
}

/// The cache file of `key` in `dir`.
pub fn cache_path(dir: &Path, key: u128) -> PathBuf {
    dir.join(format!("{key:032x}.lod"))
}

/// Serialises a LOD mesh.
pub fn encode(key: u128, mesh: &LodMesh) -> Vec<u8> {
    let mut out = Vec::new();
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&key.to_le_bytes());
    out.extend_from_slice(&(mesh.clusters.len() as u64).to_le_bytes());
    out.extend_from_slice(&(mesh.indices.len() as u64).to_le_bytes());
    let none = ErrorBounds { center: Vec3::ZERO, radius: -1.0, error: 0.0 };
    for c in &mesh.clusters {
        for u in [c.surface, c.first, c.count] {
            out.extend_from_slice(&u.to_le_bytes());
        }
        let own = c.own.unwrap_or(none);
        let floats = [
            c.center.x,
            c.center.y,
            c.center.z,
            c.radius,
            c.cone_axis.x,
            c.cone_axis.y,
            c.cone_axis.z,
            c.cone_cos,
            c.parent.center.x,
            c.parent.center.y,
            c.parent.center.z,
            c.parent.radius,
            c.parent.error,
            own.center.x,
            own.center.y,
            own.center.z,
            own.radius,
            own.error,
        ];
        for x in floats {
            out.extend_from_slice(&x.to_le_bytes());
        }
    }
    for i in &mesh.indices {
        out.extend_from_slice(&i.to_le_bytes());
    }
    let sum = xxh3_64(&out);
    out.extend_from_slice(&sum.to_le_bytes());
    out
}

const CLUSTER_RECORD: usize = 12 + 18 * 4;

/// Parses a LOD file, checking its integrity, its key and that it fits a mesh of `vertices` vertices.
pub fn decode(path: &Path, bytes: &[u8], key: u128, vertices: usize) -> Result<LodMesh, LodCacheError> {
    let bad = |m: &str| LodCacheError::Unusable(path.to_owned(), m.to_owned());
    if bytes.len() < 8 + 4 + 16 + 16 + 8 || &bytes[..8] != MAGIC {
        return Err(bad("not a LOD file (bad magic or too short)"));
    }
    let (body, sum) = bytes.split_at(bytes.len() - 8);
    if xxh3_64(body).to_le_bytes() != sum {
        return Err(bad("checksum mismatch"));
    }
    let u32_of = |s: &[u8]| u32::from_le_bytes([s[0], s[1], s[2], s[3]]);
    let u64_of = |s: &[u8]| {
        let mut b = [0u8; 8];
        b.copy_from_slice(&s[..8]);
        u64::from_le_bytes(b)
    };
    if u32_of(&body[8..12]) != FORMAT_VERSION {
        return Err(bad("another format version"));
    }
    let mut k = [0u8; 16];
    k.copy_from_slice(&body[12..28]);
    if u128::from_le_bytes(k) != key {
        return Err(bad("built for another scene"));
    }
    let (clusters, indices) = (u64_of(&body[28..36]), u64_of(&body[36..44]));
    // The file's size must be exactly what the counts say, before anything is allocated.
    let expected = 44u128 + u128::from(clusters) * CLUSTER_RECORD as u128 + u128::from(indices) * 4;
    if expected != body.len() as u128 {
        return Err(bad("truncated or padded"));
    }
    let (records, index_bytes) = body[44..].split_at(clusters as usize * CLUSTER_RECORD);
    let mut mesh = LodMesh { indices: Vec::with_capacity(indices as usize), clusters: Vec::new() };
    for r in records.chunks_exact(CLUSTER_RECORD) {
        let (surface, first, count) = (u32_of(&r[0..4]), u32_of(&r[4..8]), u32_of(&r[8..12]));
        let f: Vec<f32> = r[12..].chunks_exact(4).map(|s| f32::from_bits(u32_of(s))).collect();
        let finite = f[..12].iter().chain(&f[13..17]).all(|x| x.is_finite());
        if !finite
            || u64::from(first) + u64::from(count) > indices
            || count % 3 != 0
            || f[12].is_nan()
            || f[17].is_nan()
        {
            return Err(bad("a cluster out of range"));
        }
        let own =
            (f[16] >= 0.0).then(|| ErrorBounds { center: Vec3::new(f[13], f[14], f[15]), radius: f[16], error: f[17] });
        mesh.clusters.push(Cluster {
            surface,
            first,
            count,
            center: Vec3::new(f[0], f[1], f[2]),
            radius: f[3],
            cone_axis: Vec3::new(f[4], f[5], f[6]),
            cone_cos: f[7],
            parent: ErrorBounds { center: Vec3::new(f[8], f[9], f[10]), radius: f[11], error: f[12] },
            own,
        });
    }
    for s in index_bytes.chunks_exact(4) {
        let i = u32_of(s);
        if i as usize >= vertices {
            return Err(bad("an index past the vertices"));
        }
        mesh.indices.push(i);
    }
    Ok(mesh)
}

/// The LOD mesh of `input`, from the cache in `dir` when it holds a usable one, else built (and
/// stored there). Problems with the cache are warnings; the build never fails.
pub fn build_cached(input: &LodInput, dir: Option<&Path>) -> LodMesh {
    let key = input.key();
    let path = dir.map(|d| cache_path(d, key));
    if let Some(path) = &path {
        match std::fs::metadata(path) {
            Ok(meta) if meta.is_file() => {
                match crate::asset_files::read_regular(path, meta.len())
                    .map_err(|e| LodCacheError::Unusable(path.clone(), e.to_string()))
                    .and_then(|bytes| decode(path, &bytes, key, input.positions.len()))
                {
                    Ok(mesh) => return mesh,
                    Err(e) => log::warn!("{e}; building the levels of detail again"),
                }
            }
            Ok(_) => log::warn!("{}: not a regular file; building the levels of detail again", path.display()),
            Err(_) => {}
        }
    }
    let mesh = build(input);
    if let Some(path) = &path
        && let Err(e) = ambient_core::atomic::replace(path, &encode(key, &mesh))
    {
        log::warn!("could not cache the levels of detail: {}", LodCacheError::Io(path.clone(), e.source));
    }
    mesh
}
