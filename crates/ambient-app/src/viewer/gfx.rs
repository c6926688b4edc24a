//! The window and everything drawn into it: surface, device, renderer, depth buffer, egui, and the
//! cached panel texture.

use std::sync::Arc;

use ambient_render::gpu::GpuContext;
use ambient_render::renderer::{self, Renderer};
use anyhow::{Context, anyhow};
use winit::event_loop::ActiveEventLoop;
use winit::window::Window;

/// The window and everything drawn into it.
pub(super) struct Gfx {
    pub(super) window: Arc<Window>,
    pub(super) surface: wgpu::Surface<'static>,
    pub(super) config: wgpu::SurfaceConfiguration,
    pub(super) gpu: GpuContext,
    pub(super) renderer: Renderer,
    pub(super) depth: wgpu::TextureView,
    pub(super) egui_renderer: egui_wgpu::Renderer,
    pub(super) egui_state: egui_winit::State,
    pub(super) can_capture: bool,
    /// The swapchain accepts copies (for the cached panel).
    pub(super) can_copy: bool,
    pub(super) panel_cache: Option<PanelCache>,
}

/// The egui panel drawn into a texture of the window's size and format, drawn again where it
/// changes.
pub(super) struct PanelCache {
    pub(super) texture: wgpu::Texture,
    pub(super) view: wgpu::TextureView,
    /// egui's draws it holds and their points-to-pixels scale (`None` until it is drawn).
    pub(super) holds: Option<(Vec<egui::ClippedPrimitive>, f32)>,
    /// When it was last drawn.
    pub(super) drawn: Option<std::time::Instant>,
}

impl PanelCache {
    pub(super) fn new(device: &wgpu::Device, config: &wgpu::SurfaceConfiguration) -> PanelCache {
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("panel cache"),
            size: wgpu::Extent3d { width: config.width, height: config.height, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: config.format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = texture.create_view(&Default::default());
        PanelCache { texture, view, holds: None, drawn: None }
    }
}

/// Where the draws `new` leave other pixels than the draws `old` did, in points: `None` where
/// nothing differs, `whole` where the two lists do not pair up draw by draw. A draw whose
/// triangles are the same (indices, vertex count, clip, texture) contributes the bounds, before and
/// after, of the triangles with a vertex that moved or changed colour or texture coordinate (a
/// slider's knob and its number); any other changed draw its whole bounds before and after.
pub(super) fn changed_rect(
    old: &[egui::ClippedPrimitive],
    new: &[egui::ClippedPrimitive],
    whole: egui::Rect,
) -> Option<egui::Rect> {
    use egui::epaint::Primitive;
    if old.len() != new.len() {
        return Some(whole);
    }
    let mut changed = egui::Rect::NOTHING;
    let mut add = |r: egui::Rect| {
        if r.is_positive() {
            changed = changed.union(r);
        }
    };
    for (a, b) in old.iter().zip(new) {
        let (Primitive::Mesh(ma), Primitive::Mesh(mb)) = (&a.primitive, &b.primitive) else { return Some(whole) };
        let same_triangles = a.clip_rect == b.clip_rect
            && ma.texture_id == mb.texture_id
            && ma.vertices.len() == mb.vertices.len()
            && ma.indices == mb.indices;
        if !same_triangles {
            add(ma.calc_bounds().intersect(a.clip_rect));
            add(mb.calc_bounds().intersect(b.clip_rect));
            continue;
        }
        if ma.vertices == mb.vertices {
            continue;
        }
        let mut r = egui::Rect::NOTHING;
        for t in ma.indices.chunks_exact(3) {
            let at = |i: &u32| *i as usize;
            if t.iter().any(|i| ma.vertices.get(at(i)) != mb.vertices.get(at(i))) {
                for v in t.iter().filter_map(|i| ma.vertices.get(at(i)).zip(mb.vertices.get(at(i)))) {
                    r.extend_with(v.0.pos);
                    r.extend_with(v.1.pos);
                }
            }
        }
        add(r.intersect(a.clip_rect));
    }
    changed.is_positive().then_some(changed)
}

fn depth_view(device: &wgpu::Device, w: u32, h: u32) -> wgpu::TextureView {
    device
        .create_texture(&wgpu::TextureDescriptor {
            label: Some("window depth"),
            size: wgpu::Extent3d { width: w.max(1), height: h.max(1), depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: renderer::DEPTH_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        })
        .create_view(&Default::default())
}

impl Gfx {
    pub(super) fn new(
        event_loop: &ActiveEventLoop,
        egui: &egui::Context,
        size: (u32, u32),
        luts: &ambient_render::default_lut::Luts,
    ) -> anyhow::Result<Gfx> {
        let size = fit_window(size, event_loop.primary_monitor().map(|m| m.size().to_logical::<u32>(m.scale_factor())));
        let window = Arc::new(
            event_loop
                .create_window(
                    Window::default_attributes()
                        .with_title("ambient — generalised ambient reflection")
                        .with_inner_size(winit::dpi::LogicalSize::new(size.0, size.1)),
                )
                .context("creating the window")?,
        );
        let instance = GpuContext::instance();
        let surface = instance.create_surface(window.clone()).map_err(|e| {
            anyhow!(
                "no Vulkan driver can draw into this window ({e}); install one (on Debian: apt-get install \
                 mesa-vulkan-drivers libvulkan1) or use `ambient render` for headless images"
            )
        })?;
        let gpu = GpuContext::with_instance(instance, Some(&surface))?;
        let caps = surface.get_capabilities(&gpu.adapter);
        let format = caps
            .formats
            .iter()
            .copied()
            .find(wgpu::TextureFormat::is_srgb)
            .or_else(|| caps.formats.first().copied())
            .ok_or_else(|| anyhow!("the window surface offers no format"))?;
        let can_capture = caps.usages.contains(wgpu::TextureUsages::COPY_SRC);
        let can_copy = caps.usages.contains(wgpu::TextureUsages::COPY_DST);
        let px = window.inner_size();
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                | if can_capture { wgpu::TextureUsages::COPY_SRC } else { wgpu::TextureUsages::empty() }
                | if can_copy { wgpu::TextureUsages::COPY_DST } else { wgpu::TextureUsages::empty() },
            format,
            // The device's texture limit bounds the swapchain (a larger window shows its top-left part).
            width: px.width.clamp(1, gpu.device.limits().max_texture_dimension_2d),
            height: px.height.clamp(1, gpu.device.limits().max_texture_dimension_2d),
            present_mode: wgpu::PresentMode::AutoNoVsync,
            desired_maximum_frame_latency: 2,
            alpha_mode: caps.alpha_modes.first().copied().unwrap_or(wgpu::CompositeAlphaMode::Auto),
            view_formats: vec![],
            color_space: wgpu::SurfaceColorSpace::Auto,
        };
        surface.configure(&gpu.device, &config);
        let renderer = Renderer::new(&gpu.device, &gpu.queue, luts, format)?;
        let egui_renderer = egui_wgpu::Renderer::new(&gpu.device, format, egui_wgpu::RendererOptions::default());
        let egui_state = egui_winit::State::new(
            egui.clone(),
            egui::ViewportId::ROOT,
            &window,
            Some(window.scale_factor() as f32),
            None,
            Some(gpu.device.limits().max_texture_dimension_2d as usize),
        );
        log::info!("viewer on {} ({format:?})", gpu.adapter_name());
        let depth = depth_view(&gpu.device, config.width, config.height);
        Ok(Gfx {
            window,
            surface,
            config,
            gpu,
            renderer,
            depth,
            egui_renderer,
            egui_state,
            can_capture,
            can_copy,
            panel_cache: None,
        })
    }

    /// Whether `resize(w, h)` would reconfigure the surface.
    pub(super) fn would_change(&self, w: u32, h: u32) -> bool {
        w != 0 && h != 0 && self.clamped(w, h) != (self.config.width, self.config.height)
    }

    fn clamped(&self, w: u32, h: u32) -> (u32, u32) {
        let max = self.gpu.device.limits().max_texture_dimension_2d;
        (w.min(max), h.min(max))
    }

    /// Reconfigures the surface for a window of `w`×`h` (clamped to the device's limit).
    pub(super) fn resize(&mut self, w: u32, h: u32) {
        if w == 0 || h == 0 {
            return;
        }
        let (w, h) = self.clamped(w, h);
        self.config.width = w;
        self.config.height = h;
        self.surface.configure(&self.gpu.device, &self.config);
        self.depth = depth_view(&self.gpu.device, w, h);
        self.panel_cache = None;
    }
}

/// The window size to ask for: `--window` clamped, with a warning, to the display and to the
/// largest swapchain image. A window the display cannot hold would be resized by the display
/// server on every frame and never draw.
pub(super) fn fit_window(size: (u32, u32), display: Option<winit::dpi::LogicalSize<u32>>) -> (u32, u32) {
    // The largest swapchain side any adapter is asked for: wgpu's default texture limit.
    const MAX_SIDE: u32 = wgpu::Limits::defaults().max_texture_dimension_2d;
    let (max_w, max_h) =
        display.map_or((MAX_SIDE, MAX_SIDE), |d| (d.width.clamp(1, MAX_SIDE), d.height.clamp(1, MAX_SIDE)));
    let fitted = (size.0.clamp(1, max_w), size.1.clamp(1, max_h));
    if fitted != size {
        log::warn!(
            "--window {}x{}: larger than the display ({max_w}x{max_h} logical pixels); opening {}x{}",
            size.0,
            size.1,
            fitted.0,
            fitted.1
        );
    }
    fitted
}

/// The embedded fonts (no system fonts needed).
pub(super) fn install_fonts(ctx: &egui::Context) {
    let mut fonts = egui::FontDefinitions::empty();
    fonts.font_data.insert("ubuntu".into(), Arc::new(egui::FontData::from_static(epaint_default_fonts::UBUNTU_LIGHT)));
    fonts.font_data.insert("hack".into(), Arc::new(egui::FontData::from_static(epaint_default_fonts::HACK_REGULAR)));
    fonts.families.insert(egui::FontFamily::Proportional, vec!["ubuntu".into(), "hack".into()]);
    fonts.families.insert(egui::FontFamily::Monospace, vec!["hack".into(), "ubuntu".into()]);
    ctx.set_fonts(fonts);
}

#[cfg(test)]
mod tests {
    use super::*;
    use egui::{Color32, Pos2, Rect, pos2};

    /// Two triangles far apart in one draw (clip: the whole 100 × 100).
    fn draw(second_at: f32) -> egui::ClippedPrimitive {
        let mut m = egui::epaint::Mesh::default();
        for (k, p) in [pos2(0.0, 0.0), pos2(10.0, 0.0), pos2(0.0, 10.0)].into_iter().enumerate() {
            m.colored_vertex(p, Color32::WHITE);
            m.indices.push(k as u32);
        }
        for (k, p) in
            [pos2(second_at, 50.0), pos2(second_at + 10.0, 50.0), pos2(second_at, 60.0)].into_iter().enumerate()
        {
            m.colored_vertex(p, Color32::WHITE);
            m.indices.push(3 + k as u32);
        }
        egui::ClippedPrimitive { clip_rect: WHOLE, primitive: egui::epaint::Primitive::Mesh(m) }
    }

    const WHOLE: Rect = Rect { min: Pos2::ZERO, max: Pos2 { x: 100.0, y: 100.0 } };

    #[test]
    fn the_same_draws_change_nothing() {
        assert_eq!(changed_rect(&[draw(50.0)], &[draw(50.0)], WHOLE), None);
    }

    #[test]
    fn a_moved_triangle_changes_where_it_was_and_is() {
        let r = changed_rect(&[draw(50.0)], &[draw(70.0)], WHOLE).unwrap();
        assert_eq!(r, Rect::from_min_max(pos2(50.0, 50.0), pos2(80.0, 60.0)));
    }

    #[test]
    fn a_changed_colour_changes_its_triangle() {
        let mut new = draw(50.0);
        if let egui::epaint::Primitive::Mesh(m) = &mut new.primitive {
            m.vertices[1].color = Color32::RED;
        }
        let r = changed_rect(&[draw(50.0)], &[new], WHOLE).unwrap();
        assert_eq!(r, Rect::from_min_max(pos2(0.0, 0.0), pos2(10.0, 10.0)));
    }

    #[test]
    fn other_triangles_change_the_bounds_of_both_within_the_clip() {
        let mut new = draw(95.0);
        if let egui::epaint::Primitive::Mesh(m) = &mut new.primitive {
            m.indices.truncate(3);
            m.indices.extend([3, 5, 4]);
        }
        let r = changed_rect(&[draw(50.0)], &[new], WHOLE).unwrap();
        assert_eq!(r, Rect::from_min_max(pos2(0.0, 0.0), pos2(100.0, 60.0)));
    }

    #[test]
    fn lists_that_do_not_pair_up_change_everything() {
        assert_eq!(changed_rect(&[draw(50.0)], &[draw(50.0), draw(50.0)], WHOLE), Some(WHOLE));
    }
}
