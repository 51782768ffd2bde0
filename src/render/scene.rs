//! What the renderer draws: a camera, point lights, a background and lit surfaces.
//! Filled by the app layer from a scene file; knows nothing of TOML.

use super::camera::Camera;
use super::material::{BaseColorDesc, Emissive, FragmentLighting, NormalMapDesc, SpecularTextures};
use super::mesh::{Instance, SecondUv, Topology, VertexColor};
use super::patch_pipeline::Levels;
use super::texture_coords::UvReadings;
use super::uniforms::{Alpha, Light, Material};
use crate::geometry::{BezierPatch, Mesh, PatchGrid};
use glam::Vec3;

/// A scene ready to render.
pub struct SceneDesc {
    pub camera: Camera,
    pub lights: Vec<Light>,
    /// Linear clear colour.
    pub background: Vec3,
    pub objects: Vec<ObjectDesc>,
}

impl SceneDesc {
    /// Lets go of every texture's texels once a renderer has uploaded them (the GPU keeps its
    /// copy): after upload the description's resident memory is its meshes and numbers, not its
    /// textures. Sizes and formats stay for the HUD; a renderer can no longer be made from it.
    pub fn release_texels(&mut self) {
        for object in &mut self.objects {
            object.release_texels();
        }
    }

    /// Bytes of texel data the description holds (each shared level set counted once): zero
    /// after [`SceneDesc::release_texels`].
    pub fn texel_bytes(&self) -> u64 {
        let mut seen: Vec<*const Vec<Vec<u8>>> = Vec::new();
        let mut total = 0;
        let mut count = |levels: &std::sync::Arc<Vec<Vec<u8>>>| {
            let at = std::sync::Arc::as_ptr(levels);
            if !seen.contains(&at) {
                seen.push(at);
                total += levels.iter().map(|l| l.len() as u64).sum::<u64>();
            }
        };
        for object in &self.objects {
            let maps = object.normal_map.iter().chain(&object.normal_map_variants);
            for map in maps {
                count(&map.levels);
                count(&map.lengths);
            }
            let emissive = object.emissive.as_ref().and_then(|e| e.texture.as_ref());
            for texture in [
                object.base_color.as_ref(),
                emissive,
                object.occlusion.as_ref(),
            ] {
                texture.into_iter().for_each(|t| count(&t.levels));
            }
            let specular = object.specular.iter().flat_map(SpecularTextures::textures);
            specular.for_each(|t| count(&t.levels));
        }
        total
    }
}

impl ObjectDesc {
    fn release_texels(&mut self) {
        let maps = self
            .normal_map
            .iter_mut()
            .chain(&mut self.normal_map_variants);
        maps.for_each(NormalMapDesc::release_texels);
        let emissive = self.emissive.as_mut().and_then(|e| e.texture.as_mut());
        let lighting = self
            .fragment_lighting
            .as_mut()
            .and_then(FragmentLighting::texture_mut);
        let textures = [
            self.base_color.as_mut(),
            emissive,
            self.occlusion.as_mut(),
            lighting,
        ];
        for texture in textures {
            texture.into_iter().for_each(BaseColorDesc::release_texels);
        }
        let specular = self
            .specular
            .iter_mut()
            .flat_map(SpecularTextures::textures_mut);
        specular.for_each(BaseColorDesc::release_texels);
    }
}

/// One drawable surface and its material.
pub struct ObjectDesc {
    pub name: String,
    pub geometry: Geometry,
    /// Per vertex of a `Geometry::Mesh` or `PatchGrid`, linear RGBA multiplying the albedo and alpha (glTF
    /// `COLOR_0`); `None` is white.
    pub vertex_colors: Option<Vec<VertexColor>>,
    /// Per vertex of a `Geometry::Mesh`, the second texture coordinates (glTF `TEXCOORD_1`),
    /// for objects whose `uv_readings` name set 1; `None` reads zero.
    pub second_uvs: Option<Vec<SecondUv>>,
    pub material: Material,
    /// A tangent-space normal map, applied in the fragment shader.
    pub normal_map: Option<NormalMapDesc>,
    /// The same map in other formats, for viewers that cycle them (`DrawOptions::normal_format`);
    /// usually empty.
    pub normal_map_variants: Vec<NormalMapDesc>,
    /// An sRGB albedo texture (glTF base colour), multiplied into `material.color`.
    pub base_color: Option<BaseColorDesc>,
    /// How a `Geometry::Mesh`'s indices are read: triangles (tessera's own meshes and most
    /// glTF ones), or glTF's lines or points. Patches are always triangles.
    pub topology: Topology,
    /// Both faces drawn (the back lit with the normal reversed); `false` culls back faces, the
    /// counter-clockwise side being the front.
    pub double_sided: bool,
    /// Opaque, alpha-tested or blended (meshes only: patches are always drawn opaque).
    pub alpha: Alpha,
    /// Draw the albedo (colour × base colour texture) as it is, without lighting.
    pub unlit: bool,
    /// Linear colour added to the lit result (glTF `emissiveFactor` × `emissiveTexture`).
    pub emissive: Option<Emissive>,
    /// The ambient term's factor in its red channel (glTF `occlusionTexture` with its
    /// `strength` baked in), sRGB-encoded like a base colour so it is filtered in linear light.
    pub occlusion: Option<BaseColorDesc>,
    /// A glTF lighting model evaluated per fragment: metallic-roughness with its texture, or
    /// specular-glossiness (then `material`'s specular, shininess and metallic are unused).
    pub fragment_lighting: Option<FragmentLighting>,
    /// glTF `KHR_materials_specular`'s textures, read per fragment with the factors they
    /// multiply (its factors alone are in `material`).
    pub specular: Option<SpecularTextures>,
    /// Which coordinate set each texture reads, and its transform (identity on set 0 for
    /// tessera's own objects).
    pub uv_readings: UvReadings,
    /// For a `Geometry::Mesh` drawn many times (glTF `EXT_mesh_gpu_instancing`): each copy's
    /// model-to-world transform, none mirroring; the mesh is then in its own space, and all
    /// copies are one draw. Empty for everything else: the mesh or patches once, in world space.
    pub instances: Vec<Instance>,
}

/// Where a surface's triangles come from.
pub enum Geometry {
    /// A mesh in `geometry::Vertex` (glTF's, or one built in `f32`), packed into the GPU's
    /// vertex format at upload.
    Mesh(Mesh),
    /// Patches tessellated on the CPU by `geometry::tessellate_packed`: vertices in the GPU's
    /// format, uploaded as they are, and one index pattern drawn once per patch.
    PatchGrid(PatchGrid),
    /// Bicubic patches evaluated on the GPU by the tessellation stages.
    Patches {
        patches: Vec<BezierPatch>,
        levels: Levels,
    },
}
