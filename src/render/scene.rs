//! What the renderer draws: a camera, point lights, a background and lit surfaces.
//! Filled by the app layer from a scene file; knows nothing of TOML.

use super::camera::Camera;
use super::material::{BaseColorDesc, Emissive, NormalMapDesc};
use super::mesh::VertexColor;
use super::patch_pipeline::Levels;
use super::uniforms::{Alpha, Light, Material};
use crate::geometry::{BezierPatch, Mesh};
use glam::Vec3;

/// A scene ready to render.
pub struct SceneDesc {
    pub camera: Camera,
    pub lights: Vec<Light>,
    /// Linear clear colour.
    pub background: Vec3,
    pub objects: Vec<ObjectDesc>,
}

/// One drawable surface and its material.
pub struct ObjectDesc {
    pub name: String,
    pub geometry: Geometry,
    /// Per vertex of a `Geometry::Mesh`, linear RGBA multiplying the albedo and alpha (glTF
    /// `COLOR_0`); `None` is white.
    pub vertex_colors: Option<Vec<VertexColor>>,
    pub material: Material,
    /// A tangent-space normal map, applied in the fragment shader.
    pub normal_map: Option<NormalMapDesc>,
    /// The same map in other formats, for viewers that cycle them (`DrawOptions::normal_format`);
    /// usually empty.
    pub normal_map_variants: Vec<NormalMapDesc>,
    /// An sRGB albedo texture (glTF base colour), multiplied into `material.color`.
    pub base_color: Option<BaseColorDesc>,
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
}

/// Where a surface's triangles come from.
pub enum Geometry {
    /// Tessellated on the CPU by `geometry::tessellate`.
    Mesh(Mesh),
    /// Bicubic patches evaluated on the GPU by the tessellation stages.
    Patches {
        patches: Vec<BezierPatch>,
        levels: Levels,
    },
}
