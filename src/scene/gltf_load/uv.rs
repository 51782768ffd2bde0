//! Which texture coordinates a primitive's textures read, and `KHR_texture_transform`.
//!
//! tessera's meshes carry one set of texture coordinates and the shader applies no per-texture
//! transform (the push constants are full), so the set a material's textures name (`texCoord`, or
//! the extension's override) and their transform are applied to the mesh's coordinates at load.
//! That is exact when every texture of the primitive agrees, which is how models use it; a
//! primitive whose textures disagree is skipped with that reason.

use gltf::json::extensions::texture::TextureTransform;
use gltf::json::{Material, Value};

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

    fn of(t: &TextureTransform) -> Result<Self, String> {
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
            Err("KHR_texture_transform has a value that is not finite".into())
        }
    }
}

/// One texture's coordinate set and transform.
fn reading(
    tex_coord: u32,
    typed: Option<&TextureTransform>,
    raw: Option<&Value>,
) -> Result<(u32, UvTransform), String> {
    let parsed;
    let transform = match (typed, raw) {
        (Some(t), _) => Some(t),
        (None, Some(raw)) => {
            parsed = gltf::json::deserialize::from_value::<TextureTransform>(raw.clone())
                .map_err(|e| format!("bad KHR_texture_transform: {e}"))?;
            Some(&parsed)
        }
        (None, None) => None,
    };
    Ok(match transform {
        Some(t) => (t.tex_coord.unwrap_or(tex_coord), UvTransform::of(t)?),
        None => (tex_coord, UvTransform::IDENTITY),
    })
}

/// (what, set, transform) for each texture the material has.
pub fn texture_readings(mat: &Material) -> Result<Vec<(&'static str, u32, UvTransform)>, String> {
    const KEY: &str = "KHR_texture_transform";
    let mut out = Vec::new();
    // Plain texture infos: the gltf crate parses their KHR_texture_transform itself.
    let plain = [
        (
            "base colour",
            &mat.pbr_metallic_roughness.base_color_texture,
        ),
        ("emissive", &mat.emissive_texture),
    ];
    for (what, info) in plain {
        if let Some(t) = info {
            let transform = t
                .extensions
                .as_ref()
                .and_then(|e| e.texture_transform.as_ref());
            let (set, tr) = reading(t.tex_coord, transform, None)?;
            out.push((what, set, tr));
        }
    }
    if let Some(t) = &mat.normal_texture {
        let raw = t.extensions.as_ref().and_then(|e| e.others.get(KEY));
        let (set, tr) = reading(t.tex_coord, None, raw)?;
        out.push(("normal", set, tr));
    }
    if let Some(t) = &mat.occlusion_texture {
        let raw = t.extensions.as_ref().and_then(|e| e.others.get(KEY));
        let (set, tr) = reading(t.tex_coord, None, raw)?;
        out.push(("occlusion", set, tr));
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
    }
}
