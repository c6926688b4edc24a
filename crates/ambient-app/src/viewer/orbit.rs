//! The orbit camera: yaw and pitch around a target, pan in the view plane, zoom by distance.

use ambient_core::camera::{self, Camera};
use glam::Vec3;

/// An orbit camera around a target.
#[derive(Clone, Copy, Debug)]
pub(super) struct Orbit {
    target: Vec3,
    yaw: f32,
    pitch: f32,
    distance: f32,
    scale: f32,
}

impl Orbit {
    /// The default framing of `bounds` for an aspect ratio (the same camera `ambient render` uses).
    pub(super) fn frame(bounds: (Vec3, Vec3), aspect: f32) -> Orbit {
        let dir = camera::default_view_direction();
        let cam = Camera::frame(bounds.0, bounds.1, dir, camera::DEFAULT_FOV_DEG, aspect);
        Orbit {
            target: cam.target,
            yaw: dir.x.atan2(dir.z),
            pitch: dir.y.asin(),
            distance: (cam.eye - cam.target).length(),
            scale: (bounds.1 - bounds.0).length().max(1e-6),
        }
    }

    /// The orbit that starts at `cam` (the scene's own view), around its target.
    pub(super) fn from_camera(cam: Camera, bounds: (Vec3, Vec3)) -> Orbit {
        let dir = (cam.eye - cam.target).normalize_or(Vec3::Z);
        Orbit {
            target: cam.target,
            yaw: dir.x.atan2(dir.z),
            pitch: dir.y.clamp(-1.0, 1.0).asin(),
            distance: (cam.eye - cam.target).length(),
            scale: (bounds.1 - bounds.0).length().max(1e-6),
        }
    }

    /// The scene's view where it has one, else the default framing of `bounds`.
    pub(super) fn start(view: Option<Camera>, bounds: (Vec3, Vec3), aspect: f32) -> Orbit {
        view.map_or_else(|| Orbit::frame(bounds, aspect), |v| Orbit::from_camera(v, bounds))
    }

    pub(super) fn camera(&self) -> Camera {
        let (sp, cp) = self.pitch.sin_cos();
        let (sy, cy) = self.yaw.sin_cos();
        let dir = Vec3::new(cp * sy, sp, cp * cy);
        Camera {
            eye: self.target + dir * self.distance,
            target: self.target,
            up: Vec3::Y,
            fov_y_deg: camera::DEFAULT_FOV_DEG,
        }
    }

    pub(super) fn rotate(&mut self, dx: f32, dy: f32) {
        self.yaw -= dx * 0.01;
        self.pitch = (self.pitch + dy * 0.01).clamp(-1.55, 1.55);
    }

    pub(super) fn pan(&mut self, dx: f32, dy: f32, height_px: f32) {
        let (r, u, _) = self.camera().basis();
        let per_px = 2.0 * self.distance * (0.5 * camera::DEFAULT_FOV_DEG.to_radians()).tan() / height_px.max(1.0);
        self.target += (-r * dx + u * dy) * per_px;
    }

    pub(super) fn zoom(&mut self, steps: f32) {
        self.distance = (self.distance * 0.9f32.powf(steps)).clamp(1e-3 * self.scale, 100.0 * self.scale);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The orbit camera starts at exactly the framing `ambient render` uses.
    #[test]
    fn orbit_starts_at_the_headless_framing() {
        let b = (Vec3::new(-4.0, 0.0, -4.0), Vec3::new(4.0, 0.5, 4.0));
        let cam = Orbit::frame(b, 1.5).camera();
        let framed = Camera::frame(b.0, b.1, camera::default_view_direction(), camera::DEFAULT_FOV_DEG, 1.5);
        assert!((cam.eye - framed.eye).length() < 1e-4 && (cam.target - framed.target).length() < 1e-6);
    }
}
