//! Material terms besides textures' pixels: emission, occlusion, and the lighting model
//! (metallic-roughness, or `KHR_materials_pbrSpecularGlossiness` where a material has it).

use super::baked;
use super::{GltfError, Loader};
use glam::{Vec3, Vec4};
use gltf::json::extensions::material::PbrSpecularGlossiness;

use crate::render::material::{
    BaseColorDesc, Emissive, FragmentLighting, MetallicRoughness, SpecularGlossiness,
    SpecularTextures,
};

/// The material's `KHR_materials_pbrSpecularGlossiness`. Where a material has it, it is the
/// material's model and its `pbrMetallicRoughness` is ignored: the extension's own rule, the
/// metallic-roughness being the fallback for viewers that do not read it.
pub(super) fn specular_glossiness(mat: &gltf::json::Material) -> Option<&PbrSpecularGlossiness> {
    mat.extensions.as_ref()?.pbr_specular_glossiness.as_ref()
}

/// The reflectance at normal incidence of the material's non-metallic part: glTF's 4 % (ior
/// 1.5), or `KHR_materials_ior`'s `((ior − 1) / (ior + 1))²`; ior 0, which the extension allows
/// for files written before it, is an infinite index: F0 = 1. `KHR_materials_specular` then
/// makes it `specularFactor · min(F0 · specularColorFactor, 1)` per channel (its textures
/// multiply the factors per fragment, [`specular_texture_infos`]). Returned as its largest
/// channel and its colour scaled to a largest channel of 1 (white where it is grey), as
/// `render::Material` holds it.
pub(super) fn dielectric_f0(mat: &gltf::json::Material) -> Result<(f32, Vec3), GltfError> {
    let f = ior_f0(mat)?;
    let Some(specular) = specular_extension(mat) else {
        return Ok((f, Vec3::ONE));
    };
    let (factor, colour) = specular_factors(specular)?;
    let channels = factor * (f * colour).min(Vec3::ONE);
    let largest = channels.max_element();
    let tint = if largest > 0.0 {
        channels / largest
    } else {
        Vec3::ONE
    };
    Ok((largest, tint))
}

/// The reflectance at normal incidence the index of refraction gives: glTF's 4 % (ior 1.5), or
/// `KHR_materials_ior`'s `((ior − 1) / (ior + 1))²` (ior 0: 1).
pub(super) fn ior_f0(mat: &gltf::json::Material) -> Result<f32, GltfError> {
    let ior = mat
        .extensions
        .as_ref()
        .and_then(|e| e.others.get("KHR_materials_ior"))
        .and_then(|e| e.get("ior"));
    Ok(match ior {
        None => crate::render::DIELECTRIC_F0,
        Some(value) => match value.as_f64() {
            Some(0.0) => 1.0,
            Some(ior) if ior.is_finite() && ior >= 1.0 => {
                let f = (ior - 1.0) / (ior + 1.0);
                (f * f) as f32
            }
            _ => return Err(GltfError::Ior(value.clone())),
        },
    })
}

fn specular_extension(mat: &gltf::json::Material) -> Option<&gltf::json::Value> {
    mat.extensions
        .as_ref()?
        .others
        .get("KHR_materials_specular")
}

/// `KHR_materials_specular`'s `specularTexture` and `specularColorTexture`, where the material
/// names them: texture infos like any other (`index`, `texCoord`, `KHR_texture_transform`). A
/// value that is not one is an error naming it.
#[allow(clippy::type_complexity)]
pub(super) fn specular_texture_infos(
    mat: &gltf::json::Material,
) -> Result<
    (
        Option<gltf::json::texture::Info>,
        Option<gltf::json::texture::Info>,
    ),
    GltfError,
> {
    let Some(specular) = specular_extension(mat) else {
        return Ok((None, None));
    };
    let info = |key: &'static str| match specular.get(key) {
        None => Ok(None),
        Some(v) => gltf::json::deserialize::from_value::<gltf::json::texture::Info>(v.clone())
            .map(Some)
            .map_err(|_| GltfError::Specular(key)),
    };
    Ok((info("specularTexture")?, info("specularColorTexture")?))
}

/// `KHR_materials_specular`'s `specularFactor` (default 1) and `specularColorFactor` (default
/// white), each checked to be finite and ≥ 0.
fn specular_factors(specular: &gltf::json::Value) -> Result<(f32, Vec3), GltfError> {
    let bad = |what: &'static str| GltfError::Specular(what);
    let factor = match specular.get("specularFactor") {
        None => 1.0,
        Some(v) => v
            .as_f64()
            .filter(|f| f.is_finite() && *f >= 0.0)
            .ok_or(bad("specularFactor"))? as f32,
    };
    let colour = match specular.get("specularColorFactor") {
        None => Vec3::ONE,
        Some(v) => {
            let c: Vec<f64> = v
                .as_array()
                .map(|a| a.iter().filter_map(|c| c.as_f64()).collect())
                .unwrap_or_default();
            match c[..] {
                [r, g, b] if [r, g, b].iter().all(|c| c.is_finite() && *c >= 0.0) => {
                    Vec3::new(r as f32, g as f32, b as f32)
                }
                _ => return Err(bad("specularColorFactor")),
            }
        }
    };
    Ok((factor, colour))
}

/// The base colour factor: `baseColorFactor`, or specular-glossiness's `diffuseFactor`, which
/// takes its place (the diffuse colour and alpha); white without a material. Checked finite,
/// the error naming the model's own field.
pub(super) fn base_color_factor(mat: Option<&gltf::json::Material>) -> Result<Vec4, GltfError> {
    let (factor, not_finite) = match mat {
        None => return Ok(Vec4::ONE),
        Some(mat) => match specular_glossiness(mat) {
            Some(sg) => (sg.diffuse_factor.0, GltfError::SpecularGlossinessFactor),
            None => (
                mat.pbr_metallic_roughness.base_color_factor.0,
                GltfError::BaseColorFactor,
            ),
        },
    };
    let factor = Vec4::from_array(factor);
    if factor.is_finite() {
        Ok(factor)
    } else {
        Err(not_finite)
    }
}

/// The base colour texture and its `texCoord`: `baseColorTexture`, or specular-glossiness's
/// `diffuseTexture` (sRGB RGBA, not premultiplied: a base colour's encoding).
pub(super) fn base_color_texture(mat: &gltf::json::Material) -> Option<&gltf::json::texture::Info> {
    match specular_glossiness(mat) {
        Some(sg) => sg.diffuse_texture.as_ref(),
        None => mat.pbr_metallic_roughness.base_color_texture.as_ref(),
    }
}

/// The lighting texture: `metallicRoughnessTexture`, or `specularGlossinessTexture`.
pub(super) fn lighting_texture(mat: &gltf::json::Material) -> Option<&gltf::json::texture::Info> {
    match specular_glossiness(mat) {
        Some(sg) => sg.specular_glossiness_texture.as_ref(),
        None => mat
            .pbr_metallic_roughness
            .metallic_roughness_texture
            .as_ref(),
    }
}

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
            Some(info) => self.base_color(info.index.value())?,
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

    /// `KHR_materials_specular`'s textures with the factors they multiply, where the material
    /// has either: the strength texture's channels as they are (linear), the colour texture as a
    /// colour (sRGB), each shared with any other such use of its image. An image that cannot be
    /// decoded reads as white, as a missing texture does.
    pub(super) fn specular_textures(
        &mut self,
        mat: &gltf::json::Material,
    ) -> Result<Option<SpecularTextures>, GltfError> {
        let (strength, color) = specular_texture_infos(mat)?;
        if strength.is_none() && color.is_none() {
            return Ok(None);
        }
        let (factor, color_factor) = match specular_extension(mat) {
            Some(specular) => specular_factors(specular)?,
            None => (1.0, Vec3::ONE),
        };
        let strength = match strength {
            Some(info) => self.metallic_roughness_map(info.index.value())?,
            None => None,
        };
        let color = match color {
            Some(info) => self.base_color(info.index.value())?,
            None => None,
        };
        Ok(Some(SpecularTextures {
            factor,
            ior_f0: ior_f0(mat)?,
            color_factor,
            strength,
            color,
        }))
    }

    /// The material's lighting, where the fragment shader works it out: specular-glossiness
    /// always (its highlight colour is per channel), metallic-roughness with a texture. `None`
    /// for metallic-roughness factors alone, mapped once ([`super::blinn_phong_of`]).
    pub(super) fn fragment_lighting(
        &mut self,
        mat: &gltf::json::Material,
    ) -> Result<Option<FragmentLighting>, GltfError> {
        Ok(match specular_glossiness(mat) {
            Some(sg) => Some(FragmentLighting::SpecularGlossiness(
                self.specular_glossiness(sg)?,
            )),
            None => self
                .metallic_roughness(mat)?
                .map(FragmentLighting::MetallicRoughness),
        })
    }

    /// Specular-glossiness's factors and `specularGlossinessTexture` (held like a base colour:
    /// sRGB RGB, linear alpha, one upload with any colour use of the image). An image that
    /// cannot be decoded leaves the factors alone, as glTF reads a missing texture as 1.
    fn specular_glossiness(
        &mut self,
        sg: &PbrSpecularGlossiness,
    ) -> Result<SpecularGlossiness, GltfError> {
        let (specular, glossiness) = (
            Vec3::from_array(sg.specular_factor.0),
            sg.glossiness_factor.0,
        );
        // (The diffuse factor is checked with the base colour's, whose place it takes.)
        if !specular.is_finite() || !glossiness.is_finite() {
            return Err(GltfError::SpecularGlossinessFactor);
        }
        let texture = match &sg.specular_glossiness_texture {
            Some(info) => self.base_color(info.index.value())?,
            None => None,
        };
        Ok(SpecularGlossiness {
            specular,
            glossiness,
            texture,
        })
    }

    /// The material's `metallicRoughnessTexture` with its factors, sampled per fragment
    /// (`render::material::MetallicRoughness`); `None` without a texture (the factors alone
    /// are mapped once, [`super::blinn_phong_of`]) or where its image cannot be decoded (then
    /// the factors alone, as glTF reads a missing texture as 1).
    fn metallic_roughness(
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
        Ok(self
            .metallic_roughness_map(info.index.value())?
            .map(|texture| MetallicRoughness {
                metallic,
                roughness,
                texture,
            }))
    }
}
