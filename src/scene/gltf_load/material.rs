//! Material terms besides textures' pixels: emission, occlusion, metallic-roughness.

use super::baked;
use super::{GltfError, Loader};
use glam::Vec3;

use crate::render::material::{BaseColorDesc, Emissive, MetallicRoughness};

impl Loader<'_> {
    /// The material's emission: `emissiveFactor` × `KHR_materials_emissive_strength` (linear,
    /// may exceed 1) and its texture, the image as a colour (shared with any other colour use of
    /// it). An image that cannot be decoded leaves the factor alone. (A texture whose coordinates
    /// the primitive lacks has skipped the primitive already.)
    pub(super) fn emissive(
        &mut self,
        mat: &gltf::json::Material,
    ) -> Result<Option<Emissive>, GltfError> {
        let factor = mat.emissive_factor.0;
        if !factor.iter().all(|c| c.is_finite()) {
            return Err(GltfError::EmissiveFactor);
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
                _ => return Err(GltfError::EmissiveStrength(value.clone())),
            },
        };
        let factor = Vec3::from_array(factor) * strength;
        if factor == Vec3::ZERO {
            return Ok(None);
        }
        let texture = match &mat.emissive_texture {
            Some(info) => {
                let t = info.index.value();
                let sampling = self.sampling(t)?;
                self.base_color(t)?
                    .map(|desc| BaseColorDesc { sampling, ..desc })
            }
            None => None,
        };
        Ok(Some(Emissive { factor, texture }))
    }

    /// The material's occlusion texture with its strength baked in.
    pub(super) fn occlusion(
        &mut self,
        mat: &gltf::json::Material,
    ) -> Result<Option<BaseColorDesc>, GltfError> {
        let Some(info) = &mat.occlusion_texture else {
            return Ok(None);
        };
        let strength = info.strength.0;
        if !strength.is_finite() {
            return Err(GltfError::OcclusionStrength(strength));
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

    /// The material's `metallicRoughnessTexture` with its factors, sampled per fragment
    /// (`render::material::MetallicRoughness`); `None` without a texture (the factors alone
    /// are mapped once, [`super::blinn_phong_of`]) or where its image cannot be decoded (then
    /// the factors alone, as glTF reads a missing texture as 1).
    pub(super) fn metallic_roughness(
        &mut self,
        mat: &gltf::json::Material,
    ) -> Result<Option<MetallicRoughness>, GltfError> {
        let pbr = &mat.pbr_metallic_roughness;
        let Some(info) = &pbr.metallic_roughness_texture else {
            return Ok(None);
        };
        let (metallic, roughness) = (pbr.metallic_factor.0, pbr.roughness_factor.0);
        if !metallic.is_finite() || !roughness.is_finite() {
            return Err(GltfError::MetallicRoughnessFactor);
        }
        let t = info.index.value();
        let sampling = self.sampling(t)?;
        Ok(self
            .metallic_roughness_map(t)?
            .map(|desc| MetallicRoughness {
                metallic,
                roughness,
                texture: BaseColorDesc { sampling, ..desc },
            }))
    }
}
