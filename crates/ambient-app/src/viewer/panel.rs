//! The side panel: models, material sliders, bake settings with progress and Cancel, file opening,
//! camera and screenshot buttons, frame time. It only records what was pressed ([`Actions`]); the
//! frame applies it.

use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use ambient_core::models::{Material, Model};

use super::App;

/// Button or key presses the panel produced this frame.
#[derive(Default)]
pub(super) struct Actions {
    pub(super) rebake: bool,
    pub(super) cancel: bool,
    pub(super) open: Option<PathBuf>,
    pub(super) screenshot: bool,
    pub(super) reset_camera: bool,
}

impl App {
    /// The material the sliders set.
    pub(super) fn material(&self) -> Material {
        let s = &self.settings;
        Material { i_a: s.i_a, k_a: s.k_a, k_d: s.k_d, k_s: s.k_s, n: s.n }
    }

    pub(super) fn panel(&mut self, ui: &mut egui::Ui, actions: &mut Actions) {
        ui.heading("ambient");
        ui.label(egui::RichText::new(&self.scene_label).small());
        ui.separator();
        ui.label("Model");
        for m in Model::REFLECTION {
            ui.radio_value(&mut self.model, m, m.title());
        }
        // The debug views by their short names, wrapped: the panel fits a 720-pixel window.
        ui.horizontal_wrapped(|ui| {
            ui.label(egui::RichText::new("debug:").small());
            for m in Model::ALL.into_iter().filter(|m| m.is_debug()) {
                ui.selectable_value(&mut self.model, m, m.name()).on_hover_text(m.title());
            }
        });
        ui.separator();
        let s = &mut self.settings;
        ui.add(egui::Slider::new(&mut s.i_a, 0.0..=4.0).text("i_a"));
        ui.add(egui::Slider::new(&mut s.k_a, 0.0..=1.0).text("k_a"));
        ui.add(egui::Slider::new(&mut s.k_d, 0.0..=1.0).text("k_d"));
        ui.add(egui::Slider::new(&mut s.k_s, 0.0..=1.0).text("k_s"));
        ui.add(egui::Slider::new(&mut s.n, 0.0..=1024.0).logarithmic(true).text("n (Phong)"));
        ui.add(egui::Slider::new(&mut s.exposure, 0.05..=20.0).logarithmic(true).text("exposure"));
        ui.checkbox(&mut s.white_albedo, "white albedo (ignore the materials)");
        ui.checkbox(&mut s.lod_off, "every triangle (levels of detail off)");
        ui.separator();
        self.sky_panel(ui);
        let s = &mut self.settings;
        ui.separator();
        ui.label("Bake");
        // The bake's own range, so that the panel never changes `--rays` on its own: a slider
        // clamps its value to its range.
        ui.add(egui::Slider::new(&mut s.rays, 2..=ambient_bake::bake::MAX_RAYS).logarithmic(true).text("rays"));
        optional_value(ui, "max distance", &mut s.max_distance, 1.0, 0.01);
        optional_value(ui, "subdivide to edge", &mut s.max_edge, 0.1, 0.005);
        match &self.job {
            Some(job) => {
                let (d, t) = (job.done.load(Ordering::Relaxed), job.total.load(Ordering::Relaxed));
                let f = if t > 0 { d as f32 / t as f32 } else { 0.0 };
                ui.add(egui::ProgressBar::new(f).text(format!("baking {d}/{t}")));
                if ui.button("Cancel").clicked() {
                    actions.cancel = true;
                }
            }
            None => {
                if ui.button("Re-bake").clicked() {
                    actions.rebake = true;
                }
            }
        }
        ui.separator();
        ui.label("Open a .gltf / .glb (or drop one here):");
        ui.horizontal(|ui| {
            ui.add(egui::TextEdit::singleline(&mut self.path_field).desired_width(200.0));
            if ui.button("Open").clicked() && !self.path_field.trim().is_empty() {
                actions.open = Some(PathBuf::from(self.path_field.trim()));
            }
        });
        if let Some(e) = &self.error {
            ui.colored_label(egui::Color32::from_rgb(220, 80, 60), e);
        }
        ui.separator();
        ui.horizontal(|ui| {
            if ui.button("Reset view (R)").clicked() {
                actions.reset_camera = true;
            }
            if ui.button("Screenshot (P)").clicked() {
                actions.screenshot = true;
            }
        });
        // Refreshed twice a second: a label that changes every frame would redraw the panel every frame.
        if self.shown_at.is_none_or(|t| t.elapsed() > Duration::from_millis(500)) {
            self.shown_ms = self.frame_ms;
            self.shown_at = Some(Instant::now());
        }
        if self.shown_ms > 0.0 {
            ui.label(format!("{:.1} ms per frame, {:.1} FPS", self.shown_ms, 1000.0 / self.shown_ms));
        } else {
            ui.label("measuring the frame time…");
        }
        ui.label(egui::RichText::new(&self.status).small());
        ui.label(egui::RichText::new("drag: orbit · right/middle drag: pan · wheel: zoom · Esc: quit").small());
    }
}

impl App {
    /// The sky: uniform, the built-in map or a map from a file (or dropped on the window), its
    /// rotation and intensity.
    fn sky_panel(&mut self, ui: &mut egui::Ui) {
        use super::settings::UNIFORM;
        use crate::options::BUILT_IN_SKY;
        let s = &mut self.settings;
        ui.horizontal(|ui| {
            ui.label("Sky");
            ui.radio_value(&mut s.sky, UNIFORM.to_owned(), "uniform (i_a)");
            ui.radio_value(&mut s.sky, BUILT_IN_SKY.to_owned(), "built-in");
            if s.sky != UNIFORM && s.sky != BUILT_IN_SKY {
                ui.label(egui::RichText::new("map").small()).on_hover_text(s.sky.as_str());
            }
        });
        ui.horizontal(|ui| {
            ui.add(egui::TextEdit::singleline(&mut self.sky_field).hint_text(".hdr / .exr").desired_width(200.0));
            if ui.button("Open sky").clicked() && !self.sky_field.trim().is_empty() {
                s.sky = self.sky_field.trim().to_owned();
            }
        });
        if s.sky != UNIFORM {
            ui.add(egui::Slider::new(&mut s.env_rotation, 0.0..=360.0).text("rotation °"));
            ui.add(egui::Slider::new(&mut s.env_intensity, 0.0..=8.0).text("intensity"));
        }
    }
}

/// A checkbox that switches an optional positive setting on, with its value beside it.
fn optional_value(ui: &mut egui::Ui, label: &str, value: &mut Option<f32>, default: f32, speed: f64) {
    let mut on = value.is_some();
    ui.horizontal(|ui| {
        ui.checkbox(&mut on, label);
        let mut v = value.unwrap_or(default);
        if on {
            ui.add(egui::DragValue::new(&mut v).speed(speed).range(1e-4..=1e6));
        }
        *value = on.then_some(v);
    });
}
