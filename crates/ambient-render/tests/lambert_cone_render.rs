//! `lambert-cone` through the whole renderer: the vertex stage evaluates the cone's illuminance
//! `C(β, α)` from each vertex's normal, bent normal and aperture, and the fragments interpolate it
//! (`shaders/ambient.wgsl`). On a flat quad whose four vertices share one cone the interpolated value
//! is that constant, so every covered pixel of the linear target must be `k_d · π i_a · C(β, α)` with
//! `C` from the f64 closed form (`ambient_core::cone::lambert_cone`), in each of its three regimes:
//! the cone wholly above the horizon, clipped by it, and wholly below it.

#[allow(dead_code)] // the compute-dispatch helper serves the probe tests, not this one
mod common;

use ambient_core::camera::{self, Camera};
use ambient_core::cone::lambert_cone;
use ambient_core::models::{Material, Model};
use ambient_render::readback;
use ambient_render::renderer::{self, Frame, GpuMesh, GpuVertex, Renderer};

/// A unit quad in the x–z plane facing +y, every vertex with the bent normal at `beta` from the
/// normal (tilted towards +x) and the aperture `alpha`. The bent normal is given unnormalised (× 3)
/// as a bake's interpolated one may be: the shader normalises it.
fn quad(beta: f64, alpha: f64) -> (Vec<GpuVertex>, Vec<[u32; 3]>) {
    let bent = [3.0 * beta.sin() as f32, 3.0 * beta.cos() as f32, 0.0];
    let corners = [[-1.0, 0.0, -1.0], [1.0, 0.0, -1.0], [-1.0, 0.0, 1.0], [1.0, 0.0, 1.0]];
    let vertices = corners
        .map(|position| GpuVertex {
            position,
            normal: [0.0, 1.0, 0.0],
            color: [1.0; 4],
            bent,
            // V_u and V_c deliberately unlike C(β, α): the model must read neither.
            visibility: [0.9, 0.8, alpha.cos() as f32, 1.0],
            uv: [0.0; 4],
            caps: [[0.0, 1.0, 0.0, 0.0]; 2],
            ..Default::default()
        })
        .to_vec();
    (vertices, vec![[0, 2, 1], [1, 2, 3]])
}

#[test]
fn lambert_cone_renders_the_closed_form_in_every_regime() {
    let Some(ctx) = common::device_or_skip() else { return };
    let luts = ambient_render::default_lut::load_all().expect("luts");
    let r = Renderer::new(&ctx.device, &ctx.queue, &luts, renderer::LINEAR_FORMAT).expect("renderer");
    // k_d · π i_a = 1, so a pixel is C itself.
    let material = Material { i_a: 1.0, k_a: 0.0, k_d: std::f32::consts::FRAC_1_PI, k_s: 0.0, n: 1.0 };
    let deg = std::f64::consts::PI / 180.0;
    // (β, α): above the horizon (β + α < 90°), clipped (|90° − β| < α), below it (β − α > 90°).
    let cases = [(0.0, 60.0), (20.0, 45.0), (60.0, 50.0), (90.0, 30.0), (120.0, 40.0), (150.0, 20.0)];
    for (beta, alpha) in cases {
        let expected = lambert_cone(beta * deg, alpha * deg);
        let (v, t) = quad(beta * deg, alpha * deg);
        let mesh = GpuMesh::new(&ctx.device, &v, &t).expect("mesh");
        let cam = Camera::frame(mesh.bounds.0, mesh.bounds.1, camera::default_view_direction(), 40.0, 1.5);
        let frame = Frame {
            camera: cam,
            clip: cam.clip_planes(mesh.bounds.0, mesh.bounds.1),
            model: Model::LambertCone,
            material,
            exposure: 1.0,
            use_color: false,
            lod: None,
            environment: None,
        };
        let image = readback::render_image(&ctx.device, &ctx.queue, &r, &mesh, &frame, (64, 48), None).expect("render");
        let covered: Vec<f32> = image.pixels.iter().filter(|p| p[3] > 0.0).map(|p| p[0]).collect();
        assert!(covered.len() > 500, "β {beta}°, α {alpha}°: {} covered pixels", covered.len());
        let worst = covered.iter().map(|&c| (f64::from(c) - expected).abs()).fold(0.0, f64::max);
        common::log_uncaptured(&format!(
            "β {beta}°, α {alpha}°: C = {expected:.6}, worst |GPU − C| {worst:.2e} over {} pixels",
            covered.len()
        ));
        // The WGSL function agrees with the f64 one to 4.6e-5 (cone_gpu.rs); interpolating a
        // constant adds f32 rounding of the barycentric weights (~1e-7).
        assert!(worst < 1e-4, "β {beta}°, α {alpha}°: worst {worst:.3e} against C = {expected}");
    }
}
