//! Textures: their samplers, and their images as mip-mapped base colours, metallic-roughness
//! maps and normal maps.

use super::{GltfError, Loader};
use gltf::json::validation::Checked;
use std::sync::Arc;

use crate::render::material::{BaseColorDesc, Filter, Sampling, Wrap};
use crate::scene::input_file::MAX_IMAGE_DIMENSION;
use crate::scene::normal_source::{NormalMapSpec, NormalSource};
use crate::texture::{DecodeOptions, MipChain, NormalMap};

impl Loader<'_> {
    /// Texture `t`'s image as a colour (sRGB, mip-mapped once per image, shared by every
    /// colour use of the image), with `t`'s own sampler.
    pub(super) fn base_color(&mut self, t: usize) -> Result<Option<BaseColorDesc>, GltfError> {
        let sampling = self.sampling(t)?;
        let i = self.image_of(t)?;
        if let Some(done) = self.base_colors.get(&i) {
            return Ok(Some(BaseColorDesc {
                sampling,
                ..done.clone()
            }));
        }
        let Some(image) = self.texture_image(t)? else {
            return Ok(None);
        };
        // The RGBA8 copy and its mips, held while they are built (the budget's working set).
        let size = (image.width(), image.height());
        let _working = crate::scene::cost::reserve_colour_texture("base colour", t, size)?;
        let desc = base_color_desc(&image.to_rgba8());
        self.base_colors.insert(i, desc.clone());
        Ok(Some(BaseColorDesc { sampling, ..desc }))
    }

    /// Texture `t`'s image as a metallic-roughness map: its channels as they are (linear),
    /// mip-mapped once per image, with `t`'s own sampler.
    pub(super) fn metallic_roughness_map(
        &mut self,
        t: usize,
    ) -> Result<Option<BaseColorDesc>, GltfError> {
        let sampling = self.sampling(t)?;
        let i = self.image_of(t)?;
        if let Some(done) = self.metallic_roughness_maps.get(&i) {
            return Ok(Some(BaseColorDesc {
                sampling,
                ..done.clone()
            }));
        }
        let Some(image) = self.texture_image(t)? else {
            return Ok(None);
        };
        let size = (image.width(), image.height());
        let _working = crate::scene::cost::reserve_colour_texture("metallic-roughness", t, size)?;
        let desc = rgba8_desc(&image.to_rgba8(), Channels::Linear);
        self.metallic_roughness_maps.insert(i, desc.clone());
        Ok(Some(BaseColorDesc { sampling, ..desc }))
    }

    /// Texture `t`'s image as a normal map, its mip chain built once per image.
    pub(super) fn normal_map(&mut self, t: usize) -> Result<Option<Arc<NormalMapSpec>>, GltfError> {
        let i = self.image_of(t)?;
        if let Some(done) = self.normal_maps.get(&i) {
            return Ok(Some(done.clone()));
        }
        let Some(image) = self.texture_image(t)? else {
            return Ok(None);
        };
        let spec = Arc::new(self.normal_map_spec(i, &image)?);
        self.normal_maps.insert(i, spec.clone());
        Ok(Some(spec))
    }

    /// Texture `t`'s filters and wrap modes: its sampler's, with glTF's undefined filters as
    /// trilinear and its default wrap REPEAT.
    pub(super) fn sampling(&self, t: usize) -> Result<Sampling, GltfError> {
        use gltf::json::texture::{MagFilter, MinFilter, WrappingMode};
        let texture = self
            .root
            .textures
            .get(t)
            .ok_or(GltfError::NoSuchTexture(t))?;
        let Some(s) = texture.sampler.map(|s| s.value()) else {
            return Ok(Sampling::default());
        };
        let sampler = self.root.samplers.get(s).ok_or(GltfError::NoSuchSampler {
            texture: t,
            sampler: s,
        })?;
        let mag = match sampler.mag_filter {
            Some(Checked::Valid(MagFilter::Nearest)) => Filter::Nearest,
            _ => Filter::Linear,
        };
        let (min, mip) = match sampler.min_filter {
            Some(Checked::Valid(MinFilter::Nearest)) => (Filter::Nearest, None),
            Some(Checked::Valid(MinFilter::Linear)) => (Filter::Linear, None),
            Some(Checked::Valid(MinFilter::NearestMipmapNearest)) => {
                (Filter::Nearest, Some(Filter::Nearest))
            }
            Some(Checked::Valid(MinFilter::LinearMipmapNearest)) => {
                (Filter::Linear, Some(Filter::Nearest))
            }
            Some(Checked::Valid(MinFilter::NearestMipmapLinear)) => {
                (Filter::Nearest, Some(Filter::Linear))
            }
            _ => (Filter::Linear, Some(Filter::Linear)),
        };
        let wrap = |mode: &Checked<WrappingMode>| match mode {
            Checked::Valid(WrappingMode::ClampToEdge) => Wrap::ClampToEdge,
            Checked::Valid(WrappingMode::MirroredRepeat) => Wrap::MirroredRepeat,
            _ => Wrap::Repeat,
        };
        Ok(Sampling {
            mag,
            min,
            mip,
            wrap_u: wrap(&sampler.wrap_s),
            wrap_v: wrap(&sampler.wrap_t),
        })
    }

    /// The image index texture `t` samples: `EXT_texture_webp`'s `source` where the texture
    /// has one (its `source`, if any, is the fallback for viewers that do not decode WebP, and
    /// tessera does), else its own. The index is checked when the image is read.
    pub(super) fn image_of(&self, t: usize) -> Result<usize, GltfError> {
        let texture = self
            .root
            .textures
            .get(t)
            .ok_or(GltfError::NoSuchTexture(t))?;
        let webp = texture
            .extensions
            .as_ref()
            .and_then(|e| e.others.get("EXT_texture_webp"))
            .and_then(|e| e.get("source"));
        match webp {
            None => Ok(texture.source.value()),
            Some(value) => match value.as_u64().and_then(|i| usize::try_from(i).ok()) {
                Some(i) => Ok(i),
                None => Err(GltfError::WebpSource {
                    texture: t,
                    value: value.clone(),
                }),
            },
        }
    }

    pub(super) fn normal_map_spec(
        &self,
        i: usize,
        image: &image::DynamicImage,
    ) -> Result<NormalMapSpec, GltfError> {
        // glTF normal maps are RGB (Y up, OpenGL convention): no green flip.
        let rgb;
        let image = match image {
            image::DynamicImage::ImageRgb8(_)
            | image::DynamicImage::ImageRgba8(_)
            | image::DynamicImage::ImageRgb16(_)
            | image::DynamicImage::ImageRgba16(_) => image,
            other => {
                rgb = image::DynamicImage::ImageRgb8(other.to_rgb8());
                &rgb
            }
        };
        let _working = crate::scene::normal_source::reserve_decode(
            &format!("image {i}"),
            (image.width(), image.height()),
            0,
        )?;
        let map = NormalMap::from_image(
            image,
            DecodeOptions {
                flip_green: false,
                max_dimension: MAX_IMAGE_DIMENSION,
            },
        )
        .map_err(|problem| GltfError::NormalImage { image: i, problem })?;
        Ok(NormalMapSpec {
            label: format!("image {i}"),
            source: NormalSource::Chain(MipChain::build(&map).into()),
            format: self.options.normal_format,
            strength: 1.0,
            uv_scale: glam::Vec2::ONE,
            toksvig: self.options.toksvig,
        })
    }
}

/// What an RGBA8 image's colour channels hold (alpha is always linear).
#[derive(Clone, Copy, PartialEq, Eq)]
enum Channels {
    /// sRGB-encoded colour.
    Srgb,
    /// Numbers as they are (metallic-roughness).
    Linear,
}

/// sRGB RGBA8 pixels with a full mip chain, each level a 2×2 box filter of the one above done in
/// linear light (averaging sRGB bytes would darken edges between bright and dark texels).
/// Filtered trilinearly: how anisotropically is the device's choice, made in `prepare`.
pub fn base_color_desc(image: &image::RgbaImage) -> BaseColorDesc {
    rgba8_desc(image, Channels::Srgb)
}

/// RGBA8 pixels with a full mip chain, each level a 2×2 box filter of the one above, averaged
/// in linear terms: decoded from sRGB first where `channels` says they are colours.
fn rgba8_desc(image: &image::RgbaImage, channels: Channels) -> BaseColorDesc {
    let (mut w, mut h) = image.dimensions();
    let to_linear = |b: u8| {
        let c = f32::from(b) / 255.0;
        if channels == Channels::Linear {
            c
        } else if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        }
    };
    let encode = |c: f32| match channels {
        Channels::Srgb => to_srgb(c),
        Channels::Linear => (c.clamp(0.0, 1.0) * 255.0).round() as u8,
    };
    let mut levels = vec![image.as_raw().clone()];
    let mut linear: Vec<[f32; 4]> = image
        .pixels()
        .map(|p| {
            [
                to_linear(p[0]),
                to_linear(p[1]),
                to_linear(p[2]),
                f32::from(p[3]) / 255.0,
            ]
        })
        .collect();
    while w > 1 || h > 1 {
        let (nw, nh) = ((w / 2).max(1), (h / 2).max(1));
        let mut next = Vec::with_capacity((nw * nh) as usize);
        for y in 0..nh {
            for x in 0..nw {
                let mut sum = [0.0f32; 4];
                let (x0, y0) = ((2 * x).min(w - 1), (2 * y).min(h - 1));
                let (x1, y1) = ((2 * x + 1).min(w - 1), (2 * y + 1).min(h - 1));
                for (sx, sy) in [(x0, y0), (x1, y0), (x0, y1), (x1, y1)] {
                    let p = linear[(sy * w + sx) as usize];
                    for c in 0..4 {
                        sum[c] += p[c] / 4.0;
                    }
                }
                next.push(sum);
            }
        }
        levels.push(
            next.iter()
                .flat_map(|p| {
                    [
                        encode(p[0]),
                        encode(p[1]),
                        encode(p[2]),
                        (p[3] * 255.0).round() as u8,
                    ]
                })
                .collect(),
        );
        linear = next;
        (w, h) = (nw, nh);
    }
    BaseColorDesc {
        width: image.width(),
        height: image.height(),
        levels: Arc::new(levels),
        max_anisotropy: 1.0,
        sampling: Sampling::default(),
    }
}

/// A linear value in [0, 1] (clamped) as an 8-bit sRGB code (the sRGB transfer function).
pub(super) fn to_srgb(c: f32) -> u8 {
    let c = c.clamp(0.0, 1.0);
    let s = if c <= 0.003_130_8 {
        c * 12.92
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0).round() as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base_colour_mips_average_in_linear_light() {
        // Black and white side by side: the 1×1 level is half the light, sRGB 188, not byte 128.
        let image = image::RgbaImage::from_fn(2, 1, |x, _| {
            let v = if x == 0 { 0 } else { 255 };
            image::Rgba([v, v, v, 255])
        });
        let desc = base_color_desc(&image);
        assert_eq!(desc.levels.len(), 2);
        assert_eq!(desc.levels[1], vec![188, 188, 188, 255]);
        // The same as numbers (metallic-roughness): the plain mean, 128.
        let linear = rgba8_desc(&image, Channels::Linear);
        assert_eq!(linear.levels[1], vec![128, 128, 128, 255]);
    }
}
