//! `ambient bake --npz FILE`: the bake as a NumPy archive, for Python users (`numpy.load(FILE)`).
//!
//! One `.npy` array per quantity — `position`, `normal`, `bent` (N × 3 float32), `cap1`, `cap2`
//! (N × 4 float32: axis, cos aperture), `v_u`, `v_c`, `cos_alpha`, `mix` (N float32), `node`,
//! `mesh`, `primitive`, `vertex` (N uint32) — in the CSV's row
//! order: the vertices of each primitive instance in accessor order. The `.npy` encoding is the
//! `npyz` crate's; the archive is a stored (uncompressed) zip, as `numpy.savez` writes, built by the
//! `zip` crate in memory and written atomically.

use std::io::Cursor;

use ambient_bake::Bake;
use ambient_scene::Scene;
use anyhow::Context;
use npyz::WriterBuilder as _;

/// The archive's bytes.
pub fn archive(scene: &Scene, bake: &Bake) -> anyhow::Result<Vec<u8>> {
    // The rows in CSV order.
    let mut rows: Vec<(usize, [u32; 4])> = Vec::with_capacity(scene.vertex_count());
    for inst in &scene.instances {
        for k in 0..inst.vertex_count {
            let ids = [inst.node as u32, inst.mesh as u32, inst.primitive as u32, k];
            rows.push(((inst.first_vertex + k) as usize, ids));
        }
    }
    let n = rows.len() as u64;
    let vec3 = |f: &dyn Fn(usize) -> [f32; 3]| rows.iter().flat_map(|(i, _)| f(*i)).collect::<Vec<f32>>();
    let scalar = |f: &dyn Fn(usize) -> f32| rows.iter().map(|(i, _)| f(*i)).collect::<Vec<f32>>();
    let id = |k: usize| rows.iter().map(|(_, ids)| ids[k]).collect::<Vec<u32>>();
    let vec4 = |f: &dyn Fn(usize) -> [f32; 4]| rows.iter().flat_map(|(i, _)| f(*i)).collect::<Vec<f32>>();
    let sh = rows.iter().flat_map(|(i, _)| bake.vertices[*i].blocked_sh).collect::<Vec<f32>>();
    let floats: [(&str, Vec<f32>, &[u64]); 10] = [
        ("position", vec3(&|i| scene.positions[i].to_array()), &[n, 3]),
        ("normal", vec3(&|i| scene.normals[i].to_array()), &[n, 3]),
        ("v_u", scalar(&|i| bake.vertices[i].v_u), &[n]),
        ("v_c", scalar(&|i| bake.vertices[i].v_c), &[n]),
        ("bent", vec3(&|i| bake.vertices[i].bent), &[n, 3]),
        ("cos_alpha", scalar(&|i| bake.vertices[i].cos_alpha), &[n]),
        ("cap1", vec4(&|i| bake.vertices[i].caps[0]), &[n, 4]),
        ("cap2", vec4(&|i| bake.vertices[i].caps[1]), &[n, 4]),
        ("mix", scalar(&|i| bake.vertices[i].mix), &[n]),
        ("blocked_sh", sh, &[n, ambient_core::sh::COEFFICIENTS as u64]),
    ];
    let mut zip = zip::ZipWriter::new(Cursor::new(Vec::new()));
    let options = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
    for (name, data, shape) in &floats {
        zip.start_file(format!("{name}.npy"), options)?;
        let mut w = npyz::WriteOptions::new().default_dtype().shape(shape).writer(&mut zip).begin_nd()?;
        w.extend(data.iter().copied())?;
        w.finish()?;
    }
    for (k, name) in ["node", "mesh", "primitive", "vertex"].into_iter().enumerate() {
        zip.start_file(format!("{name}.npy"), options)?;
        let mut w = npyz::WriteOptions::new().default_dtype().shape(&[n]).writer(&mut zip).begin_nd()?;
        w.extend(id(k))?;
        w.finish()?;
    }
    Ok(zip.finish().context("finishing the archive")?.into_inner())
}
