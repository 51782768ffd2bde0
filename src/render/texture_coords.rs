//! Which texture coordinates each of a material's textures reads: its coordinate set (glTF
//! `texCoord`, 0 or 1) and a 2×3 affine transform of them (glTF `KHR_texture_transform`), and
//! the per-material uniform block (set 1, binding 5 of mesh.frag) that carries them.
//!
//! Why a uniform block and not push constants: five slots of a set index and a 2×3 matrix are
//! 5 × 32 = 160 bytes in std140, and the push-constant range is already 64 bytes of material
//! plus patch.tesc's 16 after them, against the 128 bytes every Vulkan device guarantees.
//! Why in the material's descriptor set and not the frame's: the data is per material and never
//! changes after load, exactly like the material's textures, which set 1 already holds, so one
//! bind per draw still selects everything the material needs (the frame's set changes per frame
//! and would need an index into an array, one more indirection per fragment).

use bytemuck::{Pod, Zeroable};
use glam::{Affine2, Vec2};

/// A material's textures, in the order of `MaterialBlock::readings` (and mesh.frag's `SLOT_*`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TextureSlot {
    BaseColor = 0,
    Normal = 1,
    Emissive = 2,
    Occlusion = 3,
    /// The lighting texture: metallic-roughness or specular-glossiness.
    Lighting = 4,
    /// `KHR_materials_specular`'s `specularTexture`.
    Specular = 5,
    /// `KHR_materials_specular`'s `specularColorTexture`.
    SpecularColor = 6,
}

/// How many texture slots a material has.
pub const SLOT_COUNT: usize = 7;

/// One texture's coordinates: `transform · TEXCOORD_set`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvReading {
    /// 0 (`TEXCOORD_0`, the mesh's `Vertex::texcoord`) or 1 (`TEXCOORD_1`, its own binding).
    pub set: u32,
    pub transform: Affine2,
}

impl UvReading {
    pub const IDENTITY: Self = Self {
        set: 0,
        transform: Affine2::IDENTITY,
    };

    /// The coordinates this reading gives a vertex whose two sets are `uv0` and `uv1` (what
    /// mesh.frag computes per fragment).
    pub fn apply(&self, uv0: Vec2, uv1: Vec2) -> Vec2 {
        let uv = if self.set == 0 { uv0 } else { uv1 };
        self.transform.transform_point2(uv)
    }
}

/// Every slot's reading; identity on set 0 unless a material says otherwise.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvReadings(pub [UvReading; SLOT_COUNT]);

impl Default for UvReadings {
    fn default() -> Self {
        Self([UvReading::IDENTITY; SLOT_COUNT])
    }
}

impl UvReadings {
    pub fn get(&self, slot: TextureSlot) -> UvReading {
        self.0[slot as usize]
    }

    pub fn set(&mut self, slot: TextureSlot, reading: UvReading) {
        self.0[slot as usize] = reading;
    }

    /// Whether any slot reads `TEXCOORD_1`.
    pub fn uses_set_1(&self) -> bool {
        self.0.iter().any(|r| r.set == 1)
    }
}

/// One slot in std140: the transform's rows, `u' = dot(u_row.xyz, (u, v, 1))`, likewise v';
/// `u_row.w` is the set (0.0 or 1.0).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct GpuReading {
    u_row: [f32; 4],
    v_row: [f32; 4],
}

/// `MaterialBlock` in mesh.frag (set 1, binding 5, std140): 288 bytes.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct MaterialBlock {
    readings: [GpuReading; SLOT_COUNT],
    /// The factors of a material lit per fragment (`render::material::FragmentLighting`,
    /// multiplied by the lighting texture where flag bit 9 says there is one): metallic-roughness
    /// x = `metallicFactor`, y = `roughnessFactor`; specular-glossiness (flag bit 13) rgb =
    /// `specularFactor`, a = `glossinessFactor`.
    lighting_factors: [f32; 4],
    /// rgb: the colour of the non-metallic part's reflectance (`Material::dielectric_tint`),
    /// which the metallic tint starts from; a: unused.
    dielectric_tint: [f32; 4],
    /// `KHR_materials_specular` with textures (flag bit 14): x `specularFactor`, y the
    /// reflectance of the index of refraction; zw unused.
    specular: [f32; 4],
    /// rgb: `specularColorFactor`; a: unused.
    specular_color: [f32; 4],
}

impl MaterialBlock {
    /// `specular`: `KHR_materials_specular`'s `specularFactor`, the index of refraction's
    /// reflectance and `specularColorFactor`, for a material with its textures.
    pub fn new(
        readings: &UvReadings,
        lighting_factors: [f32; 4],
        dielectric_tint: glam::Vec3,
        specular: Option<(f32, f32, glam::Vec3)>,
    ) -> Self {
        Self {
            readings: readings.0.map(|r| {
                let m = r.transform.matrix2;
                let t = r.transform.translation;
                GpuReading {
                    u_row: [m.x_axis.x, m.y_axis.x, t.x, r.set as f32],
                    v_row: [m.x_axis.y, m.y_axis.y, t.y, 0.0],
                }
            }),
            lighting_factors,
            dielectric_tint: dielectric_tint.extend(0.0).to_array(),
            specular: specular.map_or([0.0; 4], |(factor, ior_f0, _)| [factor, ior_f0, 0.0, 0.0]),
            specular_color: specular.map_or([0.0; 4], |(.., colour)| colour.extend(0.0).to_array()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn block_is_the_std140_size() {
        assert_eq!(std::mem::size_of::<MaterialBlock>(), 7 * 32 + 4 * 16);
    }

    #[test]
    fn rows_reproduce_the_affine_transform() {
        let reading = UvReading {
            set: 1,
            transform: Affine2::from_cols_array(&[2.0, -1.0, 0.5, 3.0, 0.25, 0.75]),
        };
        let mut readings = UvReadings::default();
        readings.set(TextureSlot::Occlusion, reading);
        let block = MaterialBlock::new(&readings, [1.0; 4], glam::Vec3::ONE, None);
        let row = block.readings[TextureSlot::Occlusion as usize];
        let (u, v) = (0.3f32, -0.6f32);
        let by_rows = Vec2::new(
            row.u_row[0] * u + row.u_row[1] * v + row.u_row[2],
            row.v_row[0] * u + row.v_row[1] * v + row.v_row[2],
        );
        let want = reading.apply(Vec2::ZERO, Vec2::new(u, v));
        assert!(
            (by_rows - want).abs().max_element() < 1e-6,
            "{by_rows} {want}"
        );
        assert_eq!(row.u_row[3], 1.0);
        assert_eq!(block.readings[0].u_row, [1.0, 0.0, 0.0, 0.0]);
    }
}
