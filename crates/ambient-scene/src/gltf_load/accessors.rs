//! Accessor decoding by hand (floats, normalized and unnormalized integers, strides, sparse
//! substitution), every index and byte range checked first. The `gltf` crate's own accessor readers
//! index unchecked and refuse `KHR_mesh_quantization`, so the loader cannot use them on untrusted
//! files.

use gltf::json;
use json::accessor::{ComponentType, Type};
use json::validation::Checked;

use super::loader::{Loader, Malformed, Res};

/// The accessors of a document held whole (its JSON root and its buffers), read outside a load
/// and decoded as the loader decodes them: what `gltf_refined` reads a primitive's attributes
/// back with to write them for its refined mesh.
pub(crate) struct DocumentAccessors<'a>(Loader<'a>);

impl<'a> DocumentAccessors<'a> {
    /// The accessors of `root`, whose buffer `k` is `buffers[k]`.
    pub(crate) fn new(root: &'a json::Root, buffers: Vec<Vec<u8>>) -> Self {
        DocumentAccessors(Loader {
            root,
            raw_materials: None,
            base_dir: None,
            options: crate::asset_files::LoadOptions::default(),
            stored: Vec::new(),
            bin: None,
            buffers,
            scene: crate::scene::Scene::default(),
        })
    }

    /// Accessor `index` as `count × dims` numbers, and `dims` (1 to 4).
    pub(crate) fn floats(&self, index: usize) -> Result<(Vec<f64>, usize), Malformed> {
        self.0.read_accessor64(index, &[1, 2, 3, 4])
    }
}

impl Loader<'_> {
    /// Reads a float attribute of `dims` components (float, or normalized/unnormalized integers as
    /// `KHR_mesh_quantization` allows), sparse substitution included.
    pub(super) fn read_vec(&self, index: usize, dims: usize) -> Res<Vec<[f32; 3]>> {
        let (values, n) = self.read_accessor(index, &[dims])?;
        debug_assert_eq!(n, dims);
        Ok(values.chunks_exact(dims).map(|c| [c[0], c[1], c[2]]).collect())
    }

    pub(super) fn read_colors(&self, index: usize) -> Res<Vec<[f32; 4]>> {
        let (values, n) = self.read_accessor(index, &[3, 4])?;
        Ok(values.chunks_exact(n).map(|c| [c[0], c[1], c[2], if n == 4 { c[3] } else { 1.0 }]).collect())
    }

    pub(super) fn read_indices(&self, index: usize) -> Res<Vec<u32>> {
        let acc = self.root.accessors.get(index).ok_or(malformed!("accessor {index} does not exist"))?;
        match acc.component_type {
            Checked::Valid(json::accessor::GenericComponentType(
                ComponentType::U8 | ComponentType::U16 | ComponentType::U32,
            )) => {}
            _ => return Err(malformed!("accessor {index}: indices must be unsigned integers")),
        }
        if acc.normalized {
            return Err(malformed!("accessor {index}: indices must not be normalized"));
        }
        let (values, _) = self.read_accessor64(index, &[1])?;
        // Exact: u32 values up to 2^32 − 1 survive the f64 detour.
        Ok(values64_to_u32(&values))
    }

    /// Decodes accessor `index` to `count × dims` numbers. Integer components are normalized when the
    /// accessor says so and converted exactly otherwise (indices go through [`values64_to_u32`]).
    pub(super) fn read_accessor(&self, index: usize, allowed_dims: &[usize]) -> Res<(Vec<f32>, usize)> {
        let (values, dims) = self.read_accessor64(index, allowed_dims)?;
        Ok((values.into_iter().map(|v| v as f32).collect(), dims))
    }

    pub(super) fn read_accessor64(&self, index: usize, allowed_dims: &[usize]) -> Res<(Vec<f64>, usize)> {
        let acc = self.root.accessors.get(index).ok_or(malformed!("accessor {index} does not exist"))?;
        let at = |m: Malformed| malformed!("accessor {index}: {m}");
        let ctype = match acc.component_type {
            Checked::Valid(c) => c.0,
            Checked::Invalid => return Err(at("invalid componentType".into())),
        };
        let dims = match acc.type_ {
            Checked::Valid(Type::Scalar) => 1,
            Checked::Valid(Type::Vec2) => 2,
            Checked::Valid(Type::Vec3) => 3,
            Checked::Valid(Type::Vec4) => 4,
            _ => return Err(at("unsupported or invalid type".into())),
        };
        if !allowed_dims.contains(&dims) {
            return Err(at(malformed!("has {dims} components, expected {allowed_dims:?}")));
        }
        let count = acc.count.0;
        let csize = component_size(ctype);
        let elem = (dims * csize) as u64;
        let mut out = vec![0.0f64; 0];
        if let Some(view) = acc.buffer_view {
            let offset = acc.byte_offset.map_or(0, |o| o.0);
            let (bytes, stride) = self.view_range(view.value(), offset, count, elem).map_err(at)?;
            out.reserve_exact((count as usize) * dims);
            for i in 0..count as usize {
                let e = &bytes[i * stride..i * stride + elem as usize];
                for c in 0..dims {
                    out.push(component(ctype, acc.normalized, &e[c * csize..]));
                }
            }
        } else {
            // Sparse-only accessor: zeros, then the substitutions. No buffer bounds the count here,
            // so refuse counts far beyond any real mesh instead of trying to allocate them.
            if count > (1 << 24) {
                return Err(at(malformed!("count {count} without a buffer view is implausibly large")));
            }
            out = vec![0.0; count as usize * dims];
        }
        if let Some(sparse) = &acc.sparse {
            let n = sparse.count.0;
            if n > count {
                return Err(at(malformed!("sparse count {n} exceeds count {count}")));
            }
            let itype = match sparse.indices.component_type {
                Checked::Valid(c) => c.0,
                Checked::Invalid => return Err(at("invalid sparse index componentType".into())),
            };
            if !matches!(itype, ComponentType::U8 | ComponentType::U16 | ComponentType::U32) {
                return Err(at("sparse indices must be unsigned integers".into()));
            }
            let isize_ = component_size(itype) as u64;
            let (ib, _) = self
                .view_range(sparse.indices.buffer_view.value(), sparse.indices.byte_offset.0, n, isize_)
                .map_err(|m| at(malformed!("sparse indices: {m}")))?;
            let (vb, _) = self
                .view_range(sparse.values.buffer_view.value(), sparse.values.byte_offset.0, n, elem)
                .map_err(|m| at(malformed!("sparse values: {m}")))?;
            for k in 0..n as usize {
                let target = component(itype, false, &ib[k * isize_ as usize..]) as u64;
                if target >= count {
                    return Err(at(malformed!("sparse index {target} is out of range for count {count}")));
                }
                for c in 0..dims {
                    out[target as usize * dims + c] =
                        component(ctype, acc.normalized, &vb[k * elem as usize + c * csize..]);
                }
            }
        }
        Ok((out, dims))
    }

    /// The bytes of `count` elements of `elem` bytes starting at `offset` in buffer view `view`,
    /// checked against the view and the buffer, with the element stride.
    pub(super) fn view_range(&self, view_index: usize, offset: u64, count: u64, elem: u64) -> Res<(&[u8], usize)> {
        let view =
            self.root.buffer_views.get(view_index).ok_or(malformed!("buffer view {view_index} does not exist"))?;
        let buffer = self
            .buffers
            .get(view.buffer.value())
            .ok_or(malformed!("buffer view {view_index}: buffer {} does not exist", view.buffer.value()))?;
        let stride = match view.byte_stride {
            Some(s) if (s.0 as u64) < elem => {
                return Err(malformed!(
                    "buffer view {view_index}: byteStride {} is less than the element size {elem}",
                    s.0
                ));
            }
            Some(s) => s.0 as u64,
            None => elem,
        };
        let need = if count == 0 { Some(0) } else { (count - 1).checked_mul(stride).and_then(|x| x.checked_add(elem)) }
            .and_then(|x| x.checked_add(offset))
            .ok_or(malformed!("buffer view {view_index}: accessor range overflows"))?;
        let view_len = view.byte_length.0;
        if need > view_len {
            return Err(malformed!("needs {need} bytes of buffer view {view_index}, which has {view_len}"));
        }
        let start = view.byte_offset.map_or(0, |o| o.0);
        let end = start.checked_add(view_len).ok_or(malformed!("buffer view {view_index}: range overflows"))?;
        if end > buffer.len() as u64 {
            return Err(malformed!(
                "buffer view {view_index} ends at byte {end} but buffer {} has {} bytes",
                view.buffer.value(),
                buffer.len()
            ));
        }
        let s = (start + offset) as usize;
        Ok((&buffer[s..(start + need) as usize], stride as usize))
    }
}

pub(super) fn values64_to_u32(values: &[f64]) -> Vec<u32> {
    values.iter().map(|&v| v as u32).collect()
}

pub(super) fn component_size(c: ComponentType) -> usize {
    match c {
        ComponentType::I8 | ComponentType::U8 => 1,
        ComponentType::I16 | ComponentType::U16 => 2,
        ComponentType::U32 | ComponentType::F32 => 4,
    }
}

/// One little-endian component as f64; normalized integers map to [0, 1] or [−1, 1] as glTF defines.
pub(super) fn component(c: ComponentType, normalized: bool, b: &[u8]) -> f64 {
    match c {
        ComponentType::I8 => {
            let v = b[0] as i8 as f64;
            if normalized { (v / 127.0).max(-1.0) } else { v }
        }
        ComponentType::U8 => {
            let v = b[0] as f64;
            if normalized { v / 255.0 } else { v }
        }
        ComponentType::I16 => {
            let v = i16::from_le_bytes([b[0], b[1]]) as f64;
            if normalized { (v / 32767.0).max(-1.0) } else { v }
        }
        ComponentType::U16 => {
            let v = u16::from_le_bytes([b[0], b[1]]) as f64;
            if normalized { v / 65535.0 } else { v }
        }
        ComponentType::U32 => {
            let v = u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64;
            if normalized { v / 4294967295.0 } else { v }
        }
        ComponentType::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
    }
}
