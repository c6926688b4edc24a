//! Reading rendered pixels back to the CPU: [`Readback`], the one copy-and-map helper that the
//! offscreen target ([`Offscreen`], for `render`, `compare` and the tests) and the viewer's
//! screenshots share.

use crate::renderer::{DEPTH_FORMAT, DISPLAY_FORMAT, Frame, GpuMesh, LINEAR_FORMAT, Renderer};

/// A buffer that receives one texture's pixels and hands them back tightly packed. wgpu requires
/// each copied row to start at a multiple of 256 bytes; the padding is removed on reading.
pub struct Readback {
    buffer: wgpu::Buffer,
    width: u32,
    height: u32,
    bytes_per_pixel: u32,
    padded_row: u32,
}

impl Readback {
    /// A buffer for a `width × height` texture of `bytes_per_pixel`.
    pub fn new(device: &wgpu::Device, width: u32, height: u32, bytes_per_pixel: u32) -> Readback {
        let padded_row =
            (width * bytes_per_pixel).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: u64::from(padded_row) * u64::from(height),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Readback { buffer, width, height, bytes_per_pixel, padded_row }
    }

    /// Records the copy of `texture` (mip 0, of this size) into the buffer.
    pub fn record(&self, encoder: &mut wgpu::CommandEncoder, texture: &wgpu::Texture) {
        encoder.copy_texture_to_buffer(
            texture.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &self.buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(self.padded_row),
                    rows_per_image: Some(self.height),
                },
            },
            wgpu::Extent3d { width: self.width, height: self.height, depth_or_array_layers: 1 },
        );
    }

    /// Waits for the submitted copy and returns the pixels, row 0 first, without row padding.
    pub fn read(&self, device: &wgpu::Device) -> Result<Vec<u8>, ReadbackError> {
        let slice = self.buffer.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| ReadbackError::Map(e.to_string()))?;
        rx.recv().map_err(|e| ReadbackError::Map(e.to_string()))?.map_err(|e| ReadbackError::Map(e.to_string()))?;
        let row = (self.width * self.bytes_per_pixel) as usize;
        let mut out = Vec::with_capacity(row * self.height as usize);
        {
            let data = slice.get_mapped_range().map_err(|e| ReadbackError::Map(e.to_string()))?;
            for line in data.chunks_exact(self.padded_row as usize) {
                out.extend_from_slice(&line[..row]);
            }
        }
        self.buffer.unmap();
        Ok(out)
    }
}

/// A colour and a depth texture of one size, rendered into and read back.
pub struct Offscreen {
    color: wgpu::Texture,
    color_view: wgpu::TextureView,
    depth_view: wgpu::TextureView,
    readback: Readback,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    format: wgpu::TextureFormat,
}

/// Renders `frame` at `size` and reads it back, in tiles when the image is larger than one texture
/// or one readback buffer may be on this device (`max_texture_dimension_2d`,
/// `max_buffer_size`), or than `max_tile` when given (for tests). Each tile is drawn with the
/// projection narrowed to it ([`Renderer::globals_tile`]), so the tiles join without seams.
pub fn render_image(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    renderer: &Renderer,
    mesh: &GpuMesh,
    frame: &Frame,
    (width, height): (u32, u32),
    max_tile: Option<(u32, u32)>,
) -> Result<Image, ReadbackError> {
    let limits = device.limits();
    if width == 0 || height == 0 {
        return Err(ReadbackError::Size(width, height, limits.max_texture_dimension_2d));
    }
    let bytes_per_pixel = match renderer.format {
        LINEAR_FORMAT => 16,
        DISPLAY_FORMAT => 4,
        other => return Err(ReadbackError::Format(other)),
    };
    let (cap_w, cap_h) = max_tile.unwrap_or((u32::MAX, u32::MAX));
    let tw = width.min(limits.max_texture_dimension_2d).min(cap_w.max(1));
    let padded_row = u64::from(
        (tw * bytes_per_pixel).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT,
    );
    let rows_fit = (limits.max_buffer_size / padded_row).min(u64::from(u32::MAX)) as u32;
    let th = height.min(limits.max_texture_dimension_2d).min(cap_h.max(1)).min(rows_fit.max(1));
    if (tw, th) == (width, height) {
        return Offscreen::new(device, width, height, renderer.format)?.render(device, queue, renderer, mesh, frame);
    }
    let mut pixels = vec![[0.0f32; 4]; width as usize * height as usize];
    let mut targets: std::collections::HashMap<(u32, u32), Offscreen> = std::collections::HashMap::new();
    for y0 in (0..height).step_by(th as usize) {
        for x0 in (0..width).step_by(tw as usize) {
            let (w, h) = (tw.min(width - x0), th.min(height - y0));
            let target = match targets.entry((w, h)) {
                std::collections::hash_map::Entry::Occupied(e) => e.into_mut(),
                std::collections::hash_map::Entry::Vacant(e) => {
                    e.insert(Offscreen::new(device, w, h, renderer.format)?)
                }
            };
            let globals = renderer.globals_tile(frame, (width, height), [x0, y0, w, h]);
            let mut encoder = device.create_command_encoder(&Default::default());
            let lod = frame.lod_view(&globals, height);
            renderer.draw(device, queue, &mut encoder, target.target(), mesh, &globals, frame.shading(), lod.as_ref());
            let tile = target.read(device, queue, encoder)?;
            for (r, row) in tile.pixels.chunks_exact(w as usize).enumerate() {
                let start = (y0 as usize + r) * width as usize + x0 as usize;
                pixels[start..start + w as usize].copy_from_slice(row);
            }
        }
    }
    Ok(Image { width, height, pixels })
}

/// A read-back image: RGBA, row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width × height` RGBA values: linear radiance for [`LINEAR_FORMAT`], sRGB-encoded display
    /// values in `[0, 1]` for [`DISPLAY_FORMAT`]. Alpha is 1 where the scene covers the pixel, else 0.
    pub pixels: Vec<[f32; 4]>,
}

/// Why a frame could not be read back.
#[derive(Debug, thiserror::Error)]
pub enum ReadbackError {
    /// The size is zero or beyond the device's limit.
    #[error("image size {0}x{1} is not supported (1 to {2} pixels per side)")]
    Size(u32, u32, u32),
    /// The target format cannot be read back here.
    #[error("offscreen format {0:?} is not supported (use Rgba32Float or Rgba8UnormSrgb)")]
    Format(wgpu::TextureFormat),
    /// Mapping the buffer failed.
    #[error("reading the frame back from the GPU failed: {0}")]
    Map(String),
}

impl Offscreen {
    /// Allocates targets of `width × height` in `format` ([`LINEAR_FORMAT`] or [`DISPLAY_FORMAT`]).
    pub fn new(
        device: &wgpu::Device,
        width: u32,
        height: u32,
        format: wgpu::TextureFormat,
    ) -> Result<Self, ReadbackError> {
        let max = device.limits().max_texture_dimension_2d;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(ReadbackError::Size(width, height, max));
        }
        let bytes_per_pixel = match format {
            LINEAR_FORMAT => 16,
            DISPLAY_FORMAT => 4,
            other => return Err(ReadbackError::Format(other)),
        };
        let extent = wgpu::Extent3d { width, height, depth_or_array_layers: 1 };
        let texture = |label, format, usage| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: extent,
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let color =
            texture("offscreen color", format, wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC);
        let depth = texture("offscreen depth", DEPTH_FORMAT, wgpu::TextureUsages::RENDER_ATTACHMENT);
        let readback = Readback::new(device, width, height, bytes_per_pixel);
        Ok(Offscreen {
            color_view: color.create_view(&Default::default()),
            depth_view: depth.create_view(&Default::default()),
            color,
            readback,
            width,
            height,
            format,
        })
    }

    /// The (colour, depth) views to draw into.
    pub fn target(&self) -> (&wgpu::TextureView, &wgpu::TextureView) {
        (&self.color_view, &self.depth_view)
    }

    /// Draws one frame with `renderer` (built for this target's format) and reads it back.
    pub fn render(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        renderer: &Renderer,
        mesh: &GpuMesh,
        frame: &Frame,
    ) -> Result<Image, ReadbackError> {
        let mut encoder = device.create_command_encoder(&Default::default());
        let globals = renderer.globals(frame, self.width, self.height);
        let lod = frame.lod_view(&globals, self.height);
        renderer.draw(device, queue, &mut encoder, self.target(), mesh, &globals, frame.shading(), lod.as_ref());
        self.read(device, queue, encoder)
    }

    /// Copies the colour target into the readback buffer at the end of `encoder`, submits, waits.
    pub fn read(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        mut encoder: wgpu::CommandEncoder,
    ) -> Result<Image, ReadbackError> {
        self.readback.record(&mut encoder, &self.color);
        queue.submit([encoder.finish()]);
        let bytes = self.readback.read(device)?;
        let pixels = match self.format {
            LINEAR_FORMAT => {
                let float = |b: &[u8]| f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
                bytes
                    .chunks_exact(16)
                    .map(|c| [float(&c[0..4]), float(&c[4..8]), float(&c[8..12]), float(&c[12..16])])
                    .collect()
            }
            _ => bytes.chunks_exact(4).map(|c| [c[0], c[1], c[2], c[3]].map(|b| f32::from(b) / 255.0)).collect(),
        };
        Ok(Image { width: self.width, height: self.height, pixels })
    }
}
