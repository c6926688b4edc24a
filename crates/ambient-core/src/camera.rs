//! The pinhole camera shared by the GPU renderer and the CPU reference: vertical field of view,
//! pixel centres at `(j + 0.5, i + 0.5)`, row 0 at the top, WebGPU's depth range.

use glam::{Mat4, Vec3};

/// A pinhole camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Centre of projection.
    pub eye: Vec3,
    /// The point at the centre of the image.
    pub target: Vec3,
    /// The world direction that appears upwards.
    pub up: Vec3,
    /// Vertical field of view in degrees.
    pub fov_y_deg: f32,
}

/// Default vertical field of view.
pub const DEFAULT_FOV_DEG: f32 = 40.0;
/// Default view direction from the target towards the eye when framing: 35° elevation, 30° azimuth.
pub fn default_view_direction() -> Vec3 {
    let (el, az) = (35f32.to_radians(), 30f32.to_radians());
    Vec3::new(az.sin() * el.cos(), el.sin(), az.cos() * el.cos())
}

/// Why a camera is unusable.
#[derive(Debug, PartialEq, thiserror::Error)]
pub enum CameraError {
    /// A coordinate is NaN or infinite.
    #[error("camera values must be finite")]
    NotFinite,
    /// Eye and target coincide.
    #[error("the eye and the target must differ")]
    EyeAtTarget,
    /// The up vector is zero or parallel to the view direction.
    #[error("the up vector must be non-zero and not parallel to the view direction")]
    BadUp,
    /// The field of view is outside [`MIN_FOV_DEG`, 180°).
    #[error("the field of view must be at least {MIN_FOV_DEG} and under 180 degrees, got {0}")]
    Fov(f32),
    /// A coordinate is so large that the view matrix would overflow f32.
    #[error("the eye and target must lie within {MAX_COORDINATE:e} of the origin (f32 view arithmetic), got {0:e}")]
    TooFar(f32),
}

/// The narrowest field of view, in degrees (0.01° = 1.7·10⁻⁴ rad): at 720 rows a pixel then spans
/// 2.4·10⁻⁷ rad, twice f32's relative precision (2⁻²³ = 1.2·10⁻⁷), so the rounding of the view
/// arithmetic's eye-relative coordinates stays within about a pixel. Narrower, it grows past the
/// pixels (at 10⁻⁶° the image came out blank, without a word).
pub const MIN_FOV_DEG: f32 = 0.01;

/// The largest eye or target coordinate: squares of distances must stay inside f32's range.
pub const MAX_COORDINATE: f32 = 1e18;

impl Camera {
    /// A camera at `dir` (from the target towards the eye) that shows all eight corners of the box
    /// `[min, max]` with a 4% margin, for an image of aspect `width / height`.
    pub fn frame(min: Vec3, max: Vec3, dir: Vec3, fov_y_deg: f32, aspect: f32) -> Camera {
        let target = 0.5 * (min + max);
        let f = -dir.normalize();
        let up = Vec3::Y;
        let r = f.cross(up).normalize();
        let u = r.cross(f);
        let ty = (0.5 * fov_y_deg.to_radians()).tan() / 1.04;
        let tx = ty * aspect;
        // The eye is at target − f·d; a corner c (relative to the target) lies at depth d + c·f and
        // is inside the view when |c·r| ≤ depth·tx and |c·u| ≤ depth·ty.
        let mut d: f32 = 0.0;
        for c in corners(min, max).map(|c| c - target) {
            d = d.max(c.dot(r).abs() / tx - c.dot(f)).max(c.dot(u).abs() / ty - c.dot(f));
        }
        let d = d.max(1e-3 * (max - min).length()).max(f32::MIN_POSITIVE);
        Camera { eye: target - f * d, target, up, fov_y_deg }
    }

    /// Checks the camera describes a view.
    pub fn validate(&self) -> Result<(), CameraError> {
        // The field of view first: a framing with a zero or straight angle puts the eye at infinity.
        if !(self.fov_y_deg >= MIN_FOV_DEG && self.fov_y_deg < 180.0) {
            return Err(CameraError::Fov(self.fov_y_deg));
        }
        if !(self.eye.is_finite() && self.target.is_finite() && self.up.is_finite()) {
            return Err(CameraError::NotFinite);
        }
        let far = self.eye.abs().max_element().max(self.target.abs().max_element());
        if far > MAX_COORDINATE {
            return Err(CameraError::TooFar(far));
        }
        let f = self.target - self.eye;
        if f.length_squared() == 0.0 {
            return Err(CameraError::EyeAtTarget);
        }
        if f.normalize().cross(self.up.normalize_or_zero()).length() < 1e-4 {
            return Err(CameraError::BadUp);
        }
        Ok(())
    }

    /// The orthonormal camera basis (right, up, forward).
    pub fn basis(&self) -> (Vec3, Vec3, Vec3) {
        let f = (self.target - self.eye).normalize();
        let r = f.cross(self.up).normalize();
        (r, r.cross(f), f)
    }

    /// The world-to-clip matrix (right-handed view, WebGPU depth range `[0, 1]`).
    pub fn view_proj(&self, aspect: f32, near: f32, far: f32) -> Mat4 {
        glam::camera::rh::proj::directx::perspective(self.fov_y_deg.to_radians(), aspect, near, far)
            * glam::camera::rh::view::look_at_mat4(self.eye, self.target, self.up)
    }

    /// Near and far planes that enclose a scene with bounds `[min, max]` (near never closer than
    /// 1e-4 of the box diagonal, for depth precision).
    pub fn clip_planes(&self, min: Vec3, max: Vec3) -> (f32, f32) {
        let (_, _, f) = self.basis();
        let diag = (max - min).length().max(f32::MIN_POSITIVE);
        let mut lo = f32::INFINITY;
        let mut hi: f32 = 0.0;
        for c in corners(min, max) {
            let z = (c - self.eye).dot(f);
            lo = lo.min(z);
            hi = hi.max(z);
        }
        let near = (0.99 * lo).max(1e-4 * diag);
        (near, (1.01 * hi).max(near * 2.0))
    }

    /// The primary ray through image point `(x, y)` in pixels (`x` rightwards from the left edge,
    /// `y` downwards from the top edge; pixel `(j, i)` has its centre at `(j + 0.5, i + 0.5)`):
    /// `(origin, unit direction)`.
    pub fn ray(&self, x: f64, y: f64, width: u32, height: u32) -> (Vec3, Vec3) {
        let (r, u, f) = self.basis();
        let ty = f64::from(0.5 * self.fov_y_deg.to_radians()).tan();
        let tx = ty * f64::from(width) / f64::from(height);
        let sx = (2.0 * x / f64::from(width) - 1.0) * tx;
        let sy = (1.0 - 2.0 * y / f64::from(height)) * ty;
        let d = (f.as_dvec3() + r.as_dvec3() * sx + u.as_dvec3() * sy).normalize();
        (self.eye, d.as_vec3())
    }
}

/// The eight corners of the box `[min, max]`.
pub fn corners(min: Vec3, max: Vec3) -> [Vec3; 8] {
    std::array::from_fn(|k| {
        Vec3::new(
            if k & 1 == 0 { min.x } else { max.x },
            if k & 2 == 0 { min.y } else { max.y },
            if k & 4 == 0 { min.z } else { max.z },
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec4;

    /// The CPU ray through a pixel centre and the GPU's projection agree: projecting a point on the
    /// ray lands on that pixel centre (to 1e-3 pixels, f32 rounding of a 640-pixel image).
    #[test]
    fn rays_and_projection_agree() {
        let cam =
            Camera { eye: Vec3::new(3.0, 2.0, 5.0), target: Vec3::new(0.1, 0.2, -0.3), up: Vec3::Y, fov_y_deg: 50.0 };
        let (w, h) = (640u32, 360u32);
        let vp = cam.view_proj(w as f32 / h as f32, 0.1, 100.0);
        for &(j, i) in &[(0u32, 0u32), (639, 359), (320, 17), (5, 300)] {
            let (o, d) = cam.ray(f64::from(j) + 0.5, f64::from(i) + 0.5, w, h);
            let p = o + d * 7.0;
            let c = vp * Vec4::new(p.x, p.y, p.z, 1.0);
            let ndc = c / c.w;
            // Viewport transform: x_px = (ndc.x + 1)/2·W, y_px = (1 − ndc.y)/2·H (row 0 at the top).
            let px = (ndc.x + 1.0) * 0.5 * w as f32;
            let py = (1.0 - ndc.y) * 0.5 * h as f32;
            assert!((px - (j as f32 + 0.5)).abs() < 1e-3, "{px} vs {j}");
            assert!((py - (i as f32 + 0.5)).abs() < 1e-3, "{py} vs {i}");
            assert!(ndc.z > 0.0 && ndc.z < 1.0);
        }
    }

    /// A framed box has every corner inside the image and touches the margin on one side.
    #[test]
    fn frame_shows_the_whole_box() {
        let (min, max) = (Vec3::new(-4.0, 0.0, -4.0), Vec3::new(4.0, 0.5, 4.0));
        let aspect = 4.0 / 3.0;
        let cam = Camera::frame(min, max, default_view_direction(), 40.0, aspect);
        cam.validate().unwrap();
        let vp = cam.view_proj(aspect, 0.01, 1000.0);
        let mut extent: f32 = 0.0;
        for c in corners(min, max) {
            let p = vp * c.extend(1.0);
            let (x, y) = (p.x / p.w, p.y / p.w);
            assert!(x.abs() <= 1.0 && y.abs() <= 1.0, "corner {c} at ({x}, {y})");
            extent = extent.max(x.abs()).max(y.abs());
        }
        assert!((extent - 1.0 / 1.04).abs() < 1e-3, "{extent}");
    }

    #[test]
    fn bad_cameras_are_refused() {
        let ok = Camera { eye: Vec3::Z, target: Vec3::ZERO, up: Vec3::Y, fov_y_deg: 40.0 };
        assert_eq!(Camera { eye: Vec3::ZERO, ..ok }.validate(), Err(CameraError::EyeAtTarget));
        assert_eq!(Camera { up: Vec3::Z, ..ok }.validate(), Err(CameraError::BadUp));
        assert_eq!(Camera { fov_y_deg: 180.0, ..ok }.validate(), Err(CameraError::Fov(180.0)));
        assert_eq!(Camera { fov_y_deg: 1e-6, ..ok }.validate(), Err(CameraError::Fov(1e-6)));
        assert_eq!(Camera { fov_y_deg: MIN_FOV_DEG, ..ok }.validate(), Ok(()));
        assert_eq!(Camera { eye: Vec3::NAN, ..ok }.validate(), Err(CameraError::NotFinite));
        assert_eq!(Camera { fov_y_deg: 0.0, eye: Vec3::INFINITY, ..ok }.validate(), Err(CameraError::Fov(0.0)));
        assert_eq!(Camera { eye: Vec3::new(1e30, 0.0, 0.0), ..ok }.validate(), Err(CameraError::TooFar(1e30)));
        assert!(Camera { eye: Vec3::new(1e17, 1.0, 0.0), ..ok }.validate().is_ok(), "a far but usable eye");
    }
}
