// cone_probe.wgsl — compute shader of the GPU cone test: for each (δ, α, n, cos β) point, the 3D
// cone table through cone_lut_g_w, lambert_cone and the Lagarde factor as the renderer calls them
// (the renderer samples the table's slice at its n, cone_lut_g_slice, with the same coordinates,
// cone_lut_uv; crates/ambient-render/tests/cone_slice.rs checks the slice against the 3D filter).
// Composed after eta_lut.wgsl, cone_lut.wgsl and models.wgsl.

@group(0) @binding(0) var lut: texture_3d<f32>;
@group(0) @binding(1) var lut_sampler: sampler;
@group(0) @binding(2) var<uniform> lut_params: ConeLutParams;
@group(0) @binding(3) var<storage, read> points: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> result: array<vec4<f32>>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= arrayLength(&points) {
        return;
    }
    let p = points[id.x];
    let g = cone_lut_g_w(lut, lut_sampler, p.x, p.y, cone_lut_w(p.z, lut_params), lut_params);
    // (V_c, N·V) for the Lagarde factor reuse the point's α and δ: any values in [0, 1] will do.
    let so = lagarde_specular_occlusion(cos(p.x) * 0.5 + 0.5, cos(p.y), phong_roughness(p.z));
    result[id.x] = vec4<f32>(g, lambert_cone(p.w, cos(p.y)), so, 0.0);
}
