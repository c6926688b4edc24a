//! Helpers of the GPU probe tests: a headless device (or a loud skip), logging past libtest's
//! capture, and one compute dispatch over a list of points.

use std::io::Write;

use ambient_render::gpu::GpuContext;
use wgpu::util::DeviceExt;

/// Write to the real stderr, past libtest's capture of `eprintln!`, so that CI logs show the
/// adapter and the measured errors even when the test passes.
pub fn log_uncaptured(line: &str) {
    let _ = writeln!(std::io::stderr(), "{line}");
}

/// A headless device, or `None` (with a loud message) where there is none and CI is not set.
pub fn device_or_skip() -> Option<GpuContext> {
    let _ = env_logger::builder().is_test(true).try_init();
    match GpuContext::headless() {
        Ok(ctx) => {
            log_uncaptured(&format!("GPU test on adapter: {}", ctx.adapter_name()));
            Some(ctx)
        }
        Err(e) if std::env::var("CI").as_deref() == Ok("true") => panic!("CI=true but no GPU: {e}"),
        Err(e) => {
            log_uncaptured(&format!("\n!!!!!!!! SKIPPING GPU TEST: {e} !!!!!!!!\n"));
            None
        }
    }
}

/// Runs the compute shader `main` of `source` (workgroups of 64) once per element of `points`:
/// bindings `0..resources.len()` are `resources`, the next one the points (read-only storage),
/// the one after the result (`Out` per point, read back).
pub fn dispatch<P: bytemuck::Pod, Out: bytemuck::Pod>(
    ctx: &GpuContext,
    source: String,
    resources: &[wgpu::BindingResource],
    points: &[P],
) -> Vec<Out> {
    let device = &ctx.device;
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("probe"),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("probe"),
        layout: None,
        module: &module,
        entry_point: Some("main"),
        compilation_options: Default::default(),
        cache: None,
    });
    let input = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("points"),
        contents: bytemuck::cast_slice(points),
        usage: wgpu::BufferUsages::STORAGE,
    });
    let size = (points.len() * std::mem::size_of::<Out>()) as u64;
    let output = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("result"),
        size,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let readback = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let n = resources.len() as u32;
    let mut entries: Vec<wgpu::BindGroupEntry> = resources
        .iter()
        .enumerate()
        .map(|(k, r)| wgpu::BindGroupEntry { binding: k as u32, resource: r.clone() })
        .collect();
    entries.push(wgpu::BindGroupEntry { binding: n, resource: input.as_entire_binding() });
    entries.push(wgpu::BindGroupEntry { binding: n + 1, resource: output.as_entire_binding() });
    let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("probe"),
        layout: &pipeline.get_bind_group_layout(0),
        entries: &entries,
    });
    let mut encoder = device.create_command_encoder(&Default::default());
    {
        let mut pass = encoder.begin_compute_pass(&Default::default());
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        pass.dispatch_workgroups(points.len().div_ceil(64) as u32, 1, 1);
    }
    encoder.copy_buffer_to_buffer(&output, 0, &readback, 0, size);
    ctx.queue.submit([encoder.finish()]);
    readback.slice(..).map_async(wgpu::MapMode::Read, |r| r.expect("map readback"));
    device.poll(wgpu::PollType::wait_indefinitely()).expect("poll");
    let data = readback.slice(..).get_mapped_range().expect("mapped");
    bytemuck::cast_slice(&data).to_vec()
}
