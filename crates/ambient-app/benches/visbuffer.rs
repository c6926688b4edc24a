//! The deferred alternative to the renderer, measured: a visibility buffer. Pass 1 rasterises the
//! scene writing only the triangle id (`@builtin(primitive_index)`, no varyings); pass 2, a
//! full-screen triangle, fetches each pixel's triangle from storage buffers, computes its
//! perspective-correct barycentrics and interpolates the vertex data itself. On a GPU this trades
//! per-triangle varying setup for per-pixel loads; the benchmark shows what it costs on lavapipe,
//! against the flat shader and the forward `v-u`, `traditional` and `phong` pipelines, in one run
//! (same 100k-triangle knot, 1280×720, rounds of 5 frames of each in turn, medians of 50).
//!
//! `cargo bench -p ambient-app --bench visbuffer`; skipped when the adapter lacks `PRIMITIVE_INDEX`.
//! `AMBIENT_BENCH_ONLY=K` draws only row K, 150 times (for `perf record`).

#![allow(clippy::unwrap_used)] // A benchmark fails loudly.

mod common;

use std::time::{Duration, Instant};

use ambient_core::models::Model;
use ambient_render::readback::Offscreen;
use ambient_render::renderer::{self, GpuMesh, GpuVertex, Renderer, Shading};
use wgpu::util::DeviceExt;

/// Pass 1: depth and triangle id + 1 (0: background).
const VISIBILITY: &str = r"
enable primitive_index;
struct G { view_proj: mat4x4<f32>, eye: vec4<f32>, };
@group(0) @binding(0) var<uniform> g: G;
@vertex fn vs(@location(0) p: vec3<f32>) -> @builtin(position) vec4<f32> {
    return g.view_proj * vec4<f32>(p, 1.0);
}
@fragment fn fs(@builtin(primitive_index) id: u32) -> @location(0) u32 { return id + 1u; }
";

/// Pass 2: one full-screen triangle; `ALL` loads all 16 floats of each vertex (what `phong`
/// needs), else position and V_u (what `traditional` needs).
const RESOLVE: &str = r"
override ALL: bool = false;
struct G { view_proj: mat4x4<f32>, eye: vec4<f32>, };
@group(0) @binding(0) var<uniform> g: G;
@group(0) @binding(1) var ids: texture_2d<u32>;
@group(0) @binding(2) var<storage, read> index: array<u32>;
// GpuVertex as four vec4s: (p, nx), (ny, nz, r, g), (b, a, bx, by), (bz, V_u, V_c, cos α).
@group(0) @binding(3) var<storage, read> vertex: array<vec4<f32>>;
@vertex fn vs(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let uv = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0, 0.0, 1.0);
}
fn screen(c: vec4<f32>) -> vec2<f32> { return c.xy / c.w; }
@fragment fn fs(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let id = textureLoad(ids, vec2<i32>(frag.xy), 0).x;
    if id == 0u { return vec4<f32>(0.0); }
    let t = 3u * (id - 1u);
    let i = vec3<u32>(index[t], index[t + 1u], index[t + 2u]);
    let a0 = vertex[4u * i.x]; let a1 = vertex[4u * i.y]; let a2 = vertex[4u * i.z];
    let c0 = g.view_proj * vec4<f32>(a0.xyz, 1.0);
    let c1 = g.view_proj * vec4<f32>(a1.xyz, 1.0);
    let c2 = g.view_proj * vec4<f32>(a2.xyz, 1.0);
    let size = vec2<f32>(textureDimensions(ids));
    let p = vec2<f32>(frag.x / size.x * 2.0 - 1.0, 1.0 - frag.y / size.y * 2.0);
    let s0 = screen(c0) - p; let s1 = screen(c1) - p; let s2 = screen(c2) - p;
    // Screen-space barycentrics, made perspective-correct by 1/w.
    var l = vec3<f32>((s1.x * s2.y - s2.x * s1.y) / c0.w, (s2.x * s0.y - s0.x * s2.y) / c1.w,
                      (s0.x * s1.y - s1.x * s0.y) / c2.w);
    l = l / (l.x + l.y + l.z);
    let f0 = vertex[4u * i.x + 3u]; let f1 = vertex[4u * i.y + 3u]; let f2 = vertex[4u * i.z + 3u];
    let f = l.x * f0 + l.y * f1 + l.z * f2;
    if ALL {
        let b = l.x * vertex[4u * i.x + 1u] + l.y * vertex[4u * i.y + 1u] + l.z * vertex[4u * i.z + 1u];
        let d = l.x * vertex[4u * i.x + 2u] + l.y * vertex[4u * i.y + 2u] + l.z * vertex[4u * i.z + 2u];
        let a = l.x * a0 + l.y * a1 + l.z * a2;
        let n = normalize(vec3<f32>(a.w, b.x, b.y));
        let v = normalize(g.eye.xyz - a.xyz);
        return vec4<f32>(vec3<f32>(dot(n, v) * f.z) + 0.01 * (d.xyz + f.xzw), 1.0);
    }
    // As the forward v-u view stores it: the value itself in the 8-bit sRGB target.
    let v = clamp(f.y, 0.0, 1.0);
    return vec4<f32>(vec3<f32>(select(pow((v + 0.055) / 1.055, 2.4), v / 12.92, v <= 0.04045)), 1.0);
}
";

/// What one row draws.
#[derive(Clone, Copy)]
enum Row {
    Forward(Shading),
    /// Pass 1 only.
    Visibility,
    /// Both passes; `true`: all vertex data.
    Resolve(bool),
}

fn main() {
    ambient_render::allocator::tune_for_software_rendering();
    let (w, h) = (1280u32, 720u32);
    let instance = ambient_render::gpu::GpuContext::instance();
    let adapter = pollster::block_on(instance.request_adapter(&Default::default())).unwrap();
    if !adapter.features().contains(wgpu::Features::PRIMITIVE_INDEX) {
        println!("{}: no PRIMITIVE_INDEX, nothing to measure", adapter.get_info().name);
        return;
    }
    let descriptor =
        wgpu::DeviceDescriptor { required_features: wgpu::Features::PRIMITIVE_INDEX, ..Default::default() };
    let (device, queue) = pollster::block_on(adapter.request_device(&descriptor)).unwrap();
    let (scene, vertices) = common::knot();
    let mesh = GpuMesh::new(&device, &vertices, &scene.triangles).unwrap();
    let luts = ambient_render::default_lut::load_all().unwrap();
    let r = Renderer::new(&device, &queue, &luts, renderer::DISPLAY_FORMAT).unwrap();
    let target = Offscreen::new(&device, w, h, renderer::DISPLAY_FORMAT).unwrap();
    let frame_of = |model| common::frame(mesh.bounds, (w, h), model);
    let globals = r.globals(&frame_of(Model::Phong), w, h);
    let mut g = [0f32; 20];
    g[..16].copy_from_slice(bytemuck::cast_slice(&globals.view_proj));
    g[16..19].copy_from_slice(&globals.eye);
    let buffer = |contents: &[u8], usage| {
        device.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: None, contents, usage })
    };
    let g_buf = buffer(bytemuck::cast_slice(&g), wgpu::BufferUsages::UNIFORM);
    let v_buf = buffer(bytemuck::cast_slice(&vertices), wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::STORAGE);
    let i_buf = buffer(bytemuck::cast_slice(&scene.triangles), wgpu::BufferUsages::INDEX | wgpu::BufferUsages::STORAGE);
    let ids = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("triangle ids"),
        size: wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::R32Uint,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
        view_formats: &[],
    });
    let ids_view = ids.create_view(&Default::default());
    let module = |source: &str| {
        device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: None,
            source: wgpu::ShaderSource::Wgsl(source.into()),
        })
    };
    let (vis_module, resolve_module) = (module(VISIBILITY), module(RESOLVE));
    let position = [wgpu::VertexAttribute { format: wgpu::VertexFormat::Float32x3, offset: 0, shader_location: 0 }];
    let pipeline = |module: &wgpu::ShaderModule, vis: bool, all: bool| {
        let layout = wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<GpuVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &position,
        };
        let constants = [("ALL", f64::from(u8::from(all)))];
        let buffers = [Some(layout)];
        device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: None,
            layout: None,
            vertex: wgpu::VertexState {
                module,
                entry_point: Some("vs"),
                compilation_options: Default::default(),
                buffers: &buffers[..usize::from(vis)],
            },
            primitive: Default::default(),
            depth_stencil: vis.then(renderer::depth_state),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module,
                entry_point: Some("fs"),
                compilation_options: wgpu::PipelineCompilationOptions {
                    constants: if vis { &[] } else { &constants },
                    ..Default::default()
                },
                targets: &[Some(wgpu::ColorTargetState {
                    format: if vis { wgpu::TextureFormat::R32Uint } else { renderer::DISPLAY_FORMAT },
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        })
    };
    let vis = pipeline(&vis_module, true, false);
    let resolve = [pipeline(&resolve_module, false, false), pipeline(&resolve_module, false, true)];
    let vis_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout: &vis.get_bind_group_layout(0),
        entries: &[wgpu::BindGroupEntry { binding: 0, resource: g_buf.as_entire_binding() }],
    });
    let resolve_groups = resolve.each_ref().map(|p| {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout: &p.get_bind_group_layout(0),
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: g_buf.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::TextureView(&ids_view) },
                wgpu::BindGroupEntry { binding: 2, resource: i_buf.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 3, resource: v_buf.as_entire_binding() },
            ],
        })
    });
    let (color, depth) = target.target();
    let clear = wgpu::Operations { load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT), store: wgpu::StoreOp::Store };
    let draw = |row: Row| -> Duration {
        let start = Instant::now();
        let mut encoder = device.create_command_encoder(&Default::default());
        match row {
            Row::Forward(shading) => {
                r.draw(&device, &queue, &mut encoder, (color, depth), &mesh, &globals, shading, None)
            }
            Row::Visibility | Row::Resolve(_) => {
                let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("visibility"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: &ids_view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: clear,
                    })],
                    depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                        view: depth,
                        depth_ops: Some(wgpu::Operations {
                            load: wgpu::LoadOp::Clear(1.0),
                            store: wgpu::StoreOp::Discard,
                        }),
                        stencil_ops: None,
                    }),
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                });
                pass.set_pipeline(&vis);
                pass.set_bind_group(0, &vis_group, &[]);
                pass.set_vertex_buffer(0, v_buf.slice(..));
                pass.set_index_buffer(i_buf.slice(..), wgpu::IndexFormat::Uint32);
                pass.draw_indexed(0..mesh.triangle_count() * 3, 0, 0..1);
            }
        }
        if let Row::Resolve(all) = row {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("resolve"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: color,
                    depth_slice: None,
                    resolve_target: None,
                    ops: clear,
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(&resolve[usize::from(all)]);
            pass.set_bind_group(0, &resolve_groups[usize::from(all)], &[]);
            pass.draw(0..3, 0..1);
        }
        queue.submit([encoder.finish()]);
        device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
        start.elapsed()
    };
    let rows: [(&str, Row); 7] = [
        ("flat colour (forward)", Row::Forward(Shading::Flat)),
        ("v-u (forward, one varying)", Row::Forward(frame_of(Model::VU).shading())),
        ("traditional (forward)", Row::Forward(frame_of(Model::Traditional).shading())),
        ("phong (forward)", Row::Forward(frame_of(Model::Phong).shading())),
        ("visibility pass alone", Row::Visibility),
        ("visibility + resolve, position and V_u", Row::Resolve(false)),
        ("visibility + resolve, all vertex data", Row::Resolve(true)),
    ];
    if let Some(k) = std::env::var("AMBIENT_BENCH_ONLY").ok().and_then(|k| k.parse::<usize>().ok()) {
        let row = rows.get(k).unwrap().1;
        for _ in 0..150 {
            draw(row);
        }
        return;
    }
    // The resolve computes what the forward pipeline interpolates: same V_u image but for pixels
    // on silhouettes and 8-bit rounding.
    let image = |row| {
        draw(row);
        target.read(&device, &queue, device.create_command_encoder(&Default::default())).unwrap()
    };
    let (forward, deferred) = (image(rows[1].1), image(rows[5].1));
    let covered = forward.pixels.iter().filter(|p| p[3] > 0.0).count();
    let off = forward.pixels.iter().zip(&deferred.pixels).filter(|(a, b)| (a[0] - b[0]).abs() > 2.5 / 255.0).count();
    println!("resolve against forward v-u: {off} of {covered} covered pixels differ by more than 2 levels");
    for &(_, row) in &rows {
        for _ in 0..3 {
            draw(row);
        }
    }
    let mut times = vec![Vec::new(); rows.len()];
    for _ in 0..10 {
        for (t, &(_, row)) in times.iter_mut().zip(&rows) {
            t.extend((0..5).map(|_| draw(row)));
        }
    }
    let medians: Vec<f64> = times.iter_mut().map(|t| common::median_ms(t)).collect();
    println!("adapter: {}, {} triangles, {w}x{h}", adapter.get_info().name, mesh.triangle_count());
    println!();
    println!("| pipeline | frame time (ms) | ratio to flat |");
    println!("|---|---|---|");
    for ((name, _), m) in rows.iter().zip(&medians) {
        println!("| {name} | {m:.2} | {:.2} |", m / medians[0]);
    }
}
