//! A small glTF 2.0 writer: the procedural scenes are written with it, and the loader's tests build
//! every layout the loader must read (index types, strides, sparse and quantized accessors) with its
//! low-level calls.

use serde_json::{Value, json};

use crate::shapes::Mesh;

/// glTF component type codes.
pub mod component {
    /// `BYTE`
    pub const I8: u32 = 5120;
    /// `UNSIGNED_BYTE`
    pub const U8: u32 = 5121;
    /// `SHORT`
    pub const I16: u32 = 5122;
    /// `UNSIGNED_SHORT`
    pub const U16: u32 = 5123;
    /// `UNSIGNED_INT`
    pub const U32: u32 = 5125;
    /// `FLOAT`
    pub const F32: u32 = 5126;
}

/// Builds one binary buffer and the JSON that describes it.
#[derive(Clone, Debug)]
pub struct GltfBuilder {
    /// The binary buffer.
    pub bin: Vec<u8>,
    /// The JSON document; `buffers` is filled in by [`GltfBuilder::to_glb`] / [`GltfBuilder::to_gltf`].
    pub json: Value,
}

impl Default for GltfBuilder {
    fn default() -> Self {
        GltfBuilder {
            bin: Vec::new(),
            json: json!({
                "asset": {"version": "2.0", "generator": "ambient"},
                "bufferViews": [], "accessors": [], "meshes": [], "nodes": [], "materials": [],
                "scenes": [{"nodes": []}], "scene": 0
            }),
        }
    }
}

fn push(v: &mut Value, key: &str, item: Value) -> usize {
    let arr = v[key].as_array_mut().expect("builder arrays exist");
    arr.push(item);
    arr.len() - 1
}

impl GltfBuilder {
    /// Appends raw bytes (4-byte aligned) as a buffer view; returns its index.
    pub fn view(&mut self, bytes: &[u8], stride: Option<usize>) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let mut v = json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len()});
        if let Some(s) = stride {
            v["byteStride"] = json!(s);
        }
        self.bin.extend_from_slice(bytes);
        push(&mut self.json, "bufferViews", v)
    }

    /// Adds an accessor; `extra` is merged into it (min/max, sparse, normalized …).
    pub fn accessor(&mut self, view: Option<usize>, component: u32, count: usize, ty: &str, extra: Value) -> usize {
        let mut a = json!({"componentType": component, "count": count, "type": ty});
        if let Some(v) = view {
            a["bufferView"] = json!(v);
        }
        if let Value::Object(m) = extra {
            for (k, v) in m {
                a[k] = v;
            }
        }
        push(&mut self.json, "accessors", a)
    }

    /// A float VEC3 accessor (with min/max, as POSITION requires).
    pub fn vec3(&mut self, data: &[[f32; 3]]) -> usize {
        let bytes: Vec<u8> = data.iter().flatten().flat_map(|x| x.to_le_bytes()).collect();
        let view = self.view(&bytes, None);
        let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
        for p in data {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let extra = if data.is_empty() { json!({}) } else { json!({"min": lo, "max": hi}) };
        self.accessor(Some(view), component::F32, data.len(), "VEC3", extra)
    }

    /// A `KHR_mesh_quantization` VEC3 accessor: normalized `i16` components (`c · 32767`, truncated),
    /// each element padded to 8 bytes (the byte stride vertex attributes need).
    pub fn vec3_i16_normalized(&mut self, data: &[[f32; 3]]) -> usize {
        let mut bytes = Vec::with_capacity(8 * data.len());
        for p in data {
            for c in p {
                bytes.extend_from_slice(&((c * 32767.0) as i16).to_le_bytes());
            }
            bytes.extend_from_slice(&[0, 0]);
        }
        let q = |c: f32| (c * 32767.0) as i16;
        let lo: Vec<i16> = (0..3).map(|k| data.iter().map(|p| q(p[k])).min().unwrap_or(0)).collect();
        let hi: Vec<i16> = (0..3).map(|k| data.iter().map(|p| q(p[k])).max().unwrap_or(0)).collect();
        let view = self.view(&bytes, Some(8));
        self.accessor(Some(view), component::I16, data.len(), "VEC3", json!({"normalized": true, "min": lo, "max": hi}))
    }

    /// A SCALAR index accessor of the given component type (U8, U16 or U32).
    pub fn indices(&mut self, data: &[u32], component: u32) -> usize {
        let bytes: Vec<u8> = match component {
            component::U8 => data.iter().map(|&i| i as u8).collect(),
            component::U16 => data.iter().flat_map(|&i| (i as u16).to_le_bytes()).collect(),
            _ => data.iter().flat_map(|&i| i.to_le_bytes()).collect(),
        };
        let view = self.view(&bytes, None);
        self.accessor(Some(view), component, data.len(), "SCALAR", json!({}))
    }

    /// Adds a mesh of one primitive per `(attributes, indices, mode, material)`; returns its index.
    pub fn mesh(&mut self, primitives: Vec<Value>) -> usize {
        push(&mut self.json, "meshes", json!({"primitives": primitives}))
    }

    /// Adds a node; returns its index. Root nodes must also be listed with [`GltfBuilder::root`].
    pub fn node(&mut self, node: Value) -> usize {
        push(&mut self.json, "nodes", node)
    }

    /// Lists node `n` in scene 0.
    pub fn root(&mut self, n: usize) {
        if let Some(nodes) = self.json["scenes"][0]["nodes"].as_array_mut() {
            nodes.push(json!(n));
        }
    }

    /// Adds a material with a base colour factor; returns its index.
    pub fn material(&mut self, base_color: [f32; 4]) -> usize {
        push(&mut self.json, "materials", json!({"pbrMetallicRoughness": {"baseColorFactor": base_color}}))
    }

    /// Adds `mesh` (float positions and normals, u32 indices) as a mesh, placed by a root node.
    pub fn add_mesh(&mut self, mesh: &Mesh, name: &str, material: Option<usize>) -> usize {
        let pos = self.vec3(&mesh.positions.iter().map(|p| p.to_array()).collect::<Vec<_>>());
        let nrm = self.vec3(&mesh.normals.iter().map(|p| p.to_array()).collect::<Vec<_>>());
        let flat: Vec<u32> = mesh.triangles.iter().flatten().copied().collect();
        let idx = self.indices(&flat, component::U32);
        let mut prim = json!({"attributes": {"POSITION": pos, "NORMAL": nrm}, "indices": idx});
        if let Some(m) = material {
            prim["material"] = json!(m);
        }
        let m = self.mesh(vec![prim]);
        let n = self.node(json!({"mesh": m, "name": name}));
        self.root(n);
        n
    }

    /// The document with its buffer pointing at `uri` (`None`: the GLB BIN chunk).
    pub fn document(&self, uri: Option<&str>) -> Value {
        let mut j = self.json.clone();
        let mut b = json!({"byteLength": self.bin.len()});
        if let Some(u) = uri {
            b["uri"] = json!(u);
        }
        if let Some(obj) = j.as_object_mut() {
            obj.insert("buffers".into(), json!([b]));
            // glTF forbids empty top-level arrays (the Khronos validator's EMPTY_ENTITY).
            obj.retain(|_, v| !v.as_array().is_some_and(Vec::is_empty));
        }
        j
    }

    /// A `.gltf` whose buffer is embedded as a base64 data URI.
    pub fn to_gltf_embedded(&self) -> Vec<u8> {
        use base64::Engine as _;
        let uri = format!(
            "data:application/octet-stream;base64,{}",
            base64::engine::general_purpose::STANDARD.encode(&self.bin)
        );
        serde_json::to_vec_pretty(&self.document(Some(&uri))).unwrap_or_default()
    }

    /// A `.glb` file.
    pub fn to_glb(&self) -> Vec<u8> {
        glb_container(serde_json::to_vec(&self.document(None)).unwrap_or_default(), self.bin.clone())
    }
}

/// A `.glb` container of a JSON document and a binary chunk (none when `bin` is empty), each
/// padded to 4 bytes as the format asks (JSON with spaces, BIN with zeros).
pub fn glb_container(mut json: Vec<u8>, mut bin: Vec<u8>) -> Vec<u8> {
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + json.len() + if bin.is_empty() { 0 } else { 8 + bin.len() };
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    if !bin.is_empty() {
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&bin);
    }
    out
}
