//! The ground truth (docs/design.md §6): a CPU renderer that evaluates, per pixel, the ambient integral
//! of eq. (9) over the truly unblocked directions by Monte Carlo, with the bake's BVH — no bake, no
//! per-vertex interpolation of visibility, no LUT.
//!
//! Per sample: a primary ray through a uniformly jittered point of the pixel (the same pinhole as
//! the GPU's, [`Camera::ray`]) finds the closest triangle; the surface normal there is the
//! barycentric interpolation of the vertex normals (the surface the rasteriser shades); one
//! secondary ray per term then tests visibility from that point:
//!
//! * `V_u` (traditional): a uniform direction over `H(N)`, estimator `1{unblocked}`;
//! * `V_c` (Lambert, and Phong's diffuse part): a cosine-distributed direction, estimator `1{unblocked}`;
//! * Phong's specular part `k_s i_a ∫_Π max(R_a·V, 0)^n dω`: since `R_a·V = L·R_V` with
//!   `R_V = 2N(N·V) − V`, a direction drawn with density `(n+1)/(2π) · max(L·R_V, 0)^n` gives the
//!   estimator `(2π/(n+1)) · 1{L ∈ H(N), unblocked}`.
//!
//! Surfaces as the rasteriser draws them: a primary ray passes through the back of a single-sided
//! triangle (glTF `doubleSided` false, culled) and through the cut-away texels of an alpha-tested
//! one (`MASK`), and over a blended one (`BLEND`) it goes on behind it, the layers composited front
//! to back by their alpha. The albedo is `baseColorFactor × COLOR_0 × baseColorTexture`, the texture
//! sampled on the CPU (bilinear, level 0, the sampler's wraps; [`Scene::albedo_at`]). Secondary
//! rays pass through cut-away texels too ([`crate::alpha`]); every other surface blocks them from
//! either side.
//!
//! Under an environment map ([`EnvReference`], docs/design.md §7) the uniform `i_a` becomes the
//! map's radiance `L(ω)`, looked up bilinearly in the turned map:
//!
//! * Lambert's `k_d ∫_Π L(ω) (N·ω) dω` takes two directions per sample, one cosine-distributed and
//!   one drawn from the map in proportion to its luminance ([`ambient_core::environment::Sampler`]),
//!   combined by the balance heuristic: each unblocked direction above the surface adds
//!   `L(ω)(N·ω) / (p_cos(ω) + p_env(ω))`;
//! * Phong's specular `k_s ∫_Π L(ω) max(R_V·ω, 0)^n dω` takes two directions too, one from the lobe
//!   (density `p_lobe = (n+1)/(2π) max(R_V·ω, 0)^n`) and one from the map, by the balance
//!   heuristic: each unblocked direction above the surface adds
//!   `L(ω) max(R_V·ω, 0)^n / (p_lobe(ω) + p_env(ω))` (a sun's reflection is found by the map's
//!   sample where the lobe's rarely hits it);
//! * the traditional term's `i_a` is the map's mean radiance (what a constant ambient term of the
//!   map is), `k_a · 2π L̄ · V_u`.
//!
//! A pixel's value is the mean over its samples (a missed primary ray contributes 0, like the GPU's
//! clear colour) and its coverage the fraction of samples that hit. Samples come from a
//! PCG-family generator seeded by the pixel index and the seed: deterministic, independent of the
//! thread count. The same offset and near-hit rule as the bake lift the secondary origins.

use std::f64::consts::PI;

use ambient_core::camera::Camera;
use ambient_core::environment::{Environment, Sampler, rotate_y};
use ambient_core::models::{Material, Model};
use glam::{DVec3, Vec3, Vec3A};
use rayon::prelude::*;

use crate::alpha::AlphaTest;
use crate::bake::ValidSettings;
use crate::sampling::{basis, cosine_dir, lobe_dir, uniform_dir};
use crate::trace::Tracer;
use ambient_scene::scene::{Scene, barycentric};

/// An environment map as the reference reads it: the map, its importance sampler, its rotation
/// about +Y (radians) and intensity.
#[derive(Clone, Debug)]
pub struct EnvReference {
    env: Environment,
    sampler: Option<Sampler>,
    rotation: f64,
    intensity: f64,
    mean: DVec3,
}

impl EnvReference {
    /// The map turned by `rotation_deg` about +Y and scaled by `intensity`.
    pub fn new(env: Environment, rotation_deg: f64, intensity: f64) -> EnvReference {
        let sampler = Sampler::new(&env);
        let m = env.mean();
        let mean = DVec3::new(f64::from(m[0]), f64::from(m[1]), f64::from(m[2])) * intensity;
        EnvReference { env, sampler, rotation: rotation_deg.to_radians(), intensity, mean }
    }

    /// The radiance arriving from world direction `d`: the texel's own, the map constant over
    /// each texel as its importance sampler draws it (bilinear radiance against a density constant
    /// per texel spreads a sun of a few texels into neighbours the sampler rarely draws: fireflies
    /// past any sample count).
    fn radiance(&self, d: DVec3) -> DVec3 {
        self.env.texel_radiance(d, self.rotation) * self.intensity
    }

    /// A world direction drawn from the turned map (`None`: a black map) and its density.
    fn sample(&self, u: (f64, f64)) -> Option<(DVec3, f64)> {
        self.sampler.as_ref().map(|s| {
            let (d, p) = s.sample(u);
            (rotate_y(d, self.rotation), p)
        })
    }

    /// The density of drawing world direction `d` by [`EnvReference::sample`].
    fn pdf(&self, d: DVec3) -> f64 {
        self.sampler.as_ref().map_or(0.0, |s| s.pdf(rotate_y(d, -self.rotation)))
    }
}

/// Settings of a reference render.
#[derive(Clone, Debug)]
pub struct ReferenceSettings {
    /// Samples per pixel (each: one primary ray, one or two secondary rays).
    pub spp: u32,
    /// Multiply the ambient and diffuse terms by the material albedo.
    pub use_color: bool,
    /// Seed of the sample sequence.
    pub seed: u64,
    /// The environment map in place of the uniform `i_a` (`None`: the uniform sky).
    pub env: Option<std::sync::Arc<EnvReference>>,
}

impl Default for ReferenceSettings {
    fn default() -> Self {
        ReferenceSettings { spp: 256, use_color: false, seed: 0, env: None }
    }
}

/// A reference image: per pixel the mean radiance (RGB), the coverage and the standard error of
/// the mean (the estimator's spread / √spp, over the channels).
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Row-major, row 0 at the top: `[r, g, b, coverage]`.
    pub pixels: Vec<[f32; 4]>,
    /// Standard error of each pixel's mean: the root of the three channels' mean variance of the
    /// mean (one channel's where the image is grey).
    pub std_error: Vec<f32>,
    /// Rays cast (primary and secondary).
    pub rays: u64,
}

/// Why a reference cannot be rendered.
#[derive(Debug, PartialEq, thiserror::Error)]
pub enum ReferenceError {
    /// The model has no reference.
    #[error("the reference renders traditional, lambert, phong (and their cone variants), v-u and v-c, not '{0}'")]
    Model(Model),
    /// No samples per pixel.
    #[error("--spp must be at least 1")]
    NoSamples,
    /// An empty image.
    #[error("the image size must be at least 1x1")]
    EmptyImage,
    /// A material coefficient out of range.
    #[error(transparent)]
    Material(#[from] ambient_core::models::MaterialError),
    /// A camera that cannot see.
    #[error(transparent)]
    Camera(#[from] ambient_core::camera::CameraError),
}

/// Whether `model` has a reference. The cone and heuristic variants share the exact integral of
/// the model they approximate ([`Model::ground_truth`]), which is what is rendered for them.
pub fn supports(model: Model) -> bool {
    matches!(model.ground_truth(), Model::Traditional | Model::Lambert | Model::Phong | Model::VU | Model::VC)
}

/// Renders the ground truth of `model` for `scene` (whose BVH is `tracer`), with the offset and
/// maximum distance of `bake` (so that "unblocked" means what it means in the bake).
#[allow(clippy::too_many_arguments)]
pub fn render(
    scene: &Scene,
    tracer: &Tracer,
    camera: &Camera,
    (width, height): (u32, u32),
    model: Model,
    material: &Material,
    bake: &ValidSettings,
    settings: &ReferenceSettings,
) -> Result<ReferenceImage, ReferenceError> {
    if !supports(model) {
        return Err(ReferenceError::Model(model));
    }
    let model = model.ground_truth();
    if settings.spp == 0 {
        return Err(ReferenceError::NoSamples);
    }
    if width == 0 || height == 0 {
        return Err(ReferenceError::EmptyImage);
    }
    material.validate()?;
    camera.validate()?;
    let ctx = Context {
        scene,
        tracer,
        camera,
        width,
        height,
        model,
        material,
        offset: bake.resolved_offset(scene) * tracer.scale(),
        tmax: bake.max_distance.map_or(f32::INFINITY, |d| d * tracer.scale()),
        settings,
        instance_of: scene.triangle_instances(),
        alpha: AlphaTest::new(scene),
    };
    let rows: Vec<(Vec<[f32; 4]>, Vec<f32>, u64)> = (0..height).into_par_iter().map(|i| ctx.row(i)).collect();
    let mut image = ReferenceImage {
        width,
        height,
        pixels: Vec::with_capacity(width as usize * height as usize),
        std_error: Vec::with_capacity(width as usize * height as usize),
        rays: 0,
    };
    for (p, e, r) in rows {
        image.pixels.extend(p);
        image.std_error.extend(e);
        image.rays += r;
    }
    Ok(image)
}

struct Context<'a> {
    scene: &'a Scene,
    tracer: &'a Tracer,
    camera: &'a Camera,
    width: u32,
    height: u32,
    model: Model,
    material: &'a Material,
    offset: f32,
    tmax: f32,
    settings: &'a ReferenceSettings,
    instance_of: Vec<u32>,
    alpha: Option<AlphaTest<'a>>,
}

/// Most surfaces one primary ray looks through (blended layers, cut-away texels, culled backs).
const MAX_LAYERS: usize = 64;

/// What a primary ray found.
struct SurfacePoint {
    position: DVec3,
    normal: DVec3,
    albedo: DVec3,
}

impl Context<'_> {
    fn row(&self, i: u32) -> (Vec<[f32; 4]>, Vec<f32>, u64) {
        let mut pixels = Vec::with_capacity(self.width as usize);
        let mut errors = Vec::with_capacity(self.width as usize);
        let mut rays = 0u64;
        for j in 0..self.width {
            let index = u64::from(i) * u64::from(self.width) + u64::from(j);
            let mut rng = fastrand::Rng::with_seed(splitmix(index ^ splitmix(self.settings.seed)));
            let (mut sum, mut sum_sq, mut coverage) = (DVec3::ZERO, DVec3::ZERO, 0.0f64);
            for _ in 0..self.settings.spp {
                let (x, y) = (f64::from(j) + rng.f64(), f64::from(i) + rng.f64());
                let (origin, dir) = self.camera.ray(x, y, self.width, self.height);
                rays += 1;
                let mut value = DVec3::ZERO;
                let mut covered = 0.0;
                for (p, weight) in self.hits(origin, dir) {
                    let (v, r) = self.shade(&p, dir.as_dvec3(), &mut rng);
                    rays += r;
                    value += v * weight;
                    covered += weight;
                }
                coverage += covered;
                sum += value;
                sum_sq += value * value;
            }
            let k = f64::from(self.settings.spp);
            let mean = sum / k;
            // The channels' mean variance: what an RMSE over the three channels sees of the noise
            // (coloured where the light or the albedo is; the same as one channel's where grey).
            let var = if k > 1.0 {
                ((sum_sq - mean * mean * k) / (k - 1.0)).max(DVec3::ZERO).element_sum() / 3.0
            } else {
                0.0
            };
            pixels.push([mean.x as f32, mean.y as f32, mean.z as f32, (coverage / k) as f32]);
            errors.push((var / k).sqrt() as f32);
        }
        (pixels, errors, rays)
    }

    /// The surfaces a primary ray sees, front to back, each with its weight in the pixel: an opaque
    /// one ends the list with what is left; a blended one takes its alpha of it.
    fn hits(&self, origin: Vec3, dir: Vec3) -> Vec<(SurfacePoint, f64)> {
        use ambient_core::surface::AlphaMode;
        let mut out = Vec::new();
        let (mut after, mut left) = (0.0f32, 1.0f64);
        for _ in 0..MAX_LAYERS {
            let Some((tri, t)) = self.tracer.closest_hit_after(origin, dir, after) else { break };
            // The next search starts just beyond this hit (relative, so that it moves at any scale).
            after = t + t.abs().max(1e-30) * 1e-5;
            let [a, b, c] = self.scene.triangles[tri as usize].map(|v| v as usize);
            let pos = |k: usize| self.scene.positions[k].as_dvec3();
            let inst = &self.scene.instances[self.instance_of[tri as usize] as usize];
            let material = self.scene.material_of(inst);
            let facing = (pos(b) - pos(a)).cross(pos(c) - pos(a)).dot(dir.as_dvec3());
            if !material.double_sided && facing > 0.0 {
                continue;
            }
            let position = origin.as_dvec3() + dir.as_dvec3() * f64::from(t);
            let (w0, w1, w2) = barycentric(position, pos(a), pos(b), pos(c));
            let rgba = self.scene.albedo_at(inst, tri as usize, w1 as f32, w2 as f32);
            if material.alpha_mode == AlphaMode::Mask && rgba[3] < material.alpha_cutoff {
                continue;
            }
            let nrm = |k: usize| self.scene.normals[k].as_dvec3();
            let Some(normal) = (nrm(a) * w0 + nrm(b) * w1 + nrm(c) * w2).try_normalize() else { continue };
            let albedo = if self.settings.use_color {
                DVec3::new(f64::from(rgba[0]), f64::from(rgba[1]), f64::from(rgba[2]))
            } else {
                DVec3::ONE
            };
            let weight = if material.alpha_mode == AlphaMode::Blend { f64::from(rgba[3].clamp(0.0, 1.0)) } else { 1.0 };
            out.push((SurfacePoint { position, normal, albedo }, left * weight));
            left *= 1.0 - weight;
            if left <= 0.0 {
                break;
            }
        }
        out
    }

    /// One sample's radiance and the number of secondary rays it cast.
    fn shade(&self, p: &SurfacePoint, primary: DVec3, rng: &mut fastrand::Rng) -> (DVec3, u64) {
        let m = self.material;
        let (i_a, k_a, k_d, k_s, n) =
            (f64::from(m.i_a), f64::from(m.k_a), f64::from(m.k_d), f64::from(m.k_s), f64::from(m.n));
        let normal = p.normal;
        let (t, b) = basis(normal.as_vec3());
        let to_world = |d: DVec3| t.as_dvec3() * d.x + b.as_dvec3() * d.y + normal * d.z;
        let unblocked = |d: DVec3| self.unblocked(p.position, normal, d);
        let u2 = |rng: &mut fastrand::Rng| (rng.f64(), rng.f64());
        if let Some(env) = &self.settings.env {
            return self.shade_env(env, p, primary, rng);
        }
        match self.model {
            Model::Traditional | Model::VU => {
                let v = f64::from(u8::from(unblocked(to_world(uniform_dir(u2(rng))))));
                let scale = if self.model == Model::VU { 1.0 } else { k_a * 2.0 * PI * i_a };
                (p.albedo * (scale * v), 1)
            }
            Model::Lambert | Model::VC => {
                let v = f64::from(u8::from(unblocked(to_world(cosine_dir(u2(rng))))));
                let scale = if self.model == Model::VC { 1.0 } else { k_d * PI * i_a };
                (p.albedo * (scale * v), 1)
            }
            _ => {
                let diffuse = k_d * PI * i_a * f64::from(u8::from(unblocked(to_world(cosine_dir(u2(rng))))));
                let mirror = mirrored_view(primary, normal);
                let l = lobe_dir(mirror, n, u2(rng));
                let specular = if l.dot(normal) > 0.0 && unblocked(l) { k_s * i_a * 2.0 * PI / (n + 1.0) } else { 0.0 };
                (p.albedo * diffuse + DVec3::splat(specular), 2)
            }
        }
    }

    /// [`Context::shade`] under an environment map (the module's documentation).
    fn shade_env(&self, env: &EnvReference, p: &SurfacePoint, primary: DVec3, rng: &mut fastrand::Rng) -> (DVec3, u64) {
        let m = self.material;
        let (k_a, k_d, k_s, n) = (f64::from(m.k_a), f64::from(m.k_d), f64::from(m.k_s), f64::from(m.n));
        let normal = p.normal;
        let (t, b) = basis(normal.as_vec3());
        let to_world = |d: DVec3| t.as_dvec3() * d.x + b.as_dvec3() * d.y + normal * d.z;
        let unblocked = |d: DVec3| self.unblocked(p.position, normal, d);
        let u2 = |rng: &mut fastrand::Rng| (rng.f64(), rng.f64());
        match self.model {
            Model::VU | Model::VC | Model::Traditional => {
                let d = if self.model == Model::VC { cosine_dir(u2(rng)) } else { uniform_dir(u2(rng)) };
                let v = f64::from(u8::from(unblocked(to_world(d))));
                let value = match self.model {
                    Model::Traditional => p.albedo * env.mean * (k_a * 2.0 * PI * v),
                    _ => DVec3::splat(v),
                };
                (value, 1)
            }
            _ => {
                // Two directions, one of each density, by the balance heuristic.
                let mut e = DVec3::ZERO;
                let mut rays = 0;
                let from_cosine = to_world(cosine_dir(u2(rng)));
                let from_map = env.sample(u2(rng)).map(|(d, _)| d);
                for d in std::iter::once(from_cosine).chain(from_map) {
                    let c = d.dot(normal);
                    if c <= 0.0 {
                        continue;
                    }
                    rays += 1;
                    if unblocked(d) {
                        e += env.radiance(d) * (c / (c / PI + env.pdf(d)));
                    }
                }
                let mut value = p.albedo * e * k_d;
                if self.model == Model::Phong {
                    // Two directions again, one from the lobe and one from the map, by the balance
                    // heuristic: each unblocked direction above the surface adds
                    // L(ω) max(R·ω, 0)^n / (p_lobe(ω) + p_env(ω)).
                    let mirror = mirrored_view(primary, normal);
                    let from_lobe = lobe_dir(mirror, n, u2(rng));
                    let from_map = env.sample(u2(rng)).map(|(d, _)| d);
                    let mut s = DVec3::ZERO;
                    for d in std::iter::once(from_lobe).chain(from_map) {
                        let c = d.dot(mirror);
                        if d.dot(normal) <= 0.0 || c <= 0.0 {
                            continue;
                        }
                        rays += 1;
                        if unblocked(d) {
                            let lobe = c.powf(n);
                            s += env.radiance(d) * (lobe / (lobe * (n + 1.0) / (2.0 * PI) + env.pdf(d)));
                        }
                    }
                    value += s * k_s;
                }
                (value, rays)
            }
        }
    }

    fn unblocked(&self, position: DVec3, normal: DVec3, dir: DVec3) -> bool {
        let n = Vec3A::from(normal.as_vec3());
        let origin = self.tracer.to_local(position.as_vec3()) + n * self.offset;
        let d = Vec3A::from(dir.normalize().as_vec3());
        match &self.alpha {
            None => !self.tracer.occluded_wide(origin, d, self.tmax, 2.0 * self.offset),
            Some(alpha) => {
                let s = f64::from(self.tracer.scale());
                let world = position + normal * (f64::from(self.offset) / s);
                !self.tracer.occluded_where(origin, d, self.tmax, 2.0 * self.offset, |tri, t| {
                    alpha.solid_at(tri, world + dir.normalize() * (f64::from(t) / s))
                })
            }
        }
    }
}

/// The view direction `−primary` mirrored about `normal`, `R_V = 2N(N·V) − V`; θ is clamped to 90°
/// where the interpolated normal faces away from the eye, as in the shader.
fn mirrored_view(primary: DVec3, normal: DVec3) -> DVec3 {
    let mut view = -primary;
    if view.dot(normal) < 0.0 {
        view = (view - normal * view.dot(normal)).try_normalize().unwrap_or(view);
    }
    (normal * (2.0 * normal.dot(view)) - view).normalize()
}

/// The splitmix64 finaliser.
fn splitmix(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}
