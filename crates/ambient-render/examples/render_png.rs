//! Renders the embedded scene headless in one model and writes a PNG:
//! `cargo run -p ambient-render --example render_png [MODEL] [OUT.png]` (default: phong-cone,
//! `target/render_png.png`). Without a GPU adapter it says so and exits (CI sets `CI=true`, which
//! makes that an error).

use ambient_core::camera::{self, Camera};
use ambient_core::models::{Material, Model};
use ambient_render::renderer::{self, Frame, GpuMesh, Renderer};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).filter(|a| !a.starts_with('-')).collect();
    let model: Model = args.first().map_or(Ok(Model::PhongCone), |m| m.parse())?;
    let out =
        args.get(1).cloned().unwrap_or_else(|| format!("{}/../../target/render_png.png", env!("CARGO_MANIFEST_DIR")));
    let ctx = match ambient_render::gpu::GpuContext::headless() {
        Ok(c) => c,
        Err(e) if std::env::var("CI").as_deref() == Ok("true") => return Err(e.into()),
        Err(e) => {
            eprintln!("no GPU adapter ({e}); nothing rendered");
            return Ok(());
        }
    };
    // The scene and its bake come from ambient-bake; the renderer never sees glTF.
    let scene = ambient_scene::scenes::default_scene()?;
    let settings = ambient_bake::BakeSettings { rays: 32, ..Default::default() }.validate()?;
    let bake = ambient_bake::bake(&scene, &settings, &|_, _| true)?;
    let vertices = renderer::interleave(&scene.positions, &scene.normals, &scene.albedo(), &scene.uvs, &bake.vertices);
    let mesh = GpuMesh::new(&ctx.device, &vertices, &scene.triangles)?;
    let luts = ambient_render::default_lut::load_all()?;
    let r = Renderer::new(&ctx.device, &ctx.queue, &luts, renderer::DISPLAY_FORMAT)?;
    let size = (320, 180);
    let cam = Camera::frame(mesh.bounds.0, mesh.bounds.1, camera::default_view_direction(), 40.0, 320.0 / 180.0);
    let frame = Frame {
        camera: cam,
        clip: cam.clip_planes(mesh.bounds.0, mesh.bounds.1),
        model,
        material: Material::default(),
        exposure: 1.0,
        use_color: false,
        lod: None,
        environment: None,
    };
    let image = ambient_render::readback::render_image(&ctx.device, &ctx.queue, &r, &mesh, &frame, size, None)?;
    let rgb: Vec<u8> =
        image.pixels.iter().flat_map(|p| [p[0], p[1], p[2]]).map(|v| (v * 255.0).round() as u8).collect();
    let png = image::RgbImage::from_raw(size.0, size.1, rgb).ok_or("image size")?;
    let mut bytes = std::io::Cursor::new(Vec::new());
    png.write_to(&mut bytes, image::ImageFormat::Png)?;
    ambient_core::atomic::write(std::path::Path::new(&out), bytes.get_ref())?;
    println!("wrote {out} ({model} on {})", ctx.adapter_name());
    Ok(())
}
