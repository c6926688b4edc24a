// eta_lut_probe.wgsl — compute shader for the GPU LUT test: η at a list of (θ, n) points through
// eta_lut_eta and the renderer's sampler. Composed after eta_lut.wgsl.

@group(0) @binding(0) var lut: texture_2d<f32>;
@group(0) @binding(1) var lut_sampler: sampler;
@group(0) @binding(2) var<uniform> lut_params: EtaLutParams;
@group(0) @binding(3) var<storage, read> points: array<vec2<f32>>;
@group(0) @binding(4) var<storage, read_write> result: array<f32>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= arrayLength(&points) {
        return;
    }
    let p = points[id.x];
    result[id.x] = eta_lut_eta(lut, lut_sampler, p.x, p.y, lut_params);
}
