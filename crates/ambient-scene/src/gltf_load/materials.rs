//! Materials, textures, samplers and images: what the albedo of a surface is made of.
//!
//! Only what ambient reflection needs is read: `baseColorFactor`, `baseColorTexture` (with its sampler,
//! `texCoord` and `KHR_texture_transform`), `alphaMode` / `alphaCutoff` and `doubleSided`. Images are
//! decoded by the `image` crate (PNG and JPEG) from files, data URIs and buffer views, by `mimeType`
//! and else by their magic bytes, under a bound on their size. An image that cannot be used (another
//! format such as KTX2 or WebP, a corrupt file, a missing one) is a warning naming the image and the
//! problem, and the materials that use it fall back to their factor: the geometry still loads.

use std::collections::HashMap;

use ambient_core::surface::{
    AlphaMode, Filter, IDENTITY_TRANSFORM, Image, Sampler, SurfaceMaterial, TextureRef, Wrap, texture_transform,
};
use gltf::json;
use json::validation::Checked;

use super::loader::{Loader, Malformed, Res};
use crate::asset_files;

/// Largest image side accepted (texels): 16384, the largest texture most GPUs take.
pub const MAX_IMAGE_SIDE: u32 = 16384;
/// Largest decoded size of one image: 1 GiB of RGBA8 (a 16384² image).
const MAX_IMAGE_BYTES: u64 = 1 << 30;

impl<'a> Loader<'a> {
    /// Reads every material, decoding the images their base-colour textures use (each once).
    pub(super) fn load_materials(&mut self) -> Res<()> {
        let mut decoded: HashMap<ImageSource<'a>, Option<u32>> = HashMap::new();
        for (i, mat) in self.root.materials.iter().enumerate() {
            let name = format!("material {i}{}", mat.name.as_ref().map_or(String::new(), |n| format!(" ({n:?})")));
            let pbr = &mat.pbr_metallic_roughness;
            let base_color: [f32; 4] = pbr.base_color_factor.0;
            if !base_color.iter().all(|c| c.is_finite()) {
                return Err(malformed!("{name}: baseColorFactor is not finite"));
            }
            let alpha_mode = match mat.alpha_mode {
                Checked::Valid(json::material::AlphaMode::Opaque) => AlphaMode::Opaque,
                Checked::Valid(json::material::AlphaMode::Mask) => AlphaMode::Mask,
                Checked::Valid(json::material::AlphaMode::Blend) => AlphaMode::Blend,
                Checked::Invalid => {
                    self.scene.warn(format!("{name}: unknown alphaMode; treated as OPAQUE"));
                    AlphaMode::Opaque
                }
            };
            let alpha_cutoff = mat.alpha_cutoff.map_or(0.5, |c| c.0);
            if !alpha_cutoff.is_finite() {
                return Err(malformed!("{name}: alphaCutoff is not finite"));
            }
            let mut base_color = base_color;
            let mut info = pbr.base_color_texture.clone();
            // KHR_materials_pbrSpecularGlossiness (older assets): its diffuse colour is the albedo.
            if let Some(sg) = self.spec_gloss(i) {
                match sg {
                    Ok((factor, texture)) => {
                        base_color = factor;
                        info = texture;
                    }
                    Err(e) => {
                        self.scene.warn(format!("{name}: {} is malformed ({e}); ignored", super::loader::SPEC_GLOSS))
                    }
                }
            }
            let texture = match &info {
                None => None,
                Some(info) => self.texture_ref(&name, info, &mut decoded)?,
            };
            self.scene.materials.push(SurfaceMaterial {
                name,
                base_color: base_color.map(|c| c.clamp(0.0, 1.0)),
                texture,
                alpha_mode,
                alpha_cutoff,
                double_sided: mat.double_sided,
            });
        }
        Ok(())
    }

    /// Material `i`'s specular-glossiness diffuse factor and texture, when it has the extension.
    #[allow(clippy::type_complexity)]
    fn spec_gloss(&self, i: usize) -> Option<Result<([f32; 4], Option<json::texture::Info>), serde_json::Error>> {
        let ext = self.raw_materials.as_ref()?.get(i)?.get("extensions")?.get(super::loader::SPEC_GLOSS)?;
        #[derive(serde::Deserialize)]
        #[serde(rename_all = "camelCase")]
        struct SpecGloss {
            #[serde(default = "white")]
            diffuse_factor: [f32; 4],
            diffuse_texture: Option<json::texture::Info>,
        }
        fn white() -> [f32; 4] {
            [1.0; 4]
        }
        Some(
            serde_json::from_value::<SpecGloss>(ext.clone())
                .and_then(|sg| {
                    if sg.diffuse_factor.iter().all(|c| c.is_finite()) {
                        Ok(sg)
                    } else {
                        Err(serde::de::Error::custom("diffuseFactor is not finite"))
                    }
                })
                .map(|sg| (sg.diffuse_factor, sg.diffuse_texture)),
        )
    }

    /// The texture reference of `info`, `None` (with a warning) when its image cannot be used.
    fn texture_ref(
        &mut self,
        material: &str,
        info: &json::texture::Info,
        decoded: &mut HashMap<ImageSource<'a>, Option<u32>>,
    ) -> Res<Option<TextureRef>> {
        let ti = info.index.value();
        let texture =
            self.root.textures.get(ti).ok_or(malformed!("{material}: base colour texture {ti} does not exist"))?;
        let source = texture.source.value();
        if self.root.images.get(source).is_none() {
            self.scene.warn(format!(
                "{material}: texture {ti} has no image this loader can decode (only PNG and JPEG are); \
                 the base colour factor is used alone"
            ));
            return Ok(None);
        }
        // Images that name one source (a URI, a buffer view) are decoded once.
        let root: &'a json::Root = self.root;
        let img = &root.images[source];
        let key: ImageSource<'a> = (img.uri.as_deref(), img.buffer_view.map(|v| v.value()));
        let image = match decoded.get(&key) {
            Some(&d) => d,
            None => {
                let d = match self.decode_image(source) {
                    Ok((img, warning)) => {
                        if let Some(w) = warning {
                            self.scene.warn(format!("image {source}: {w}"));
                        }
                        self.scene.images.push(img);
                        Some(self.scene.images.len() as u32 - 1)
                    }
                    Err(problem) => {
                        self.scene
                            .warn(format!("image {source}: {problem}; its materials use their base colour factor"));
                        None
                    }
                };
                decoded.insert(key, d);
                d
            }
        };
        let Some(image) = image else { return Ok(None) };
        let sampler = match texture.sampler {
            None => Sampler::default(),
            Some(s) => {
                let index = s.value();
                let s = self.root.samplers.get(index).ok_or(malformed!("texture {ti}: sampler does not exist"))?;
                let invalid: Vec<&str> = [
                    ("magFilter", matches!(s.mag_filter, Some(Checked::Invalid))),
                    ("minFilter", matches!(s.min_filter, Some(Checked::Invalid))),
                    ("wrapS", matches!(s.wrap_s, Checked::Invalid)),
                    ("wrapT", matches!(s.wrap_t, Checked::Invalid)),
                ]
                .into_iter()
                .filter_map(|(name, bad)| bad.then_some(name))
                .collect();
                if !invalid.is_empty() {
                    self.scene.warn(format!(
                        "sampler {index}: {} not a value glTF allows; the default (linear, repeat) is used",
                        invalid.join(", ") + if invalid.len() == 1 { " is" } else { " are" }
                    ));
                }
                sampler(s)
            }
        };
        let mut tex_coord = info.tex_coord;
        let mut transform = IDENTITY_TRANSFORM;
        if let Some(t) = info.extensions.as_ref().and_then(|e| e.texture_transform.as_ref()) {
            transform = texture_transform(t.offset.0, t.rotation.0, t.scale.0);
            if !transform.iter().all(|c| c.is_finite()) {
                return Err(malformed!("{material}: KHR_texture_transform is not finite"));
            }
            tex_coord = t.tex_coord.unwrap_or(tex_coord);
        }
        if tex_coord > 1 {
            self.scene.warn(format!(
                "{material}: TEXCOORD_{tex_coord} is not read (only TEXCOORD_0 and TEXCOORD_1); the texture is ignored"
            ));
            return Ok(None);
        }
        Ok(Some(TextureRef { image, sampler, tex_coord, transform }))
    }

    /// Decodes image `index` to RGBA8, with a warning when its data ends early; the error says what
    /// went wrong, for the warning.
    fn decode_image(&self, index: usize) -> Result<(Image, Option<String>), ImageProblem> {
        let img = &self.root.images[index];
        let (bytes, name): (std::borrow::Cow<[u8]>, String) = match (&img.uri, img.buffer_view) {
            (Some(uri), _) if uri.starts_with("data:") => {
                (super::loader::decode_data_uri(uri).map_err(ImageProblem::Source)?.into(), "a data URI".to_owned())
            }
            (Some(uri), _) => {
                let base = self
                    .base_dir
                    .ok_or(ImageProblem::Source(malformed!("external URI {uri:?} but no directory to resolve it")))?;
                let path = asset_files::resolve_uri(base, uri, self.options)?;
                let bytes = asset_files::read_whole(&path)?;
                (bytes.into(), path.display().to_string())
            }
            (None, Some(view)) => {
                let v = self
                    .root
                    .buffer_views
                    .get(view.value())
                    .ok_or(ImageProblem::Source("its buffer view does not exist".into()))?;
                let (b, _) = self.view_range(view.value(), 0, 1, v.byte_length.0).map_err(ImageProblem::Source)?;
                (b.into(), format!("buffer view {}", view.value()))
            }
            (None, None) => return Err(ImageProblem::Source("it has neither a URI nor a buffer view".into())),
        };
        let format = match img.mime_type.as_ref().map(|m| m.0.as_str()) {
            Some("image/png") => image::ImageFormat::Png,
            Some("image/jpeg") => image::ImageFormat::Jpeg,
            _ => match bytes.get(..4) {
                Some([0x89, b'P', b'N', b'G']) => image::ImageFormat::Png,
                Some([0xFF, 0xD8, 0xFF, _]) => image::ImageFormat::Jpeg,
                _ => return Err(ImageProblem::Format(name)),
            },
        };
        // Every decoded image is kept (RGBA8, plus a third for the GPU's mipmaps): all of them together
        // must fit the memory budget, so a file cannot make the loader allocate without bound.
        let mut reader = image::ImageReader::with_format(std::io::Cursor::new(&bytes[..]), format);
        let mut limits = image::Limits::default();
        limits.max_image_width = Some(MAX_IMAGE_SIDE);
        limits.max_image_height = Some(MAX_IMAGE_SIDE);
        limits.max_alloc = Some(MAX_IMAGE_BYTES * 2);
        reader.limits(limits);
        let decoder = reader.into_decoder().map_err(|e| ImageProblem::Decode(name.clone(), e))?;
        // At the peak the image is held at its own depth (16-bit RGBA: 8 bytes a texel) beside
        // its RGBA8 copy; the images kept before it carry a third more for the GPU's mipmaps.
        let (w, h) = image::ImageDecoder::dimensions(&decoder);
        // A header can claim far more texels than the file holds (the decoders then allocate the
        // claimed size and fill it with grey): refused before anything is allocated.
        if let Some(most) = asset_files::most_texels(format, bytes.len() as u64)
            && u64::from(w) * u64::from(h) > most
        {
            return Err(ImageProblem::Lies(name, w, h, bytes.len()));
        }
        let native = image::ImageDecoder::total_bytes(&decoder);
        let kept: u64 = self.scene.images.iter().map(|i| i.rgba.len() as u64).sum();
        let what = format!("decoding {name} ({w}×{h}) after {} images", self.scene.images.len());
        let rgba8 = u64::from(w) * u64::from(h) * 4;
        ambient_core::budget::check(&what, (kept + rgba8) * 4 / 3 + native).map_err(ImageProblem::Budget)?;
        let decoded = image::DynamicImage::from_decoder(decoder).map_err(|e| ImageProblem::Decode(name.clone(), e))?;
        let rgba = decoded.into_rgba8();
        let (width, height) = rgba.dimensions();
        if width == 0 || height == 0 {
            return Err(ImageProblem::Empty(name));
        }
        let warning = (format == image::ImageFormat::Jpeg && jpeg_truncated(&bytes)).then(|| {
            format!("{name}: the JPEG ends before its end-of-image marker (truncated); what is missing decodes grey")
        });
        Ok((Image { name, width, height, rgba: rgba.into_raw() }, warning))
    }
}

/// Whether a JPEG lacks the end-of-image marker after its last scan. Entropy-coded data never
/// holds `FF DA` or `FF D9` (a data byte `FF` is followed by `00` or a restart marker), so the last
/// `FF DA` starts the main image's last scan (a thumbnail's come before it) and its `FF D9` must
/// follow; data after the marker is allowed.
fn jpeg_truncated(bytes: &[u8]) -> bool {
    let last = |marker: u8| bytes.windows(2).rposition(|w| w == [0xFF, marker]);
    match (last(0xDA), last(0xD9)) {
        (Some(scan), Some(end)) => end < scan,
        _ => true,
    }
}

/// What an image is decoded from: its URI or its buffer view (borrowed from the document: a data
/// URI can be hundreds of megabytes).
type ImageSource<'a> = (Option<&'a str>, Option<usize>);

/// Why an image cannot be used (a warning; its materials fall back to their factor).
#[derive(Debug, thiserror::Error)]
enum ImageProblem {
    /// Its bytes cannot be had: a bad data URI or buffer view.
    #[error(transparent)]
    Source(Malformed),
    /// Its file cannot be read or is outside the asset's folder.
    #[error(transparent)]
    File(#[from] asset_files::AssetFileError),
    /// Neither PNG nor JPEG.
    #[error("{0}: not a PNG or JPEG image (KTX2, WebP and others are not decoded)")]
    Format(String),
    /// The decoder refused it.
    #[error("{0}: {1}")]
    Decode(String, #[source] image::ImageError),
    /// Its header claims more texels than its bytes can encode.
    #[error(
        "{0}: its header says {1}×{2} texels, more than its {3} bytes can encode (the file is truncated or its header lies)"
    )]
    Lies(String, u32, u32, usize),
    /// No texels.
    #[error("{0}: the image is empty")]
    Empty(String),
    /// It would pass the memory budget.
    #[error(transparent)]
    Budget(ambient_core::budget::BudgetError),
}

/// A glTF sampler as [`Sampler`]; filters the file leaves out are linear (trilinear minification).
fn sampler(s: &json::texture::Sampler) -> Sampler {
    use json::texture::{MagFilter, MinFilter, WrappingMode};
    let wrap = |w: &Checked<WrappingMode>| match w {
        Checked::Valid(WrappingMode::ClampToEdge) => Wrap::ClampToEdge,
        Checked::Valid(WrappingMode::MirroredRepeat) => Wrap::MirroredRepeat,
        _ => Wrap::Repeat,
    };
    let mag = match s.mag_filter {
        Some(Checked::Valid(MagFilter::Nearest)) => Filter::Nearest,
        _ => Filter::Linear,
    };
    let (min, mipmap) = match s.min_filter {
        Some(Checked::Valid(MinFilter::Nearest)) => (Filter::Nearest, None),
        Some(Checked::Valid(MinFilter::Linear)) => (Filter::Linear, None),
        Some(Checked::Valid(MinFilter::NearestMipmapNearest)) => (Filter::Nearest, Some(Filter::Nearest)),
        Some(Checked::Valid(MinFilter::LinearMipmapNearest)) => (Filter::Linear, Some(Filter::Nearest)),
        Some(Checked::Valid(MinFilter::NearestMipmapLinear)) => (Filter::Nearest, Some(Filter::Linear)),
        _ => (Filter::Linear, Some(Filter::Linear)),
    };
    Sampler { wrap_s: wrap(&s.wrap_s), wrap_t: wrap(&s.wrap_t), mag, min, mipmap }
}
