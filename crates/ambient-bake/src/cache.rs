//! Bake files and the bake cache.
//!
//! A bake file is little-endian binary:
//!
//! | bytes | content |
//! |---|---|
//! | 8 | magic `AMBBAKE\0` |
//! | 4 | format version ([`FORMAT_VERSION`]) |
//! | 16 | key: XXH3-128 of the scene geometry and the resolved bake settings ([`key`]) |
//! | 4 | rays per vertex |
//! | 8 | vertex count `n` |
//! | 160 n | `n` × [`BakedVertex`] (`v_u, v_c, bx, by, bz, cos α`, then per cap `ax, ay, az, cos α_k`, then `s`, then the 25 `B_lm`, as f32) |
//! | 8 | XXH3-64 of everything before |
//!
//! A file that is short, long, fails its checksum, or whose key or vertex count do not match the scene
//! and settings is refused with a [`CacheError`] saying which; the caller warns and bakes again.

use std::path::{Path, PathBuf};

use xxhash_rust::xxh3::{Xxh3, xxh3_64};

use crate::bake::{BakedVertex, ValidSettings};
use ambient_scene::scene::Scene;

/// Bumped whenever the file layout or the bake's algorithm changes what a key maps to.
pub const FORMAT_VERSION: u32 = 9;
const MAGIC: &[u8; 8] = b"AMBBAKE\0";
const HEADER: usize = 8 + 4 + 16 + 4 + 8;
const RECORD: usize = std::mem::size_of::<BakedVertex>();

/// Why a bake file was not used.
#[derive(Debug, thiserror::Error)]
pub enum CacheError {
    /// The file does not exist.
    #[error("{}: no such bake file", .0.display())]
    Missing(PathBuf),
    /// It could not be read or written.
    #[error("{}: {err}", .0.display(), err = .1)]
    Io(PathBuf, std::io::Error),
    /// It is not a bake file, or it is damaged.
    #[error("{}: corrupt bake file: {why}", .0.display(), why = .1)]
    Corrupt(PathBuf, String),
    /// It is intact but belongs to another scene or other settings.
    #[error("{}: stale bake file: {why}", .0.display(), why = .1)]
    Stale(PathBuf, String),
}

/// The cache key of baking `scene` with `settings`: geometry (positions, normals, triangles), the
/// resolved settings (the scene-relative default offset made explicit), and the format version.
pub fn key(scene: &Scene, settings: &ValidSettings) -> u128 {
    let mut h = Xxh3::new();
    h.update(MAGIC);
    h.update(&FORMAT_VERSION.to_le_bytes());
    h.update(&(scene.positions.len() as u64).to_le_bytes());
    for v in scene.positions.iter().chain(&scene.normals) {
        for c in v.to_array() {
            h.update(&c.to_le_bytes());
        }
    }
    h.update(&(scene.triangles.len() as u64).to_le_bytes());
    for t in &scene.triangles {
        for i in t {
            h.update(&i.to_le_bytes());
        }
    }
    // Alpha-tested surfaces occlude where their texture is solid: what decides that is part of the
    // key (nothing is added for scenes without them, so their keys are unchanged).
    if scene.has_masks() {
        h.update(b"alpha-mask");
        for inst in &scene.instances {
            let m = scene.material_of(inst);
            h.update(&[m.alpha_mode as u8]);
            h.update(&m.alpha_cutoff.to_le_bytes());
            for c in m.base_color {
                h.update(&c.to_le_bytes());
            }
            if let Some(t) = m.texture {
                h.update(format!("{t:?}").as_bytes());
                h.update(&scene.images[t.image as usize].rgba);
            }
        }
        for c in scene.uvs.iter().flatten().chain(scene.colors.iter().flatten()) {
            h.update(&c.to_le_bytes());
        }
    }
    h.update(&settings.rays.to_le_bytes());
    h.update(&settings.max_distance.unwrap_or(f32::INFINITY).to_le_bytes());
    h.update(&settings.resolved_offset(scene).to_le_bytes());
    h.update(&settings.max_edge.unwrap_or(0.0).to_le_bytes());
    h.digest128()
}

/// Serialises a bake.
pub fn encode(key: u128, rays: u32, vertices: &[BakedVertex]) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER + RECORD * vertices.len() + 8);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&key.to_le_bytes());
    out.extend_from_slice(&rays.to_le_bytes());
    out.extend_from_slice(&(vertices.len() as u64).to_le_bytes());
    // The record's floats in field order (`BakedVertex` is `repr(C)`, all `f32`), little-endian.
    for x in bytemuck::cast_slice::<BakedVertex, f32>(vertices) {
        out.extend_from_slice(&x.to_le_bytes());
    }
    let sum = xxh3_64(&out);
    out.extend_from_slice(&sum.to_le_bytes());
    out
}

/// Parses a bake file, checking its integrity and that it is the bake of `key` with `vertices` vertices.
pub fn decode(path: &Path, bytes: &[u8], key: u128, vertices: usize) -> Result<Vec<BakedVertex>, CacheError> {
    let corrupt = |m: String| CacheError::Corrupt(path.to_owned(), m);
    if bytes.len() < HEADER + 8 || &bytes[..8] != MAGIC {
        return Err(corrupt("not a bake file (bad magic or too short)".into()));
    }
    let (body, sum) = bytes.split_at(bytes.len() - 8);
    let u32_at = |o: usize| u32::from_le_bytes([body[o], body[o + 1], body[o + 2], body[o + 3]]);
    let version = u32_at(8);
    if version != FORMAT_VERSION {
        return Err(CacheError::Stale(path.to_owned(), format!("format version {version}, expected {FORMAT_VERSION}")));
    }
    let mut k = [0u8; 16];
    k.copy_from_slice(&body[12..28]);
    let mut n = [0u8; 8];
    n.copy_from_slice(&body[32..40]);
    let n = u64::from_le_bytes(n);
    let expected_len = (n as u128) * RECORD as u128 + HEADER as u128;
    if body.len() as u128 != expected_len {
        return Err(corrupt(format!("{} bytes of data for {n} vertices (truncated or padded)", body.len())));
    }
    let mut s = [0u8; 8];
    s.copy_from_slice(sum);
    if xxh3_64(body) != u64::from_le_bytes(s) {
        return Err(corrupt("checksum mismatch".into()));
    }
    if u128::from_le_bytes(k) != key {
        return Err(CacheError::Stale(path.to_owned(), "made from another scene or other bake settings".into()));
    }
    if n as usize != vertices {
        return Err(CacheError::Stale(path.to_owned(), format!("{n} vertices, the scene has {vertices}")));
    }
    let f = |o: usize| f32::from_le_bytes([body[o], body[o + 1], body[o + 2], body[o + 3]]);
    let out: Vec<BakedVertex> = (0..vertices)
        .map(|i| {
            let o = HEADER + i * RECORD;
            BakedVertex {
                v_u: f(o),
                v_c: f(o + 4),
                bent: [f(o + 8), f(o + 12), f(o + 16)],
                cos_alpha: f(o + 20),
                caps: [0, 1].map(|k| std::array::from_fn(|j| f(o + 24 + 16 * k + 4 * j))),
                mix: f(o + 56),
                blocked_sh: std::array::from_fn(|k| f(o + 60 + 4 * k)),
            }
        })
        .collect();
    if let Some(i) = out.iter().position(|v| {
        let vals = [v.v_u, v.v_c, v.cos_alpha, v.caps[0][3], v.caps[1][3]];
        !vals.iter().all(|x| (0.0..=1.0).contains(x))
            || !(0.0..=2.0).contains(&v.mix)
            || !v.bent.iter().chain(&v.caps[0][..3]).chain(&v.caps[1][..3]).all(|x| x.is_finite())
            // The estimate (1/π) Σ c_i z_i |Y_lm(ω_i)| is at most (K / K_c) max |Y_lm| < 2.
            || !v.blocked_sh.iter().all(|x| x.abs() <= 2.0)
    }) {
        return Err(corrupt(format!("vertex {i} holds values out of range")));
    }
    Ok(out)
}

/// Reads a bake file. Only a regular file of exactly the size a bake of `vertices` has is read, so
/// a FIFO, a device or an oversized file in its place is refused without blocking or allocating.
pub fn read(path: &Path, key: u128, vertices: usize) -> Result<Vec<BakedVertex>, CacheError> {
    let meta = std::fs::metadata(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => CacheError::Missing(path.to_owned()),
        _ => CacheError::Io(path.to_owned(), e),
    })?;
    if !meta.is_file() {
        return Err(CacheError::Corrupt(path.to_owned(), "not a regular file".into()));
    }
    let expected = (vertices as u128) * RECORD as u128 + HEADER as u128 + 8;
    if u128::from(meta.len()) != expected {
        // Only the header is read: it tells a bake of another scene from a damaged file.
        let head = ambient_scene::asset_files::read_regular(path, meta.len().min(HEADER as u64)).unwrap_or_default();
        if head.len() == HEADER && &head[..8] == MAGIC {
            let version = u32::from_le_bytes([head[8], head[9], head[10], head[11]]);
            let mut n = [0u8; 8];
            n.copy_from_slice(&head[32..40]);
            let n = u64::from_le_bytes(n);
            if version != FORMAT_VERSION {
                return Err(CacheError::Stale(
                    path.to_owned(),
                    format!("format version {version}, expected {FORMAT_VERSION}"),
                ));
            }
            if n != vertices as u64 && u128::from(meta.len()) == u128::from(n) * RECORD as u128 + HEADER as u128 + 8 {
                return Err(CacheError::Stale(path.to_owned(), format!("{n} vertices, the scene has {vertices}")));
            }
        }
        return Err(CacheError::Corrupt(
            path.to_owned(),
            format!("{} bytes, a bake of {vertices} vertices has {expected} (truncated or padded)", meta.len()),
        ));
    }
    let bytes = ambient_scene::asset_files::read_regular(path, meta.len()).map_err(|e| match e {
        ambient_scene::asset_files::AssetFileError::Io { source, .. } => CacheError::Io(path.to_owned(), source),
        other => CacheError::Corrupt(path.to_owned(), other.to_string()),
    })?;
    decode(path, &bytes, key, vertices)
}

/// Writes a bake file atomically (a temporary file in the same folder, then a rename), creating the folder.
pub fn write(path: &Path, key: u128, rays: u32, vertices: &[BakedVertex]) -> Result<(), CacheError> {
    // A link planted in the cache folder is replaced, never written through.
    ambient_core::atomic::replace(path, &encode(key, rays, vertices))
        .map_err(|e| CacheError::Io(path.to_owned(), e.source))
}

/// The cache folder: `$AMBIENT_CACHE_DIR`, else the platform cache folder's `ambient/bakes`
/// (`$XDG_CACHE_HOME` or `~/.cache` on Linux); `None` when there is neither.
pub fn cache_dir() -> Option<PathBuf> {
    if let Some(d) = std::env::var_os("AMBIENT_CACHE_DIR").filter(|d| !d.is_empty()) {
        return Some(PathBuf::from(d));
    }
    dirs::cache_dir().map(|d| d.join("ambient").join("bakes"))
}

/// The cache file of a key.
pub fn cache_path(dir: &Path, key: u128) -> PathBuf {
    dir.join(format!("{key:032x}.bake"))
}

/// What [`bake_cached`] did.
#[derive(Clone, Debug, PartialEq)]
pub enum CacheOutcome {
    /// The cached bake was used.
    Hit(PathBuf),
    /// A fresh bake; `stored` is where it was cached (`None`: caching off or the write failed).
    Baked {
        /// Why the cache was not used (`None` when there was simply nothing cached).
        reason: Option<String>,
        /// Where the new bake was stored.
        stored: Option<PathBuf>,
    },
}

/// [`crate::bake::bake`] through the cache in `dir` (`None`: no caching). With `reuse` false the cached
/// entry is not read but still replaced. A corrupt, truncated or stale entry is logged as a warning,
/// reported in the outcome and replaced; a cache that cannot be written is a warning too, never a
/// failed bake.
pub fn bake_cached(
    scene: &Scene,
    settings: &ValidSettings,
    dir: Option<&Path>,
    reuse: bool,
    progress: &(dyn Fn(usize, usize) -> bool + Sync),
) -> Result<(crate::bake::Bake, CacheOutcome), crate::bake::BakeError> {
    let k = key(scene, settings);
    let mut reason = None;
    if let Some(dir) = dir.filter(|_| reuse) {
        let path = cache_path(dir, k);
        match read(&path, k, scene.vertex_count()) {
            Ok(vertices) => {
                let stats = crate::bake::BakeStats {
                    vertices: vertices.len(),
                    triangles: scene.triangles.len(),
                    ..Default::default()
                };
                return Ok((crate::bake::Bake { vertices, stats }, CacheOutcome::Hit(path)));
            }
            Err(CacheError::Missing(_)) => {}
            Err(e) => {
                log::warn!("{e}; baking again");
                reason = Some(e.to_string());
            }
        }
    }
    let bake = crate::bake::bake(scene, settings, progress)?;
    let stored = dir.and_then(|dir| {
        let path = cache_path(dir, k);
        match write(&path, k, settings.rays, &bake.vertices) {
            Ok(()) => Some(path),
            Err(e) => {
                log::warn!("could not cache the bake: {e}");
                None
            }
        }
    });
    Ok((bake, CacheOutcome::Baked { reason, stored }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Vec<BakedVertex> {
        (0..10)
            .map(|i| {
                let x = i as f32 / 10.0;
                BakedVertex {
                    v_u: x,
                    v_c: x * x,
                    bent: [0.0, 1.0, 0.0],
                    cos_alpha: 1.0 - x,
                    caps: [[0.0, 1.0, 0.0, 1.0 - x], [0.0, 0.0, 1.0, x]],
                    mix: 2.0 * x,
                    blocked_sh: std::array::from_fn(|k| x * 0.1 * k as f32 - 0.3),
                }
            })
            .collect()
    }

    #[test]
    fn round_trip_and_every_kind_of_damage_is_named() {
        let p = Path::new("x.bake");
        let v = sample();
        let bytes = encode(42, 64, &v);
        assert_eq!(decode(p, &bytes, 42, 10).unwrap(), v);
        assert!(matches!(decode(p, &bytes, 43, 10), Err(CacheError::Stale(..))));
        assert!(matches!(decode(p, &bytes, 42, 11), Err(CacheError::Stale(..))));
        for cut in [0, 7, HEADER, bytes.len() - 1] {
            assert!(matches!(decode(p, &bytes[..cut], 42, 10), Err(CacheError::Corrupt(..))), "cut at {cut}");
        }
        let mut longer = bytes.clone();
        longer.extend_from_slice(&[0; 24]);
        assert!(matches!(decode(p, &longer, 42, 10), Err(CacheError::Corrupt(..))));
        // Every single-bit flip is caught (by the magic, version, length or checksum).
        for byte in 0..bytes.len() {
            for bit in 0..8 {
                let mut b = bytes.clone();
                b[byte] ^= 1 << bit;
                assert!(decode(p, &b, 42, 10).is_err(), "flip of bit {bit} in byte {byte} went unnoticed");
            }
        }
    }

    #[test]
    fn write_then_read_and_missing_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sub").join("a.bake");
        assert!(matches!(read(&path, 1, 10), Err(CacheError::Missing(_))));
        write(&path, 1, 8, &sample()).unwrap();
        assert_eq!(read(&path, 1, 10).unwrap(), sample());
    }
}
