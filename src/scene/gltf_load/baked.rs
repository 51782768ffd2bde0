//! Textures whose material factors are baked into the texels, so the shader needs no extra
//! constants (the push constants are full): the emissive colour (`emissiveFactor` ×
//! `emissiveTexture`) and the ambient occlusion factor (`1 + strength · (occlusion − 1)`).
//! Both are stored sRGB-encoded like a base colour, so the GPU decodes them back to the linear
//! values and filters and mip-maps them in linear light.

use super::base_color_desc;
use crate::render::material::BaseColorDesc;

fn to_linear(b: u8) -> f32 {
    let c = f32::from(b) / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

fn to_srgb(c: f32) -> u8 {
    let c = c.clamp(0.0, 1.0);
    let s = if c <= 0.003_130_8 {
        c * 12.92
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0).round() as u8
}

/// `factor` (linear RGB) times the sRGB `texture`, or the factor alone as a 1 × 1 texture.
pub fn emissive(factor: [f32; 3], texture: Option<&image::RgbaImage>) -> BaseColorDesc {
    let image = match texture {
        Some(texture) => image::RgbaImage::from_fn(texture.width(), texture.height(), |x, y| {
            let p = texture.get_pixel(x, y);
            image::Rgba([
                to_srgb(factor[0] * to_linear(p[0])),
                to_srgb(factor[1] * to_linear(p[1])),
                to_srgb(factor[2] * to_linear(p[2])),
                255,
            ])
        }),
        None => image::RgbaImage::from_pixel(
            1,
            1,
            image::Rgba([
                to_srgb(factor[0]),
                to_srgb(factor[1]),
                to_srgb(factor[2]),
                255,
            ]),
        ),
    };
    base_color_desc(&image)
}

/// The ambient factor `1 + strength · (r − 1)` of a linear occlusion texture's red channel.
pub fn occlusion(strength: f32, texture: &image::RgbaImage) -> BaseColorDesc {
    let strength = strength.clamp(0.0, 1.0);
    let image = image::RgbaImage::from_fn(texture.width(), texture.height(), |x, y| {
        let r = f32::from(texture.get_pixel(x, y)[0]) / 255.0;
        let o = to_srgb(1.0 + strength * (r - 1.0));
        image::Rgba([o, o, o, 255])
    });
    base_color_desc(&image)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn factors_are_baked_in_linear_light() {
        // sRGB 188 is 0.5029 linear; times 0.5 is 0.2515, sRGB 137.
        let texture = image::RgbaImage::from_pixel(1, 1, image::Rgba([188, 0, 255, 255]));
        let e = emissive([0.5, 1.0, 0.25], Some(&texture));
        assert_eq!(e.levels[0][..3], [137, 0, 137]);
        // Occlusion 0.5 at strength 1 is ambient × 0.5: sRGB 188; at strength 0 it is 1.
        let grey = image::RgbaImage::from_pixel(1, 1, image::Rgba([128, 0, 0, 255]));
        assert_eq!(occlusion(1.0, &grey).levels[0][0], to_srgb(128.0 / 255.0));
        assert_eq!(occlusion(0.0, &grey).levels[0][0], 255);
    }
}
