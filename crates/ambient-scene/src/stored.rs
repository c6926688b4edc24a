//! The stored-bake format: what `ambient bake --gltf-out` writes into a glTF file and the loader
//! reads back (`Scene::stored_bake`). One home for its names, so that the writer
//! ([`crate::gltf_export`]) and the reader (`gltf_load`'s `stored`) cannot drift apart.
//!
//! * Per vertex, in the mesh's own space: [`VU`], [`VC`], [`COS_ALPHA`], [`CAPS_MIX`] (SCALAR
//!   float), [`BENT`] (VEC3 float, unit), [`CAP1`] and [`CAP2`] (VEC4 float: unit axis, cos
//!   aperture). The cone's four ([`CONE`]) make a stored bake; the caps' three ([`CAPS`]) add the
//!   two-cap model's fit.
//! * Per vertex, in the scene's world axes: [`SH0`] … [`SH5`] (VEC4 float) and [`SH6`] (SCALAR
//!   float), the blocked light's 25 SH coefficients `B_lm` (bands 0–4) in order, four to an
//!   attribute and the last alone ([`TRANSFER`];
//!   `ambient_core::baked::BakedVertex::blocked_sh`). World axes, not the mesh's: the transfer
//!   belongs to the placement it was baked in (what blocks depends on where everything is), and
//!   an environment lights the scene in world axes. A stored bake without all seven (a file written
//!   before they existed, or with the sixteen coefficients of bands 0–3 that earlier versions
//!   wrote) is not used: the loader warns and the scene is baked afresh.
//! * `asset.extras.`[`SETTINGS_KEY`]: the settings the bake was made with ([`RecordedSettings`]).
//! * A primitive's `extras.`[`COLOR_KEY`]: which `COLOR_n` holds the bake's grey, for engines
//!   to show; not the surface's colour.

use serde::{Deserialize, Serialize};

/// `V_u`, the unblocked solid angle's fraction.
pub const VU: &str = "_AMBIENT_VU";
/// `V_c`, the cosine-weighted visibility.
pub const VC: &str = "_AMBIENT_VC";
/// The bent normal.
pub const BENT: &str = "_AMBIENT_BENT";
/// `cos α`, the unblocked cone's aperture.
pub const COS_ALPHA: &str = "_AMBIENT_COS_ALPHA";
/// The two-cap model's first cap (axis, cos aperture).
pub const CAP1: &str = "_AMBIENT_CAP1";
/// Its second cap.
pub const CAP2: &str = "_AMBIENT_CAP2";
/// Its mix `s`.
pub const CAPS_MIX: &str = "_AMBIENT_CAPS_MIX";
/// The blocked light's SH coefficients 0–3.
pub const SH0: &str = "_AMBIENT_SH0";
/// Coefficients 4–7.
pub const SH1: &str = "_AMBIENT_SH1";
/// Coefficients 8–11.
pub const SH2: &str = "_AMBIENT_SH2";
/// Coefficients 12–15.
pub const SH3: &str = "_AMBIENT_SH3";
/// Coefficients 16–19.
pub const SH4: &str = "_AMBIENT_SH4";
/// Coefficients 20–23.
pub const SH5: &str = "_AMBIENT_SH5";
/// Coefficient 24 (SCALAR).
pub const SH6: &str = "_AMBIENT_SH6";
/// The transfer's attributes: all or none.
pub const TRANSFER: [&str; 7] = [SH0, SH1, SH2, SH3, SH4, SH5, SH6];
/// The coefficients each of [`TRANSFER`] holds (its accessor's components), in order.
pub const TRANSFER_WIDTHS: [usize; 7] = [4, 4, 4, 4, 4, 4, 1];
/// The attributes of the cone, in the order the reader takes them: all or none make a stored bake.
pub const CONE: [&str; 4] = [VU, VC, BENT, COS_ALPHA];
/// The attributes of the two-cap model's fit: all or none.
pub const CAPS: [&str; 3] = [CAP1, CAP2, CAPS_MIX];
/// Every attribute of the format: what a re-bake replaces.
pub const ALL: [&str; 14] = [VU, VC, BENT, COS_ALPHA, CAP1, CAP2, CAPS_MIX, SH0, SH1, SH2, SH3, SH4, SH5, SH6];
/// The key under `asset.extras` that holds the [`RecordedSettings`].
pub const SETTINGS_KEY: &str = "ambient_bake";
/// The key under a primitive's `extras` that names the colour attribute the bake's grey was
/// written to (`"COLOR_0"`, …): the loader leaves it out of the albedo, so that the file renders as
/// its source did, and a re-bake replaces it.
pub const COLOR_KEY: &str = "ambient_bake_color";

/// The settings a stored bake was made with, as the file records them: the offset resolved
/// against the scene it was baked on. What settings record and whether given settings would make
/// the same bake are `crate::settings`' (`RecordedSettings::of`, `RecordedSettings::made_with`),
/// so that this module, which the scene's type names, names nothing of the scene's.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RecordedSettings {
    /// Rays per vertex.
    pub rays: u32,
    /// The maximum occluder distance, `None`: unlimited.
    pub max_distance: Option<f32>,
    /// The ray offset used (world units).
    pub offset: f32,
    /// The maximum edge length the scene was subdivided to, if any.
    pub max_edge: Option<f32>,
}

impl RecordedSettings {
    /// The record as `asset.extras.`[`SETTINGS_KEY`] holds it.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::to_value(self).unwrap_or(serde_json::Value::Null)
    }

    /// The record a file's `asset.extras` holds, `None` where there is none or it does not parse.
    pub fn from_extras(extras: &serde_json::Value) -> Option<Self> {
        serde_json::from_value(extras.get(SETTINGS_KEY)?.clone()).ok()
    }
}

impl std::fmt::Display for RecordedSettings {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} rays, offset {}", self.rays, self.offset)?;
        if let Some(d) = self.max_distance {
            write!(f, ", max distance {d}")?;
        }
        if let Some(e) = self.max_edge {
            write!(f, ", max edge {e}")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The record reads back from the JSON the writer puts under `asset.extras`, also from the
    /// form earlier files carry (`max_distance` and `max_edge` as `null`).
    #[test]
    fn the_record_reads_back_from_its_json() {
        let r = RecordedSettings { rays: 256, max_distance: None, offset: 2.5e-4, max_edge: Some(0.1) };
        let extras = serde_json::json!({ SETTINGS_KEY: r.to_json(), "other": 1 });
        assert_eq!(RecordedSettings::from_extras(&extras), Some(r));
        let written =
            serde_json::json!({"ambient_bake": {"rays": 32, "max_distance": null, "offset": 0.001, "max_edge": null}});
        assert_eq!(
            RecordedSettings::from_extras(&written),
            Some(RecordedSettings { rays: 32, max_distance: None, offset: 0.001, max_edge: None })
        );
        assert_eq!(RecordedSettings::from_extras(&serde_json::json!({"ambient_bake": "garbage"})), None);
    }
}
