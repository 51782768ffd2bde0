//! Decoding RGB(A) tangent-space normal maps into unit vectors.
//!
//! Everything downstream (mips, two-channel encodings, error metrics) works on unit vectors rather
//! than bytes: averaging or compressing bytes would mix the 8-bit quantisation into every later step.

use glam::Vec3;
use image::DynamicImage;

use super::error::TextureError;

/// A decoded normal map: `texels` row by row, first row = top of the image, each a unit vector in
/// the OpenGL/glTF tangent-space convention (X right, Y up, Z out of the surface).
#[derive(Debug, Clone, PartialEq)]
pub struct NormalMap {
    pub width: u32,
    pub height: u32,
    pub texels: Vec<Vec3>,
}

/// How to read the source pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DecodeOptions {
    /// DirectX-convention maps store Y down; flipping green turns them into our Y-up convention.
    pub flip_green: bool,
    /// Largest accepted width or height, so a hostile or mistaken file cannot ask for gigabytes.
    pub max_dimension: u32,
}

impl Default for DecodeOptions {
    fn default() -> Self {
        Self {
            flip_green: false,
            max_dimension: 16384,
        }
    }
}

impl NormalMap {
    /// Builds a map from vectors that are already unit length (generators, tests).
    pub fn from_texels(width: u32, height: u32, texels: Vec<Vec3>) -> Result<Self, TextureError> {
        let expected = texel_count(width, height)?;
        if texels.len() != expected {
            return Err(TextureError::TexelCount {
                width,
                height,
                expected,
                got: texels.len(),
            });
        }
        Ok(Self {
            width,
            height,
            texels,
        })
    }

    /// Decodes an `image` crate image. Grey and grey+alpha images are rejected rather than guessed at.
    pub fn from_image(image: &DynamicImage, options: DecodeOptions) -> Result<Self, TextureError> {
        let (w, h) = (image.width(), image.height());
        match image {
            DynamicImage::ImageRgb8(buf) => Self::from_rgb8(w, h, buf.as_raw(), options),
            DynamicImage::ImageRgba8(buf) => Self::from_rgba8(w, h, buf.as_raw(), options),
            DynamicImage::ImageRgb16(buf) => Self::from_rgb16(w, h, buf.as_raw(), options),
            DynamicImage::ImageRgba16(buf) => Self::from_rgba16(w, h, buf.as_raw(), options),
            DynamicImage::ImageRgb32F(buf) => decode(w, h, 3, buf.as_raw(), |v| v, options),
            DynamicImage::ImageRgba32F(buf) => decode(w, h, 4, buf.as_raw(), |v| v, options),
            other => Err(TextureError::NotRgb(format!("{:?}", other.color()))),
        }
    }

    /// Decodes tightly packed RGB8 pixels.
    pub fn from_rgb8(
        w: u32,
        h: u32,
        data: &[u8],
        options: DecodeOptions,
    ) -> Result<Self, TextureError> {
        decode(w, h, 3, data, |b| f32::from(b) / 255.0, options)
    }

    /// Decodes tightly packed RGBA8 pixels; alpha is ignored.
    pub fn from_rgba8(
        w: u32,
        h: u32,
        data: &[u8],
        options: DecodeOptions,
    ) -> Result<Self, TextureError> {
        decode(w, h, 4, data, |b| f32::from(b) / 255.0, options)
    }

    /// Decodes tightly packed RGB16 pixels.
    pub fn from_rgb16(
        w: u32,
        h: u32,
        data: &[u16],
        options: DecodeOptions,
    ) -> Result<Self, TextureError> {
        decode(w, h, 3, data, |v| f32::from(v) / 65535.0, options)
    }

    /// Decodes tightly packed RGBA16 pixels; alpha is ignored.
    pub fn from_rgba16(
        w: u32,
        h: u32,
        data: &[u16],
        options: DecodeOptions,
    ) -> Result<Self, TextureError> {
        decode(w, h, 4, data, |v| f32::from(v) / 65535.0, options)
    }

    /// Decodes tightly packed pixels with any channel count; 1 and 2 channels are not normal maps.
    pub fn from_raw_u8(
        w: u32,
        h: u32,
        channels: usize,
        data: &[u8],
        options: DecodeOptions,
    ) -> Result<Self, TextureError> {
        decode(w, h, channels, data, |b| f32::from(b) / 255.0, options)
    }
}

/// Checked `width · height`, so that a 65536×65536 request fails instead of wrapping.
pub(crate) fn texel_count(width: u32, height: u32) -> Result<usize, TextureError> {
    if width == 0 || height == 0 {
        return Err(TextureError::ZeroSize { width, height });
    }
    (width as usize)
        .checked_mul(height as usize)
        .ok_or(TextureError::TooLarge {
            width,
            height,
            max: u32::MAX,
        })
}

fn decode<T: Copy>(
    width: u32,
    height: u32,
    channels: usize,
    data: &[T],
    to_unorm: impl Fn(T) -> f32,
    options: DecodeOptions,
) -> Result<NormalMap, TextureError> {
    if channels < 3 {
        let what = if channels == 2 {
            "2 channels (grey + alpha)"
        } else {
            "1 channel (grey)"
        };
        return Err(TextureError::NotRgb(what.to_string()));
    }
    if channels > 4 {
        return Err(TextureError::NotRgb(format!("{channels} channels")));
    }
    if width > options.max_dimension || height > options.max_dimension {
        return Err(TextureError::TooLarge {
            width,
            height,
            max: options.max_dimension,
        });
    }
    let count = texel_count(width, height)?;
    let expected = count.checked_mul(channels).ok_or(TextureError::TooLarge {
        width,
        height,
        max: options.max_dimension,
    })?;
    if data.len() != expected {
        return Err(TextureError::DataLength {
            width,
            height,
            channels,
            expected,
            got: data.len(),
        });
    }
    let texels = data
        .chunks_exact(channels)
        .map(|px| texel(px, &to_unorm, options))
        .collect();
    Ok(NormalMap {
        width,
        height,
        texels,
    })
}

/// One pixel's unit vector.
fn texel<T: Copy>(px: &[T], to_unorm: &impl Fn(T) -> f32, options: DecodeOptions) -> Vec3 {
    let green_sign = if options.flip_green { -1.0 } else { 1.0 };
    let v = Vec3::new(
        2.0 * to_unorm(px[0]) - 1.0,
        green_sign * (2.0 * to_unorm(px[1]) - 1.0),
        2.0 * to_unorm(px[2]) - 1.0,
    );
    // A (near) zero vector has no direction; "straight out" is the least surprising answer.
    v.try_normalize().unwrap_or(Vec3::Z)
}

/// Decodes `image` a row at a time, top row first, each row's unit vectors handed to `row` and
/// dropped: the same vectors as [`NormalMap::from_image`] without its 12 bytes a texel, for maps
/// whose float copy would not fit in memory (a 16384² map: 3 GiB).
pub fn for_each_row(
    image: &DynamicImage,
    options: DecodeOptions,
    mut row: impl FnMut(&[Vec3]),
) -> Result<(), TextureError> {
    fn rows<T: Copy>(
        (width, height): (u32, u32),
        channels: usize,
        data: &[T],
        to_unorm: impl Fn(T) -> f32,
        options: DecodeOptions,
        row: &mut impl FnMut(&[Vec3]),
    ) -> Result<(), TextureError> {
        // Validate as the whole-map decoder does, on an empty map of the same shape.
        if !(3..=4).contains(&channels) {
            return decode(width, height, channels, data, to_unorm, options).map(|_| ());
        }
        if width > options.max_dimension || height > options.max_dimension {
            return Err(TextureError::TooLarge {
                width,
                height,
                max: options.max_dimension,
            });
        }
        let expected = texel_count(width, height)? * channels;
        if data.len() != expected {
            return Err(TextureError::DataLength {
                width,
                height,
                channels,
                expected,
                got: data.len(),
            });
        }
        let mut texels = Vec::with_capacity(width as usize);
        for pixels in data.chunks_exact(width as usize * channels) {
            texels.clear();
            texels.extend(
                pixels
                    .chunks_exact(channels)
                    .map(|px| texel(px, &to_unorm, options)),
            );
            row(&texels);
        }
        Ok(())
    }
    let size = (image.width(), image.height());
    let u8_unorm = |b: u8| f32::from(b) / 255.0;
    let u16_unorm = |v: u16| f32::from(v) / 65535.0;
    match image {
        DynamicImage::ImageRgb8(buf) => rows(size, 3, buf.as_raw(), u8_unorm, options, &mut row),
        DynamicImage::ImageRgba8(buf) => rows(size, 4, buf.as_raw(), u8_unorm, options, &mut row),
        DynamicImage::ImageRgb16(buf) => rows(size, 3, buf.as_raw(), u16_unorm, options, &mut row),
        DynamicImage::ImageRgba16(buf) => rows(size, 4, buf.as_raw(), u16_unorm, options, &mut row),
        DynamicImage::ImageRgb32F(buf) => rows(size, 3, buf.as_raw(), |v| v, options, &mut row),
        DynamicImage::ImageRgba32F(buf) => rows(size, 4, buf.as_raw(), |v| v, options, &mut row),
        other => Err(TextureError::NotRgb(format!("{:?}", other.color()))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_decode_to_the_whole_map() {
        let image = DynamicImage::ImageRgba8(image::RgbaImage::from_fn(5, 3, |x, y| {
            image::Rgba([(x * 50) as u8, (y * 90) as u8, 200, 7])
        }));
        let options = DecodeOptions {
            flip_green: true,
            ..Default::default()
        };
        let whole = NormalMap::from_image(&image, options).unwrap();
        let mut rows = Vec::new();
        for_each_row(&image, options, |row| rows.extend_from_slice(row)).unwrap();
        assert_eq!(rows, whole.texels);
        let grey = DynamicImage::ImageLuma8(image::GrayImage::new(2, 2));
        assert!(for_each_row(&grey, options, |_| {}).is_err());
    }

    #[test]
    fn decodes_flat_blue_to_z() {
        let m = NormalMap::from_rgb8(1, 1, &[128, 128, 255], DecodeOptions::default()).unwrap();
        let n = m.texels[0];
        assert!((n.length() - 1.0).abs() < 1e-6);
        assert!(n.z > 0.9999, "{n}");
    }

    #[test]
    fn flip_green_negates_y() {
        let px = [128u8, 230, 200, 255];
        let a = NormalMap::from_rgba8(1, 1, &px, DecodeOptions::default()).unwrap();
        let opts = DecodeOptions {
            flip_green: true,
            ..Default::default()
        };
        let b = NormalMap::from_rgba8(1, 1, &px, opts).unwrap();
        assert!(a.texels[0].y > 0.5);
        assert!((a.texels[0].y + b.texels[0].y).abs() < 1e-6);
        assert!((a.texels[0].x - b.texels[0].x).abs() < 1e-6);
    }

    #[test]
    fn sixteen_bit_matches_eight_bit() {
        let a = NormalMap::from_rgb8(1, 1, &[0, 255, 128], DecodeOptions::default()).unwrap();
        let b =
            NormalMap::from_rgb16(1, 1, &[0, 65535, 128 * 257], DecodeOptions::default()).unwrap();
        assert!((a.texels[0] - b.texels[0]).length() < 1e-5);
    }

    #[test]
    fn rejects_bad_sizes_and_lengths() {
        let o = DecodeOptions {
            max_dimension: 8,
            ..Default::default()
        };
        assert!(matches!(
            NormalMap::from_rgb8(0, 4, &[], o),
            Err(TextureError::ZeroSize { .. })
        ));
        assert!(matches!(
            NormalMap::from_rgb8(9, 1, &[0; 27], o),
            Err(TextureError::TooLarge { max: 8, .. })
        ));
        assert!(matches!(
            NormalMap::from_rgb8(2, 2, &[0; 11], o),
            Err(TextureError::DataLength {
                expected: 12,
                got: 11,
                ..
            })
        ));
        assert!(matches!(
            NormalMap::from_raw_u8(2, 2, 2, &[0; 8], o),
            Err(TextureError::NotRgb(_))
        ));
    }
}
