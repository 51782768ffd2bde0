//! What a loaded glTF file becomes: the model, its drawn primitives and their material terms.

use glam::{Mat4, Vec3, Vec4};
use std::path::PathBuf;
use std::sync::Arc;

use crate::geometry::tangents::TangentMethod;
use crate::geometry::{box_corners, placed_box, Mesh};
use crate::render::material::{
    BaseColorDesc, Emissive, FragmentLighting, Sampling, SpecularTextures,
};
use crate::render::mesh::{SecondUv, Topology, VertexColor};
use crate::render::texture_coords::UvReadings;
use crate::render::Alpha;
use crate::scene::normal_source::{NormalMapSpec, StorageFormat};

/// How to turn the file into meshes (from the scene file's keys).
#[derive(Clone, Copy, Debug)]
pub struct GltfOptions {
    pub tangents: TangentMethod,
    pub normal_format: StorageFormat,
    pub toksvig: bool,
}

/// A loaded model: one entry per drawn primitive, and what was skipped.
#[derive(Clone, Debug)]
pub struct GltfModel {
    pub primitives: Vec<GltfPrimitive>,
    /// One entry per skipped primitive (or the whole file), e.g. "mesh 2 primitive 0: mode LINES".
    pub skipped: Vec<String>,
    /// What is drawn differently from the file, one line each: an image that cannot be decoded
    /// is named once, however many textures use it.
    pub warnings: Vec<String>,
    /// The external files read besides the `.gltf` itself (buffers and images named by URI),
    /// for a viewer that reloads the model when one of them changes.
    pub files: Vec<PathBuf>,
}

/// One primitive: a world-space (Z-up) mesh with its material, or a mesh drawn at each of its
/// `instances`.
#[derive(Clone, Debug)]
pub struct GltfPrimitive {
    /// "mesh M primitive P" (tessera builds `gltf` without names).
    pub label: String,
    /// In world space; for an instanced primitive, in its own space (see `instances`).
    pub mesh: Mesh,
    /// `EXT_mesh_gpu_instancing`: each copy's model-to-world transform (none of them mirroring:
    /// the loader gives a node's mirrored copies a mirrored mesh of their own). Empty: `mesh` is
    /// drawn once, as it is. Shared by every primitive of the node's mesh.
    pub instances: Arc<[Mat4]>,
    /// How `mesh`'s indices are read: glTF's mode, as a list of its class.
    pub topology: Topology,
    /// `COLOR_0`, one per vertex of `mesh`: linear RGBA multiplying the base colour and alpha.
    pub vertex_colors: Option<Vec<VertexColor>>,
    /// `TEXCOORD_1`, one per vertex of `mesh`, where some texture reads it (`TEXCOORD_0` is
    /// the mesh's own `texcoord`).
    pub second_uvs: Option<Vec<SecondUv>>,
    /// Each texture's coordinate set and `KHR_texture_transform`, applied per fragment.
    pub uv_readings: UvReadings,
    /// Linear RGBA (`baseColorFactor`, or specular-glossiness's `diffuseFactor`), its alpha
    /// used as `alpha` says.
    pub base_color_factor: Vec4,
    /// Shared (its levels are one allocation) by every primitive whose texture names the image.
    pub base_color: Option<BaseColorDesc>,
    /// The normal texture's image as a map (strength 1), one per image however many
    /// primitives use it: encode and upload it once per `Arc`.
    pub normal_map: Option<Arc<NormalMapSpec>>,
    /// The material's `normalTexture.scale`: the strength the map is applied with.
    pub normal_scale: f32,
    /// The normal texture's sampler (the base colour's is in `base_color`).
    pub normal_sampling: Sampling,
    /// Whether tangents came from the file (else generated, or unused without a normal map).
    pub file_tangents: bool,
    /// The material's `doubleSided` (false without a material, as glTF's default material).
    pub double_sided: bool,
    /// The material's `alphaMode` (and `alphaCutoff`, default 0.5) with the base colour
    /// factor's alpha.
    pub alpha: Alpha,
    /// Metallic-roughness factors as Blinn-Phong terms ([`blinn_phong_of`]); `None` for a
    /// primitive without a material, which takes the scene object's terms, and for a
    /// specular-glossiness material, lit by `fragment_lighting` alone.
    pub lit: Option<BlinnPhongTerms>,
    /// The lighting the fragment shader works out: the `metallicRoughnessTexture` with the
    /// factors (the same mapping as `lit`'s, per fragment, in its place), or
    /// `KHR_materials_pbrSpecularGlossiness`.
    pub fragment_lighting: Option<FragmentLighting>,
    /// `KHR_materials_specular`'s textures, with the factors they multiply per fragment.
    pub specular: Option<SpecularTextures>,
    /// `KHR_materials_unlit`: the base colour is drawn as it is, without lighting.
    pub unlit: bool,
    /// `emissiveFactor` × `KHR_materials_emissive_strength` × `emissiveTexture`; `None` where
    /// the factor is black.
    pub emissive: Option<Emissive>,
    /// `occlusionTexture` with its strength baked in (see `baked`).
    pub occlusion: Option<BaseColorDesc>,
}

/// Above this many vertex transforms, [`GltfPrimitive::world_bounds`] bounds an instanced mesh
/// by its box's corners at each copy instead of by every vertex.
const EXACT_BOUNDS_TRANSFORMS: usize = 1 << 22;

impl GltfPrimitive {
    /// How many times the mesh is drawn: once, or once per instance.
    pub fn copies(&self) -> usize {
        self.instances.len().max(1)
    }

    /// The first copy (0 for a primitive drawn once) that puts a corner of the mesh's own box
    /// beyond ±`MAX_COORDINATE` (or at NaN), where `f32` positions lose all precision; `None`
    /// where every copy keeps the mesh within range (its vertices lie inside the box).
    pub fn copy_beyond_range(&self) -> Option<usize> {
        let (lo, hi) = self.mesh.bounds()?;
        let corners = box_corners(lo, hi);
        let within = |m: &Mat4| {
            corners
                .iter()
                .all(|&c| m.transform_point3(c).abs().max_element() <= super::MAX_COORDINATE)
        };
        if self.instances.is_empty() {
            (!within(&Mat4::IDENTITY)).then_some(0)
        } else {
            self.instances.iter().position(|m| !within(m))
        }
    }

    /// Copy `i` (below [`Self::copies`]) in world space: the mesh itself, or baked at instance
    /// `i` as the GPU places it ([`Mesh::transformed`]).
    pub fn world_mesh(&self, i: usize) -> std::borrow::Cow<'_, Mesh> {
        match self.instances.get(i) {
            None => std::borrow::Cow::Borrowed(&self.mesh),
            Some(&m) => std::borrow::Cow::Owned(self.mesh.transformed(m)),
        }
    }

    /// The box around every copy's vertices in world space (`None` for an empty mesh). Exact,
    /// unless vertices × copies exceeds `EXACT_BOUNDS_TRANSFORMS` (2²²): then the box around the
    /// corners of the mesh's own box at each copy, which contains it.
    pub fn world_bounds(&self) -> Option<(Vec3, Vec3)> {
        let (lo, hi) = self.mesh.bounds()?;
        if self.instances.is_empty() {
            return Some((lo, hi));
        }
        let exact = self
            .mesh
            .vertices
            .len()
            .saturating_mul(self.instances.len())
            <= EXACT_BOUNDS_TRANSFORMS;
        if !exact {
            return placed_box(lo, hi, self.instances.iter().copied());
        }
        let vertices = &self.mesh.vertices;
        let placed = self.instances.iter().flat_map(|m| {
            vertices
                .iter()
                .map(move |v| m.transform_point3(Vec3::from(v.position)))
        });
        Some(
            placed.fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p), hi.max(p))
            }),
        )
    }
}

/// What a metallic-roughness material becomes in the lecture's Blinn-Phong model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BlinnPhongTerms {
    /// The factor clamped to [0, 1]: the shader takes the base colour's share of the diffuse
    /// colour and of the highlight from it (`render::Material::metallic`).
    pub metallic: f32,
    pub specular: f32,
    pub shininess: f32,
    /// The non-metallic part's F0 (`KHR_materials_ior`), which the shader's tint needs: its
    /// largest channel, and its colour scaled to a largest channel of 1
    /// (`KHR_materials_specular`'s `specularColorFactor`; white without it).
    pub dielectric_f0: f32,
    pub dielectric_tint: glam::Vec3,
}

/// glTF metallic-roughness as Blinn-Phong, with α = roughness² (applied here to the factors of
/// a material without a `metallicRoughnessTexture`; with one, lighting.glsl's
/// `metallic_roughness_terms` applies the same formula per fragment to factor × texel):
///
/// - shininess `s = 2 / α² − 2`, clamped to [1, 1024]: the Blinn-Phong exponent whose lobe
///   matches a Beckmann distribution of roughness α (Walter et al. 2007);
/// - specular `F0 · (s + 8) / 8` with `F0 = f + (1 − f) · metallic`: normalised Blinn-Phong
///   (its lobe integrates to F0 whatever the exponent), `f` the dielectric reflectance
///   (`dielectric_f0`: 4 % for glTF's default ior 1.5, else `KHR_materials_ior`'s); F0 is the
///   value for a white base colour: the shader tints it, glTF's `mix(f, base, metallic)` per
///   channel (lighting.glsl's `specular_color`);
/// - diffuse colour `base · (1 − metallic)` (the light a metal reflects is all in the
///   highlight), also applied in the shader.
pub fn blinn_phong_of(
    metallic: f32,
    roughness: f32,
    (dielectric_f0, dielectric_tint): (f32, glam::Vec3),
) -> BlinnPhongTerms {
    let (metallic, roughness) = (metallic.clamp(0.0, 1.0), roughness.clamp(0.0, 1.0));
    let alpha = roughness * roughness;
    let shininess = if alpha > 0.0 {
        (2.0 / (alpha * alpha) - 2.0).clamp(1.0, 1024.0)
    } else {
        1024.0
    };
    let f0 = dielectric_f0 + (1.0 - dielectric_f0) * metallic;
    BlinnPhongTerms {
        metallic,
        specular: f0 * (shininess + 8.0) / 8.0,
        shininess,
        dielectric_f0,
        dielectric_tint,
    }
}
