//! Textures whose material factors are baked into the texels, so the shader needs no extra
//! constant: the ambient occlusion factor (`1 + strength · (occlusion − 1)`), which lies in
//! [0, 1]. It is stored sRGB-encoded like a base colour, so the GPU decodes it back to the linear
//! value and filters and mip-maps it in linear light. (Emission is not baked: its factor may
//! exceed 1, so it is a push constant times the unchanged image.)

use super::base_color_desc;
use super::texture::to_srgb;
use crate::render::material::BaseColorDesc;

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
    fn occlusion_strength_is_baked_in_linear_light() {
        // Occlusion 0.5 at strength 1 is ambient × 0.5: sRGB 188; at strength 0 it is 1.
        let grey = image::RgbaImage::from_pixel(1, 1, image::Rgba([128, 0, 0, 255]));
        assert_eq!(occlusion(1.0, &grey).levels[0][0], to_srgb(128.0 / 255.0));
        assert_eq!(occlusion(0.0, &grey).levels[0][0], 255);
    }
}
