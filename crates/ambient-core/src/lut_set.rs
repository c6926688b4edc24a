//! A table's files as one set: each file `ambient lut` writes carries the set's id, and a reader
//! that finds files of two runs in one folder refuses them by name.
//!
//! The id is the xxh3-64 hash of the table's f32 texels (little-endian), as 16 hexadecimal digits:
//! two runs that make the same table make the same id, and any change of size, mapping or texel
//! makes another. Where each file keeps it:
//!
//! | file | where |
//! |---|---|
//! | `BASE.json` | the field `set_id` |
//! | `BASE.f32` | nothing: its texels hash to the id |
//! | `BASE.exr` | the header's text attribute `ambientSetId` |
//! | `BASE.ktx2` | the key/value entry `ambient.setId` (a NUL-terminated string) |
//! | `BASE.dds` | the header's reserved words (`dwReserved1`, bytes 32–51 of the file): `AMBS` and the 16 digits |
//! | `--header` `.h` / `.wgsl` | a comment, and in C `#define BASE_SET_ID "…"` |
//!
//! DDS has no place for metadata; `dwReserved1` is where tools put theirs (NVIDIA's texture tools
//! write their tag in its last two words, so the first five are left to others).
//!
//! The KTX2 and DDS ids are read here from the files' first bytes (two header words and one
//! key/value entry; twenty bytes at a fixed offset) rather than through the `ktx2` and `ddsfile`
//! readers: those parse and check the whole file, and `ddsfile` keeps the reserved words private.
//! The tests read the written files back with both crates.

use std::path::{Path, PathBuf};

/// The EXR header attribute holding the id.
pub const EXR_ATTRIBUTE: &str = "ambientSetId";
/// The KTX2 key holding the id.
pub const KTX2_KEY: &str = "ambient.setId";
/// The tag before the id in a DDS header's reserved words.
pub const DDS_TAG: &[u8; 4] = b"AMBS";
/// Where the DDS tag starts: after the magic (4 bytes) and seven header words.
pub const DDS_OFFSET: usize = 4 + 7 * 4;

/// The set id of a table with these texels.
pub fn id(values: &[f32]) -> String {
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    format!("{:016x}", xxhash_rust::xxh3::xxh3_64(&bytes))
}

/// Why a folder's files are not one set.
#[derive(Debug, thiserror::Error)]
pub enum SetError {
    /// A file of the set could not be read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        source: std::io::Error,
    },
    /// A file carries another id, or none.
    #[error(
        "{}: not of the table {} describes ({}; its set id is {expected}): the folder mixes files of two runs of `ambient lut`; generate the table again into an empty folder",
        path.display(), json.display(), found.as_deref().map_or("it carries no set id".to_owned(), |f| format!("this file's is {f}"))
    )]
    Mixed {
        /// The file that does not belong.
        path: PathBuf,
        /// The metadata file whose id it should carry.
        json: PathBuf,
        /// Its id, if it carries one.
        found: Option<String>,
        /// The metadata's id.
        expected: String,
    },
}

/// The id a KTX2 file's key/value data holds under [`KTX2_KEY`].
fn ktx2_id(bytes: &[u8]) -> Option<String> {
    let word = |at: usize| bytes.get(at..at + 4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize);
    let (offset, length) = (word(56)?, word(60)?);
    let kvd = bytes.get(offset..offset.checked_add(length)?)?;
    let mut at = 0;
    while at + 4 <= kvd.len() {
        let len = u32::from_le_bytes([kvd[at], kvd[at + 1], kvd[at + 2], kvd[at + 3]]) as usize;
        let entry = kvd.get(at + 4..at + 4 + len)?;
        let key_end = entry.iter().position(|&b| b == 0)?;
        if &entry[..key_end] == KTX2_KEY.as_bytes() {
            let value = &entry[key_end + 1..];
            let value = value.strip_suffix(&[0]).unwrap_or(value);
            return std::str::from_utf8(value).ok().map(str::to_owned);
        }
        at += (4 + len).next_multiple_of(4);
    }
    None
}

/// The id a DDS file's reserved words hold after [`DDS_TAG`].
fn dds_id(bytes: &[u8]) -> Option<String> {
    let tag = bytes.get(DDS_OFFSET..DDS_OFFSET + 4)?;
    let digits = bytes.get(DDS_OFFSET + 4..DDS_OFFSET + 20)?;
    (tag == DDS_TAG).then(|| String::from_utf8_lossy(digits).into_owned())
}

/// The id an EXR file's header holds in [`EXR_ATTRIBUTE`].
fn exr_id(path: &Path) -> Option<String> {
    let meta = exr::meta::MetaData::read_from_file(path, false).ok()?;
    let header = meta.headers.first()?;
    let key = exr::meta::attribute::Text::new_or_none(EXR_ATTRIBUTE)?;
    // Written as an image attribute; the reader files attributes it does not know under the layer.
    match header.shared_attributes.other.get(&key).or_else(|| header.own_attributes.other.get(&key)) {
        Some(exr::meta::attribute::AttributeValue::Text(t)) => Some(t.to_string()),
        _ => None,
    }
}

/// Checks that the files of table `base` in `dir` are one set: the `.f32` at `f32_path`, holding
/// `values`, hashes to the id in the `.json` (`json`: its path and the id it records), and the
/// `.exr`, `.ktx2` and `.dds` beside them carry it ([`check_siblings`]). A `.json` written before
/// the id existed records none, and its set is taken as it is.
pub fn check(
    dir: &Path,
    base: &str,
    (json, id): (&Path, Option<&str>),
    f32_path: &Path,
    values: &[f32],
) -> Result<(), SetError> {
    let Some(id) = id else { return Ok(()) };
    let texels = self::id(values);
    if texels != id {
        return Err(SetError::Mixed {
            path: f32_path.to_owned(),
            json: json.to_owned(),
            found: Some(texels),
            expected: id.to_owned(),
        });
    }
    check_siblings(dir, base, json, id)
}

/// Checks that the `.exr`, `.ktx2` and `.dds` files of table `base` present in `dir` carry `id`,
/// the id of `json`'s table. Files that are absent are not needed (a folder may hold only the
/// three a renderer reads).
pub fn check_siblings(dir: &Path, base: &str, json: &Path, id: &str) -> Result<(), SetError> {
    for ext in ["exr", "ktx2", "dds"] {
        let path = dir.join(format!("{base}.{ext}"));
        if !path.is_file() {
            continue;
        }
        let found = match ext {
            "exr" => exr_id(&path),
            _ => {
                // The id lies in the first hundred-odd bytes: no more is read.
                use std::io::Read as _;
                let io = |source| SetError::Io { path: path.clone(), source };
                let mut head = Vec::new();
                std::fs::File::open(&path).map_err(io)?.take(64 << 10).read_to_end(&mut head).map_err(io)?;
                if ext == "ktx2" { ktx2_id(&head) } else { dds_id(&head) }
            }
        };
        if found.as_deref() != Some(id) {
            return Err(SetError::Mixed { path, json: json.to_owned(), found, expected: id.to_owned() });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_id_follows_the_texels() {
        let a = id(&[0.0, 1.0, 2.0]);
        assert_eq!(a, id(&[0.0, 1.0, 2.0]));
        assert_eq!(a.len(), 16);
        assert_ne!(a, id(&[0.0, 1.0, 2.000_001]));
        assert_ne!(a, id(&[0.0, 1.0]));
        // xxh3-64 of no bytes, from the algorithm's published test vectors.
        assert_eq!(id(&[]), "2d06800538d394c2");
    }

    /// Every file of a set written by the writers carries its id, and a file of another table is
    /// named.
    #[test]
    fn every_file_of_a_set_carries_its_id() {
        use crate::lut::{EtaLut, LutSpec};
        let dir = tempfile::tempdir().unwrap();
        let spec = LutSpec { width: 8, height: 6, ..LutSpec::default() };
        let write = |spec: LutSpec, into: &Path| {
            let (lut, meta) = crate::lut_files::generate_with_metadata(spec).unwrap();
            let mut batch = crate::atomic::Batch::default();
            crate::lut_files::write(&mut batch, into, &lut, &meta).unwrap();
            let size = crate::texture_files::Extent3 { width: spec.width, height: spec.height, depth: 1 };
            batch.add(&into.join("eta_lut.ktx2"), &crate::texture_files::ktx2_bytes(size, &lut.values)).unwrap();
            let dds = into.join("eta_lut.dds");
            batch.add(&dds, &crate::texture_files::dds_bytes(&dds, size, &lut.values).unwrap()).unwrap();
            batch.commit().unwrap();
            lut
        };
        let lut: EtaLut = write(spec, dir.path());
        let json = dir.path().join("eta_lut.json");
        let id = id(&lut.values);
        check_siblings(dir.path(), "eta_lut", &json, &id).unwrap();
        let other = dir.path().join("other");
        write(LutSpec { width: 9, ..spec }, &other);
        for file in ["eta_lut.exr", "eta_lut.ktx2", "eta_lut.dds"] {
            let kept = std::fs::read(dir.path().join(file)).unwrap();
            std::fs::copy(other.join(file), dir.path().join(file)).unwrap();
            let e = check_siblings(dir.path(), "eta_lut", &json, &id).unwrap_err().to_string();
            assert!(e.contains(file) && e.contains("this file's is") && e.contains(&id), "{e}");
            std::fs::write(dir.path().join(file), b"not a table").unwrap();
            let e = check_siblings(dir.path(), "eta_lut", &json, &id).unwrap_err().to_string();
            assert!(e.contains("carries no set id"), "{e}");
            std::fs::write(dir.path().join(file), kept).unwrap();
        }
    }
}
