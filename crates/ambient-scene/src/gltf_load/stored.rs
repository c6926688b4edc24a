//! The bake a file written by `ambient bake --gltf-out` carries, read back as vertex attributes
//! (`_AMBIENT_*`): the cone's four and the two-cap model's three, each checked against the
//! primitive's vertex count and its range.

use std::collections::HashMap;

use glam::{Mat3, Vec3};

use super::loader::{Loader, Malformed, Res};
use crate::stored;

impl Loader<'_> {
    /// The bake a file written by `ambient bake --gltf-out` carries: the four `_AMBIENT_*`
    /// attributes of the cone (all of them, or `None`, with a warning when only some are there),
    /// and the two-cap model's `_AMBIENT_CAP1`, `_AMBIENT_CAP2` and `_AMBIENT_CAPS_MIX` where all
    /// three are present (a file without them gets the cone itself: cap 1 the cone, mix 1).
    /// Directions go from mesh to world space like a normal.
    ///
    /// A stored bake that breaks its format (an attribute not plain FLOAT, a value out of its
    /// range, a direction not of unit length) is a warning and is baked afresh: the file's
    /// geometry is still good, and `--rebake` must be able to replace it.
    pub(super) fn read_stored_bake(
        &mut self,
        custom: &HashMap<String, usize>,
        count: usize,
        normal_matrix: Mat3,
    ) -> Res<Option<Vec<ambient_core::baked::BakedVertex>>> {
        match self.read_stored_bake_checked(custom, count, normal_matrix) {
            Ok(bake) => Ok(bake),
            Err(problem) => {
                self.scene.warn(format!("the stored bake cannot be used ({}): it is baked afresh", problem.0));
                Ok(None)
            }
        }
    }

    fn read_stored_bake_checked(
        &mut self,
        custom: &HashMap<String, usize>,
        count: usize,
        normal_matrix: Mat3,
    ) -> Res<Option<Vec<ambient_core::baked::BakedVertex>>> {
        let names = stored::CONE;
        let found: Vec<usize> = names.iter().filter_map(|n| custom.get(*n).copied()).collect();
        if found.is_empty() {
            return Ok(None);
        }
        if found.len() < names.len() {
            self.scene.warn("some but not all _AMBIENT_* attributes are present; the stored bake is ignored".into());
            return Ok(None);
        }
        // The transfer (world axes, crate::stored): all of it or the stored bake is ignored, so
        // that an environment never lights it as if nothing blocked.
        let sh_found: Vec<usize> = stored::TRANSFER.iter().filter_map(|n| custom.get(*n).copied()).collect();
        if sh_found.len() != stored::TRANSFER.len() {
            self.scene.warn(format!(
                "the stored bake has no complete {} (written before the environment transfer existed, or with its bands 0–3 only): it is baked afresh",
                stored::TRANSFER.join("/")
            ));
            return Ok(None);
        }
        let values = |i: usize, dims: usize, what: &str| -> Res<Vec<f32>> {
            // The format is plain FLOAT (`gltf_export`): a quantized or normalized form is not it.
            let plain = self.root.accessors.get(i).is_some_and(|a| {
                !a.normalized
                    && matches!(
                        a.component_type,
                        gltf::json::validation::Checked::Valid(gltf::json::accessor::GenericComponentType(
                            gltf::json::accessor::ComponentType::F32
                        ))
                    )
            });
            if !plain {
                return Err(malformed!("{what}: accessor {i} is not plain FLOAT"));
            }
            let (v, _) = self.read_accessor(i, &[dims]).map_err(|m| malformed!("{what}: {m}"))?;
            if v.len() != count * dims || v.iter().any(|x| !x.is_finite()) {
                return Err(malformed!(
                    "{what}: {} finite values needed (POSITION has {count}), not {}",
                    count * dims,
                    v.len()
                ));
            }
            Ok(v)
        };
        let scalar = |i: usize, what: &str, max: f32| -> Res<Vec<f32>> {
            let v = values(i, 1, what)?;
            if v.iter().any(|x| !(0.0..=max).contains(x)) {
                return Err(malformed!("{what}: each value must lie in [0, {max}]"));
            }
            Ok(v)
        };
        let (vu, vc) = (scalar(found[0], names[0], 1.0)?, scalar(found[1], names[1], 1.0)?);
        let ca = scalar(found[3], names[3], 1.0)?;
        // Directions are written as unit vectors; one of another length is not a direction.
        let unit = |d: &[f32]| (Vec3::new(d[0], d[1], d[2]).length() - 1.0).abs() <= 1e-3;
        let bent = values(found[2], 3, stored::BENT)?;
        if !bent.chunks_exact(3).all(unit) {
            return Err(malformed!("{}: a direction is not of unit length", stored::BENT));
        }
        let mut sh: Vec<Vec<f32>> = Vec::with_capacity(stored::TRANSFER.len());
        for (k, &w) in stored::TRANSFER_WIDTHS.iter().enumerate() {
            sh.push(values(sh_found[k], w, stored::TRANSFER[k])?);
        }
        if sh.iter().flatten().any(|x| x.abs() > 2.0) {
            return Err(malformed!("{}: each coefficient must lie in [-2, 2]", stored::TRANSFER.join("/")));
        }
        let caps_names = stored::CAPS;
        let caps_found: Vec<usize> = caps_names.iter().filter_map(|n| custom.get(*n).copied()).collect();
        let caps = if caps_found.len() == caps_names.len() {
            let (c1, c2) = (values(caps_found[0], 4, caps_names[0])?, values(caps_found[1], 4, caps_names[1])?);
            let mix = scalar(caps_found[2], caps_names[2], 2.0)?;
            // Every fourth value, from the fourth on, of both (each a whole number of VEC4s).
            if !c1.iter().chain(&c2).skip(3).step_by(4).all(|x| (0.0..=1.0).contains(x)) {
                return Err(malformed!("_AMBIENT_CAP1/2: each cap's cos aperture (w) must lie in [0, 1]"));
            }
            if !c1.chunks_exact(4).chain(c2.chunks_exact(4)).all(unit) {
                return Err(malformed!("_AMBIENT_CAP1/2: a cap's axis (xyz) is not of unit length"));
            }
            Some((c1, c2, mix))
        } else {
            if !caps_found.is_empty() {
                self.scene.warn("some but not all _AMBIENT_CAP* attributes are present; they are ignored".into());
            }
            None
        };
        let world = |d: &[f32], fallback: Vec3| {
            (normal_matrix * Vec3::new(d[0], d[1], d[2])).try_normalize().unwrap_or(fallback)
        };
        Ok(Some(
            (0..count)
                .map(|i| {
                    let b = world(&bent[3 * i..3 * i + 3], Vec3::Y);
                    let cone = [b.x, b.y, b.z, ca[i]];
                    let (caps, mix) = match &caps {
                        Some((c1, c2, mix)) => {
                            let cap = |c: &[f32]| {
                                let a = world(&c[4 * i..4 * i + 3], b);
                                [a.x, a.y, a.z, c[4 * i + 3]]
                            };
                            ([cap(c1), cap(c2)], mix[i])
                        }
                        None => ([cone, [b.x, b.y, b.z, 1.0]], 1.0),
                    };
                    ambient_core::baked::BakedVertex {
                        v_u: vu[i],
                        v_c: vc[i],
                        bent: b.to_array(),
                        cos_alpha: ca[i],
                        caps,
                        mix,
                        blocked_sh: std::array::from_fn(|k| {
                            let w = stored::TRANSFER_WIDTHS[k / 4];
                            sh[k / 4][w * i + k % 4]
                        }),
                    }
                })
                .collect(),
        ))
    }
}
