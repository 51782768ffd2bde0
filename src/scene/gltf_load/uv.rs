//! Which texture coordinates each of a material's textures reads, and `KHR_texture_transform`.
//!
//! Each texture names its set (`texCoord`, or the extension's override) and its own transform;
//! both travel to the GPU as they are (`render::texture_coords`: a set index and a 2×3 matrix per
//! texture slot, in the material's uniform block) and are applied per fragment, so textures of
//! one primitive may disagree. tessera's meshes carry two sets, TEXCOORD_0 and TEXCOORD_1.

use glam::{Affine2, Mat2, Vec2};
use gltf::json::extensions::texture::TextureTransform;
use gltf::json::{Material, Value};

use super::GltfError;
use crate::render::texture_coords::TextureSlot;

/// `KHR_texture_transform`'s offset, rotation (radians, counter-clockwise in UV space) and scale.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvTransform {
    pub offset: [f32; 2],
    pub rotation: f32,
    pub scale: [f32; 2],
}

impl UvTransform {
    pub const IDENTITY: Self = Self {
        offset: [0.0, 0.0],
        rotation: 0.0,
        scale: [1.0, 1.0],
    };

    /// `T · R · S · uv` with the extension's matrices: R = [[cos, sin], [−sin, cos]].
    pub fn apply(&self, [u, v]: [f32; 2]) -> [f32; 2] {
        let (s, c) = self.rotation.sin_cos();
        let (su, sv) = (self.scale[0] * u, self.scale[1] * v);
        [
            c * su + s * sv + self.offset[0],
            -s * su + c * sv + self.offset[1],
        ]
    }

    /// The same map as a 2×3 affine transform: columns (c·Su, −s·Su), (s·Sv, c·Sv), offset.
    pub fn affine(&self) -> Affine2 {
        let (s, c) = self.rotation.sin_cos();
        let [su, sv] = self.scale;
        Affine2::from_mat2_translation(
            Mat2::from_cols(Vec2::new(c * su, -s * su), Vec2::new(s * sv, c * sv)),
            Vec2::from_array(self.offset),
        )
    }

    fn of(t: &TextureTransform) -> Result<Self, GltfError> {
        let out = Self {
            offset: t.offset.0,
            rotation: t.rotation.0,
            scale: t.scale.0,
        };
        let finite =
            out.offset.iter().chain(&out.scale).all(|x| x.is_finite()) && out.rotation.is_finite();
        if finite {
            Ok(out)
        } else {
            Err(GltfError::TextureTransformNotFinite)
        }
    }
}

/// One texture's coordinate set and transform.
fn reading(
    tex_coord: u32,
    typed: Option<&TextureTransform>,
    raw: Option<&Value>,
) -> Result<(u32, UvTransform), GltfError> {
    let parsed;
    let transform = match (typed, raw) {
        (Some(t), _) => Some(t),
        (None, Some(raw)) => {
            parsed = gltf::json::deserialize::from_value::<TextureTransform>(raw.clone())
                .map_err(GltfError::BadTextureTransform)?;
            Some(&parsed)
        }
        (None, None) => None,
    };
    Ok(match transform {
        Some(t) => (t.tex_coord.unwrap_or(tex_coord), UvTransform::of(t)?),
        None => (tex_coord, UvTransform::IDENTITY),
    })
}

/// One texture of a material and the coordinates it reads.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextureReading {
    pub slot: TextureSlot,
    /// "base colour", "normal", …: for messages.
    pub what: &'static str,
    pub set: u32,
    pub transform: UvTransform,
}

/// A reading for each texture the material has, in slot order.
pub fn texture_readings(mat: &Material) -> Result<Vec<TextureReading>, GltfError> {
    const KEY: &str = "KHR_texture_transform";
    let mut out = Vec::new();
    let mut push = |slot, what, (set, transform)| {
        out.push(TextureReading {
            slot,
            what,
            set,
            transform,
        })
    };
    // Plain texture infos: the gltf crate parses their KHR_texture_transform itself.
    let typed = |t: &gltf::json::texture::Info| {
        let transform = t
            .extensions
            .as_ref()
            .and_then(|e| e.texture_transform.as_ref());
        reading(t.tex_coord, transform, None)
    };
    let sg = super::material::specular_glossiness(mat).is_some();
    if let Some(t) = super::material::base_color_texture(mat) {
        let what = if sg { "diffuse" } else { "base colour" };
        push(TextureSlot::BaseColor, what, typed(t)?);
    }
    if let Some(t) = &mat.normal_texture {
        let raw = t.extensions.as_ref().and_then(|e| e.others.get(KEY));
        push(
            TextureSlot::Normal,
            "normal",
            reading(t.tex_coord, None, raw)?,
        );
    }
    if let Some(t) = &mat.emissive_texture {
        push(TextureSlot::Emissive, "emissive", typed(t)?);
    }
    if let Some(t) = &mat.occlusion_texture {
        let raw = t.extensions.as_ref().and_then(|e| e.others.get(KEY));
        push(
            TextureSlot::Occlusion,
            "occlusion",
            reading(t.tex_coord, None, raw)?,
        );
    }
    if let Some(t) = super::material::lighting_texture(mat) {
        let what = if sg {
            "specular-glossiness"
        } else {
            "metallic-roughness"
        };
        push(TextureSlot::Lighting, what, typed(t)?);
    }
    let (strength, colour) = super::material::specular_texture_infos(mat)?;
    if let Some(t) = &strength {
        push(TextureSlot::Specular, "specular", typed(t)?);
    }
    if let Some(t) = &colour {
        push(TextureSlot::SpecularColor, "specular colour", typed(t)?);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transform_is_translation_rotation_scale() {
        let t = UvTransform {
            offset: [0.5, 0.25],
            rotation: std::f32::consts::FRAC_PI_2,
            scale: [2.0, 3.0],
        };
        // S: (1, 1) → (2, 3); R(90°): (c·2 + s·3, −s·2 + c·3) = (3, −2); T: (3.5, −1.75).
        let [u, v] = t.apply([1.0, 1.0]);
        assert!((u - 3.5).abs() < 1e-6 && (v + 1.75).abs() < 1e-6, "{u} {v}");
        assert_eq!(UvTransform::IDENTITY.apply([0.3, 0.7]), [0.3, 0.7]);
        let by_matrix = t.affine().transform_point2(Vec2::ONE);
        assert!((by_matrix - Vec2::new(u, v)).abs().max_element() < 1e-6);
    }
}
