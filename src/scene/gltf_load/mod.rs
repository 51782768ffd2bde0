//! glTF 2.0 models (`.glb`, or `.gltf` with external or `data:` buffers and images) as lit meshes.
//!
//! What is drawn: every triangle-list primitive (indexed or not) of the default scene, with its node
//! transforms baked into the vertices (an `EXT_mesh_gpu_instancing` node's copies instead keep one
//! mesh and a transform each, `nodes.rs`), POSITION, NORMAL, TANGENT,
//! TEXCOORD_0, TEXCOORD_1 (where a texture reads it) and COLOR_0, and the material's base colour (factor × sRGB texture × vertex colour)
//! and `normalTexture` (with its `scale`). Y-up glTF data becomes tessera's Z-up world by +90° about X: the inverse of the −90° that
//! `scene::export` puts on each node, so an exported file loads back to the exact vertices it came from.
//!
//! Images are PNG, JPEG (baseline and progressive) or WebP (`EXT_texture_webp`). An image that cannot be decoded (another
//! format, or damaged data) is one warning naming it, and every texture that uses it falls back to
//! none (the base colour factor alone, the vertex normals): the primitive is still drawn.
//!
//! Morph targets are applied at their default weights (POSITION and NORMAL deltas), and skins in
//! the rest pose of their joints ([`skin`]), with one warning that animation is not played.
//!
//! Each texture's coordinate set and `KHR_texture_transform` ([`uv`]) travel to the shader, which
//! applies them per fragment; generated tangents follow the normal texture's (`tangent_frames`).
//!
//! What is not drawn: primitive modes other than TRIANGLES, skins whose joints are outside the
//! scene, textures on a coordinate set the primitive lacks (or beyond TEXCOORD_1), and files
//! requiring unsupported extensions. Each such
//! primitive (or file) is skipped and named in one warning line: drawing it without what it asks
//! for would draw it wrong. Per primitive the loader keeps `doubleSided`, `alphaMode` /
//! `alphaCutoff`, each texture's sampler (filters, mip mode, wrap per axis), `KHR_materials_unlit`
//! the metallic-roughness factors as Blinn-Phong terms ([`blinn_phong_of`]), emission (factor ×
//! `KHR_materials_emissive_strength`, unbounded, times the texture), occlusion baked into a
//! texture ([`baked`]) and the metallic-roughness texture, mapped by the same formula per fragment,
//! or in its place `KHR_materials_pbrSpecularGlossiness` (its diffuse colour in the base colour's
//! place, its specular colour and glossiness lit per fragment). Attributes may be stored as
//! `KHR_mesh_quantization`'s integers where the file uses it (`attribute_types`).
//! docs/gltf.md is the user's view.
//!
//! The file is untrusted: [`access`] checks every number before reading, and nothing here indexes
//! the document without `get`, so a malformed file is an error, never a panic.
//!
//! Order of work per primitive: read and bounds-check → every mode as a list of its class
//! (`topology`) → bake the node transform → flat normals where there are none (each triangle
//! corner its own vertex, `topology`) → generate missing tangents where a normal map
//! needs them (MikkTSpace or Lengyel). Under a mirroring node (negative determinant) glTF's front faces
//! are the clockwise ones: each triangle's winding is reversed while baking, so front faces stay
//! counter-clockwise for the renderer, and normals generated afterwards point to the front; tangents
//! read from the file have their `w` flipped, as the mirror flips the frame's handedness.
//!
//! `doubleSided` is kept per primitive: false (also without a material) culls back faces, true draws
//! them lit with the normal reversed.
//!
//! Layout: this file parses the document and holds the `Loader`'s state; its work is split by
//! concern, each an `impl Loader` block: `nodes` (the scene walk, transforms, skins, meshes),
//! `primitive` (attributes into a mesh), `uv` (each texture's coordinates), `tangent_frames`
//! (generated tangents on the normal texture's coordinates), `material` and `texture` (material
//! terms, samplers, mip-mapped images), `images` (encoded bytes and decoding); `model` is what a
//! load returns; `topology` turns the primitive modes into lists and unwelds for flat normals.
//! Under them, `buffers` reads the container, buffers and bufferViews, `meshopt` decodes the
//! compressed bufferViews into plain ones, and `access` reads the accessors; `error` and
//! `access_error` say why a file is refused.

pub mod access;
pub mod access_error;
mod attribute_types;
pub mod baked;
pub mod buffers;
mod error;
mod images;
mod instancing;
mod material;
pub mod meshopt;
mod model;
mod nodes;
mod primitive;
pub mod skin;
mod tangent_frames;
mod texture;
mod topology;
pub mod uv;

pub use error::{GltfError, ImageRefused};
pub use images::decode_images;
use images::DecodedImage;
pub use model::{blinn_phong_of, BlinnPhongTerms, GltfModel, GltfOptions, GltfPrimitive};
pub use texture::base_color_desc;

use gltf::json::Root;
use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

use super::input_file;
use super::normal_source::NormalMapSpec;
use crate::render::material::BaseColorDesc;

/// Extensions a file may require and still be drawn right: the ones tessera reads.
pub const SUPPORTED_REQUIRED_EXTENSIONS: &[&str] = &[
    "KHR_materials_unlit",
    "KHR_materials_emissive_strength",
    "KHR_materials_ior",
    "KHR_materials_specular",
    "KHR_materials_pbrSpecularGlossiness",
    "KHR_mesh_quantization",
    "KHR_texture_transform",
    "EXT_texture_webp",
    "EXT_meshopt_compression",
    "KHR_meshopt_compression",
    instancing::EXTENSION,
];

/// Whether a node or skin transform's linear part is singular relative to its own scale: its
/// determinant not finite, or at most 10⁻⁶ of its columns' lengths multiplied (columns nearly
/// dependent). A small determinant alone is not singular: dequantizing KHR_mesh_quantization's
/// integer positions (as gltfpack writes them) scales each axis by 10⁻⁷ or less, a determinant
/// of 10⁻²⁰ for a map that inverts well.
pub(super) fn nearly_singular(linear: glam::Mat3) -> bool {
    let det = linear.determinant();
    let columns = linear.x_axis.length() * linear.y_axis.length() * linear.z_axis.length();
    !det.is_finite() || det.abs() <= 1e-6 * columns
}

/// A rotation as stored made a unit quaternion (a file's, and quantized ones, are near unit
/// length, not at it); a zero one, which names no rotation, is none. Scaled by its largest
/// component first, so that components near `f32::MAX` do not overflow the length.
pub(super) fn unit_quaternion(q: glam::Quat) -> glam::Quat {
    let largest = glam::Vec4::from(q).abs().max_element();
    if largest > 0.0 {
        (q / largest).normalize()
    } else {
        glam::Quat::IDENTITY
    }
}

/// Most nodes visited and primitives drawn per file: more is an absurd file, not a model.
pub const MAX_NODES: usize = 1 << 16;
pub const MAX_PRIMITIVES: usize = 1 << 14;
/// Largest coordinate accepted (positions after the node transform, texture coordinates).
pub const MAX_COORDINATE: f32 = 1e16;
/// Most vertices over all drawn primitives of one file.
pub const MAX_TOTAL_VERTICES: usize = 1 << 26;
/// Most elements one accessor may have: 2^26 (64 M) is far beyond any real model and keeps a
/// hostile count from turning into a multi-gigabyte allocation.
pub const MAX_ACCESSOR_COUNT: u64 = 1 << 26;
/// Most elements of an accessor without a bufferView (all zeros until its sparse values): a
/// few bytes of JSON must not allocate gigabytes of zeros.
pub const MAX_ZERO_ACCESSOR_COUNT: u64 = 1 << 20;

/// Skip reasons ("mesh 2 primitive 0: its node transform is singular (determinant 0)") grouped by
/// reason, one line each in order of first appearance, with a count and at most three places:
/// "its node transform is singular (determinant 0) [4×: mesh 2 primitive 0, mesh 2 primitive 1,
/// mesh 5 primitive 0 and 1 more]".
pub fn grouped_skips(skipped: &[String]) -> Vec<String> {
    let mut groups: Vec<(&str, Vec<&str>)> = Vec::new();
    for line in skipped {
        let (place, why) = line.split_once(": ").unwrap_or(("", line.as_str()));
        match groups.iter_mut().find(|(w, _)| *w == why) {
            Some((_, places)) => places.push(place),
            None => groups.push((why, vec![place])),
        }
    }
    groups
        .into_iter()
        .map(|(why, places)| {
            let mut list = places
                .iter()
                .take(3)
                .copied()
                .collect::<Vec<_>>()
                .join(", ");
            if places.len() > 3 {
                list += &format!(" and {} more", places.len() - 3);
            }
            format!("{why} [{}×: {list}]", places.len())
        })
        .collect()
}

/// Loads `path`. The error renders as one line without the file name (callers prefix it).
pub fn load(path: &Path, options: &GltfOptions) -> Result<GltfModel, GltfError> {
    let bytes = input_file::read(path).map_err(|problem| match problem {
        input_file::InputError::NotFound => GltfError::NotFound,
        _ => GltfError::Unreadable(problem),
    })?;
    let base_dir = path.parent().unwrap_or(Path::new(""));
    load_bytes(&bytes, base_dir, options)
}

/// Loads a model from its bytes; external files resolve against `base_dir`. The error and each
/// skip reason are one line: control characters in the URIs and names they quote are escaped
/// (the error's variants escape what they quote when displayed).
pub fn load_bytes(
    bytes: &[u8],
    base_dir: &Path,
    options: &GltfOptions,
) -> Result<GltfModel, GltfError> {
    let mut model = parse(bytes, base_dir, options)?;
    for why in model.skipped.iter_mut().chain(&mut model.warnings) {
        *why = input_file::escape_controls(why).into_owned();
    }
    Ok(model)
}

fn parse(bytes: &[u8], base_dir: &Path, options: &GltfOptions) -> Result<GltfModel, GltfError> {
    let container = buffers::container(bytes)?;
    let root = Root::from_slice(container.json).map_err(GltfError::Json)?;
    if !root.asset.version.starts_with("2.") {
        return Err(GltfError::Version(root.asset.version.clone()));
    }
    let unsupported = not_read(&root.extensions_required);
    if !unsupported.is_empty() {
        return Ok(GltfModel {
            primitives: Vec::new(),
            skipped: vec![format!(
                "the whole file: required extensions {} are not supported",
                unsupported.join(", ")
            )],
            warnings: Vec::new(),
            files: Vec::new(),
        });
    }
    let mut files = Vec::new();
    let mut root = root;
    let mut buffers = buffers::load_buffers(&root, container.bin, base_dir, &mut files)?;
    // Compressed views become plain views of buffers holding their decoded bytes, held against
    // the memory budget while the model is read.
    let _decoded = meshopt::decode_views(&mut root, &mut buffers)?;
    let root = root;
    let mut loader = Loader {
        root: &root,
        attribute_types: attribute_types::AttributeTypes::of(&root),
        buffers: &buffers,
        base_dir,
        options,
        images: HashMap::new(),
        base_colors: HashMap::new(),
        metallic_roughness_maps: HashMap::new(),
        normal_maps: HashMap::new(),
        morphed: false,
        skinned: false,
        occlusions: HashMap::new(),
        out: GltfModel {
            primitives: Vec::new(),
            skipped: Vec::new(),
            warnings: Vec::new(),
            files,
        },
        total_vertices: 0,
        held: Vec::new(),
    };
    loader.decode_used_images()?;
    loader.scene()?;
    if let Some(line) = unread_extensions(&root) {
        loader.out.warnings.push(line);
    }
    if loader.morphed || loader.skinned || !root.animations.is_empty() {
        let mut drawn = Vec::new();
        if loader.morphed || !loader.skinned {
            drawn.push("morph targets are drawn at their default weights");
        }
        if loader.skinned {
            drawn.push("skinned meshes in the rest pose of their joints");
        }
        loader
            .out
            .warnings
            .push(format!("animation is not played: {}", drawn.join(", ")));
    }
    Ok(loader.out)
}

/// The names in `extensions` that tessera does not read.
fn not_read(extensions: &[String]) -> Vec<&str> {
    extensions
        .iter()
        .map(String::as_str)
        .filter(|e| !SUPPORTED_REQUIRED_EXTENSIONS.contains(e))
        .collect()
}

/// One warning naming the extensions the file uses (without requiring them) that tessera does
/// not read, so that a model drawn without its clearcoat or its lights says so; `None` where it
/// reads them all. At most five names, each quoted as untrusted text.
fn unread_extensions(root: &Root) -> Option<String> {
    let unread = not_read(&root.extensions_used);
    if unread.is_empty() {
        return None;
    }
    let names: Vec<String> = unread.iter().map(|e| input_file::quoted(e)).collect();
    Some(format!(
        "extensions not read, drawn without them: {}",
        first_few(&names)
    ))
}

/// `items` for a one-line warning: the first five, and a count of the rest ("a, b, c, d, e,
/// and 2 more").
fn first_few(items: &[String]) -> String {
    const SHOWN: usize = 5;
    let mut shown: Vec<&str> = items.iter().take(SHOWN).map(String::as_str).collect();
    let more = items.len().saturating_sub(SHOWN);
    let more = format!("and {more} more");
    if items.len() > SHOWN {
        shown.push(&more);
    }
    shown.join(", ")
}

struct Loader<'a> {
    root: &'a Root,
    /// What the file's vertex attributes may be stored as (`KHR_mesh_quantization`).
    attribute_types: attribute_types::AttributeTypes,
    buffers: &'a [Vec<u8>],
    base_dir: &'a Path,
    options: &'a GltfOptions,
    /// Decoded once per image index, however many materials use it.
    images: HashMap<usize, DecodedImage>,
    /// Built once per image index: mip-mapped base colours and normal maps (an image used
    /// both ways gets both; the sRGB and the vector interpretation differ).
    base_colors: HashMap<usize, BaseColorDesc>,
    metallic_roughness_maps: HashMap<usize, BaseColorDesc>,
    normal_maps: HashMap<usize, Arc<NormalMapSpec>>,
    /// Baked once per (image, strength).
    /// Some drawn primitive has morph targets, or a skin (for the one warning about animation).
    morphed: bool,
    skinned: bool,
    occlusions: HashMap<(usize, u32), BaseColorDesc>,
    out: GltfModel,
    total_vertices: usize,
    /// Memory-budget reservations for what lives until the model is loaded (decoded images).
    held: Vec<crate::scene::budget::Reservation>,
}

/// A primitive that cannot be drawn right: skipped with this reason.
struct Skip(String);

#[cfg(test)]
mod tests {
    use super::nearly_singular;
    use glam::{Mat3, Vec3};

    #[test]
    fn singularity_is_relative_to_the_transforms_own_scale() {
        // gltfpack's dequantization: tiny, but uniform and invertible.
        assert!(!nearly_singular(Mat3::from_diagonal(Vec3::splat(6.1e-5))));
        assert!(!nearly_singular(Mat3::from_diagonal(Vec3::splat(1e-7))));
        // Flattened, or two columns almost the same direction, at any scale.
        assert!(nearly_singular(Mat3::from_diagonal(Vec3::new(
            1.0, 1.0, 0.0
        ))));
        let sheared = Mat3::from_cols(Vec3::X, Vec3::new(1.0, 1e-7, 0.0), Vec3::Z);
        assert!(nearly_singular(sheared * 1e3));
        assert!(nearly_singular(Mat3::from_diagonal(Vec3::splat(f32::NAN))));
    }
}
