//! The fragment stages that declare only the locations their model reads (`ambient_render::varyings`)
//! draw what the stage declaring all seven draws: every model and debug view, with and without the
//! material's colour, on a mesh whose vertices differ in every attribute (so a location left out,
//! which arrives as zero, changes the image), with opaque, alpha-tested and blended textured
//! materials and a plain one, with and without vertex colours (without, `phong-caps` carries its
//! second cap in the colour's location), under the uniform sky, a map, and a map with a sun.

#[allow(dead_code)] // the compute-dispatch helper serves the probe tests, not this one
mod common;

use ambient_core::camera::{self, Camera};
use ambient_core::models::{Material, Model};
use ambient_core::surface::{AlphaMode, IDENTITY_TRANSFORM, Image, Sampler, SurfaceMaterial, TextureRef};
use ambient_render::readback;
use ambient_render::renderer::{self, Frame, GpuMesh, GpuVertex, Renderer};
use ambient_render::surfaces::GpuSurfaces;

const N: usize = 24;

/// A wavy `N × N` grid; every attribute varies from vertex to vertex.
fn grid(vertex_colors: bool) -> (Vec<GpuVertex>, Vec<[u32; 3]>) {
    let mut v = Vec::new();
    for j in 0..N {
        for i in 0..N {
            let (x, z) = (i as f32 / (N - 1) as f32 * 2.0 - 1.0, j as f32 / (N - 1) as f32 * 2.0 - 1.0);
            let y = 0.15 * (3.0 * x).sin() * (2.0 * z).cos();
            let n = glam::Vec3::new(
                -0.45 * (3.0 * x).cos() * (2.0 * z).cos(),
                1.0,
                0.3 * (3.0 * x).sin() * (2.0 * z).sin(),
            )
            .normalize();
            let wobble = |k: f32| 0.5 + 0.4 * (k * x + 1.7 * k * z).sin();
            let bent = (n + glam::Vec3::new(wobble(2.0) - 0.5, 0.0, wobble(3.0) - 0.5)).normalize();
            let cap2 = glam::Vec3::new(wobble(5.0) - 0.5, 1.0, wobble(1.3) - 0.5).normalize();
            v.push(GpuVertex {
                position: [x, y, z],
                normal: n.to_array(),
                color: if vertex_colors { [wobble(1.0), wobble(2.5), wobble(4.0), 1.0] } else { [1.0; 4] },
                bent: bent.to_array(),
                visibility: [wobble(1.5), wobble(2.2), wobble(3.1) * 0.9, 2.0 * wobble(0.7)],
                uv: [x * 2.0, z * 2.0, z, x],
                caps: [[n.x, n.y, n.z, wobble(1.1)], [cap2.x, cap2.y, cap2.z, wobble(2.9)]],
                sh: [
                    [0.3 * wobble(0.4), 0.1 * wobble(1.9), -0.1 * wobble(2.3), 0.05],
                    [0.02, -0.03, 0.04 * wobble(3.3), 0.01],
                    [-0.02 * wobble(1.2), 0.01, 0.02 * wobble(0.9), -0.01],
                    [0.01 * wobble(2.1), -0.02, 0.0, 0.015],
                    [0.01, -0.01 * wobble(0.7), 0.005, 0.01 * wobble(2.7)],
                    [-0.005 * wobble(1.6), 0.01, -0.01, 0.005 * wobble(0.2)],
                ],
                sh24: 0.01 * wobble(1.1),
            });
        }
    }
    let mut t = Vec::new();
    for j in 0..N - 1 {
        for i in 0..N - 1 {
            let k = (j * N + i) as u32;
            t.push([k, k + N as u32, k + 1]);
            t.push([k + 1, k + N as u32, k + 1 + N as u32]);
        }
    }
    (v, t)
}

/// A checker with a ramp in alpha: 0.2–1, so the alpha test cuts and blending shows.
fn texture() -> Image {
    let (w, h) = (16u32, 16u32);
    let mut rgba = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let on = (x / 4 + y / 4) % 2 == 0;
            rgba.extend_from_slice(&[if on { 230 } else { 40 }, (x * 16) as u8, (y * 16) as u8, (50 + x * 13) as u8]);
        }
    }
    Image { name: "checker".into(), width: w, height: h, rgba }
}

fn surfaces(device: &wgpu::Device, queue: &wgpu::Queue) -> GpuSurfaces {
    let tex = |tex_coord| {
        Some(TextureRef { image: 0, sampler: Sampler::default(), tex_coord, transform: IDENTITY_TRANSFORM })
    };
    let material = |alpha_mode, texture, base_color| SurfaceMaterial {
        name: format!("{alpha_mode:?}"),
        base_color,
        texture,
        alpha_mode,
        alpha_cutoff: 0.5,
        double_sided: true,
    };
    let materials = [
        material(AlphaMode::Opaque, tex(0), [0.9, 0.8, 0.7, 1.0]),
        material(AlphaMode::Mask, tex(1), [1.0; 4]),
        material(AlphaMode::Blend, tex(0), [0.6, 0.9, 1.0, 0.8]),
        material(AlphaMode::Opaque, None, [0.5, 0.7, 0.9, 1.0]),
    ];
    GpuSurfaces::new(device, queue, &materials, &[texture()], &SurfaceMaterial::default())
}

/// The lights a case is drawn under.
#[derive(Clone, Copy, Debug)]
enum Light {
    /// The uniform sky.
    Uniform,
    /// The built-in sky (no sun split off): every model reads other values under a map (the
    /// irradiance map at the normal, the blocked irradiance, the cone's irradiance, the lobe map
    /// at the mirror direction).
    Sky,
    /// A map with a sun split off: the models that shadow it read the world position too (`SUNS`).
    Sun,
}

/// Draws every model under `light` with both renderers, on the grid with or without vertex
/// colours, with and without the material's colour, and asserts the same bytes.
fn pruned_and_full_agree(light: Light, vertex_colors: bool) {
    let Some(ctx) = common::device_or_skip() else { return };
    let luts = ambient_render::default_lut::load_all().expect("luts");
    let mut pruned = Renderer::new(&ctx.device, &ctx.queue, &luts, renderer::DISPLAY_FORMAT).expect("renderer");
    let mut full = Renderer::new(&ctx.device, &ctx.queue, &luts, renderer::DISPLAY_FORMAT)
        .expect("renderer")
        .reading_every_location();
    let map = match light {
        Light::Uniform => None,
        Light::Sky => Some(ambient_core::environment::procedural_sky(32)),
        Light::Sun => {
            // A disc 4° across, 35° up, holding most of the light, over a dim gradient.
            let sun = glam::DVec3::new(0.6, 0.57, 0.56).normalize();
            Some(ambient_core::environment::Environment::from_fn("sun", 128, move |d| {
                let glow = if d.dot(sun) > 2f64.to_radians().cos() { 900.0 } else { 0.0 };
                [(0.3 + 0.2 * d.y + glow) as f32, (0.35 + 0.2 * d.y + glow) as f32, (0.4 + 0.3 * d.y + glow) as f32]
            }))
        }
    };
    if let (Light::Sun, Some(m)) = (light, &map) {
        assert_eq!(ambient_core::sun::split(m).map(|s| s.suns.len()), Some(1), "the map's sun is split off");
    }
    for r in [&mut pruned, &mut full] {
        r.set_environment(&ctx.device, &ctx.queue, map.as_ref());
    }
    let environment = map.as_ref().map(|_| renderer::EnvLight { rotation_deg: 70.0, intensity: 0.8 });
    let material = Material { i_a: 0.25, k_a: 0.5, k_d: 0.6, k_s: 1.0, n: 10.0 };
    let (v, t) = grid(vertex_colors);
    // Materials in bands of triangles, so each covers a part of the image.
    let surface_of: Vec<u32> = (0..t.len()).map(|i| (i * 4 / t.len()) as u32).collect();
    let mut mesh =
        GpuMesh::with_surfaces(&ctx.device, &v, &t, &surface_of, surfaces(&ctx.device, &ctx.queue)).expect("mesh");
    mesh.vertex_colors = vertex_colors;
    let cam = Camera::frame(mesh.bounds.0, mesh.bounds.1, camera::default_view_direction(), 40.0, 1.3);
    // Under a sun only the models that read it.
    let models: Vec<Model> = match light {
        Light::Sun => Model::ALL.into_iter().filter(|&m| ambient_render::sun_shadow::reads_sun(m)).collect(),
        _ => Model::ALL.to_vec(),
    };
    assert!(!models.is_empty());
    for &model in &models {
        for use_color in [false, true] {
            let frame = Frame {
                camera: cam,
                clip: cam.clip_planes(mesh.bounds.0, mesh.bounds.1),
                model,
                material,
                exposure: 1.5,
                use_color,
                lod: None,
                environment,
            };
            let render = |r: &Renderer| {
                readback::render_image(&ctx.device, &ctx.queue, r, &mesh, &frame, (96, 64), None).expect("render")
            };
            let (a, b) = (render(&pruned), render(&full));
            let covered = b.pixels.iter().filter(|p| p[3] > 0.0).count();
            assert!(covered > 1000, "{model:?}: {covered} covered pixels");
            // The same arithmetic on the same interpolated values: the same stored bytes.
            let worst = a
                .pixels
                .iter()
                .zip(&b.pixels)
                .flat_map(|(p, q)| (0..4).map(move |c| (p[c] - q[c]).abs()))
                .fold(0.0f32, f32::max);
            assert!(
                worst == 0.0,
                "{model:?}, colour {use_color}, vertex colours {vertex_colors}, {light:?}: worst difference {worst}"
            );
        }
    }
}

// Six tests, so that the harness draws them on both cores: the pipelines' compilation is the time.
#[test]
fn pruned_stages_agree_under_the_uniform_sky_with_vertex_colours() {
    pruned_and_full_agree(Light::Uniform, true);
}

#[test]
fn pruned_stages_agree_under_the_uniform_sky_without_vertex_colours() {
    pruned_and_full_agree(Light::Uniform, false);
}

#[test]
fn pruned_stages_agree_under_a_map_with_vertex_colours() {
    pruned_and_full_agree(Light::Sky, true);
}

#[test]
fn pruned_stages_agree_under_a_map_without_vertex_colours() {
    pruned_and_full_agree(Light::Sky, false);
}

#[test]
fn pruned_stages_agree_under_a_sun_with_vertex_colours() {
    pruned_and_full_agree(Light::Sun, true);
}

#[test]
fn pruned_stages_agree_under_a_sun_without_vertex_colours() {
    pruned_and_full_agree(Light::Sun, false);
}
