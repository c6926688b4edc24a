//! Appending to a glTF document held as JSON (`serde_json::Value`) with its one buffer beside it:
//! what the writers of a baked file (`gltf_export`, `gltf_refined`) add their views and accessors
//! with.

use serde_json::{Value, json};

/// Appends `bytes` to the consolidated buffer (4-aligned) and returns the new buffer view's index.
pub(crate) fn push_view(doc: &mut Value, bin: &mut Vec<u8>, bytes: &[u8], target: Option<u32>) -> usize {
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

/// Appends `item` to the array `doc[key]` (made where there is none) and returns its index.
pub(crate) fn push(doc: &mut Value, key: &str, item: Value) -> usize {
    if !doc[key].is_array() {
        doc[key] = json!([]);
    }
    doc[key].as_array_mut().map_or(0, |a| {
        a.push(item);
        a.len() - 1
    })
}
