//! The loader's state and its error type: the first room of `gltf_load`, which the others
//! (the document in `mod.rs`, `accessors`, `materials`, `nodes`, `stored`) build on; it uses none of them.

use std::path::Path;

use base64::Engine as _;
use gltf::json;

use crate::asset_files::LoadOptions;
use crate::scene::Scene;

/// The specular-glossiness extension's name: its diffuse colour is the base colour.
pub(super) const SPEC_GLOSS: &str = "KHR_materials_pbrSpecularGlossiness";

pub(super) struct Loader<'a> {
    pub(super) root: &'a json::Root,
    /// The materials as untyped JSON, where an extension the typed root drops is present.
    pub(super) raw_materials: Option<serde_json::Value>,
    pub(super) base_dir: Option<&'a Path>,
    pub(super) options: LoadOptions,
    /// Per instance, the bake the file stores (`ambient bake --gltf-out`), if any.
    pub(super) stored: Vec<Option<Vec<ambient_core::baked::BakedVertex>>>,
    pub(super) bin: Option<Vec<u8>>,
    pub(super) buffers: Vec<Vec<u8>>,
    pub(super) scene: Scene,
}

/// A defect of the file that stops the load: its message names the element (node, mesh, accessor,
/// buffer) and what is wrong with it. [`SceneError`] adds the file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct Malformed(pub String);

impl From<&str> for Malformed {
    fn from(s: &str) -> Self {
        Malformed(s.to_owned())
    }
}

/// `format!` into a [`Malformed`].
macro_rules! malformed {
    ($($t:tt)*) => {
        Malformed(format!($($t)*))
    };
}

pub(super) type Res<T> = Result<T, Malformed>;

/// The bytes of a base64 `data:` URI.
pub(crate) fn decode_data_uri(uri: &str) -> Res<Vec<u8>> {
    let (header, data) = uri.split_once(',').ok_or(malformed!("data URI has no ','"))?;
    if !header.ends_with(";base64") {
        return Err(malformed!("data URI is not base64-encoded"));
    }
    base64::engine::general_purpose::STANDARD
        .decode(data.trim())
        .map_err(|e| malformed!("data URI: invalid base64: {e}"))
}
