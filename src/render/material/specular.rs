//! glTF `KHR_materials_specular`'s textures, read per fragment.

use super::BaseColorDesc;
use glam::Vec3;

/// A material's `specularTexture` and `specularColorTexture` with the factors they multiply.
/// mesh.frag makes the non-metallic part's reflectance at normal incidence, per channel,
/// `factor · strength.a · min(ior_f0 · color_factor · color.rgb, 1)` (what the loader computes
/// once from the factors for a material without the textures), and from it the highlight's
/// strength and tint as `render::Material`'s `dielectric_f0` and `dielectric_tint` say.
#[derive(Clone, Debug)]
pub struct SpecularTextures {
    /// `specularFactor`.
    pub factor: f32,
    /// The reflectance the index of refraction gives (`KHR_materials_ior`; 0.04 at glTF's
    /// default 1.5), before `KHR_materials_specular` scales and colours it.
    pub ior_f0: f32,
    /// `specularColorFactor`.
    pub color_factor: Vec3,
    /// `specularTexture`: its alpha scales `factor`, linear (UNORM); `None` reads 1.
    pub strength: Option<BaseColorDesc>,
    /// `specularColorTexture`: its RGB scale `color_factor`, sRGB; `None` reads white.
    pub color: Option<BaseColorDesc>,
}

impl SpecularTextures {
    /// Both textures, for what walks a material's images.
    pub fn textures(&self) -> impl Iterator<Item = &BaseColorDesc> {
        self.strength.iter().chain(&self.color)
    }

    /// The same, mutably.
    pub fn textures_mut(&mut self) -> impl Iterator<Item = &mut BaseColorDesc> {
        self.strength.iter_mut().chain(&mut self.color)
    }
}
