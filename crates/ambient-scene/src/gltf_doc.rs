//! Appending to a glTF document held as JSON (`serde_json::Value`) with its one buffer beside it:
//! what the writers of a baked file (`gltf_export`, `gltf_refined`) add their views and float
//! accessors with.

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

/// A float vertex attribute accessor of `dims` components over `values`, with `min` and `max`
/// where `bounds` asks (glTF requires them of `POSITION`): at index `reuse` where given (the
/// accessor of the attribute it replaces, so that a re-bake leaves none unused), else appended.
pub(crate) fn push_floats(
    doc: &mut Value,
    bin: &mut Vec<u8>,
    (values, dims): (&[f32], usize),
    reuse: Option<usize>,
    bounds: bool,
) -> usize {
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    let view = push_view(doc, bin, &bytes, Some(34962));
    let ty = ["SCALAR", "VEC2", "VEC3", "VEC4"][dims.clamp(1, 4) - 1];
    let mut accessor = json!({"bufferView": view, "componentType": 5126, "count": values.len() / dims, "type": ty});
    if bounds {
        let fold = |f: fn(f32, f32) -> f32, start: f32| -> Vec<f32> {
            (0..dims).map(|c| values.iter().skip(c).step_by(dims).fold(start, |x, &v| f(x, v))).collect()
        };
        accessor["min"] = json!(fold(f32::min, f32::INFINITY));
        accessor["max"] = json!(fold(f32::max, f32::NEG_INFINITY));
    }
    match reuse.filter(|&k| doc["accessors"].get(k).is_some()) {
        Some(k) => {
            doc["accessors"][k] = accessor;
            k
        }
        None => push(doc, "accessors", accessor),
    }
}
