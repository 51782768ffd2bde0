//! Why a glTF file cannot be loaded: [`GltfError`], one variant per thing a malformed file can
//! get wrong, each rendered as the one-line sentence the user sees after the file's name.
//!
//! A *malformed* file is an error; a valid file asking for something tessera does not draw
//! right is not: that primitive is skipped with a reason (`GltfModel::skipped`), and the rest is
//! drawn. Skip reasons stay sentences, not a typed enum, on purpose: nothing matches on them —
//! they are only grouped by their text and printed as warnings — and each is written once, where
//! the loader finds it, with the values that explain it; an enum would add a variant per sentence
//! and take nothing off the reader's plate.
//!
//! Text taken from the file (its version string, serde's wording of a JSON error, the URIs inside
//! [`UriError`]) is escaped where it is displayed, so every message stays one line.

use super::access_error::{AccessorError, ContainerError, UriError, ViewError};
use super::{MAX_COORDINATE, MAX_NODES, MAX_PRIMITIVES, MAX_TOTAL_VERTICES};
use crate::scene::budget::Refused;
use crate::scene::input_file::{escape_controls, InputError, MAX_IMAGE_DIMENSION};
use crate::texture::TextureError;

#[derive(Debug, thiserror::Error)]
pub enum GltfError {
    /// The model file itself does not exist (the scene layer says where it looked).
    #[error("not found")]
    NotFound,
    #[error("{0}")]
    Unreadable(InputError),
    #[error(transparent)]
    Container(#[from] ContainerError),
    #[error("bad glTF JSON: {}", escape_controls(&.0.to_string()))]
    Json(#[source] gltf::json::Error),
    #[error("glTF version {} is not supported (only 2.x)", escape_controls(.0))]
    Version(String),

    #[error("buffer {0} has no uri and there is no GLB BIN chunk")]
    NoBinChunk(usize),
    #[error("buffer {buffer}: {problem}")]
    BufferUri { buffer: usize, problem: UriError },
    #[error("buffer {buffer}: byteLength is {declared} but only {len} bytes are there")]
    BufferShort {
        buffer: usize,
        declared: u64,
        len: usize,
    },
    #[error(transparent)]
    Accessor(#[from] AccessorError),

    #[error("the file has no scene to draw")]
    NoScene,
    #[error("default scene {0} does not exist")]
    NoDefaultScene(usize),
    #[error("node {0} does not exist")]
    NoSuchNode(usize),
    #[error("node {0} is reached twice: the node graph is not a forest")]
    NotAForest(usize),
    #[error("more than {MAX_NODES} nodes")]
    TooManyNodes,
    #[error("node {0}: the transform is not finite")]
    NodeTransform(usize),
    #[error("skin {0} does not exist")]
    NoSuchSkin(usize),
    #[error("skin {skin}: {problem}")]
    InverseBindMatrices { skin: usize, problem: AccessorError },
    #[error("skin {skin}: {matrices} inverseBindMatrices for {joints} joints")]
    TooFewInverseBindMatrices {
        skin: usize,
        matrices: usize,
        joints: usize,
    },
    #[error("skin {skin}: joint node {joint} does not exist")]
    NoSuchJoint { skin: usize, joint: usize },
    #[error("mesh {0} does not exist")]
    NoSuchMesh(usize),
    #[error("node {node}: {}: {problem}", super::instancing::EXTENSION)]
    Instancing {
        node: usize,
        problem: super::instancing::InstancingError,
    },
    #[error("more than {MAX_PRIMITIVES} primitives")]
    TooManyPrimitives,
    /// Anything wrong inside a primitive, named by it ("mesh 2 primitive 0").
    #[error("{label}: {problem}")]
    InPrimitive {
        label: String,
        problem: Box<GltfError>,
    },

    #[error("material {0} does not exist")]
    NoSuchMaterial(usize),
    #[error("baseColorFactor is not finite")]
    BaseColorFactor,
    #[error("normalTexture scale {0} is not finite")]
    NormalScale(f32),
    #[error("emissiveFactor is not finite")]
    EmissiveFactor,
    /// The extension's value as the file wrote it (JSON, so any control character is escaped).
    #[error("KHR_materials_emissive_strength: emissiveStrength {0} is not a finite number ≥ 0")]
    EmissiveStrength(gltf::json::Value),
    #[error("occlusionTexture strength {0} is not finite")]
    OcclusionStrength(f32),
    #[error("metallicFactor or roughnessFactor is not finite")]
    MetallicRoughnessFactor,
    /// The extension's value as the file wrote it (JSON, so any control character is escaped).
    #[error("KHR_materials_ior: ior {0} is neither 0 nor a finite number ≥ 1")]
    Ior(gltf::json::Value),
    #[error("KHR_materials_specular: {0} is not a finite number ≥ 0 (or three)")]
    Specular(&'static str),
    #[error(
        "KHR_materials_pbrSpecularGlossiness: diffuseFactor, specularFactor or glossinessFactor \
         is not finite"
    )]
    SpecularGlossinessFactor,
    #[error("KHR_texture_transform has a value that is not finite")]
    TextureTransformNotFinite,
    #[error("bad KHR_texture_transform: {}", escape_controls(&.0.to_string()))]
    BadTextureTransform(#[source] gltf::json::Error),
    #[error("{what} has {len} elements, POSITION {positions}")]
    CountMismatch {
        what: &'static str,
        len: usize,
        positions: usize,
    },
    #[error("morph weight {0} is not finite")]
    MorphWeight(usize),
    #[error("vertex {vertex}: joint {joint} is past the skin's {joints} joints")]
    JointPastSkin {
        vertex: usize,
        joint: usize,
        joints: usize,
    },
    #[error("index {index} (at position {at}) is out of range: there are {vertices} vertices")]
    IndexOutOfRange {
        index: u32,
        at: usize,
        vertices: usize,
    },
    #[error("{indices} indices is not a whole number of {mode}")]
    NotWholePrimitives { indices: usize, mode: &'static str },
    #[error("more than {MAX_TOTAL_VERTICES} vertices in all")]
    TooManyVertices,
    #[error("vertex {vertex}: its transformed position {position} is beyond ±{MAX_COORDINATE:e}")]
    PositionTooFar { vertex: usize, position: glam::Vec3 },
    #[error("vertex {vertex}: {set} is beyond ±{MAX_COORDINATE:e}")]
    TexcoordTooFar { vertex: usize, set: &'static str },

    #[error("texture {0} does not exist")]
    NoSuchTexture(usize),
    #[error("texture {texture}: sampler {sampler} does not exist")]
    NoSuchSampler { texture: usize, sampler: usize },
    /// The extension's value as the file wrote it (JSON, so any control character is escaped).
    #[error("texture {texture}: EXT_texture_webp: source {value} is not an image index")]
    WebpSource {
        texture: usize,
        value: gltf::json::Value,
    },
    #[error("image {0} does not exist")]
    NoSuchImage(usize),
    #[error("image {0} has neither uri nor bufferView")]
    ImageWithoutSource(usize),
    #[error("image {image}: {problem}")]
    ImageUri { image: usize, problem: UriError },
    #[error("image {image}: {problem}")]
    ImageView { image: usize, problem: ViewError },
    #[error("image {image}: {problem}")]
    ImageRefused { image: usize, problem: ImageRefused },
    #[error("normal image {image}: {problem}")]
    NormalImage { image: usize, problem: TextureError },

    /// The memory budget refused what the file needs.
    #[error(transparent)]
    Budget(#[from] Refused),
    #[error("bufferView {view}: {extension}: {problem}")]
    Meshopt {
        view: usize,
        extension: &'static str,
        problem: super::meshopt::MeshoptError,
    },
}

/// An image the file is refused for (as opposed to one that merely cannot be decoded, whose
/// textures are left out with a warning): one that cannot be read at all, or one beyond the
/// size limits.
#[derive(Debug, thiserror::Error)]
pub enum ImageRefused {
    #[error("{0}")]
    Read(std::io::Error),
    #[error(
        "{} (at most {MAX_IMAGE_DIMENSION}x{MAX_IMAGE_DIMENSION} pixels)",
        crate::scene::input_file::decoder_message(.0)
    )]
    TooLarge(image::ImageError),
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::gltf_load::access_error::AccessorProblem;

    /// Every variant's sentence, word for word as the loader wrote it when its errors were
    /// strings (the accessor's own are pinned in `access_error`).
    #[test]
    fn each_error_renders_its_one_line_sentence() {
        let json = gltf::json::Root::from_slice(b"{\"asset\": 1}").unwrap_err();
        let json_text = json.to_string();
        let accessor = || AccessorError::Bad {
            what: "inverseBindMatrices",
            index: 4,
            problem: AccessorProblem::MatrixNotFinite(0),
        };
        let too_large = image::ImageError::Limits(image::error::LimitError::from_kind(
            image::error::LimitErrorKind::DimensionError,
        ));
        let too_large_text = too_large.to_string();
        // serde's words may quote the file (a key, say) with a control character: escaped.
        let transform = <gltf::json::Error as serde::de::Error>::custom("offset\u{1b}");
        let cases: Vec<(GltfError, String)> = vec![
            (GltfError::NotFound, "not found".into()),
            (
                GltfError::Unreadable(InputError::NotRegular),
                "is not a regular file".into(),
            ),
            (
                GltfError::Container(ContainerError::NoJsonChunk),
                "malformed .glb: no JSON chunk".into(),
            ),
            (GltfError::Json(json), format!("bad glTF JSON: {json_text}")),
            (
                GltfError::Version("1.0\n".into()),
                "glTF version 1.0\\n is not supported (only 2.x)".into(),
            ),
            (
                GltfError::NoBinChunk(1),
                "buffer 1 has no uri and there is no GLB BIN chunk".into(),
            ),
            (
                GltfError::BufferUri {
                    buffer: 0,
                    problem: UriError::BadBase64,
                },
                "buffer 0: bad base64 in data: URI".into(),
            ),
            (
                GltfError::BufferShort {
                    buffer: 0,
                    declared: 16,
                    len: 8,
                },
                "buffer 0: byteLength is 16 but only 8 bytes are there".into(),
            ),
            (
                GltfError::Accessor(accessor()),
                "inverseBindMatrices (accessor 4): matrix 0 is not finite".into(),
            ),
            (GltfError::NoScene, "the file has no scene to draw".into()),
            (
                GltfError::NoDefaultScene(2),
                "default scene 2 does not exist".into(),
            ),
            (GltfError::NoSuchNode(5), "node 5 does not exist".into()),
            (
                GltfError::NotAForest(5),
                "node 5 is reached twice: the node graph is not a forest".into(),
            ),
            (GltfError::TooManyNodes, "more than 65536 nodes".into()),
            (
                GltfError::NodeTransform(3),
                "node 3: the transform is not finite".into(),
            ),
            (GltfError::NoSuchSkin(1), "skin 1 does not exist".into()),
            (
                GltfError::InverseBindMatrices {
                    skin: 0,
                    problem: accessor(),
                },
                "skin 0: inverseBindMatrices (accessor 4): matrix 0 is not finite".into(),
            ),
            (
                GltfError::TooFewInverseBindMatrices {
                    skin: 0,
                    matrices: 1,
                    joints: 2,
                },
                "skin 0: 1 inverseBindMatrices for 2 joints".into(),
            ),
            (
                GltfError::NoSuchJoint { skin: 0, joint: 9 },
                "skin 0: joint node 9 does not exist".into(),
            ),
            (GltfError::NoSuchMesh(4), "mesh 4 does not exist".into()),
            (
                GltfError::TooManyPrimitives,
                "more than 16384 primitives".into(),
            ),
            (
                GltfError::InPrimitive {
                    label: "mesh 2 primitive 0".into(),
                    problem: Box::new(GltfError::NotWholePrimitives {
                        indices: 4,
                        mode: "TRIANGLES",
                    }),
                },
                "mesh 2 primitive 0: 4 indices is not a whole number of TRIANGLES".into(),
            ),
            (
                GltfError::NoSuchMaterial(3),
                "material 3 does not exist".into(),
            ),
            (
                GltfError::BaseColorFactor,
                "baseColorFactor is not finite".into(),
            ),
            (
                GltfError::NormalScale(f32::NAN),
                "normalTexture scale NaN is not finite".into(),
            ),
            (
                GltfError::CountMismatch {
                    what: "NORMAL",
                    len: 2,
                    positions: 3,
                },
                "NORMAL has 2 elements, POSITION 3".into(),
            ),
            (
                GltfError::MorphWeight(1),
                "morph weight 1 is not finite".into(),
            ),
            (
                GltfError::JointPastSkin {
                    vertex: 0,
                    joint: 2,
                    joints: 2,
                },
                "vertex 0: joint 2 is past the skin's 2 joints".into(),
            ),
            (
                GltfError::IndexOutOfRange {
                    index: 7,
                    at: 2,
                    vertices: 3,
                },
                "index 7 (at position 2) is out of range: there are 3 vertices".into(),
            ),
            (
                GltfError::TooManyVertices,
                "more than 67108864 vertices in all".into(),
            ),
            (
                GltfError::PositionTooFar {
                    vertex: 1,
                    position: glam::Vec3::new(2e16, 0.0, 0.0),
                },
                format!(
                    "vertex 1: its transformed position {} is beyond ±1e16",
                    glam::Vec3::new(2e16, 0.0, 0.0)
                ),
            ),
            (
                GltfError::TexcoordTooFar {
                    vertex: 0,
                    set: "TEXCOORD_0",
                },
                "vertex 0: TEXCOORD_0 is beyond ±1e16".into(),
            ),
            (GltfError::NoSuchImage(2), "image 2 does not exist".into()),
            (
                GltfError::ImageWithoutSource(2),
                "image 2 has neither uri nor bufferView".into(),
            ),
            (
                GltfError::ImageUri {
                    image: 1,
                    problem: UriError::NotBase64,
                },
                "image 1: only base64 data: URIs are supported".into(),
            ),
            (
                GltfError::ImageView {
                    image: 1,
                    problem: ViewError::Missing(6),
                },
                "image 1: bufferView 6 does not exist".into(),
            ),
            (
                GltfError::ImageRefused {
                    image: 0,
                    problem: ImageRefused::TooLarge(too_large),
                },
                format!("image 0: {too_large_text} (at most 16384x16384 pixels)"),
            ),
            (
                GltfError::EmissiveFactor,
                "emissiveFactor is not finite".into(),
            ),
            (
                GltfError::EmissiveStrength(gltf::json::Value::from("\u{1b}")),
                "KHR_materials_emissive_strength: emissiveStrength \"\\u001b\" is not a finite number ≥ 0"
                    .into(),
            ),
            (
                GltfError::OcclusionStrength(f32::INFINITY),
                "occlusionTexture strength inf is not finite".into(),
            ),
            (
                GltfError::MetallicRoughnessFactor,
                "metallicFactor or roughnessFactor is not finite".into(),
            ),
            (
                GltfError::Ior(gltf::json::Value::from(0.5)),
                "KHR_materials_ior: ior 0.5 is neither 0 nor a finite number ≥ 1".into(),
            ),
            (
                GltfError::SpecularGlossinessFactor,
                "KHR_materials_pbrSpecularGlossiness: diffuseFactor, specularFactor or \
                 glossinessFactor is not finite"
                    .into(),
            ),
            (
                GltfError::TextureTransformNotFinite,
                "KHR_texture_transform has a value that is not finite".into(),
            ),
            (
                GltfError::BadTextureTransform(transform),
                "bad KHR_texture_transform: offset\\u{1b}".into(),
            ),
            (GltfError::NoSuchTexture(3), "texture 3 does not exist".into()),
            (
                GltfError::WebpSource {
                    texture: 1,
                    value: gltf::json::Value::from(-2),
                },
                "texture 1: EXT_texture_webp: source -2 is not an image index".into(),
            ),
            (
                GltfError::NoSuchSampler {
                    texture: 3,
                    sampler: 1,
                },
                "texture 3: sampler 1 does not exist".into(),
            ),
            (
                GltfError::NormalImage {
                    image: 2,
                    problem: TextureError::ZeroSize {
                        width: 0,
                        height: 4,
                    },
                },
                "normal image 2: normal map has zero size (0x4)".into(),
            ),
        ];
        for (error, expected) in cases {
            assert_eq!(error.to_string(), expected);
        }
    }
}
