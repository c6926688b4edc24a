//! The settings a bake is made with: [`BakeSettings`] as given, [`ValidSettings`] once checked.
//! They live with the scene because what they resolve to depends on it (the default offset is a
//! fraction of the scene's robust extent) and because a baked file records them
//! ([`crate::stored::RecordedSettings`]); the bake (`ambient-bake`) takes [`ValidSettings`].

use crate::scene::Scene;
use crate::stored::RecordedSettings;

/// Most rays per vertex a bake takes (2^16: far past where the estimates stop improving visibly,
/// and a bound on the work one option can ask for).
pub const MAX_RAYS: u32 = 1 << 16;

/// Default self-intersection offset, as a fraction of the scene's bounding diagonal.
pub const DEFAULT_OFFSET_FRACTION: f32 = 1e-4;

/// What the bake does; `None` fields take scene-relative defaults.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BakeSettings {
    /// Rays per vertex, split between the two estimators (at least 2).
    pub rays: u32,
    /// Occluders farther than this (world units) are ignored; `None`: unlimited.
    pub max_distance: Option<f32>,
    /// Ray origins are lifted by this along the normal (world units); `None`: [`DEFAULT_OFFSET_FRACTION`]
    /// of the scene's bounding diagonal.
    pub offset: Option<f32>,
    /// Subdivide triangles before the bake until no edge is longer than this (world units).
    pub max_edge: Option<f32>,
}

impl Default for BakeSettings {
    fn default() -> Self {
        BakeSettings { rays: 256, max_distance: None, offset: None, max_edge: None }
    }
}

/// A bake setting out of range; the message names the option.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum SettingsError {
    /// Fewer than two rays (one of each estimator), or more than [`MAX_RAYS`].
    #[error("rays must be 2 (one of each kind) to {MAX_RAYS}, not {0}")]
    Rays(u32),
    /// A maximum distance that is not positive and finite.
    #[error("max distance must be a positive finite number, not {0}")]
    MaxDistance(f32),
    /// A maximum edge length that is not positive and finite.
    #[error("max edge must be a positive finite number, not {0}")]
    MaxEdge(f32),
    /// A negative or non-finite offset.
    #[error("offset must be a finite number ≥ 0, not {0}")]
    Offset(f32),
}

/// Bake settings that passed [`BakeSettings::validate`]. The bake, the cache and its key take this
/// type, so settings are checked once, where they enter (the CLI, the viewer, a library caller), and
/// nothing downstream can receive unchecked ones.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ValidSettings(BakeSettings);

impl std::ops::Deref for ValidSettings {
    type Target = BakeSettings;
    fn deref(&self) -> &BakeSettings {
        &self.0
    }
}

impl BakeSettings {
    /// Checks the values.
    pub fn validate(self) -> Result<ValidSettings, SettingsError> {
        if !(2..=MAX_RAYS).contains(&self.rays) {
            return Err(SettingsError::Rays(self.rays));
        }
        let positive = |v: Option<f32>, e: fn(f32) -> SettingsError| match v {
            Some(x) if !(x.is_finite() && x > 0.0) => Err(e(x)),
            _ => Ok(()),
        };
        positive(self.max_distance, SettingsError::MaxDistance)?;
        positive(self.max_edge, SettingsError::MaxEdge)?;
        match self.offset {
            Some(x) if !(x.is_finite() && x >= 0.0) => Err(SettingsError::Offset(x)),
            _ => Ok(ValidSettings(self)),
        }
    }

    /// The offset this scene gets: as set, else [`DEFAULT_OFFSET_FRACTION`] of the diagonal of the
    /// scene's robust extent ([`ambient_core::extent::Extent`]: its bounding box without stray
    /// vertices).
    pub fn resolved_offset(&self, scene: &Scene) -> f32 {
        self.offset.unwrap_or_else(|| {
            ambient_core::extent::Extent::of(&scene.positions).map_or(0.0, |e| e.diagonal()) * DEFAULT_OFFSET_FRACTION
        })
    }

    /// Rays of the cosine (`V_c`) and uniform (`V_u`) estimators.
    pub fn split(&self) -> (u32, u32) {
        (self.rays.div_ceil(2), self.rays / 2)
    }
}

impl RecordedSettings {
    /// What a bake of `scene` with `settings` records.
    pub fn of(settings: &ValidSettings, scene: &Scene) -> Self {
        RecordedSettings {
            rays: settings.rays,
            max_distance: settings.max_distance,
            offset: settings.resolved_offset(scene),
            max_edge: settings.max_edge,
        }
    }

    /// Whether a bake made with these settings is one `given` would make: the same rays and
    /// maximum distance, and the same offset where `given` sets one (an unset offset takes the
    /// scene's default, which a stored bake's scene fixed).
    pub fn made_with(&self, given: &ValidSettings) -> bool {
        self.rays == given.rays
            && self.max_distance == given.max_distance
            && given.offset.is_none_or(|o| o == self.offset)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn valid(rays: u32, max_distance: Option<f32>, offset: Option<f32>) -> ValidSettings {
        BakeSettings { rays, max_distance, offset, max_edge: None }.validate().expect("valid")
    }

    /// A record matches the settings that made it and no other rays, distance or offset.
    #[test]
    fn a_record_matches_only_the_settings_that_made_it() {
        let r = RecordedSettings { rays: 64, max_distance: Some(2.0), offset: 1e-3, max_edge: None };
        assert!(r.made_with(&valid(64, Some(2.0), None)));
        assert!(r.made_with(&valid(64, Some(2.0), Some(1e-3))));
        assert!(!r.made_with(&valid(32, Some(2.0), None)));
        assert!(!r.made_with(&valid(64, None, None)));
        assert!(!r.made_with(&valid(64, Some(2.0), Some(2e-3))));
    }
}
