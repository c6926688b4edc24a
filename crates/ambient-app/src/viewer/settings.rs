//! What the viewer remembers between runs: `viewer.json` in the user's config folder.

use std::path::PathBuf;

use ambient_bake::bake::BakeSettings;
use ambient_core::models::{Material, Model};

#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub(super) struct Settings {
    pub(super) model: String,
    pub(super) i_a: f32,
    pub(super) k_a: f32,
    pub(super) k_d: f32,
    pub(super) k_s: f32,
    pub(super) n: f32,
    pub(super) exposure: f32,
    /// Draw with white instead of the scene's material albedo.
    pub(super) white_albedo: bool,
    /// Draw every triangle instead of the levels of detail.
    pub(super) lod_off: bool,
    pub(super) rays: u32,
    pub(super) max_distance: Option<f32>,
    pub(super) max_edge: Option<f32>,
    /// The sky: `uniform` (i_a), `built-in` or an environment map's path.
    pub(super) sky: String,
    /// The environment's rotation about +Y in degrees.
    pub(super) env_rotation: f32,
    /// The environment's intensity.
    pub(super) env_intensity: f32,
}

/// [`Settings::sky`] for the uniform sky.
pub(super) const UNIFORM: &str = "uniform";

impl Default for Settings {
    fn default() -> Self {
        let m = Material::default();
        Settings {
            model: Model::Phong.name().into(),
            i_a: m.i_a,
            k_a: m.k_a,
            k_d: m.k_d,
            k_s: m.k_s,
            n: m.n,
            exposure: 1.0,
            white_albedo: false,
            lod_off: false,
            rays: BakeSettings::default().rays,
            max_distance: None,
            max_edge: None,
            sky: UNIFORM.into(),
            env_rotation: 0.0,
            env_intensity: 1.0,
        }
    }
}

pub(super) fn settings_path() -> Option<PathBuf> {
    dirs::config_dir().map(|d| d.join("ambient").join("viewer.json"))
}

pub(super) fn load_settings() -> Settings {
    let Some(path) = settings_path() else { return Settings::default() };
    // A regular file of at most 1 MiB: a FIFO or a device in its place is not read (it could block
    // or never end).
    let text = match std::fs::metadata(&path) {
        Err(_) => return Settings::default(),
        Ok(m) if !m.is_file() || m.len() > 1 << 20 => {
            log::warn!("{}: not a regular file of at most 1 MiB; using the default settings", path.display());
            return Settings::default();
        }
        Ok(_) => ambient_scene::asset_files::read_whole(&path).map(|b| String::from_utf8_lossy(&b).into_owned()),
    };
    match text {
        Ok(text) => serde_json::from_str(&text).unwrap_or_else(|e| {
            log::warn!("{}: unreadable viewer settings, using defaults: {e}", path.display());
            Settings::default()
        }),
        Err(_) => Settings::default(),
    }
}

pub(super) fn save_settings(s: &Settings) {
    let Some(path) = settings_path() else { return };
    if let Err(e) = ambient_core::atomic::write(&path, serde_json::to_string_pretty(s).unwrap_or_default().as_bytes()) {
        log::warn!("could not save the viewer settings: {e}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Settings survive a save/load round trip; a file from an older version with fields missing
    /// loads with defaults for those fields; garbage falls back to the defaults.
    #[test]
    fn settings_round_trip_and_tolerate_old_files() {
        let s = Settings { model: "lambert".into(), n: 37.5, max_edge: Some(0.05), ..Settings::default() };
        let text = serde_json::to_string(&s).unwrap_or_default();
        assert_eq!(serde_json::from_str::<Settings>(&text).ok(), Some(s));
        let old: Settings = serde_json::from_str(r#"{"model": "phong", "k_d": 0.2}"#).unwrap_or_default();
        assert_eq!((old.k_d, old.rays), (0.2, BakeSettings::default().rays));
        assert!(serde_json::from_str::<Settings>("not json").is_err());
    }
}
