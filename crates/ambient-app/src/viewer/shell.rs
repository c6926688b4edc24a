//! The application shell in the manner of wgpu's examples framework: `init` (the window and GPU
//! when the event loop resumes), `resize`, `update` (input: camera, keys, dropped files, wake-ups
//! from the worker) and `render` (a frame on each redraw request), as winit's `ApplicationHandler`.

use std::sync::atomic::Ordering;

use anyhow::anyhow;
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow};
use winit::keyboard::{Key, NamedKey};
use winit::window::WindowId;

use super::App;
use super::gfx::Gfx;
use super::jobs::Wake;
use super::settings::save_settings;

impl App {
    /// Render: one frame, then the end of a scripted run.
    fn redraw(&mut self, event_loop: &ActiveEventLoop) {
        self.poll_job();
        // Scripted runs cannot wait for a scene that failed to load.
        if self.args.frames.is_some()
            && self.mesh.is_none()
            && self.job.is_none()
            && let Some(e) = self.error.take()
        {
            self.exit = Some(Err(anyhow!(e)));
            event_loop.exit();
            return;
        }
        let Some(mut gfx) = self.gfx.take() else { return };
        let result = self.draw(&mut gfx);
        self.gfx = Some(gfx);
        if let Err(e) = result {
            self.exit = Some(Err(e));
            event_loop.exit();
            return;
        }
        if self.last_scripted_frame() {
            self.report_frames();
            self.exit = Some(Ok(()));
            event_loop.exit();
        }
    }
}

impl ApplicationHandler<Wake> for App {
    /// Init: the window, the surface and the renderer, then the first scene's job.
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.gfx.is_some() {
            return;
        }
        let luts = ambient_render::default_lut::load_with(self.args.lut.as_deref(), self.args.cone_lut.as_deref());
        match luts.map_err(anyhow::Error::from).and_then(|l| Gfx::new(event_loop, &self.egui, self.args.window, &l)) {
            Ok(gfx) => {
                gfx.window.request_redraw();
                self.gfx = Some(gfx);
                let path = self.args.scene.clone();
                self.start(path, false);
            }
            Err(e) => {
                self.exit = Some(Err(e));
                event_loop.exit();
            }
        }
    }

    fn user_event(&mut self, _: &ActiveEventLoop, _: Wake) {
        if let Some(g) = &self.gfx {
            g.window.request_redraw();
        }
    }

    /// Resize, input and redraw requests.
    fn window_event(&mut self, event_loop: &ActiveEventLoop, _: WindowId, event: WindowEvent) {
        let Some(gfx) = &mut self.gfx else { return };
        let consumed = gfx.egui_state.on_window_event(&gfx.window, &event).consumed;
        gfx.window.request_redraw();
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => gfx.resize(size.width, size.height),
            WindowEvent::RedrawRequested => self.redraw(event_loop),
            WindowEvent::DroppedFile(path) => {
                let ext = path.extension().map(|e| e.to_ascii_lowercase());
                if ext.as_ref().is_some_and(|e| e == "hdr" || e == "exr") {
                    // An environment map: the sky, not a scene.
                    self.sky_field = path.display().to_string();
                    self.settings.sky = self.sky_field.clone();
                } else {
                    self.path_field = path.display().to_string();
                    self.start(Some(path), false);
                }
            }
            WindowEvent::KeyboardInput { event, .. } if !consumed && event.state == ElementState::Pressed => {
                if let Some(o) = &mut self.orbit {
                    match event.logical_key {
                        Key::Named(NamedKey::ArrowLeft) => o.rotate(-20.0, 0.0),
                        Key::Named(NamedKey::ArrowRight) => o.rotate(20.0, 0.0),
                        Key::Named(NamedKey::ArrowUp) => o.rotate(0.0, 20.0),
                        Key::Named(NamedKey::ArrowDown) => o.rotate(0.0, -20.0),
                        Key::Named(NamedKey::PageUp) => o.zoom(1.0),
                        Key::Named(NamedKey::PageDown) => o.zoom(-1.0),
                        _ => {}
                    }
                }
                if event.logical_key == Key::Named(NamedKey::Escape) {
                    event_loop.exit();
                }
            }
            WindowEvent::MouseInput { state, button, .. } => match state {
                ElementState::Pressed if !consumed => self.drag = Some((button, self.cursor)),
                _ => self.drag = None,
            },
            WindowEvent::CursorMoved { position, .. } => {
                let p = (position.x, position.y);
                if let (Some((button, last)), Some(o)) = (self.drag, &mut self.orbit) {
                    let (dx, dy) = ((p.0 - last.0) as f32, (p.1 - last.1) as f32);
                    match button {
                        MouseButton::Left => o.rotate(dx, dy),
                        _ => o.pan(dx, dy, self.region[3]),
                    }
                    self.drag = Some((button, p));
                }
                self.cursor = p;
            }
            WindowEvent::MouseWheel { delta, .. } if !consumed => {
                let steps = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
                };
                if let Some(o) = &mut self.orbit {
                    o.zoom(steps);
                }
            }
            _ => {}
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        // Bake progress arrives as Wake events; otherwise wait for input.
        event_loop.set_control_flow(if self.args.frames.is_some() { ControlFlow::Poll } else { ControlFlow::Wait });
    }

    fn exiting(&mut self, _: &ActiveEventLoop) {
        if let Some(job) = &self.job {
            job.cancel.store(true, Ordering::Relaxed);
        }
        if self.persist {
            self.settings.model = self.model.name().into();
            save_settings(&self.settings);
        }
    }
}
