//! Material terms besides textures' pixels: emission, occlusion, metallic-roughness.

use super::baked;
use super::Loader;
use glam::Vec3;

use crate::render::material::{BaseColorDesc, Emissive};

impl Loader<'_> {
    /// The material's emission: `emissiveFactor` × `KHR_materials_emissive_strength` (linear,
    /// may exceed 1) and its texture, the image as a colour (shared with any other colour use of
    /// it). A texture whose coordinates the primitive lacks, or an image that cannot be decoded,
    /// leaves the factor alone.
    pub(super) fn emissive(
        &mut self,
        mat: &gltf::json::Material,
        has_uv: bool,
    ) -> Result<Option<Emissive>, String> {
        let factor = mat.emissive_factor.0;
        if !factor.iter().all(|c| c.is_finite()) {
            return Err("emissiveFactor is not finite".into());
        }
        let strength = match mat
            .extensions
            .as_ref()
            .and_then(|e| e.others.get("KHR_materials_emissive_strength"))
            .and_then(|e| e.get("emissiveStrength"))
        {
            None => 1.0,
            Some(value) => match value.as_f64() {
                Some(s) if s.is_finite() && s >= 0.0 => s as f32,
                _ => {
                    return Err(format!(
                        "KHR_materials_emissive_strength: emissiveStrength {value} is not a finite number ≥ 0"
                    ))
                }
            },
        };
        let factor = Vec3::from_array(factor) * strength;
        if factor == Vec3::ZERO {
            return Ok(None);
        }
        let texture = match &mat.emissive_texture {
            Some(info) if has_uv => {
                let t = info.index.value();
                let sampling = self.sampling(t)?;
                self.base_color(t)?
                    .map(|desc| BaseColorDesc { sampling, ..desc })
            }
            Some(info) => {
                self.out.warnings.push(format!(
                    "an emissiveTexture on TEXCOORD_{} is drawn as its factor alone",
                    info.tex_coord
                ));
                None
            }
            None => None,
        };
        Ok(Some(Emissive { factor, texture }))
    }

    /// The material's occlusion texture with its strength baked in (left out, with a warning,
    /// where the primitive lacks its coordinates).
    pub(super) fn occlusion(
        &mut self,
        mat: &gltf::json::Material,
        has_uv: bool,
    ) -> Result<Option<BaseColorDesc>, String> {
        let Some(info) = &mat.occlusion_texture else {
            return Ok(None);
        };
        if !has_uv {
            self.out.warnings.push(format!(
                "an occlusionTexture on TEXCOORD_{} is left out",
                info.tex_coord
            ));
            return Ok(None);
        }
        let strength = info.strength.0;
        if !strength.is_finite() {
            return Err(format!(
                "occlusionTexture strength {strength} is not finite"
            ));
        }
        let t = info.index.value();
        let sampling = self.sampling(t)?;
        let key = (self.image_of(t)?, strength.to_bits());
        if let Some(done) = self.occlusions.get(&key) {
            return Ok(Some(BaseColorDesc {
                sampling,
                ..done.clone()
            }));
        }
        let Some(image) = self.texture_image(t)? else {
            return Ok(None);
        };
        let desc = baked::occlusion(strength, &image.to_rgba8());
        self.occlusions.insert(key, desc.clone());
        Ok(Some(BaseColorDesc { sampling, ..desc }))
    }

    /// The mean metalness (blue) and roughness (green) of texture `t`'s image, `[1, 1]` (the
    /// factors alone) where it cannot be decoded.
    pub(super) fn mean_metal_rough(&mut self, t: usize) -> Result<[f32; 2], String> {
        let Some(image) = self.texture_image(t)? else {
            return Ok([1.0, 1.0]);
        };
        let rgb = image.to_rgb8();
        let (mut g, mut b) = (0u64, 0u64);
        for p in rgb.pixels() {
            g += u64::from(p[1]);
            b += u64::from(p[2]);
        }
        let n = (u64::from(rgb.width()) * u64::from(rgb.height())).max(1) as f32 * 255.0;
        Ok([b as f32 / n, g as f32 / n])
    }
}
