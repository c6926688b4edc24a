//! Alpha-tested occluders (glTF `MASK`): a texel whose alpha is under the material's cutoff is cut
//! away, for the rays of the bake and of the ground truth as for the rasteriser. The test samples the
//! texture on the CPU ([`Scene::albedo_at`]) at the hit's barycentric coordinates, as production bakers
//! do for foliage and fences.
//!
//! The bake keeps its fast path: the opaque triangles go into the main BVH (bundled rays); the masked
//! ones into a second BVH ([`Cutouts`]) that only the rays the first left unblocked are cast against,
//! one at a time, each hit offered to the alpha test. `BLEND` surfaces occlude fully: a blended
//! window darkens what is under it as much as a wall (a per-ray coverage would need stochastic
//! transparency, which the per-vertex integral cannot represent with one occluder set).

use ambient_core::surface::AlphaMode;
use glam::{DVec3, Vec3, Vec3A};

use crate::trace::Tracer;
use ambient_scene::scene::Scene;

/// Which triangles are alpha-tested, and the test.
pub struct AlphaTest<'a> {
    scene: &'a Scene,
    instance_of: Vec<u32>,
    masked: Vec<bool>,
}

impl<'a> AlphaTest<'a> {
    /// `None` when no material of the scene cuts texels away.
    pub fn new(scene: &'a Scene) -> Option<Self> {
        if !scene.has_masks() {
            return None;
        }
        let instance_of = scene.triangle_instances();
        let masked_instance: Vec<bool> =
            scene.instances.iter().map(|i| scene.material_of(i).alpha_mode == AlphaMode::Mask).collect();
        let masked = instance_of.iter().map(|&i| masked_instance[i as usize]).collect();
        Some(AlphaTest { scene, instance_of, masked })
    }

    /// Whether triangle `tri` is alpha-tested.
    pub fn is_masked(&self, tri: u32) -> bool {
        self.masked.get(tri as usize).copied().unwrap_or(false)
    }

    /// Whether the surface of triangle `tri` is there at the world point `p` (on its plane): true
    /// unless it is alpha-tested and its alpha there is under the cutoff.
    pub fn solid_at(&self, tri: u32, p: DVec3) -> bool {
        if !self.is_masked(tri) {
            return true;
        }
        let [ta, tb, tc] = self.scene.triangles[tri as usize].map(|i| self.scene.positions[i as usize].as_dvec3());
        let (_, w1, w2) = ambient_scene::scene::barycentric(p, ta, tb, tc);
        let inst = &self.scene.instances[self.instance_of[tri as usize] as usize];
        let alpha = self.scene.albedo_at(inst, tri as usize, w1 as f32, w2 as f32)[3];
        alpha >= self.scene.material_of(inst).alpha_cutoff
    }
}

/// The bake's second BVH, over the alpha-tested triangles only.
pub struct Cutouts<'a> {
    test: AlphaTest<'a>,
    tracer: Tracer,
    /// Scene triangle of each of the tracer's triangles.
    ids: Vec<u32>,
}

impl<'a> Cutouts<'a> {
    /// Splits `scene`'s triangles: the opaque ones (for the main BVH) and, when some are
    /// alpha-tested, their own BVH. Without alpha tests the scene's triangles are borrowed as they are.
    pub fn split(scene: &'a Scene) -> (std::borrow::Cow<'a, [[u32; 3]]>, Option<Cutouts<'a>>) {
        let Some(test) = AlphaTest::new(scene) else { return (scene.triangles.as_slice().into(), None) };
        let (mut opaque, mut masked, mut ids) = (Vec::new(), Vec::new(), Vec::new());
        for (i, t) in scene.triangles.iter().enumerate() {
            if test.is_masked(i as u32) {
                masked.push(*t);
                ids.push(i as u32);
            } else {
                opaque.push(*t);
            }
        }
        // Copies of a triangle are one occluder only where they cut the same texels away.
        let cut = |k: usize| {
            let tri = ids[k] as usize;
            let inst = &scene.instances[test.instance_of[tri] as usize];
            (inst.material, scene.triangles[tri].map(|v| scene.uvs[v as usize].map(f32::to_bits)))
        };
        let tracer = Tracer::new_keyed(&scene.positions, &masked, cut);
        (opaque.into(), Some(Cutouts { test, tracer, ids }))
    }

    /// Whether an alpha-tested surface blocks the world-space ray from `origin` along the unit
    /// `dir` within world distance `tmax`, under the bake's near-hit rule (`near`, world).
    pub fn blocks(&self, origin: Vec3, dir: Vec3, tmax: f32, near: f32) -> bool {
        let s = self.tracer.scale();
        let o = self.tracer.to_local(origin);
        let d = Vec3A::from(dir);
        self.tracer.occluded_where(o, d, tmax * s, near * s, |tri, t| {
            let p = origin.as_dvec3() + dir.as_dvec3() * f64::from(t / s);
            self.test.solid_at(self.ids[tri as usize], p)
        })
    }
}
