//! CPU mirrors of the shaders' uniform and push-constant blocks (std140 / std430 layouts).
//! Field order and padding match `shaders-glsl/frame.glsl` and `mesh.frag` exactly.

use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec3};

/// Most point lights a frame can carry (`MAX_LIGHTS` in frame.glsl, defined from this value).
pub use super::shader_constants::MAX_LIGHTS;

/// A point light: position and linear colour.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Light {
    pub position: Vec3,
    pub color: Vec3,
}

/// `FrameUniforms` in frame.glsl: 208 bytes, std140. How many lights are used, and their
/// colours, are not here but specialization constants of the pipelines (`render::lit_pipeline`);
/// only the positions, which may move every frame.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct FrameUniforms {
    view_proj: [[f32; 4]; 4],
    camera_position: [f32; 4],
    light_positions: [[f32; 4]; MAX_LIGHTS],
}

impl FrameUniforms {
    /// Packs the camera and up to `MAX_LIGHTS` light positions (callers validate the count).
    pub fn new(view_proj: Mat4, camera_position: Vec3, lights: &[Light]) -> Self {
        let mut light_positions = [[0.0; 4]; MAX_LIGHTS];
        for (slot, light) in light_positions.iter_mut().zip(lights) {
            *slot = light.position.extend(1.0).to_array();
        }
        Self {
            view_proj: view_proj.to_cols_array_2d(),
            camera_position: camera_position.extend(1.0).to_array(),
            light_positions,
        }
    }
}

/// A surface's response to light (the lighting formula of docs/conventions.md).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// Linear albedo (glTF: the base colour, before `metallic` takes its share).
    pub color: Vec3,
    pub specular: f32,
    pub shininess: f32,
    pub ambient: f32,
    /// glTF metallic, 0 to 1: the diffuse colour is `color · (1 − metallic)` and the highlight
    /// takes the colour of `color` in proportion (docs/gltf.md). 0 for a scene material: the
    /// lecture's white highlight and `color` as the albedo.
    pub metallic: f32,
    /// The reflectance at normal incidence of the non-metallic part (glTF: ((ior − 1) /
    /// (ior + 1))², [`DIELECTRIC_F0`] at glTF's default ior 1.5): the shader's metallic tint
    /// needs it to share the highlight between white and `color`. A scene material has metallic
    /// 0, whose highlight it does not change.
    pub dielectric_f0: f32,
    /// The colour of that reflectance, scaled so that its largest channel is 1 (`dielectric_f0`
    /// is that channel): white but for glTF's `KHR_materials_specular` with a coloured
    /// `specularColorFactor`. The highlight of the non-metallic part is `dielectric_f0 ·
    /// dielectric_tint` per channel.
    pub dielectric_tint: Vec3,
}

/// glTF's dielectric reflectance at normal incidence without `KHR_materials_ior`: 4 %, an index
/// of refraction of 1.5.
pub const DIELECTRIC_F0: f32 = 0.04;

/// How a material's normal map is applied: what the push constants say about it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NormalMapping {
    /// x, y, z stored (RGBA8); otherwise two channels with z rebuilt in the shader.
    pub three_channel: bool,
    /// Scales x, y before z is rebuilt.
    pub strength: f32,
    /// Texture coordinates are multiplied by this.
    pub uv_scale: glam::Vec2,
    /// Toksvig specular anti-aliasing from the filtered normal's length.
    pub toksvig: bool,
}

/// A lighting model evaluated per fragment (`render::material::FragmentLighting`), as the
/// push constants' flags say it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FragmentModel {
    /// Metallic-roughness from its texture and the block's factors.
    MetallicRoughnessTexture,
    /// Specular-glossiness from the block's factors, times its texture where `textured`.
    SpecularGlossiness { textured: bool },
}

/// `MaterialConstants` push constants in mesh.frag: 64 bytes (patch.tesc's constants start
/// after them, at `TESSELLATION_OFFSET`; new switches go into `flags`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct MaterialConstants {
    albedo_ambient: [f32; 4],
    /// x: specular strength, y: shininess.
    specular_shininess: [f32; 2],
    /// Base colour alpha factor (low 16 bits) and alpha cutoff (high 16), each UNORM16:
    /// GLSL's `unpackUnorm2x16`.
    alpha: u32,
    /// Bit 0: Toksvig on; bit 1: base colour texture; bits 2–3: alpha mode (0 opaque, 1 mask,
    /// 2 blend); bit 4: unlit; bit 5: emissive texture; bit 6: occlusion texture; bits 7–8:
    /// normal map (0 none, 1 two channels with z rebuilt, 2 three channels); bit 9: the
    /// lighting texture (binding 6: metallic-roughness, whose lighting terms and metallic then
    /// come per fragment from it and the factors of the material block, not from
    /// `specular_shininess` and `metallic`; or with bit 13 specular-glossiness); bit 10: vertex
    /// colours; bit 11: metallic tint; bit 12: emission (bits 10–12 only choose a pipeline
    /// variant: the shader's paths for them give the same result where they are not needed);
    /// bit 13: specular-glossiness (the lighting terms per fragment from the block's factors,
    /// times the lighting texture with bit 9); bit 14: `KHR_materials_specular`'s textures
    /// (bindings 7 and 8: the dielectric reflectance per fragment, from them and the block's
    /// factors, in place of `emissive.a` and the block's tint).
    flags: u32,
    /// Texture-coordinate scale of the normal map (repeats across a patch).
    normal_uv_scale: [f32; 2],
    /// Scales the map's x, y before z is rebuilt.
    normal_strength: f32,
    /// glTF metallic: darkens the diffuse colour and tints the highlight in the shader.
    metallic: f32,
    /// rgb: the emitted colour, or its factor where bit 5 adds a texture (linear, unbounded);
    /// a: the dielectric F0 ([`Material::dielectric_f0`]), which the metallic tint reads.
    emissive: [f32; 4],
}

/// Which of mesh.frag's code paths a pipeline variant contains (its specialization constant
/// `SHADER_PATHS`), as the `flags` bits of the materials that need them, in the same positions:
/// the texture lookups — Toksvig (bit 0), base colour (1), emissive (5), occlusion (6), the
/// normal map (7–8), the lighting texture (9) — and the other work only some materials do: the
/// alpha test (bit 2, alpha mode MASK), blending's alpha (bit 3, BLEND), unlit (4), vertex
/// colours (10), a metallic tint (11), emission (12), specular-glossiness lighting (13) and the
/// specular textures (14). mesh.vert reads the same constant and writes only the outputs the
/// paths read.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ShaderPaths(pub u32);

impl ShaderPaths {
    pub const TOKSVIG: Self = Self(1);
    pub const BASE_COLOR: Self = Self(2);
    pub const ALPHA_MASK: Self = Self(ALPHA_MASK);
    pub const ALPHA_BLEND: Self = Self(ALPHA_BLEND);
    pub const UNLIT: Self = Self(UNLIT);
    pub const EMISSIVE: Self = Self(32);
    pub const OCCLUSION: Self = Self(64);
    pub const NORMAL_MAP: Self = Self(NORMAL_MAP_MASK);
    pub const LIGHTING_TEXTURE: Self = Self(LIGHTING_TEXTURE);
    pub const VERTEX_COLORS: Self = Self(VERTEX_COLORS);
    pub const METALLIC: Self = Self(METALLIC);
    pub const EMISSION: Self = Self(EMITS);
    pub const SPECULAR_GLOSSINESS: Self = Self(SPECULAR_GLOSSINESS);
    pub const SPECULAR_TEXTURES: Self = Self(SPECULAR_TEXTURES);
    /// Every path: draws any material (its flags still switch each path per draw).
    pub const ALL: Self = Self(
        Self::TOKSVIG.0
            | Self::BASE_COLOR.0
            | ALPHA_MASK
            | ALPHA_BLEND
            | UNLIT
            | Self::EMISSIVE.0
            | Self::OCCLUSION.0
            | NORMAL_MAP_MASK
            | LIGHTING_TEXTURE
            | VERTEX_COLORS
            | METALLIC
            | EMITS
            | SPECULAR_GLOSSINESS
            | SPECULAR_TEXTURES,
    );
    /// No optional path: an opaque, lit, untextured, non-metallic, non-emitting material on a
    /// mesh without vertex colours.
    pub const NONE: Self = Self(0);

    /// Whether a variant with these paths can draw a material that needs `needed`.
    pub fn contains(self, needed: Self) -> bool {
        needed.0 & !self.0 == 0
    }

    /// Whether these paths read only the interpolated position and normal: no texture lookup
    /// (which reads the texture coordinates; the normal map also the tangent) and no vertex
    /// colours. Such a variant can be drawn through mesh.vert.plain and mesh.frag.plain
    /// (mesh.vert's `WRITES_*` constants are this test, output by output).
    pub fn reads_position_and_normal_only(self) -> bool {
        const LOOKUPS: u32 = ShaderPaths::TOKSVIG.0
            | ShaderPaths::BASE_COLOR.0
            | ShaderPaths::EMISSIVE.0
            | ShaderPaths::OCCLUSION.0
            | NORMAL_MAP_MASK
            | LIGHTING_TEXTURE
            | SPECULAR_TEXTURES;
        self.0 & (LOOKUPS | VERTEX_COLORS) == 0
    }
}

/// `flags` bits 2–3: the alpha mode (0 opaque, 1 mask, 2 blend), so that as path bits bit 2 is
/// the alpha test and bit 3 blending.
const ALPHA_MODE_SHIFT: u32 = 2;
const ALPHA_MASK: u32 = 1 << ALPHA_MODE_SHIFT;
const ALPHA_BLEND: u32 = 2 << ALPHA_MODE_SHIFT;
/// `flags` bit 4: unlit (glTF `KHR_materials_unlit`).
const UNLIT: u32 = 1 << 4;
/// `flags` bit 10: the mesh has vertex colours (glTF `COLOR_0`), which multiply the base colour.
const VERTEX_COLORS: u32 = 1 << 10;
/// `flags` bit 11: metallic above 0, or read from a texture, or a coloured dielectric
/// reflectance: the diffuse colour darkens and the highlight takes its tint, between the
/// dielectric's colour and the base colour.
const METALLIC: u32 = 1 << 11;
/// `flags` bit 12: the emissive factor is above black.
const EMITS: u32 = 1 << 12;
/// `flags` bits 7–8: which normal map the shader reads.
const NORMAL_MAP_SHIFT: u32 = 7;
const NORMAL_MAP_MASK: u32 = 0b11 << NORMAL_MAP_SHIFT;
/// `flags` bit 9: a lighting texture (set 1, binding 6): metallic-roughness, or with bit 13
/// specular-glossiness.
const LIGHTING_TEXTURE: u32 = 1 << 9;
/// `flags` bit 13: the specular-glossiness model, per fragment.
const SPECULAR_GLOSSINESS: u32 = 1 << 13;
/// `flags` bit 14: `KHR_materials_specular`'s textures (set 1, bindings 7 and 8).
const SPECULAR_TEXTURES: u32 = 1 << 14;

impl MaterialConstants {
    /// The same material with its normal map switched off (the shader's mode 0).
    pub fn without_normal_map(&self) -> Self {
        let mut constants = *self;
        constants.flags &= !NORMAL_MAP_MASK;
        constants
    }

    pub fn new(m: &Material, normal_map: Option<NormalMapping>) -> Self {
        let (mode, strength, scale, toksvig) = match normal_map {
            None => (0, 1.0, glam::Vec2::ONE, false),
            Some(map) => {
                let mode = if map.three_channel { 2 } else { 1 };
                (mode, map.strength, map.uv_scale, map.toksvig)
            }
        };
        Self {
            albedo_ambient: m.color.extend(m.ambient).to_array(),
            specular_shininess: [m.specular, m.shininess],
            alpha: unorm16(1.0),
            flags: u32::from(toksvig)
                | (mode << NORMAL_MAP_SHIFT)
                // The tint between white (or a coloured dielectric's reflectance) and the base
                // colour.
                | if m.metallic > 0.0 || m.dielectric_tint != Vec3::ONE {
                    METALLIC
                } else {
                    0
                },
            normal_uv_scale: scale.to_array(),
            normal_strength: strength,
            metallic: m.metallic,
            emissive: [0.0, 0.0, 0.0, m.dielectric_f0],
        }
    }

    /// The code paths mesh.frag runs for this material: the pipeline variant it needs. Either
    /// normal-map mode is the same lookup; Toksvig reads the normal map's lengths, so it counts
    /// only with a normal map.
    pub fn shader_paths(&self) -> ShaderPaths {
        let mut paths = self.flags & ShaderPaths::ALL.0;
        if paths & NORMAL_MAP_MASK == 0 {
            paths &= !ShaderPaths::TOKSVIG.0;
        } else {
            paths |= NORMAL_MAP_MASK;
        }
        ShaderPaths(paths)
    }

    /// Sets whether the albedo is multiplied by the base colour texture (set 1, binding 2).
    pub fn with_base_color_texture(mut self, on: bool) -> Self {
        let bit = ShaderPaths::BASE_COLOR.0;
        self.flags = (self.flags & !bit) | (u32::from(on) * bit);
        self
    }

    /// Sets the alpha mode, the base colour's alpha factor and (for MASK) the cutoff; both
    /// are clamped to [0, 1] and stored to 1/65535.
    pub fn with_alpha(mut self, alpha: Alpha) -> Self {
        let (mode, cutoff) = match alpha.mode {
            AlphaMode::Opaque => (0, 0.0),
            AlphaMode::Mask { cutoff } => (1, cutoff),
            AlphaMode::Blend => (2, 0.0),
        };
        self.alpha = unorm16(alpha.factor) | (unorm16(cutoff) << 16);
        self.flags = (self.flags & !(ALPHA_MASK | ALPHA_BLEND)) | (mode << ALPHA_MODE_SHIFT);
        self
    }
}

impl MaterialConstants {
    /// Sets whether the albedo is drawn as it is (glTF `KHR_materials_unlit`).
    pub fn with_unlit(mut self, on: bool) -> Self {
        self.flags = (self.flags & !UNLIT) | (u32::from(on) * UNLIT);
        self
    }

    /// Sets the emitted colour (factor, and whether an emissive texture (set 1, binding 3)
    /// multiplies it) and whether an occlusion texture scales the ambient term (binding 4).
    pub fn with_emissive_and_occlusion(
        mut self,
        emissive: Option<(glam::Vec3, bool)>,
        occlusion: bool,
    ) -> Self {
        let (factor, textured) = emissive.unwrap_or((glam::Vec3::ZERO, false));
        self.emissive = factor.extend(self.emissive[3]).to_array();
        let emits = factor.max_element() > 0.0;
        self.flags = (self.flags & !EMITS) | (u32::from(emits) * EMITS);
        self.flags = (self.flags & !(ShaderPaths::EMISSIVE.0 | ShaderPaths::OCCLUSION.0))
            | (u32::from(textured) * ShaderPaths::EMISSIVE.0)
            | (u32::from(occlusion) * ShaderPaths::OCCLUSION.0);
        self
    }
}

impl MaterialConstants {
    /// Sets which lighting model, if any, the shader evaluates per fragment from the material
    /// block's factors (and the lighting texture, set 1 binding 6), in place of the push
    /// constants' `specular_shininess` and `metallic`.
    pub fn with_fragment_lighting(mut self, model: Option<FragmentModel>) -> Self {
        self.flags &= !(LIGHTING_TEXTURE | SPECULAR_GLOSSINESS);
        match model {
            None => {}
            // It reads metallic, so the metallic tint is on too.
            Some(FragmentModel::MetallicRoughnessTexture) => {
                self.flags |= LIGHTING_TEXTURE | METALLIC;
            }
            Some(FragmentModel::SpecularGlossiness { textured }) => {
                self.flags |= SPECULAR_GLOSSINESS | (u32::from(textured) * LIGHTING_TEXTURE);
            }
        }
        self
    }

    /// Sets whether the dielectric reflectance comes per fragment from `KHR_materials_specular`'s
    /// textures; it tints the highlight, so the metallic tint is on too.
    pub fn with_specular_textures(mut self, on: bool) -> Self {
        self.flags &= !SPECULAR_TEXTURES;
        if on {
            self.flags |= SPECULAR_TEXTURES | METALLIC;
        }
        self
    }

    /// Sets whether the mesh's vertex colours (vertex binding 1) multiply the base colour;
    /// without them the shader does not read the attribute.
    pub fn with_vertex_colors(mut self, on: bool) -> Self {
        self.flags = (self.flags & !VERTEX_COLORS) | (u32::from(on) * VERTEX_COLORS);
        self
    }
}

fn unorm16(v: f32) -> u32 {
    (v.clamp(0.0, 1.0) * 65535.0).round() as u32
}

/// How a surface's alpha (base colour factor × texture alpha) is used: glTF's `alphaMode`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AlphaMode {
    /// Alpha ignored.
    Opaque,
    /// Fragments with alpha below `cutoff` are discarded, the rest drawn opaque.
    Mask { cutoff: f32 },
    /// Blended over what is behind, in linear light, after every opaque object, back to front
    /// by object, without depth writes.
    Blend,
}

/// An object's alpha mode and its base colour alpha factor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Alpha {
    pub mode: AlphaMode,
    pub factor: f32,
}

impl Default for Alpha {
    fn default() -> Self {
        Self {
            mode: AlphaMode::Opaque,
            factor: 1.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_match_the_glsl_blocks() {
        assert_eq!(
            std::mem::size_of::<FrameUniforms>(),
            64 + 16 + MAX_LIGHTS * 16
        );
        assert_eq!(std::mem::size_of::<MaterialConstants>(), 64);
    }

    #[test]
    fn shader_paths_are_the_work_the_material_needs() {
        let m = Material {
            color: glam::Vec3::ONE,
            specular: 1.0,
            shininess: 16.0,
            ambient: 0.0,
            metallic: 0.0,
            dielectric_f0: DIELECTRIC_F0,
            dielectric_tint: Vec3::ONE,
        };
        let mapped = MaterialConstants::new(
            &m,
            Some(NormalMapping {
                three_channel: false,
                strength: 1.0,
                uv_scale: glam::Vec2::ONE,
                toksvig: true,
            }),
        );
        let normal_and_toksvig = ShaderPaths(ShaderPaths::NORMAL_MAP.0 | ShaderPaths::TOKSVIG.0);
        assert_eq!(mapped.shader_paths(), normal_and_toksvig);
        // Toksvig reads the map's lengths: without the map it is no lookup.
        assert_eq!(
            mapped.without_normal_map().shader_paths(),
            ShaderPaths::NONE
        );
        let textured = mapped.with_base_color_texture(true).shader_paths();
        assert_eq!(textured.0, normal_and_toksvig.0 | ShaderPaths::BASE_COLOR.0);
        // The alpha test and blending are paths of their own; opaque is none.
        let with_alpha = |mode| {
            MaterialConstants::new(&m, None)
                .with_alpha(Alpha { mode, factor: 1.0 })
                .shader_paths()
        };
        assert_eq!(
            with_alpha(AlphaMode::Mask { cutoff: 0.5 }),
            ShaderPaths::ALPHA_MASK
        );
        assert_eq!(with_alpha(AlphaMode::Blend), ShaderPaths::ALPHA_BLEND);
        assert_eq!(with_alpha(AlphaMode::Opaque), ShaderPaths::NONE);
        let unlit = MaterialConstants::new(&m, None).with_unlit(true);
        assert_eq!(unlit.shader_paths(), ShaderPaths::UNLIT);
        // Emission: the factor's path, and the texture's lookup inside it.
        let glowing = MaterialConstants::new(&m, None)
            .with_emissive_and_occlusion(Some((glam::Vec3::new(0.0, 0.2, 0.0), true)), false);
        assert_eq!(
            glowing.shader_paths(),
            ShaderPaths(ShaderPaths::EMISSION.0 | ShaderPaths::EMISSIVE.0)
        );
        let dark = MaterialConstants::new(&m, None)
            .with_emissive_and_occlusion(Some((glam::Vec3::ZERO, false)), false);
        assert_eq!(dark.shader_paths(), ShaderPaths::NONE);
        // A metallic-roughness texture reads metallic, so it tints too.
        let lit_by = |model| {
            MaterialConstants::new(&m, None)
                .with_fragment_lighting(model)
                .shader_paths()
        };
        assert_eq!(
            lit_by(Some(FragmentModel::MetallicRoughnessTexture)),
            ShaderPaths(ShaderPaths::LIGHTING_TEXTURE.0 | ShaderPaths::METALLIC.0)
        );
        // Specular-glossiness has a path of its own, and its texture is the lighting texture's
        // lookup; without a texture it reads no texture coordinates.
        let sg = |textured| lit_by(Some(FragmentModel::SpecularGlossiness { textured }));
        assert_eq!(sg(false), ShaderPaths::SPECULAR_GLOSSINESS);
        assert!(sg(false).reads_position_and_normal_only());
        assert_eq!(
            sg(true),
            ShaderPaths(ShaderPaths::SPECULAR_GLOSSINESS.0 | ShaderPaths::LIGHTING_TEXTURE.0)
        );
        assert_eq!(lit_by(None), ShaderPaths::NONE);
        // Metallic from the factor alone, and vertex colours.
        let metal = MaterialConstants::new(&Material { metallic: 0.5, ..m }, None);
        assert_eq!(metal.shader_paths(), ShaderPaths::METALLIC);
        // A coloured dielectric reflectance takes the tint's path too, without metal.
        let tinted = Material {
            dielectric_tint: Vec3::new(1.0, 0.5, 0.25),
            ..m
        };
        assert_eq!(
            MaterialConstants::new(&tinted, None).shader_paths(),
            ShaderPaths::METALLIC
        );
        let colored = MaterialConstants::new(&m, None).with_vertex_colors(true);
        assert_eq!(colored.shader_paths(), ShaderPaths::VERTEX_COLORS);
        assert!(ShaderPaths::ALL.contains(textured));
        assert!(textured.contains(normal_and_toksvig));
        assert!(!normal_and_toksvig.contains(textured));
    }

    #[test]
    fn only_lookups_and_vertex_colours_need_more_than_position_and_normal() {
        // Each lookup reads texture coordinates (the normal map also the tangent), vertex
        // colours read the colour; everything else is arithmetic on the position, the normal
        // and the material's constants.
        let needs_more = [
            ShaderPaths::TOKSVIG,
            ShaderPaths::BASE_COLOR,
            ShaderPaths::EMISSIVE,
            ShaderPaths::OCCLUSION,
            ShaderPaths::NORMAL_MAP,
            ShaderPaths::LIGHTING_TEXTURE,
            ShaderPaths::SPECULAR_TEXTURES,
            ShaderPaths::VERTEX_COLORS,
        ];
        let plain = [
            ShaderPaths::NONE,
            ShaderPaths::ALPHA_MASK,
            ShaderPaths::ALPHA_BLEND,
            ShaderPaths::UNLIT,
            ShaderPaths::METALLIC,
            ShaderPaths::EMISSION,
            ShaderPaths::SPECULAR_GLOSSINESS,
        ];
        for paths in needs_more {
            assert!(!paths.reads_position_and_normal_only(), "{paths:?}");
        }
        let all_plain = ShaderPaths(plain.iter().fold(0, |bits, p| bits | p.0));
        for paths in plain.into_iter().chain([all_plain]) {
            assert!(paths.reads_position_and_normal_only(), "{paths:?}");
        }
        // The two lists name every path.
        let named = all_plain.0 | needs_more.iter().fold(0, |bits, p| bits | p.0);
        assert_eq!(named, ShaderPaths::ALL.0);
        assert!(!ShaderPaths::ALL.reads_position_and_normal_only());
    }

    /// mesh.vert writes the texture coordinates for the variants whose paths include one of its
    /// `LOOKUP_PATHS`; they must be the lookups `reads_position_and_normal_only` names, or a
    /// lookup would read coordinates nobody wrote.
    #[test]
    fn mesh_vert_writes_texture_coordinates_for_every_lookup() {
        let source = include_str!("../../shaders-glsl/mesh.vert");
        let line = source
            .lines()
            .find(|l| l.starts_with("const uint LOOKUP_PATHS ="))
            .expect("mesh.vert declares LOOKUP_PATHS");
        let expression = line["const uint LOOKUP_PATHS =".len()..].trim_end_matches(';');
        let bits = expression.split('|').fold(0u32, |bits, term| {
            let term = term.trim().trim_start_matches('(').trim_end_matches(')');
            let value = match term.split_once("<<") {
                Some((a, b)) => {
                    let a: u32 = a.trim().trim_end_matches('u').parse().expect("a number");
                    a << b.trim().parse::<u32>().expect("a shift")
                }
                None => term.trim_end_matches('u').parse().expect("a number"),
            };
            bits | value
        });
        let lookups = ShaderPaths::TOKSVIG.0
            | ShaderPaths::BASE_COLOR.0
            | ShaderPaths::EMISSIVE.0
            | ShaderPaths::OCCLUSION.0
            | ShaderPaths::NORMAL_MAP.0
            | ShaderPaths::LIGHTING_TEXTURE.0
            | ShaderPaths::SPECULAR_TEXTURES.0;
        assert_eq!(bits, lookups, "{expression}");
    }

    #[test]
    fn alpha_packs_as_unorm16_pairs() {
        let m = Material {
            color: glam::Vec3::ONE,
            specular: 1.0,
            shininess: 16.0,
            ambient: 0.0,
            metallic: 0.0,
            dielectric_f0: DIELECTRIC_F0,
            dielectric_tint: Vec3::ONE,
        };
        let c = MaterialConstants::new(&m, None)
            .with_base_color_texture(true)
            .with_alpha(Alpha {
                mode: AlphaMode::Mask { cutoff: 0.5 },
                factor: 0.25,
            });
        assert_eq!(c.alpha, 16384 | (32768 << 16)); // round(0.25·65535), round(0.5·65535)
        assert_eq!(c.flags, 0b0110);
        assert_eq!(c.with_base_color_texture(false).flags, 0b0100);
    }
}
