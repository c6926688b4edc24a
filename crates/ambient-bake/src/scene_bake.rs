//! A scene's bake as the program makes it, in one call: the bake the file stores, if it carries
//! one and the caller allows it; else the bake through the cache; then the refinement passes,
//! each cached. [`bake_scene`] is what every command and the viewer use, and what a library user
//! gets with the same cache and refinement; what happened is in the returned [`SceneBake`], for the
//! caller to report.

use std::path::PathBuf;

use ambient_scene::Scene;
use ambient_scene::settings::ValidSettings;
use ambient_scene::stored::RecordedSettings;

use crate::bake::{Bake, BakeError, BakeStats};
use crate::cache::{self, CacheOutcome};
use crate::refine::{self, Refine, RefineStats};

/// How to bake a scene.
#[derive(Clone, Debug, Default)]
pub struct BakeRequest {
    /// The settings (checked once, where they entered).
    pub settings: ValidSettings,
    /// Refine where the visibility changes faster than the vertices (`None`: the scene's own
    /// vertices only).
    pub refine: Option<Refine>,
    /// The cache folder (`None`: no cache, [`cache::cache_dir`] for the user's).
    pub cache_dir: Option<PathBuf>,
    /// Read the cache (false: bake afresh, but still leave the result in the cache).
    pub reuse_cache: bool,
    /// Use the bake the scene's file stores, where it has one.
    pub use_stored: bool,
}

/// Where a scene's bake came from.
#[derive(Clone, Debug, PartialEq)]
pub enum Source {
    /// The bake the file stores (`ambient bake --gltf-out`), made with `recorded` (`None`: the
    /// file does not say); `matches` when those are the settings asked for.
    Stored {
        /// The settings the file records.
        recorded: Option<RecordedSettings>,
        /// Whether they are the settings of the request ([`RecordedSettings::made_with`]).
        matches: bool,
    },
    /// Baked or read from the cache.
    Baked(CacheOutcome),
}

/// A scene and its bake, with where the bake came from and what refinement did.
#[derive(Clone, Debug)]
pub struct SceneBake {
    /// The scene the bake belongs to: refined when the request refines, else the scene given.
    pub scene: Scene,
    /// One entry per vertex of [`SceneBake::scene`].
    pub bake: Bake,
    /// Where the bake came from.
    pub source: Source,
    /// What refinement did (`None`: not asked for, or the stored bake was used).
    pub refined: Option<RefineStats>,
}

/// Bakes `scene` as `request` asks; `progress(done, total)` returns false to cancel.
pub fn bake_scene(
    scene: Scene,
    request: &BakeRequest,
    progress: &(dyn Fn(usize, usize) -> bool + Sync),
) -> Result<SceneBake, BakeError> {
    if let (Some(stored), true) = (&scene.stored_bake, request.use_stored) {
        let recorded = stored.settings;
        let matches = recorded.is_some_and(|r| r.made_with(&request.settings));
        let stats =
            BakeStats { vertices: stored.vertices.len(), triangles: scene.triangles.len(), ..Default::default() };
        let bake = Bake { vertices: stored.vertices.clone(), stats };
        return Ok(SceneBake { scene, bake, source: Source::Stored { recorded, matches }, refined: None });
    }
    let dir = request.cache_dir.as_deref();
    match &request.refine {
        Some(r) => {
            let (scene, bake, outcome, stats) =
                refine::bake_refined(scene, &request.settings, r, dir, request.reuse_cache, progress)?;
            Ok(SceneBake { scene, bake, source: Source::Baked(outcome), refined: Some(stats) })
        }
        None => {
            let (bake, outcome) = cache::bake_cached(&scene, &request.settings, dir, request.reuse_cache, progress)?;
            Ok(SceneBake { scene, bake, source: Source::Baked(outcome), refined: None })
        }
    }
}

#[cfg(test)]
mod tests {
    use ambient_scene::scene::StoredBake;
    use ambient_scene::settings::BakeSettings;
    use glam::Vec3;

    use super::*;

    fn request(rays: u32, use_stored: bool, refine: Option<Refine>) -> BakeRequest {
        let settings = BakeSettings { rays, ..Default::default() }.validate().expect("valid");
        BakeRequest { settings, refine, cache_dir: None, reuse_cache: false, use_stored }
    }

    /// A convex sphere whose file claims a bake of its own: `V_u` of ½ everywhere (a bake would
    /// give 1), recorded as made with 32 rays.
    fn sphere_with_a_stored_bake() -> Scene {
        let mut scene = Scene::default();
        ambient_scene::shapes::sphere(Vec3::ZERO, 1.0, 16, 8).add_to(&mut scene, (0, 0, 0));
        let fake = crate::bake::BakedVertex { v_u: 0.5, ..Default::default() };
        let recorded = RecordedSettings { rays: 32, max_distance: None, offset: 1e-4, max_edge: None };
        scene.stored_bake = Some(StoredBake { vertices: vec![fake; scene.vertex_count()], settings: Some(recorded) });
        scene
    }

    /// The stored bake is used as it is when allowed, and said to match only the settings it
    /// records; refused, the scene is baked (a convex sphere: every `V_u` 1), and refined when asked.
    #[test]
    fn the_stored_bake_the_cache_and_refinement_as_asked() {
        let scene = sphere_with_a_stored_bake();
        let yes = |_: usize, _: usize| true;
        let stored = bake_scene(scene.clone(), &request(32, true, None), &yes).expect("baked");
        assert_eq!(
            stored.source,
            Source::Stored { recorded: scene.stored_bake.as_ref().and_then(|s| s.settings), matches: true }
        );
        assert!(stored.bake.vertices.iter().all(|v| v.v_u == 0.5));
        let other = bake_scene(scene.clone(), &request(64, true, None), &yes).expect("baked");
        assert!(matches!(other.source, Source::Stored { matches: false, .. }));
        let fresh = bake_scene(scene.clone(), &request(32, false, None), &yes).expect("baked");
        assert!(matches!(fresh.source, Source::Baked(CacheOutcome::Baked { .. })));
        assert!(fresh.bake.vertices.iter().all(|v| v.v_u == 1.0), "a convex sphere is unoccluded");
        assert!(fresh.refined.is_none());
        let refined = bake_scene(scene, &request(32, false, Some(Refine::default())), &yes).expect("baked");
        assert_eq!(refined.refined.map(|r| r.vertices_after), Some(refined.scene.vertex_count()));
        assert_eq!(refined.bake.vertices.len(), refined.scene.vertex_count());
    }
}
