//! Environment lighting (docs/design.md §7): an equirectangular HDR map of the radiance arriving
//! from every direction, in place of the paper's uniform `i_a`.
//!
//! **Convention** (Blender's after its glTF import, and three.js's): a direction `(x, y, z)` in the
//! scene's axes (glTF, `y` up) reads the image at `u = ½ + atan2(z, x)/2π`, row `acos(y)/π` from
//! the top; the image centre faces +X. A rotation `D` turns the content by `D` about +Y by the
//! right-hand rule (+X towards −Z): the rotated map reads the original at the direction turned by
//! `−D`, which is `u + D/2π`.
//!
//! What the renderers take from a map, each computed once per map here on the CPU:
//!
//! * the **irradiance map** `E(N) = ∫ L(ω) max(N·ω, 0) dω`, by direct summation over a box-filtered
//!   copy of the map ([`Environment::irradiance_cube`], [`Environment::irradiance_map`]): exact up
//!   to the copy's texels, unlike nine spherical-harmonic coefficients, which reach 35–43 dB on a
//!   convex sphere under real maps. A rotation about +Y commutes with the convolution, so rotating
//!   is a turn of the lookup direction;
//! * the **SH coefficients** of the rotated map ([`Environment::sh`]), which the bake's blocked-light
//!   transfer multiplies; recomputed per rotation from a small copy (microseconds);
//! * an **importance sampler** for the ground truth ([`Sampler`]).
//!
//! A texel covers the solid angle `(2π/W)(cos θ₀ − cos θ₁)` between its rows' polar angles.

use glam::{DVec3, Vec3};
use rayon::prelude::*;

use crate::sh::{self, COEFFICIENTS};

/// Linear RGB.
pub type Rgb = [f32; 3];

/// An equirectangular environment map, row 0 at the top (`+Y`).
#[derive(Clone, Debug, PartialEq)]
pub struct Environment {
    /// Where it came from (a file name, or the name of a built-in map), for messages.
    pub name: String,
    width: u32,
    height: u32,
    texels: Vec<Rgb>,
}

/// Why a map is unusable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EnvironmentError {
    /// Not 2:1.
    #[error("{name}: an equirectangular environment is twice as wide as it is high, this one is {width}x{height}")]
    NotEquirectangular {
        /// The map.
        name: String,
        /// Its width.
        width: u32,
        /// Its height.
        height: u32,
    },
    /// A texel is NaN or infinite.
    #[error("{name}: texel ({x}, {y}) is not a finite radiance ({value})")]
    NotFinite {
        /// The map.
        name: String,
        /// Column.
        x: u32,
        /// Row.
        y: u32,
        /// The value found.
        value: f32,
    },
    /// The texel count does not match the size.
    #[error("{name}: {got} texels for a {width}x{height} map")]
    Size {
        /// The map.
        name: String,
        /// Its width.
        width: u32,
        /// Its height.
        height: u32,
        /// Texels given.
        got: usize,
    },
}

/// The height of the copy the irradiance map sums over (its width twice that).
pub const IRRADIANCE_SOURCE_HEIGHT: u32 = 128;
/// The irradiance map's height (its width twice that): the cosine convolution is smooth, so
/// bilinear interpolation of 64 rows is within 3·10⁻⁴ of the peak away from a point light's
/// terminator (`h²/8` with `h = π/64`).
pub const IRRADIANCE_HEIGHT: u32 = 64;
/// The height of the copy the SH projection sums over.
const SH_SOURCE_HEIGHT: u32 = 64;

impl Environment {
    /// A map from its texels, row-major from the top. Non-finite texels are refused; negative ones
    /// (an HDR image's filtering ringing) are set to zero, and their count returned for a warning.
    pub fn new(
        name: &str,
        width: u32,
        height: u32,
        mut texels: Vec<Rgb>,
    ) -> Result<(Environment, usize), EnvironmentError> {
        let name = name.to_owned();
        if height == 0 || width != 2 * height {
            return Err(EnvironmentError::NotEquirectangular { name, width, height });
        }
        if texels.len() != width as usize * height as usize {
            return Err(EnvironmentError::Size { name, width, height, got: texels.len() });
        }
        let mut negative = 0;
        for (i, t) in texels.iter_mut().enumerate() {
            for c in t.iter_mut() {
                if !c.is_finite() {
                    let (x, y) = ((i % width as usize) as u32, (i / width as usize) as u32);
                    return Err(EnvironmentError::NotFinite { name, x, y, value: *c });
                }
                if *c < 0.0 {
                    *c = 0.0;
                    negative += 1;
                }
            }
        }
        Ok((Environment { name, width, height, texels }, negative))
    }

    /// A map whose radiance is `f(direction)` at each texel centre.
    pub fn from_fn(name: &str, height: u32, f: impl Fn(DVec3) -> Rgb + Sync) -> Environment {
        let width = 2 * height;
        let texels = (0..width * height)
            .into_par_iter()
            .map(|k| f(texel_direction(k % width, k / width, width, height)))
            .collect();
        Environment::new(name, width, height, texels).expect("a 2:1 map of finite values").0
    }

    /// Width in texels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in texels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The texels, row-major from the top.
    pub fn texels(&self) -> &[Rgb] {
        &self.texels
    }

    /// The radiance from direction `d` (unit) of the map turned by `rotation` radians about +Y,
    /// bilinear between texel centres (`u` wraps, rows clamp at the poles).
    pub fn radiance(&self, d: DVec3, rotation: f64) -> DVec3 {
        let (u, v) = uv(d, rotation);
        let (w, h) = (f64::from(self.width), f64::from(self.height));
        let (x, y) = (u * w - 0.5, (v * h - 0.5).clamp(0.0, h - 1.0));
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let at = |i: f64, j: f64| {
            let col = (i.rem_euclid(w)) as usize;
            let row = (j.min(h - 1.0)) as usize;
            let t = self.texels[row * self.width as usize + col];
            DVec3::new(f64::from(t[0]), f64::from(t[1]), f64::from(t[2]))
        };
        let top = at(x0, y0) * (1.0 - fx) + at(x0 + 1.0, y0) * fx;
        let bottom = at(x0, y0 + 1.0) * (1.0 - fx) + at(x0 + 1.0, y0 + 1.0) * fx;
        top * (1.0 - fy) + bottom * fy
    }

    /// The radiance of the texel that holds direction `d` (unit) of the map turned by `rotation`
    /// radians about +Y: the map as a function constant over each texel, as the irradiance sums
    /// and the importance sampler ([`Sampler`]) read it.
    pub fn texel_radiance(&self, d: DVec3, rotation: f64) -> DVec3 {
        let (u, v) = uv(d, rotation);
        let i = ((u * f64::from(self.width)) as usize).min(self.width as usize - 1);
        let j = ((v * f64::from(self.height)) as usize).min(self.height as usize - 1);
        let t = self.texels[j * self.width as usize + i];
        DVec3::new(f64::from(t[0]), f64::from(t[1]), f64::from(t[2]))
    }

    /// A box-filtered copy `height` texels high (`height` at most the map's): each texel the
    /// solid-angle-weighted mean of the texels whose centres fall in it, so the map's total power
    /// is kept.
    pub fn downsampled(&self, height: u32) -> Environment {
        if height >= self.height {
            return self.clone();
        }
        let (w, h) = (2 * height, height);
        let (sw, sh) = (self.width as usize, self.height as usize);
        let texels = (0..w * h)
            .into_par_iter()
            .map(|k| {
                let (i, j) = ((k % w) as usize, (k / w) as usize);
                let (r0, r1) = (j * sh / h as usize, ((j + 1) * sh / h as usize).max(j * sh / h as usize + 1));
                let (c0, c1) = (i * sw / w as usize, ((i + 1) * sw / w as usize).max(i * sw / w as usize + 1));
                let (mut sum, mut weight) = ([0.0f64; 3], 0.0f64);
                for r in r0..r1 {
                    let omega = row_solid_angle(r as u32, self.height);
                    for c in c0..c1 {
                        let t = self.texels[r * sw + c];
                        for ch in 0..3 {
                            sum[ch] += f64::from(t[ch]) * omega;
                        }
                        weight += omega;
                    }
                }
                sum.map(|s| (s / weight) as f32)
            })
            .collect();
        Environment { name: self.name.clone(), width: w, height: h, texels }
    }

    /// The irradiance `E(N) = ∫ L(ω) max(N·ω, 0) dω` of the unrotated map at the centres of a
    /// `2h × h` equirectangular grid (`h` = [`IRRADIANCE_HEIGHT`]), summed over the map's copy
    /// [`IRRADIANCE_SOURCE_HEIGHT`] high. Read it at `u + rotation/2π` for the rotated map.
    pub fn irradiance_map(&self) -> (u32, u32, Vec<Rgb>) {
        let h = IRRADIANCE_HEIGHT;
        let w = 2 * h;
        let normals: Vec<Vec3> = (0..w * h).map(|k| texel_direction(k % w, k / w, w, h).as_vec3()).collect();
        (w, h, self.irradiance_at(&normals))
    }

    /// The irradiance of the unrotated map at the cube map's texel centres, face after face in
    /// the order +X, −X, +Y, −Y, +Z, −Z, `size × size` each, row-major from the top
    /// ([`cube_direction`]): what the renderer samples with the normal turned by the rotation.
    pub fn irradiance_cube(&self, size: u32) -> Vec<Rgb> {
        let n = size * size;
        let normals: Vec<Vec3> =
            (0..6 * n).map(|k| cube_direction(k / n, (k % n) % size, (k % n) / size, size).as_vec3()).collect();
        self.irradiance_at(&normals)
    }

    /// The irradiance of the unrotated map at each unit normal of `normals`.
    pub fn irradiance_at(&self, normals: &[Vec3]) -> Vec<Rgb> {
        let source = self.downsampled(IRRADIANCE_SOURCE_HEIGHT);
        let weighted: Vec<(Vec3, Vec3)> = source
            .texels
            .iter()
            .enumerate()
            .filter(|(_, t)| t.iter().any(|&c| c > 0.0))
            .map(|(k, t)| {
                let (i, j) = (k as u32 % source.width, k as u32 / source.width);
                let omega = row_solid_angle(j, source.height) as f32;
                (texel_direction(i, j, source.width, source.height).as_vec3(), Vec3::from_array(*t) * omega)
            })
            .collect();
        normals
            .par_iter()
            .map(|&n| {
                // f64 partial sums per row of the source would cost more than they gain: 32k terms
                // of f32 products summed in f32 lose about 10⁻⁵ relative.
                let mut e = Vec3::ZERO;
                for (d, l) in &weighted {
                    e += *l * n.dot(*d).max(0.0);
                }
                e.to_array()
            })
            .collect()
    }

    /// The map turned by `rotation` radians about +Y, projected onto the 25 SH functions
    /// ([`crate::sh`]), per channel: `L_lm = ∫ L(R⁻¹ω) Y_lm(ω) dω`, summed over a copy 64 texels high.
    pub fn sh(&self, rotation: f64) -> [Rgb; COEFFICIENTS] {
        // A map already this small is read as it is (the renderer keeps such a copy, and
        // re-projects it at every new rotation): no copy of it per call.
        let small;
        let source = if self.height <= SH_SOURCE_HEIGHT {
            self
        } else {
            small = self.downsampled(SH_SOURCE_HEIGHT);
            &small
        };
        let mut c = [[0.0f64; 3]; COEFFICIENTS];
        for j in 0..source.height {
            let omega = row_solid_angle(j, source.height);
            for i in 0..source.width {
                // The texel's direction in the rotated map: turned by +rotation about +Y.
                let d = rotate_y(texel_direction(i, j, source.width, source.height), rotation);
                let t = source.texels[(j * source.width + i) as usize];
                for (ck, yk) in c.iter_mut().zip(sh::basis(d)) {
                    for ch in 0..3 {
                        ck[ch] += f64::from(t[ch]) * yk * omega;
                    }
                }
            }
        }
        c.map(|k| k.map(|v| v as f32))
    }

    /// The map's mean radiance (its power over 4π).
    pub fn mean(&self) -> Rgb {
        let mut sum = [0.0f64; 3];
        for j in 0..self.height {
            let omega = row_solid_angle(j, self.height);
            for i in 0..self.width {
                let t = self.texels[(j * self.width + i) as usize];
                for ch in 0..3 {
                    sum[ch] += f64::from(t[ch]) * omega;
                }
            }
        }
        sum.map(|s| (s / (4.0 * std::f64::consts::PI)) as f32)
    }
}

/// `(u, v)` of direction `d` in the map turned by `rotation` radians about +Y (`v` from the top).
pub fn uv(d: DVec3, rotation: f64) -> (f64, f64) {
    let tau = std::f64::consts::TAU;
    let u = 0.5 + d.z.atan2(d.x) / tau + rotation / tau;
    (u - u.floor(), d.y.clamp(-1.0, 1.0).acos() / std::f64::consts::PI)
}

/// `d` turned by `angle` radians about +Y by the right-hand rule (+X towards −Z).
pub fn rotate_y(d: DVec3, angle: f64) -> DVec3 {
    let (s, c) = angle.sin_cos();
    DVec3::new(c * d.x + s * d.z, d.y, -s * d.x + c * d.z)
}

/// The direction of texel `(i, j)`'s centre in a `w × h` map (unrotated).
pub fn texel_direction(i: u32, j: u32, w: u32, h: u32) -> DVec3 {
    let u = (f64::from(i) + 0.5) / f64::from(w);
    let theta = (f64::from(j) + 0.5) / f64::from(h) * std::f64::consts::PI;
    let phi = (u - 0.5) * std::f64::consts::TAU;
    DVec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin())
}

/// The direction of texel `(i, j)`'s centre on face `face` (+X, −X, +Y, −Y, +Z, −Z) of a cube
/// map `size` texels a side, as Vulkan and WebGPU select cube faces: with `s, t ∈ (−1, 1)` the
/// texel's coordinates across the face (rightwards, downwards), +X is `(1, −t, −s)`, −X
/// `(−1, −t, s)`, +Y `(s, 1, t)`, −Y `(s, −1, −t)`, +Z `(s, −t, 1)`, −Z `(−s, −t, −1)`.
pub fn cube_direction(face: u32, i: u32, j: u32, size: u32) -> DVec3 {
    let s = 2.0 * (f64::from(i) + 0.5) / f64::from(size) - 1.0;
    let t = 2.0 * (f64::from(j) + 0.5) / f64::from(size) - 1.0;
    let d = match face {
        0 => DVec3::new(1.0, -t, -s),
        1 => DVec3::new(-1.0, -t, s),
        2 => DVec3::new(s, 1.0, t),
        3 => DVec3::new(s, -1.0, -t),
        4 => DVec3::new(s, -t, 1.0),
        _ => DVec3::new(-s, -t, -1.0),
    };
    d.normalize()
}

/// The solid angle of one texel of row `j` in a map `h` rows high: `(2π/2h)(cos θ₀ − cos θ₁)`.
pub fn row_solid_angle(j: u32, h: u32) -> f64 {
    let pi = std::f64::consts::PI;
    let (t0, t1) = (f64::from(j) / f64::from(h) * pi, f64::from(j + 1) / f64::from(h) * pi);
    pi / f64::from(h) * (t0.cos() - t1.cos())
}

/// The built-in sky of the viewer and the examples, written in code (no file): a blue zenith
/// fading to a pale horizon, a warm sun 35° up towards +X+Z, and a darker ground below. Values in
/// the range of a uniform sky of radiance 1 (its mean is about 1).
pub fn procedural_sky(height: u32) -> Environment {
    let sun = DVec3::new(1.0, 0.7, 0.6).normalize();
    Environment::from_fn("built-in sky", height, move |d| {
        let up = d.y;
        let sky = if up >= 0.0 {
            let t = up.powf(0.5);
            [0.9 - 0.55 * t, 1.0 - 0.35 * t, 1.1 - 0.05 * t]
        } else {
            let t = (-up).powf(0.3).min(1.0);
            [0.45 - 0.2 * t, 0.42 - 0.2 * t, 0.38 - 0.18 * t]
        };
        // A soft sun: a lobe of about 6° with a wide glow.
        let c = d.dot(sun).max(0.0);
        let glow = 30.0 * c.powi(800) + 0.8 * c.powi(12);
        let glow = if up > -0.05 { glow } else { 0.0 };
        [(sky[0] + glow * 1.0) as f32, (sky[1] + glow * 0.9) as f32, (sky[2] + glow * 0.7) as f32]
    })
}

/// Importance sampling of a map (the ground truth's light samples): texels drawn in proportion to
/// their luminance × solid angle (a marginal over rows, a conditional per row), a point uniform in
/// the texel's `(u, v)` rectangle. Directions are of the unrotated map; turn them with
/// [`rotate_y`].
#[derive(Clone, Debug)]
pub struct Sampler {
    width: u32,
    height: u32,
    /// Cumulative row weights, normalised to end at 1.
    rows: Vec<f64>,
    /// Per row, cumulative column weights normalised to end at 1 (rows of zero weight: uniform).
    columns: Vec<f64>,
    /// Each texel's probability.
    probability: Vec<f64>,
}

impl Sampler {
    /// The sampler of `env` (none when the map is black).
    pub fn new(env: &Environment) -> Option<Sampler> {
        let (w, h) = (env.width as usize, env.height as usize);
        let lum = |t: &Rgb| 0.2126 * f64::from(t[0]) + 0.7152 * f64::from(t[1]) + 0.0722 * f64::from(t[2]);
        let mut columns = vec![0.0; w * h];
        let mut probability = vec![0.0; w * h];
        let mut row_weight = vec![0.0; h];
        for j in 0..h {
            let omega = row_solid_angle(j as u32, env.height);
            let mut acc = 0.0;
            for i in 0..w {
                let p = lum(&env.texels[j * w + i]) * omega;
                probability[j * w + i] = p;
                acc += p;
                columns[j * w + i] = acc;
            }
            row_weight[j] = acc;
            for i in 0..w {
                columns[j * w + i] = if acc > 0.0 { columns[j * w + i] / acc } else { (i + 1) as f64 / w as f64 };
            }
        }
        let total: f64 = row_weight.iter().sum();
        if total <= 0.0 || !total.is_finite() {
            return None;
        }
        let mut rows = Vec::with_capacity(h);
        let mut acc = 0.0;
        for r in &row_weight {
            acc += r / total;
            rows.push(acc);
        }
        probability.iter_mut().for_each(|p| *p /= total);
        Some(Sampler { width: env.width, height: env.height, rows, columns, probability })
    }

    /// A direction (unrotated map) and its density per steradian, from two uniform numbers.
    pub fn sample(&self, (u1, u2): (f64, f64)) -> (DVec3, f64) {
        let j = self.rows.partition_point(|&c| c <= u1).min(self.height as usize - 1);
        let w = self.width as usize;
        let row = &self.columns[j * w..(j + 1) * w];
        let i = row.partition_point(|&c| c <= u2).min(w - 1);
        // The point within the texel: reuse what is left of each number.
        let lo_r = if j == 0 { 0.0 } else { self.rows[j - 1] };
        let fr = ((u1 - lo_r) / (self.rows[j] - lo_r).max(1e-300)).clamp(0.0, 1.0);
        let lo_c = if i == 0 { 0.0 } else { row[i - 1] };
        let fc = ((u2 - lo_c) / (row[i] - lo_c).max(1e-300)).clamp(0.0, 1.0);
        let pi = std::f64::consts::PI;
        // Uniform in cos θ within the row (uniform in solid angle over the texel).
        let (c0, c1) = ((j as f64 / self.height as f64 * pi).cos(), ((j + 1) as f64 / self.height as f64 * pi).cos());
        let cos_t = c0 + (c1 - c0) * fr;
        let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
        let phi = ((i as f64 + fc) / w as f64 - 0.5) * std::f64::consts::TAU;
        let d = DVec3::new(sin_t * phi.cos(), cos_t, sin_t * phi.sin());
        (d, self.probability[j * w + i] / row_solid_angle(j as u32, self.height))
    }

    /// The density per steradian of drawing the unrotated direction `d`.
    pub fn pdf(&self, d: DVec3) -> f64 {
        let (u, v) = uv(d, 0.0);
        let i = ((u * f64::from(self.width)) as usize).min(self.width as usize - 1);
        let j = ((v * f64::from(self.height)) as usize).min(self.height as usize - 1);
        self.probability[j * self.width as usize + i] / row_solid_angle(j as u32, self.height)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn directions_follow_the_convention() {
        // The image centre faces +X, u = 0.75 faces +Z, the top row +Y.
        let (u, v) = uv(DVec3::X, 0.0);
        assert!((u - 0.5).abs() < 1e-12 && (v - 0.5).abs() < 1e-12);
        assert!((uv(DVec3::Z, 0.0).0 - 0.75).abs() < 1e-12);
        assert!(uv(DVec3::Y, 0.0).1.abs() < 1e-12);
        // Texel centres map back to their own (u, v).
        let d = texel_direction(37, 11, 64, 32);
        let (u, v) = uv(d, 0.0);
        assert!((u - 37.5 / 64.0).abs() < 1e-12 && (v - 11.5 / 32.0).abs() < 1e-12);
        // A right-hand turn about +Y takes +X towards −Z and +Z to +X.
        assert!(rotate_y(DVec3::X, PI / 2.0).distance(DVec3::NEG_Z) < 1e-12);
        assert!(rotate_y(DVec3::Z, PI / 2.0).distance(DVec3::X) < 1e-12);
        // The rotated map, read at the turned direction, gives the original: content moves with D.
        let env = patch(DVec3::Z, 0.9, 32);
        let rotated = rotate_y(DVec3::Z, 0.4);
        assert!((env.radiance(rotated, 0.4) - env.radiance(DVec3::Z, 0.0)).length() < 1e-9);
    }

    /// A map of radiance 1 within a cap of `cos` around `axis`, 0 elsewhere.
    fn patch(axis: DVec3, cos: f64, height: u32) -> Environment {
        Environment::from_fn("patch", height, move |d| if d.dot(axis) > cos { [1.0; 3] } else { [0.0; 3] })
    }

    #[test]
    fn the_irradiance_map_matches_closed_forms() {
        // L = a + b·ω_y: E(N) = π a + (2π/3) b N_y.
        let (a, b) = (0.6f64, 0.3f64);
        let env = Environment::from_fn("linear", 256, |d| [(a + b * d.y) as f32; 3]);
        let (w, h, map) = env.irradiance_map();
        let mut worst = 0.0f64;
        for j in 0..h {
            for i in 0..w {
                let n = texel_direction(i, j, w, h);
                let want = PI * a + 2.0 * PI / 3.0 * b * n.y;
                worst = worst.max((f64::from(map[(j * w + i) as usize][0]) - want).abs() / want);
            }
        }
        // The copy's texels are 1.4° wide: the sums' quadrature error is about 10⁻⁴.
        assert!(worst < 1e-3, "worst relative error {worst}");
    }

    #[test]
    fn a_bright_patch_at_plus_z_lights_the_plus_z_side_and_turns_with_the_rotation() {
        let env = patch(DVec3::Z, 0.95, 128);
        let (w, h, map) = env.irradiance_map();
        let at = |n: DVec3, rotation: f64| {
            let (u, v) = uv(n, rotation);
            let (i, j) = (((u * f64::from(w)) as u32).min(w - 1), ((v * f64::from(h)) as u32).min(h - 1));
            map[(j * w + i) as usize][0]
        };
        // The patch's power is 2π(1 − 0.95) ≈ 0.314; facing it, E is about that.
        let (front, back, side) = (at(DVec3::Z, 0.0), at(DVec3::NEG_Z, 0.0), at(DVec3::X, 0.0));
        // Side-on, the 18° patch's half beyond the horizon still lights a little (≈ 0.03).
        assert!(front > 0.28 && back == 0.0 && side < 0.05, "{front} {back} {side}");
        // Turned by 90°, +Z goes to +X.
        let r = PI / 2.0;
        assert!(at(DVec3::X, r) > 0.28 && at(DVec3::Z, r) < 0.05 && at(DVec3::NEG_X, r) == 0.0);
        // The SH of the turned map has its band-1 x coefficient (index 3) positive, z (index 2) ≈ 0.
        let c = env.sh(r);
        assert!(c[3][0] > 0.1 && c[2][0].abs() < 0.01, "{c:?}");
    }

    #[test]
    fn the_sh_projection_of_a_constant_is_its_dc_term() {
        let env = Environment::from_fn("uniform", 32, |_| [2.0, 1.0, 0.5]);
        let c = env.sh(1.234);
        // L_00 = L·√(4π); the rest vanish.
        let s = (4.0 * PI).sqrt() as f32;
        assert!((c[0][0] - 2.0 * s).abs() < 1e-4 && (c[0][2] - 0.5 * s).abs() < 1e-4);
        // The projection sums texel centres (the midpoint rule in θ), whose error for band 2's
        // polynomials in y is about (π/64)²/12 ≈ 2·10⁻⁴ of the band's scale: 1.5·10⁻³ of L_00.
        assert!(c[1..].iter().flatten().all(|v| v.abs() < 1.5e-3 * c[0][0]), "{c:?}");
        assert!((env.mean()[1] - 1.0).abs() < 1e-6);
    }

    #[test]
    fn bad_maps_are_refused_or_cleaned_by_name() {
        let e = Environment::new("sky.hdr", 30, 20, vec![[0.0; 3]; 600]).unwrap_err();
        assert!(e.to_string().contains("sky.hdr") && e.to_string().contains("30x20"), "{e}");
        let mut t = vec![[1.0; 3]; 8];
        t[5][1] = f32::NAN;
        let e = Environment::new("sky.exr", 4, 2, t).unwrap_err();
        assert!(e.to_string().contains("sky.exr") && e.to_string().contains("(1, 1)"), "{e}");
        let mut t = vec![[1.0; 3]; 8];
        t[2] = [-1.0, 0.5, -0.1];
        let (env, negative) = Environment::new("sky.exr", 4, 2, t).unwrap();
        assert_eq!(negative, 2);
        assert_eq!(env.texels()[2], [0.0, 0.5, 0.0]);
        assert!(Environment::new("x", 4, 2, vec![[1.0; 3]; 7]).is_err());
    }

    #[test]
    fn the_sampler_draws_in_proportion_to_radiance_and_its_density_integrates_to_one() {
        let env = procedural_sky(64);
        let s = Sampler::new(&env).unwrap();
        // ∫ pdf dω = 1 over the texels; the estimate of ∫ L_lum dω from samples matches the sum.
        let mut integral = 0.0;
        for j in 0..env.height() {
            for i in 0..env.width() {
                integral += s.pdf(texel_direction(i, j, env.width(), env.height())) * row_solid_angle(j, env.height());
            }
        }
        assert!((integral - 1.0).abs() < 1e-9, "{integral}");
        let mut rng = fastrand::Rng::with_seed(3);
        let lum = |l: DVec3| 0.2126 * l.x + 0.7152 * l.y + 0.0722 * l.z;
        let k = 20_000;
        let mut est = 0.0;
        for _ in 0..k {
            let (d, pdf) = s.sample((rng.f64(), rng.f64()));
            assert!((d.length() - 1.0).abs() < 1e-9);
            assert!((pdf - s.pdf(d)).abs() <= 1e-9 * pdf, "the density of a drawn direction is the one reported");
            est += lum(env.radiance(d, 0.0)) / pdf;
        }
        est /= f64::from(k);
        let m = env.mean();
        let want = 4.0 * PI * (0.2126 * f64::from(m[0]) + 0.7152 * f64::from(m[1]) + 0.0722 * f64::from(m[2]));
        // The estimator's ratio L/pdf is near constant (bilinear against the texel's value): 1 %.
        assert!((est - want).abs() < 0.01 * want, "{est} against {want}");
    }
}
