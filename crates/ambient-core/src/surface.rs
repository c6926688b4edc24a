//! What a surface looks like besides its geometry: the glTF material's base colour (factor, texture,
//! sampler, `KHR_texture_transform`), its alpha mode and whether it is double-sided — the albedo
//! `k_d` and `k_a` are multiplied by, shared by the loader, the GPU renderer and the CPU ground truth.
//!
//! [`Image::sample`] is the CPU's texture lookup: bilinear on level 0 with the sampler's wrap modes,
//! texels decoded from sRGB before they are filtered (as a GPU does for an `*Srgb` texture). It is
//! written independently of the GPU's sampler, so that the ground truth checks the renderer's textures
//! instead of repeating them.

/// How the material's alpha is used (glTF `alphaMode`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum AlphaMode {
    /// Alpha is ignored.
    #[default]
    Opaque,
    /// Texels with alpha below the cutoff are cut away: not drawn and not occluding.
    Mask,
    /// Blended over what is behind; in the bake it occludes fully.
    Blend,
}

/// A texture coordinate's wrap mode (glTF sampler `wrapS` / `wrapT`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Wrap {
    /// `REPEAT` (10497), the glTF default.
    #[default]
    Repeat,
    /// `CLAMP_TO_EDGE` (33071).
    ClampToEdge,
    /// `MIRRORED_REPEAT` (33648).
    MirroredRepeat,
}

impl Wrap {
    /// The texel index `i` of a row of `n` texels under this mode.
    pub fn texel(self, i: i64, n: u32) -> u32 {
        let n = i64::from(n.max(1));
        let j = match self {
            Wrap::Repeat => i.rem_euclid(n),
            Wrap::ClampToEdge => i.clamp(0, n - 1),
            Wrap::MirroredRepeat => {
                let m = i.rem_euclid(2 * n);
                if m >= n { 2 * n - 1 - m } else { m }
            }
        };
        j as u32
    }
}

/// A filter (glTF sampler `magFilter`, and the two halves of `minFilter`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Filter {
    /// `NEAREST`.
    Nearest,
    /// `LINEAR`, what this program uses where the file says nothing.
    #[default]
    Linear,
}

/// A glTF sampler. Where the file leaves a filter undefined the glTF specification lets the
/// implementation choose: this program chooses trilinear filtering (linear, linear between mipmaps).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Sampler {
    /// Wrap of the first texture coordinate.
    pub wrap_s: Wrap,
    /// Wrap of the second texture coordinate.
    pub wrap_t: Wrap,
    /// Magnification filter.
    pub mag: Filter,
    /// Minification filter within a level.
    pub min: Filter,
    /// Filter between mipmap levels; `None`: level 0 only (`minFilter` `NEAREST` or `LINEAR`).
    pub mipmap: Option<Filter>,
}

impl Default for Sampler {
    fn default() -> Self {
        Sampler {
            wrap_s: Wrap::Repeat,
            wrap_t: Wrap::Repeat,
            mag: Filter::Linear,
            min: Filter::Linear,
            mipmap: Some(Filter::Linear),
        }
    }
}

/// A material's base-colour texture: which image, how it is sampled and with which coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextureRef {
    /// Index into the scene's images.
    pub image: u32,
    /// The sampler.
    pub sampler: Sampler,
    /// Which `TEXCOORD_n` (0 or 1) it reads, after `KHR_texture_transform`'s override.
    pub tex_coord: u32,
    /// `KHR_texture_transform` as the affine map `uv' = [a b c; d e f] · (u, v, 1)`, rows first.
    pub transform: [f32; 6],
}

/// The identity texture transform.
pub const IDENTITY_TRANSFORM: [f32; 6] = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0];

/// `KHR_texture_transform`'s matrix `T · R · S` (its specification's order and sign of rotation:
/// `R = [cos r, sin r; −sin r, cos r]`), as [`TextureRef::transform`].
pub fn texture_transform(offset: [f32; 2], rotation: f32, scale: [f32; 2]) -> [f32; 6] {
    let (s, c) = rotation.sin_cos();
    [c * scale[0], s * scale[1], offset[0], -s * scale[0], c * scale[1], offset[1]]
}

impl TextureRef {
    /// The texture coordinate this reference samples at, given a vertex's `(TEXCOORD_0, TEXCOORD_1)`.
    pub fn uv(&self, uvs: [f32; 4]) -> [f32; 2] {
        let (u, v) = if self.tex_coord == 1 { (uvs[2], uvs[3]) } else { (uvs[0], uvs[1]) };
        let m = self.transform;
        [m[0] * u + m[1] * v + m[2], m[3] * u + m[4] * v + m[5]]
    }
}

/// A material of the scene (glTF `material`), reduced to what ambient reflection needs.
#[derive(Clone, Debug, PartialEq)]
pub struct SurfaceMaterial {
    /// The file's name for it, or its index, for messages.
    pub name: String,
    /// Linear RGBA `baseColorFactor`.
    pub base_color: [f32; 4],
    /// `baseColorTexture`; `None` also when its image could not be decoded (the loader warned).
    pub texture: Option<TextureRef>,
    /// `alphaMode`.
    pub alpha_mode: AlphaMode,
    /// `alphaCutoff` (0.5 by default), used by [`AlphaMode::Mask`].
    pub alpha_cutoff: f32,
    /// `doubleSided`: false culls back faces.
    pub double_sided: bool,
}

impl Default for SurfaceMaterial {
    /// The glTF default material: white, opaque, single-sided.
    fn default() -> Self {
        SurfaceMaterial {
            name: "default".into(),
            base_color: [1.0; 4],
            texture: None,
            alpha_mode: AlphaMode::Opaque,
            alpha_cutoff: 0.5,
            double_sided: false,
        }
    }
}

/// A decoded 8-bit RGBA image whose colour channels are sRGB-encoded (glTF base-colour textures are).
#[derive(Clone, PartialEq)]
pub struct Image {
    /// Where it came from (a file, a data URI, a buffer view), for messages.
    pub name: String,
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// Row-major RGBA, 4 bytes a texel, the first row at `v = 0`.
    pub rgba: Vec<u8>,
}

impl std::fmt::Debug for Image {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Image({}, {}×{})", self.name, self.width, self.height)
    }
}

/// The inverse of the sRGB transfer function (IEC 61966-2-1) of an 8-bit value (from a table of
/// the 256 values, computed once: mipmap generation and the CPU sampler decode millions of texels).
pub fn srgb_to_linear(v: u8) -> f32 {
    static TABLE: std::sync::LazyLock<[f32; 256]> = std::sync::LazyLock::new(|| {
        std::array::from_fn(|i| {
            let c = i as f32 / 255.0;
            if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }
        })
    });
    TABLE[usize::from(v)]
}

/// The sRGB transfer function of a linear value in `[0, 1]` (clamped).
pub fn linear_to_srgb(c: f32) -> f32 {
    let c = c.clamp(0.0, 1.0);
    if c <= 0.003_130_8 { c * 12.92 } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 }
}

impl Image {
    /// The linear RGBA of texel `(x, y)` (alpha is stored linearly).
    pub fn texel(&self, x: u32, y: u32) -> [f32; 4] {
        let i = 4 * (y as usize * self.width as usize + x as usize);
        match self.rgba.get(i..i + 4) {
            Some(t) => [srgb_to_linear(t[0]), srgb_to_linear(t[1]), srgb_to_linear(t[2]), f32::from(t[3]) / 255.0],
            None => [1.0; 4],
        }
    }

    /// The linear RGBA at `uv`: bilinear on level 0 with `sampler`'s wrap modes, or the nearest texel
    /// where the sampler's magnification filter is `NEAREST`. Texel centres lie at `(i + ½) / width`.
    pub fn sample(&self, sampler: &Sampler, uv: [f32; 2]) -> [f32; 4] {
        if self.width == 0 || self.height == 0 || !uv.iter().all(|c| c.is_finite()) {
            return [1.0; 4];
        }
        let x = f64::from(uv[0]) * f64::from(self.width) - 0.5;
        let y = f64::from(uv[1]) * f64::from(self.height) - 0.5;
        if sampler.mag == Filter::Nearest {
            let tx = sampler.wrap_s.texel((x + 0.5).floor() as i64, self.width);
            let ty = sampler.wrap_t.texel((y + 0.5).floor() as i64, self.height);
            return self.texel(tx, ty);
        }
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
        let xs = [sampler.wrap_s.texel(x0 as i64, self.width), sampler.wrap_s.texel(x0 as i64 + 1, self.width)];
        let ys = [sampler.wrap_t.texel(y0 as i64, self.height), sampler.wrap_t.texel(y0 as i64 + 1, self.height)];
        let mut out = [0.0f32; 4];
        for (j, wy) in [(0, 1.0 - fy), (1, fy)] {
            for (i, wx) in [(0, 1.0 - fx), (1, fx)] {
                let t = self.texel(xs[i], ys[j]);
                for k in 0..4 {
                    out[k] += wx * wy * t[k];
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_modes_match_their_definitions() {
        // n = 3: repeat … 1 2 | 0 1 2 | 0 1; mirrored … 1 0 | 0 1 2 | 2 1 0 | 0; clamp 0 | 0 1 2 | 2.
        let got = |w: Wrap| (-4..7).map(|i| w.texel(i, 3)).collect::<Vec<_>>();
        assert_eq!(got(Wrap::Repeat), [2, 0, 1, 2, 0, 1, 2, 0, 1, 2, 0]);
        assert_eq!(got(Wrap::MirroredRepeat), [2, 2, 1, 0, 0, 1, 2, 2, 1, 0, 0]);
        assert_eq!(got(Wrap::ClampToEdge), [0, 0, 0, 0, 0, 1, 2, 2, 2, 2, 2]);
    }

    #[test]
    fn srgb_round_trips() {
        for v in 0..=255u8 {
            assert!((linear_to_srgb(srgb_to_linear(v)) * 255.0 - f32::from(v)).abs() < 1e-3);
        }
        // The curve's textbook values: mid-grey 128 is 0.2158 linear.
        assert!((srgb_to_linear(128) - 0.215_861).abs() < 1e-5);
    }

    /// A 2×1 image black | white: at texel centres the texels, halfway the mean (in linear), at the
    /// seam under repeat the mean again, under clamp the edge texel.
    #[test]
    fn bilinear_sampling_at_known_points() {
        let img = Image { name: "t".into(), width: 2, height: 1, rgba: vec![0, 0, 0, 255, 255, 255, 255, 255] };
        let s = Sampler::default();
        assert_eq!(img.sample(&s, [0.25, 0.5])[0], 0.0);
        assert_eq!(img.sample(&s, [0.75, 0.5])[0], 1.0);
        assert!((img.sample(&s, [0.5, 0.5])[0] - 0.5).abs() < 1e-6);
        assert!((img.sample(&s, [0.0, 0.5])[0] - 0.5).abs() < 1e-6);
        let clamp = Sampler { wrap_s: Wrap::ClampToEdge, ..s };
        assert_eq!(img.sample(&clamp, [0.0, 0.5])[0], 0.0);
        assert_eq!(img.sample(&clamp, [1.0, 0.5])[0], 1.0);
        let nearest = Sampler { mag: Filter::Nearest, ..s };
        assert_eq!(img.sample(&nearest, [0.49, 0.5])[0], 0.0);
        assert_eq!(img.sample(&nearest, [0.51, 0.5])[0], 1.0);
    }

    /// The extension's example: a quarter turn about the origin, then scale and offset, checked on
    /// the corners of the unit square against the map written out by hand.
    #[test]
    fn texture_transform_is_translation_rotation_scale() {
        let r = std::f32::consts::FRAC_PI_2;
        let t = TextureRef {
            image: 0,
            sampler: Sampler::default(),
            tex_coord: 0,
            transform: texture_transform([0.5, 0.25], r, [2.0, 3.0]),
        };
        // S: (u, v) → (2u, 3v); R(π/2): (x, y) → (y, −x); T: + (0.5, 0.25).
        for (u, v) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (0.3, 0.7)] {
            let [x, y] = t.uv([u, v, 9.0, 9.0]);
            let (ex, ey) = (3.0 * v + 0.5, -2.0 * u + 0.25);
            assert!((x - ex).abs() < 1e-6 && (y - ey).abs() < 1e-6, "({u}, {v}) → ({x}, {y})");
        }
        let t1 = TextureRef { tex_coord: 1, transform: IDENTITY_TRANSFORM, ..t };
        assert_eq!(t1.uv([0.1, 0.2, 0.3, 0.4]), [0.3, 0.4]);
    }
}
