//! The lighting models a glTF material may ask the fragment shader to work out itself:
//! metallic-roughness with its texture, and specular-glossiness.

use super::BaseColorDesc;
use crate::render::uniforms::FragmentModel;
use ash::vk;

/// A glTF material whose lighting terms the fragment shader works out itself, from factors in
/// the material's uniform block and, where there is one, a texture in binding 6 (the *lighting
/// texture*). Either the metallic-roughness model with its texture, or the specular-glossiness
/// model with or without one (its highlight has a colour of its own, which the push constants'
/// scalar strength cannot carry).
#[derive(Clone, Debug)]
pub enum FragmentLighting {
    MetallicRoughness(MetallicRoughness),
    SpecularGlossiness(SpecularGlossiness),
}

impl FragmentLighting {
    /// The texture of binding 6, if any.
    pub fn texture(&self) -> Option<&BaseColorDesc> {
        match self {
            Self::MetallicRoughness(m) => Some(&m.texture),
            Self::SpecularGlossiness(s) => s.texture.as_ref(),
        }
    }

    pub fn texture_mut(&mut self) -> Option<&mut BaseColorDesc> {
        match self {
            Self::MetallicRoughness(m) => Some(&mut m.texture),
            Self::SpecularGlossiness(s) => s.texture.as_mut(),
        }
    }

    /// How binding 6's texels are stored: roughness and metalness are numbers (`UNORM`, read as
    /// they are); a specular colour is sRGB like any colour, with glossiness linear in alpha,
    /// which is exactly what an `_SRGB` format decodes.
    pub fn texture_format(&self) -> vk::Format {
        match self {
            Self::MetallicRoughness(_) => vk::Format::R8G8B8A8_UNORM,
            Self::SpecularGlossiness(_) => vk::Format::R8G8B8A8_SRGB,
        }
    }

    /// The material block's `lighting_factors` (mesh.frag).
    pub fn factors(&self) -> [f32; 4] {
        match self {
            Self::MetallicRoughness(m) => [m.metallic, m.roughness, 0.0, 0.0],
            Self::SpecularGlossiness(s) => s.specular.extend(s.glossiness).to_array(),
        }
    }

    /// What the push constants' flags say of it.
    pub fn model(&self) -> FragmentModel {
        match self {
            Self::MetallicRoughness(_) => FragmentModel::MetallicRoughnessTexture,
            Self::SpecularGlossiness(s) => FragmentModel::SpecularGlossiness {
                textured: s.texture.is_some(),
            },
        }
    }
}

/// glTF metallic-roughness with a texture, evaluated per fragment: metallic = `metallic` ×
/// blue, roughness = `roughness` × green, then the Blinn-Phong terms of docs/gltf.md's formula
/// (lighting.glsl's `metallic_roughness_terms`). Without a texture the same formula is applied
/// once at load and the object's `Material` carries the result.
#[derive(Clone, Debug)]
pub struct MetallicRoughness {
    pub metallic: f32,
    pub roughness: f32,
    /// The image's channels as they are (linear, not colours): RGBA8 levels in a
    /// `BaseColorDesc`, uploaded `R8G8B8A8_UNORM` rather than sRGB.
    pub texture: BaseColorDesc,
}

/// glTF `KHR_materials_pbrSpecularGlossiness`, evaluated per fragment (lighting.glsl's
/// `specular_glossiness_material`): the highlight's colour F0 = `specular` × the texture's RGB,
/// glossiness = `glossiness` × its alpha, roughness = 1 − glossiness; the diffuse colour is the
/// base colour (the extension's diffuse factor × texture, which the loader puts in the base
/// colour's place) times 1 − max(F0).
#[derive(Clone, Debug)]
pub struct SpecularGlossiness {
    /// `specularFactor`: linear F0 per channel.
    pub specular: glam::Vec3,
    /// `glossinessFactor`.
    pub glossiness: f32,
    /// `specularGlossinessTexture`: sRGB specular colour, linear glossiness in alpha, held like
    /// a base colour (one upload with any colour use of the image).
    pub texture: Option<BaseColorDesc>,
}
