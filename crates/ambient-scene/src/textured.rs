//! The textured demonstration scene (`assets/scenes/textured.glb`): every way a glTF file colours a
//! surface, on shapes whose occlusion shows — a checker-textured floor (`REPEAT`), a crate with a
//! plank texture on each face, a fence whose texture's alpha cuts the gaps between its boards
//! (`MASK`, double-sided: it occludes only where it is solid), and a sphere coloured by `COLOR_0`.
//! The images are made here and embedded as PNG, so the file is deterministic and freshness-checked
//! like the other scenes.

use glam::Vec3;
use serde_json::json;

use crate::gltf_write::{GltfBuilder, component};
use crate::shapes::{self, Mesh};

/// PNG bytes of a `w × h` RGBA image given texel by texel.
fn png(w: u32, h: u32, texel: impl Fn(u32, u32) -> [u8; 4]) -> Vec<u8> {
    let rgba: Vec<u8> = (0..h).flat_map(|y| (0..w).map(move |x| (x, y))).flat_map(|(x, y)| texel(x, y)).collect();
    let mut out = std::io::Cursor::new(Vec::new());
    // An in-memory encode of a valid buffer cannot fail; an empty image would only make the texture
    // unusable, which the loader reports.
    if let Some(img) = image::RgbaImage::from_raw(w, h, rgba) {
        let _ = img.write_to(&mut out, image::ImageFormat::Png);
    }
    out.into_inner()
}

/// Texture coordinates of a [`Mesh::grid`]-built mesh of `faces` grids of `n × n` quads each.
fn grid_uvs(faces: usize, n: u32, scale: f32) -> Vec<[f32; 2]> {
    (0..faces)
        .flat_map(|_| {
            (0..=n).flat_map(move |j| (0..=n).map(move |i| [scale * i as f32 / n as f32, scale * j as f32 / n as f32]))
        })
        .collect()
}

/// Adds `mesh` with TEXCOORD_0 `uvs` (and COLOR_0 `colors`) as a mesh of one primitive.
fn add(
    b: &mut GltfBuilder,
    mesh: &Mesh,
    name: &str,
    uvs: Option<&[[f32; 2]]>,
    colors: Option<&[[f32; 4]]>,
    material: usize,
) {
    let pos = b.vec3(&mesh.positions.iter().map(|p| p.to_array()).collect::<Vec<_>>());
    let nrm = b.vec3(&mesh.normals.iter().map(|p| p.to_array()).collect::<Vec<_>>());
    let mut attributes = json!({"POSITION": pos, "NORMAL": nrm});
    if let Some(uvs) = uvs {
        let bytes: Vec<u8> = uvs.iter().flatten().flat_map(|x| x.to_le_bytes()).collect();
        let view = b.view(&bytes, None);
        attributes["TEXCOORD_0"] = json!(b.accessor(Some(view), component::F32, uvs.len(), "VEC2", json!({})));
    }
    if let Some(colors) = colors {
        let bytes: Vec<u8> = colors.iter().flatten().flat_map(|x| x.to_le_bytes()).collect();
        let view = b.view(&bytes, None);
        attributes["COLOR_0"] = json!(b.accessor(Some(view), component::F32, colors.len(), "VEC4", json!({})));
    }
    let flat: Vec<u32> = mesh.triangles.iter().flatten().copied().collect();
    let idx = b.indices(&flat, component::U32);
    let m = b.mesh(vec![json!({"attributes": attributes, "indices": idx, "material": material})]);
    let n = b.node(json!({"mesh": m, "name": name}));
    b.root(n);
}

/// The scene as `.glb` bytes.
pub fn glb() -> Vec<u8> {
    let mut b = GltfBuilder::default();
    let images = [
        png(64, 64, |x, y| if (x / 8 + y / 8) % 2 == 0 { [214, 196, 160, 255] } else { [70, 92, 120, 255] }),
        png(64, 64, |x, y| {
            let plank = (y / 16) % 2 == 0;
            let grain = ((x * 7 + y * 3) % 11) as u8 * 3;
            if y % 16 == 0 {
                [60, 40, 25, 255]
            } else if plank {
                [170 - grain, 120 - grain, 70, 255]
            } else {
                [150 - grain, 100 - grain, 55, 255]
            }
        }),
        png(64, 16, |x, _| if (x % 16) < 10 { [235, 235, 230, 255] } else { [0, 0, 0, 0] }),
    ];
    let mut image_json = Vec::new();
    for (k, bytes) in images.iter().enumerate() {
        let view = b.view(bytes, None);
        image_json.push(json!({"bufferView": view, "mimeType": "image/png", "name": format!("image {k}")}));
    }
    b.json["images"] = json!(image_json);
    b.json["samplers"] = json!([{"magFilter": 9729, "minFilter": 9987, "wrapS": 10497, "wrapT": 10497}]);
    b.json["textures"] = json!([{"source": 0, "sampler": 0}, {"source": 1, "sampler": 0}, {"source": 2, "sampler": 0}]);
    b.json["materials"] = json!([
        {"name": "checker floor", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicFactor": 0.0}},
        {"name": "crate", "pbrMetallicRoughness": {"baseColorTexture": {"index": 1}, "metallicFactor": 0.0}},
        {"name": "fence", "pbrMetallicRoughness": {"baseColorTexture": {"index": 2}, "metallicFactor": 0.0},
         "alphaMode": "MASK", "alphaCutoff": 0.5, "doubleSided": true},
        {"name": "vertex colours", "pbrMetallicRoughness": {"baseColorFactor": [1.0, 1.0, 1.0, 1.0], "metallicFactor": 0.0}},
    ]);
    let floor = shapes::plane(Vec3::ZERO, 6.0, 96);
    add(&mut b, &floor, "floor", Some(&grid_uvs(1, 96, 6.0)), None, 0);
    let crate_ = shapes::grid_box(Vec3::new(-0.9, 0.5, 0.3), Vec3::splat(0.5), 16);
    add(&mut b, &crate_, "crate", Some(&grid_uvs(6, 16, 1.0)), None, 1);
    let mut fence = Mesh::grid(64, 16, false, |u, v| Vec3::new(-2.0 + 4.0 * u, 1.1 * v, -1.2));
    fence.normals = vec![Vec3::Z; fence.positions.len()];
    let fence_uv: Vec<[f32; 2]> =
        (0..=16).flat_map(|j| (0..=64).map(move |i| [4.0 * i as f32 / 64.0, 1.0 - j as f32 / 16.0])).collect();
    add(&mut b, &fence, "fence", Some(&fence_uv), None, 2);
    let sphere = shapes::sphere(Vec3::new(1.0, 0.55, 0.5), 0.55, 48, 24);
    let colors: Vec<[f32; 4]> =
        sphere.normals.iter().map(|n| [0.5 + 0.45 * n.x, 0.5 + 0.45 * n.y, 0.5 + 0.45 * n.z, 1.0]).collect();
    add(&mut b, &sphere, "sphere", None, Some(&colors), 3);
    b.to_glb()
}
