//! One frame of the window, in named steps: run the panel, apply what it asked for, acquire the
//! swapchain image, draw the scene into the 3D region, draw (or copy the cached) panel, capture a
//! screenshot if one is due, submit and present.

use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::time::Duration;

use ambient_render::readback::Readback;
use ambient_render::renderer::Frame;

use super::gfx::{Gfx, PanelCache, changed_rect};
use super::orbit::Orbit;
use super::panel::Actions;
use super::screenshot::{copy_frame, save_frame, screenshot_path};
use super::{App, PANEL_WIDTH};

/// How often a panel that changes much every frame is drawn again.
const PANEL_REFRESH: Duration = Duration::from_millis(100);

/// A change of more than this share of the panel's area is a large one ([`PANEL_REFRESH`]).
const LARGE_CHANGE: f32 = 0.25;

/// What the panel produced this frame.
struct UiFrame {
    actions: Actions,
    shapes: Vec<egui::epaint::ClippedShape>,
    pixels_per_point: f32,
    /// egui's wish for the next repaint.
    repaint: Duration,
    /// A texture changed: the cached panel must be drawn again.
    textures_changed: bool,
}

impl App {
    /// Draws one frame.
    pub(super) fn draw(&mut self, gfx: &mut Gfx) -> anyhow::Result<()> {
        self.time_frame();
        self.scripted_events();
        let ui = self.run_ui(gfx);
        self.apply(&ui.actions);
        self.sync_sky(gfx);
        let Some(frame) = acquire(gfx) else { return self.skipped_frame(gfx) };
        self.skipped_frames = 0;
        let view = frame.texture.create_view(&Default::default());
        let mut encoder = gfx.gpu.device.create_command_encoder(&Default::default());
        self.draw_scene(gfx, &mut encoder, &view);
        let extra = self.draw_panel(gfx, &mut encoder, &view, &frame.texture, &ui);
        // A scripted run's last frame waits for a bake in flight (`--rebake-at`), so that what it
        // shows and reports is the bake's result, however slow the machine.
        let waiting = self.job.is_some() && self.args.frames.is_some_and(|n| self.frames_ready + 1 >= n);
        if self.mesh.is_some() && !waiting {
            self.frames_ready += 1;
        }
        let shot = self.capture(gfx, &mut encoder, &frame.texture, ui.actions.screenshot);
        gfx.gpu.queue.submit(extra.into_iter().chain([encoder.finish()]));
        if let Some((path, readback)) = shot {
            self.save_screenshot(gfx, &path, &readback)?;
        }
        gfx.window.pre_present_notify();
        gfx.gpu.queue.present(frame);
        for id in self.pending_free.drain(..) {
            gfx.egui_renderer.free_texture(&id);
        }
        if self.args.frames.is_some() || self.job.is_some() || ui.repaint.is_zero() || self.panel_stale {
            gfx.window.request_redraw();
        }
        Ok(())
    }

    /// Runs the panel and the keyboard shortcuts, uploads egui's new textures and updates the 3D
    /// region (what the panel leaves of the window, in physical pixels).
    fn run_ui(&mut self, gfx: &mut Gfx) -> UiFrame {
        let raw = gfx.egui_state.take_egui_input(&gfx.window);
        let mut actions = Actions::default();
        let mut region_points = egui::Rect::NOTHING;
        // Drawn into the cached texture, the panel's background is that texture's clear colour
        // (`panel_clear`), not a rectangle: on lavapipe each of egui's fragments costs about as
        // much as one of the scene's, and the background covered the panel's whole area.
        let clear_background = gfx.can_copy;
        let full = self.egui.clone().run_ui(raw, |ui| {
            let frame = egui::Frame::side_top_panel(ui.style());
            let frame = if clear_background { frame.fill(egui::Color32::TRANSPARENT) } else { frame };
            egui::Panel::left("controls").exact_size(PANEL_WIDTH).resizable(false).frame(frame).show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| self.panel(ui, &mut actions));
            });
            region_points = ui.available_rect_before_wrap();
            if ui.input(|i| i.key_pressed(egui::Key::P) || i.key_pressed(egui::Key::F12))
                && !ui.ctx().egui_wants_keyboard_input()
            {
                actions.screenshot = true;
            }
            if ui.input(|i| i.key_pressed(egui::Key::R)) && !ui.ctx().egui_wants_keyboard_input() {
                actions.reset_camera = true;
            }
        });
        let egui::FullOutput { platform_output, mut textures_delta, shapes, pixels_per_point: ppp, viewport_output } =
            full;
        gfx.egui_state.handle_platform_output(&gfx.window, platform_output);
        // Texture uploads now, frees after this frame (or the next, if this one is skipped): egui
        // requires every delta to be applied.
        let textures_changed = !textures_delta.set.is_empty();
        for (id, deltas) in textures_delta.set.drain() {
            for delta in &deltas {
                gfx.egui_renderer.update_texture(&gfx.gpu.device, &gfx.gpu.queue, id, delta);
            }
        }
        self.pending_free.extend(textures_delta.free.drain());
        let (w, h) = (gfx.config.width as f32, gfx.config.height as f32);
        let x0 = (region_points.min.x * ppp).clamp(0.0, w);
        let y0 = (region_points.min.y * ppp).clamp(0.0, h);
        self.region = [
            x0,
            y0,
            ((region_points.max.x * ppp).min(w) - x0).max(1.0),
            ((region_points.max.y * ppp).min(h) - y0).max(1.0),
        ];
        let repaint = viewport_output.get(&egui::ViewportId::ROOT).map_or(Duration::MAX, |v| v.repaint_delay);
        UiFrame { actions, shapes, pixels_per_point: ppp, repaint, textures_changed }
    }

    /// Cancel, re-bake, open, reset the view.
    fn apply(&mut self, actions: &Actions) {
        if actions.cancel
            && let Some(job) = &self.job
        {
            job.cancel.store(true, Ordering::Relaxed);
        }
        if actions.rebake {
            self.start(self.scene_path.clone(), true);
        }
        if let Some(p) = &actions.open {
            self.start(Some(p.clone()), false);
        }
        if actions.reset_camera
            && let Some((m, b)) = &self.mesh
        {
            self.orbit = Some(Orbit::start(m.default_view, *b, self.region[2] / self.region[3]));
        }
    }

    /// The scene in the 3D region, or a black window while there is none yet.
    fn draw_scene(&self, gfx: &Gfx, encoder: &mut wgpu::CommandEncoder, view: &wgpu::TextureView) {
        let (device, queue) = (&gfx.gpu.device, &gfx.gpu.queue);
        match (&self.mesh, &self.orbit) {
            (Some((mesh, bounds)), Some(orbit)) => {
                let cam = orbit.camera();
                let f = Frame {
                    camera: cam,
                    clip: cam.clip_planes(bounds.0, bounds.1),
                    model: self.model,
                    material: self.material(),
                    exposure: self.settings.exposure,
                    use_color: mesh.has_albedo && !self.settings.white_albedo,
                    lod: (!self.settings.lod_off).then_some(ambient_core::lod::DEFAULT_THRESHOLD_PX),
                    environment: self.env_light(),
                };
                let globals = gfx.renderer.globals(&f, self.region[2] as u32, self.region[3] as u32);
                let lod = f.lod_view(&globals, self.region[3] as u32);
                gfx.renderer.draw_in(
                    device,
                    queue,
                    encoder,
                    (view, &gfx.depth),
                    Some(self.region),
                    mesh,
                    &globals,
                    f.shading(),
                    lod.as_ref(),
                );
            }
            _ => {
                encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("clear"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                            store: wgpu::StoreOp::Store,
                        },
                    })],
                    depth_stencil_attachment: None,
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                });
            }
        }
    }

    /// The panel: drawn into the cached texture where its triangles change (all of it after a
    /// texture did), then copied into the frame: on lavapipe drawing all of it at 1280×720 costs
    /// about 20 ms (twice that with its background a rectangle, `run_ui`), a slider's row and
    /// copying it next to nothing.
    /// Without copy support it is drawn straight into the frame. Returns egui's extra command buffers.
    fn draw_panel(
        &mut self,
        gfx: &mut Gfx,
        encoder: &mut wgpu::CommandEncoder,
        view: &wgpu::TextureView,
        frame: &wgpu::Texture,
        ui: &UiFrame,
    ) -> Vec<wgpu::CommandBuffer> {
        let (device, queue) = (&gfx.gpu.device, &gfx.gpu.queue);
        let ppp = ui.pixels_per_point;
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [gfx.config.width, gfx.config.height],
            pixels_per_point: ppp,
        };
        let jobs = self.egui.tessellate(ui.shapes.clone(), ppp);
        let panel_px = self.region[0].round() as u32;
        let (w, h) = (gfx.config.width as f32 / ppp, gfx.config.height as f32 / ppp);
        let whole = egui::Rect::from_min_size(egui::Pos2::ZERO, egui::vec2(w, h));
        // What to draw again: everything without a cached panel of this scale or after a texture
        // changed, else where the triangles changed.
        let dirty = match gfx.panel_cache.as_ref().and_then(|c| c.holds.as_ref()) {
            Some((old, old_ppp)) if *old_ppp == ppp && !ui.textures_changed => changed_rect(old, &jobs, whole),
            _ => Some(whole),
        };
        // A large change every frame (the panel scrolled, a window resized) is drawn at most every
        // PANEL_REFRESH: the whole panel costs about a scene's frame on lavapipe. A small one (a
        // slider's knob and number) is drawn every frame. The last scripted frame and a screenshot
        // always show the panel as it is.
        let last = self.args.frames.is_some_and(|n| self.frames_ready + 1 >= n);
        let recent = gfx.panel_cache.as_ref().is_some_and(|c| c.drawn.is_some_and(|t| t.elapsed() < PANEL_REFRESH));
        let panel_area = (panel_px as f32 / ppp) * h;
        let large = dirty.is_some_and(|d| d.area() > LARGE_CHANGE * panel_area);
        let throttled = large && recent && !(ui.actions.screenshot || last);
        self.panel_stale = throttled;
        let extra = match dirty.filter(|_| !throttled) {
            None => Vec::new(),
            Some(dirty) => {
                let fill_colour = self.egui.global_style().visuals.panel_fill;
                let target = match &gfx.panel_cache {
                    Some(c) if gfx.can_copy => c.view.clone(),
                    _ if gfx.can_copy => {
                        let cache = PanelCache::new(device, &gfx.config);
                        let v = cache.view.clone();
                        gfx.panel_cache = Some(cache);
                        v
                    }
                    _ => view.clone(),
                };
                // Without a cache the panel is drawn over the frame; a whole redraw of the cache
                // clears it to the background (`run_ui`); a part (only a cache that holds a panel
                // has one: `dirty` is whole otherwise) is painted over with the background where it
                // changed, and every draw there repeated, clipped to it.
                let part = (gfx.can_copy && dirty != whole).then(|| dirty_draws(&jobs, dirty, ppp, fill_colour));
                let load = match &part {
                    Some(_) => wgpu::LoadOp::Load,
                    None if gfx.can_copy => wgpu::LoadOp::Clear(panel_clear(fill_colour, gfx.config.format)),
                    None => wgpu::LoadOp::Load,
                };
                let draws = part.as_deref().unwrap_or(&jobs);
                let extra = gfx.egui_renderer.update_buffers(device, queue, encoder, draws, &screen);
                let mut pass = encoder
                    .begin_render_pass(&wgpu::RenderPassDescriptor {
                        label: Some("egui"),
                        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                            view: &target,
                            depth_slice: None,
                            resolve_target: None,
                            ops: wgpu::Operations { load, store: wgpu::StoreOp::Store },
                        })],
                        depth_stencil_attachment: None,
                        timestamp_writes: None,
                        occlusion_query_set: None,
                        multiview_mask: None,
                    })
                    .forget_lifetime();
                gfx.egui_renderer.render(&mut pass, draws, &screen);
                drop(pass);
                if let Some(c) = &mut gfx.panel_cache {
                    c.holds = Some((jobs, ppp));
                    c.drawn = Some(std::time::Instant::now());
                }
                extra
            }
        };
        if let (Some(c), true) = (&gfx.panel_cache, gfx.can_copy && panel_px > 0) {
            encoder.copy_texture_to_texture(
                c.texture.as_image_copy(),
                frame.as_image_copy(),
                wgpu::Extent3d {
                    width: panel_px.min(gfx.config.width),
                    height: gfx.config.height,
                    depth_or_array_layers: 1,
                },
            );
        }
        extra
    }

    /// A screenshot is due (the button or key, or a scripted run's last frame with `--screenshot`):
    /// records the frame's copy and returns where it goes.
    fn capture(
        &mut self,
        gfx: &Gfx,
        encoder: &mut wgpu::CommandEncoder,
        frame: &wgpu::Texture,
        asked: bool,
    ) -> Option<(PathBuf, Readback)> {
        let path = if asked {
            screenshot_path()
        } else if self.last_scripted_frame() {
            self.args.screenshot.clone()?
        } else {
            return None;
        };
        if !gfx.can_capture {
            self.error = Some("this window surface cannot be read back for screenshots".into());
            return None;
        }
        Some((path, copy_frame(&gfx.gpu.device, encoder, frame)))
    }

    /// A frame the surface could not give. A scripted run keeps trying, and ends with an error
    /// after `MAX_SKIPPED` tries in a row rather than wait for ever.
    fn skipped_frame(&mut self, gfx: &Gfx) -> anyhow::Result<()> {
        self.skipped_frames += 1;
        if self.args.frames.is_some() {
            anyhow::ensure!(
                self.skipped_frames < MAX_SKIPPED,
                "the window's surface gave no image to draw into in {MAX_SKIPPED} tries in a row (the display \
                 keeps resizing or hiding the window); try a smaller --window"
            );
            gfx.window.request_redraw();
        }
        Ok(())
    }

    /// Writes a captured frame. A failure ends a scripted run; interactively it shows in the panel.
    fn save_screenshot(&mut self, gfx: &Gfx, path: &std::path::Path, readback: &Readback) -> anyhow::Result<()> {
        match save_frame(&gfx.gpu.device, readback, (gfx.config.width, gfx.config.height), gfx.config.format, path) {
            Ok(()) => {
                status!("wrote {}", path.display());
                self.status = format!("wrote {}", path.display());
            }
            Err(e) if self.last_scripted_frame() => return Err(e),
            Err(e) => self.error = Some(format!("{e:#}")),
        }
        Ok(())
    }
}

/// Tries in a row without a swapchain image after which a scripted run gives up.
const MAX_SKIPPED: u32 = 300;

/// The swapchain image to draw into, or `None` when this frame is skipped (the surface was
/// reconfigured, or the window is minimized or covered).
fn acquire(gfx: &mut Gfx) -> Option<wgpu::SurfaceTexture> {
    match gfx.surface.get_current_texture() {
        wgpu::CurrentSurfaceTexture::Success(f) => Some(f),
        wgpu::CurrentSurfaceTexture::Suboptimal(f) => {
            let size = gfx.window.inner_size();
            if !gfx.would_change(size.width, size.height) {
                // The surface is as close to the window as the device allows (a window larger
                // than its texture limit): draw into it rather than reconfigure for ever.
                return Some(f);
            }
            drop(f);
            gfx.resize(size.width, size.height);
            None
        }
        wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
            let size = gfx.window.inner_size();
            gfx.resize(size.width, size.height);
            None
        }
        // Minimized, covered, or a driver hiccup: skip this frame.
        _ => None,
    }
}

/// The clear value that leaves `fill` in a texture of `format`: linear for an sRGB format (the
/// store encodes it), the gamma-encoded value itself otherwise.
fn panel_clear(fill: egui::Color32, format: wgpu::TextureFormat) -> wgpu::Color {
    let [r, g, b, a] =
        if format.is_srgb() { egui::Rgba::from(fill).to_array() } else { fill.to_normalized_gamma_f32() };
    wgpu::Color { r: f64::from(r), g: f64::from(g), b: f64::from(b), a: f64::from(a) }
}

/// The draws that repaint `dirty` (points) of a cached panel: the background over it, then every
/// draw of `jobs` that reaches it, clipped to it. `dirty` is widened by a point for egui's
/// feathering and rounded out to whole pixels, so that the background and the clipped draws cover
/// the same pixels.
fn dirty_draws(
    jobs: &[egui::ClippedPrimitive],
    dirty: egui::Rect,
    ppp: f32,
    fill: egui::Color32,
) -> Vec<egui::ClippedPrimitive> {
    let d = dirty.expand(1.0);
    let r = egui::Rect::from_min_max(
        egui::pos2((d.min.x * ppp).floor() / ppp, (d.min.y * ppp).floor() / ppp),
        egui::pos2((d.max.x * ppp).ceil() / ppp, (d.max.y * ppp).ceil() / ppp),
    );
    let mut background = egui::epaint::Mesh::default();
    background.add_colored_rect(r, fill);
    let first = egui::ClippedPrimitive { clip_rect: r, primitive: egui::epaint::Primitive::Mesh(background) };
    let clipped = jobs.iter().filter_map(|j| {
        let clip = j.clip_rect.intersect(r);
        clip.is_positive().then(|| egui::ClippedPrimitive { clip_rect: clip, primitive: j.primitive.clone() })
    });
    std::iter::once(first).chain(clipped).collect()
}
