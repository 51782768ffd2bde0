//! glTF 2.0 models (`.glb`, or `.gltf` with external or `data:` buffers and images) as lit meshes.
//!
//! What is drawn: every triangle-list primitive (indexed or not) of the default scene, with its node
//! transforms baked into the vertices (objects carry no transform), POSITION, NORMAL, TANGENT and
//! TEXCOORD_0, and the material's base colour (factor × sRGB texture) and `normalTexture` (with its
//! `scale`). Y-up glTF data becomes tessera's Z-up world by +90° about X: the inverse of the −90° that
//! `scene::export` puts on each node, so an exported file loads back to the exact vertices it came from.
//!
//! Images are PNG or JPEG (baseline and progressive). An image that cannot be decoded (another
//! format, or damaged data) is one warning naming it, and every texture that uses it falls back to
//! none (the base colour factor alone, the vertex normals): the primitive is still drawn.
//!
//! Morph targets are applied at their default weights (POSITION and NORMAL deltas), with one
//! warning that animation is not played.
//!
//! Texture coordinate sets and `KHR_texture_transform` are applied to the mesh's coordinates
//! ([`uv`]): one set and transform per primitive.
//!
//! What is not drawn: primitive modes other than TRIANGLES, skins, vertex colours, textures of
//! one primitive that disagree on coordinates, and files requiring unsupported extensions. Each such
//! primitive (or file) is skipped and named in one warning line: drawing it without what it asks
//! for would draw it wrong. Per primitive the loader keeps `doubleSided`, `alphaMode` /
//! `alphaCutoff`, each texture's sampler (filters, mip mode, wrap per axis), `KHR_materials_unlit`
//! the metallic-roughness factors as Blinn-Phong terms ([`blinn_phong_of`]), and emission and
//! occlusion baked into textures ([`baked`]). The metallic-roughness texture is ignored.
//! docs/gltf.md is the user's view.
//!
//! The file is untrusted: [`access`] checks every number before reading, and nothing here indexes
//! the document without `get`, so a malformed file is an error, never a panic.
//!
//! Order of work per primitive: read and bounds-check → bake the node transform → compute missing
//! normals (area-weighted, see `geometry::tangents`) → generate missing tangents where a normal map
//! needs them (MikkTSpace or Lengyel). Under a mirroring node (negative determinant) glTF's front faces
//! are the clockwise ones: each triangle's winding is reversed while baking, so front faces stay
//! counter-clockwise for the renderer, and normals generated afterwards point to the front; tangents
//! read from the file have their `w` flipped, as the mirror flips the frame's handedness.
//!
//! `doubleSided` is kept per primitive: false (also without a material) culls back faces, true draws
//! them lit with the normal reversed.

pub mod access;
pub mod baked;
pub mod uv;

use access::Expect;
use glam::{Mat3, Mat4, Quat, Vec3, Vec4};
use gltf::json::accessor::{ComponentType, Type};
use gltf::json::mesh::{Mode, Semantic};
use gltf::json::validation::Checked;
use gltf::json::Root;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::input_file::{self, MAX_IMAGE_DIMENSION};
use super::normal_source::{NormalMapSpec, NormalSource, StorageFormat};
use crate::geometry::tangents::{
    area_weighted_normals, generate_tangents, normalize_robust, TangentMethod,
};
use crate::geometry::{Mesh, Vertex};
use crate::render::material::{BaseColorDesc, Filter, Sampling, Wrap};
use crate::render::{Alpha, AlphaMode};
use crate::texture::{DecodeOptions, MipChain, NormalMap};

/// Extensions a file may require and still be drawn right.
pub const SUPPORTED_REQUIRED_EXTENSIONS: &[&str] = &["KHR_materials_unlit"];

/// Most nodes visited and primitives drawn per file: more is an absurd file, not a model.
pub const MAX_NODES: usize = 1 << 16;
pub const MAX_PRIMITIVES: usize = 1 << 14;
/// Largest coordinate accepted (positions after the node transform, texture coordinates).
pub const MAX_COORDINATE: f32 = 1e16;
/// Most vertices over all drawn primitives of one file.
pub const MAX_TOTAL_VERTICES: usize = 1 << 26;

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

/// One primitive: a world-space (Z-up) mesh with its material.
#[derive(Clone, Debug)]
pub struct GltfPrimitive {
    /// "mesh M primitive P" (tessera builds `gltf` without names).
    pub label: String,
    pub mesh: Mesh,
    /// Linear RGBA; alpha is ignored (drawn opaque).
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
    /// Metallic-roughness as Blinn-Phong terms ([`blinn_phong_of`]); `None` for a primitive
    /// without a material, which takes the scene object's terms.
    pub lit: Option<BlinnPhongTerms>,
    /// `KHR_materials_unlit`: the base colour is drawn as it is, without lighting.
    pub unlit: bool,
    /// `emissiveFactor` × `emissiveTexture` (see `baked`); `None` where the factor is black.
    pub emissive: Option<BaseColorDesc>,
    /// `occlusionTexture` with its strength baked in (see `baked`).
    pub occlusion: Option<BaseColorDesc>,
}

/// What a metallic-roughness material becomes in the lecture's Blinn-Phong model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BlinnPhongTerms {
    /// Multiplies the albedo: a metal reflects no diffuse light.
    pub diffuse: f32,
    pub specular: f32,
    pub shininess: f32,
}

/// glTF metallic-roughness (the factors, times the mean of `metallicRoughnessTexture` where there
/// is one: it is not sampled per pixel) as Blinn-Phong, with α = roughness²:
///
/// - shininess `s = 2 / α² − 2`, clamped to [1, 1024]: the Blinn-Phong exponent whose lobe
///   matches a Beckmann distribution of roughness α (Walter et al. 2007);
/// - specular `F0 · (s + 8) / 8` with `F0 = 0.04 + 0.96 · metallic`: normalised Blinn-Phong
///   (its lobe integrates to F0 whatever the exponent), with the dielectric 4 % reflectance;
///   tessera's highlight is white, so a metal's tint is lost;
/// - diffuse `1 − metallic` (the light a metal reflects is all in the highlight).
pub fn blinn_phong_of(metallic: f32, roughness: f32) -> BlinnPhongTerms {
    let (metallic, roughness) = (metallic.clamp(0.0, 1.0), roughness.clamp(0.0, 1.0));
    let alpha = roughness * roughness;
    let shininess = if alpha > 0.0 {
        (2.0 / (alpha * alpha) - 2.0).clamp(1.0, 1024.0)
    } else {
        1024.0
    };
    let f0 = 0.04 + 0.96 * metallic;
    BlinnPhongTerms {
        diffuse: 1.0 - metallic,
        specular: f0 * (shininess + 8.0) / 8.0,
        shininess,
    }
}

/// Skip reasons ("mesh 2 primitive 0: mode Lines (only TRIANGLES)") grouped by reason, one line
/// each in order of first appearance, with a count and at most three places: "mode Lines (only
/// TRIANGLES) [4×: mesh 2 primitive 0, mesh 2 primitive 1, mesh 5 primitive 0 and 1 more]".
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

/// [`load`]'s whole error when the model file itself does not exist.
pub const NOT_FOUND: &str = "not found";

/// Loads `path`. The error is one line without the file name (callers prefix it).
pub fn load(path: &Path, options: &GltfOptions) -> Result<GltfModel, String> {
    let bytes = input_file::read(path).map_err(|problem| match problem {
        input_file::InputError::NotFound => NOT_FOUND.to_string(),
        _ => problem.to_string(),
    })?;
    let base_dir = path.parent().unwrap_or(Path::new(""));
    load_bytes(&bytes, base_dir, options)
}

/// Loads a model from its bytes; external files resolve against `base_dir`. The error and each
/// skip reason are one line: control characters in the URIs and names they quote are escaped.
pub fn load_bytes(
    bytes: &[u8],
    base_dir: &Path,
    options: &GltfOptions,
) -> Result<GltfModel, String> {
    let one_line = |s: &str| input_file::escape_controls(s).into_owned();
    let mut model = parse(bytes, base_dir, options).map_err(|e| one_line(&e))?;
    for why in model.skipped.iter_mut().chain(&mut model.warnings) {
        *why = one_line(why);
    }
    Ok(model)
}

fn parse(bytes: &[u8], base_dir: &Path, options: &GltfOptions) -> Result<GltfModel, String> {
    let container = access::container(bytes)?;
    let root = Root::from_slice(container.json).map_err(|e| format!("bad glTF JSON: {e}"))?;
    if !root.asset.version.starts_with("2.") {
        return Err(format!(
            "glTF version {} is not supported (only 2.x)",
            root.asset.version
        ));
    }
    let unsupported: Vec<&str> = root
        .extensions_required
        .iter()
        .map(String::as_str)
        .filter(|e| !SUPPORTED_REQUIRED_EXTENSIONS.contains(e))
        .collect();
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
    let buffers = access::load_buffers(&root, container.bin, base_dir, &mut files)?;
    let mut loader = Loader {
        root: &root,
        buffers: &buffers,
        base_dir,
        options,
        images: HashMap::new(),
        base_colors: HashMap::new(),
        normal_maps: HashMap::new(),
        emissives: HashMap::new(),
        morphed: false,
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
    loader.scene()?;
    if loader.morphed || !root.animations.is_empty() {
        loader.out.warnings.push(
            "animation is not played: morph targets are drawn at their default weights".into(),
        );
    }
    Ok(loader.out)
}

/// A decoded image, or `None` where it cannot be decoded (its textures fall back to none).
type DecodedImage = Option<Arc<image::DynamicImage>>;

struct Loader<'a> {
    root: &'a Root,
    buffers: &'a [Vec<u8>],
    base_dir: &'a Path,
    options: &'a GltfOptions,
    /// Decoded once per image index, however many materials use it.
    images: HashMap<usize, DecodedImage>,
    /// Built once per image index: mip-mapped base colours and normal maps (an image used
    /// both ways gets both; the sRGB and the vector interpretation differ).
    base_colors: HashMap<usize, BaseColorDesc>,
    normal_maps: HashMap<usize, Arc<NormalMapSpec>>,
    /// Baked once per (image, factor) and (image, strength).
    emissives: HashMap<(usize, [u32; 3]), BaseColorDesc>,
    /// Some drawn primitive has morph targets (for the one warning about animation).
    morphed: bool,
    occlusions: HashMap<(usize, u32), BaseColorDesc>,
    out: GltfModel,
    total_vertices: usize,
    /// Memory-budget reservations for what lives until the model is loaded (decoded images).
    held: Vec<crate::scene::budget::Reservation>,
}

/// A primitive that cannot be drawn right: skipped with this reason.
struct Skip(String);

impl Loader<'_> {
    /// Walks the default scene's node trees, iteratively (no recursion a file could overflow).
    fn scene(&mut self) -> Result<(), String> {
        let root = self.root;
        if root.scenes.is_empty() {
            return Err("the file has no scene to draw".into());
        }
        let index = root.scene.map_or(0, |s| s.value());
        let scene = root
            .scenes
            .get(index)
            .ok_or_else(|| format!("default scene {index} does not exist"))?;
        // +90° about X: glTF's +Y up becomes tessera's +Z up.
        let y_up_to_z_up = Mat4::from_rotation_x(std::f32::consts::FRAC_PI_2);
        let mut visited = vec![false; root.nodes.len()];
        let mut stack: Vec<(usize, Mat4)> = scene
            .nodes
            .iter()
            .rev()
            .map(|n| (n.value(), y_up_to_z_up))
            .collect();
        let mut count = 0usize;
        while let Some((n, parent)) = stack.pop() {
            let node = root
                .nodes
                .get(n)
                .ok_or_else(|| format!("node {n} does not exist"))?;
            if std::mem::replace(&mut visited[n], true) {
                return Err(format!(
                    "node {n} is reached twice: the node graph is not a forest"
                ));
            }
            count += 1;
            if count > MAX_NODES {
                return Err(format!("more than {MAX_NODES} nodes"));
            }
            let world = parent * local_matrix(node).map_err(|e| format!("node {n}: {e}"))?;
            if let Some(mesh) = node.mesh {
                if node.skin.is_some() {
                    self.out
                        .skipped
                        .push(format!("node {n}: skinned meshes are not supported"));
                } else {
                    self.mesh(mesh.value(), world, node.weights.as_deref())?;
                }
            }
            for child in node.children.iter().flatten().rev() {
                stack.push((child.value(), world));
            }
        }
        Ok(())
    }

    /// `weights`: the node's morph weights, which take precedence over the mesh's.
    fn mesh(&mut self, m: usize, world: Mat4, weights: Option<&[f32]>) -> Result<(), String> {
        let mesh = self
            .root
            .meshes
            .get(m)
            .ok_or_else(|| format!("mesh {m} does not exist"))?;
        for p in 0..mesh.primitives.len() {
            if self.out.primitives.len() >= MAX_PRIMITIVES {
                return Err(format!("more than {MAX_PRIMITIVES} primitives"));
            }
            let label = format!("mesh {m} primitive {p}");
            match self.primitive(m, p, world, weights) {
                Ok(Ok(primitive)) => self
                    .out
                    .primitives
                    .push(GltfPrimitive { label, ..primitive }),
                Ok(Err(Skip(why))) => self.out.skipped.push(format!("{label}: {why}")),
                Err(e) => return Err(format!("{label}: {e}")),
            }
        }
        Ok(())
    }

    /// `Err`: the file is malformed. `Ok(Err(Skip))`: valid, but not something tessera draws right.
    fn primitive(
        &mut self,
        m: usize,
        p: usize,
        world: Mat4,
        weights: Option<&[f32]>,
    ) -> Result<Result<GltfPrimitive, Skip>, String> {
        let root = self.root;
        let prim = &root.meshes[m].primitives[p];
        macro_rules! skip {
            ($($t:tt)*) => { return Ok(Err(Skip(format!($($t)*)))) };
        }
        match prim.mode {
            Checked::Valid(Mode::Triangles) => {}
            Checked::Valid(mode) => skip!("mode {mode:?} (only TRIANGLES)"),
            Checked::Invalid => skip!("unknown primitive mode"),
        }
        let mut attr = HashMap::new();
        for (semantic, accessor) in &prim.attributes {
            match semantic {
                Checked::Valid(Semantic::Colors(i)) => {
                    skip!("vertex colours (COLOR_{i}) are not supported")
                }
                Checked::Valid(s) => {
                    attr.insert(s.clone(), accessor.value());
                }
                // Application-specific ("_NAME") or unknown: nothing tessera would use.
                Checked::Invalid => {}
            }
        }
        let Some(&positions_at) = attr.get(&Semantic::Positions) else {
            skip!("no POSITION attribute");
        };

        // The material first: a texture on another coordinate set or in an unsupported image
        // format skips the primitive before any vertex work.
        let material = match prim.material.map(|i| i.value()) {
            None => None,
            Some(i) => Some(
                root.materials
                    .get(i)
                    .ok_or_else(|| format!("material {i} does not exist"))?,
            ),
        };
        let factor = material.map_or([1.0; 4], |mat| {
            mat.pbr_metallic_roughness.base_color_factor.0
        });
        let base_color_factor = Vec4::from_array(factor);
        if !base_color_factor.is_finite() {
            return Err("baseColorFactor is not finite".into());
        }
        // One coordinate set and transform for all the primitive's textures (see `uv`).
        let readings = match material {
            Some(mat) => uv::texture_readings(mat)?,
            None => Vec::new(),
        };
        let (uv_set, uv_transform) = match readings.first() {
            None => (0, uv::UvTransform::IDENTITY),
            Some(&(_, set, transform)) => {
                if let Some((what, other, _)) = readings
                    .iter()
                    .find(|(_, s, t)| (*s, *t) != (set, transform))
                {
                    skip!(
                        "its {what} texture reads TEXCOORD_{other} or a KHR_texture_transform unlike its {} texture (tessera applies one per primitive)",
                        readings[0].0
                    );
                }
                if !attr.contains_key(&Semantic::TexCoords(set)) {
                    skip!(
                        "its {} texture needs TEXCOORD_{set}, which it lacks",
                        readings[0].0
                    );
                }
                (set, transform)
            }
        };
        let base_info = material.and_then(|mat| {
            mat.pbr_metallic_roughness
                .base_color_texture
                .as_ref()
                .map(|t| (t.index.value(), t.tex_coord))
        });
        let normal_info = material.and_then(|mat| {
            mat.normal_texture
                .as_ref()
                .map(|t| (t.index.value(), t.tex_coord, t.scale))
        });
        // An image that cannot be decoded leaves its texture out (warned once per image).
        let base_color = match base_info {
            None => None,
            Some((t, _)) => {
                let sampling = self.sampling(t)?;
                self.base_color(t)?
                    .map(|desc| BaseColorDesc { sampling, ..desc })
            }
        };
        let has_uv = attr.contains_key(&Semantic::TexCoords(uv_set));
        let (emissive, occlusion) = match material {
            Some(mat) => (self.emissive(mat, has_uv)?, self.occlusion(mat, has_uv)?),
            None => (None, None),
        };
        let normal_sampling = match normal_info {
            Some((t, _, _)) => self.sampling(t)?,
            None => Sampling::default(),
        };
        let (normal_map, normal_scale) = match normal_info {
            None => (None, 1.0),
            Some((t, _, scale)) => {
                if !scale.is_finite() {
                    return Err(format!("normalTexture scale {scale} is not finite"));
                }
                (self.normal_map(t)?, scale)
            }
        };

        // Its cost, from the accessors' counts, before any of it is read (a count past the
        // accessor limit is left to the reader to report as malformed).
        let count = |at: usize| {
            root.accessors
                .get(at)
                .map(|a| a.count.0)
                .filter(|&c| c <= access::MAX_ACCESSOR_COUNT)
                .unwrap_or(0)
        };
        let _working = crate::scene::cost::reserve_gltf_primitive(
            count(positions_at),
            prim.indices
                .map_or(count(positions_at), |at| count(at.value())),
        )?;

        // Vertex data, every accessor checked.
        let f32_only: &[ComponentType] = &[ComponentType::F32];
        let read = |at: usize, what, types: &'static [Type], components| {
            access::read_accessor(
                root,
                self.buffers,
                at,
                &Expect {
                    what,
                    types,
                    components,
                    normalized_ints: true,
                },
            )
        };
        let positions = read(positions_at, "POSITION", &[Type::Vec3], f32_only)?;
        let n = positions.len();
        let same_count = |what: &str, v: &Vec<[f32; 4]>| {
            if v.len() == n {
                Ok(())
            } else {
                Err(format!("{what} has {} elements, POSITION {n}", v.len()))
            }
        };
        let normals = match attr.get(&Semantic::Normals) {
            Some(&at) => Some(read(at, "NORMAL", &[Type::Vec3], f32_only)?),
            None => None,
        };
        let tangents = match attr.get(&Semantic::Tangents) {
            Some(&at) => Some(read(at, "TANGENT", &[Type::Vec4], f32_only)?),
            None => None,
        };
        let uv_name = ["TEXCOORD_0", "TEXCOORD_1", "TEXCOORD_2", "TEXCOORD_3"]
            .get(uv_set as usize)
            .copied()
            .unwrap_or("TEXCOORD_n");
        let texcoords = match attr.get(&Semantic::TexCoords(uv_set)) {
            Some(&at) => Some(read(
                at,
                uv_name,
                &[Type::Vec2],
                &[ComponentType::F32, ComponentType::U8, ComponentType::U16],
            )?),
            None => None,
        };
        let texcoords = texcoords.map(|uvs| {
            uvs.into_iter()
                .map(|t| {
                    let [u, v] = uv_transform.apply([t[0], t[1]]);
                    [u, v, 0.0, 0.0]
                })
                .collect::<Vec<_>>()
        });
        for (what, v) in [
            ("NORMAL", &normals),
            ("TANGENT", &tangents),
            (uv_name, &texcoords),
        ] {
            if let Some(v) = v {
                same_count(what, v)?;
            }
        }
        // Morph targets at their default weights (the node's, else the mesh's, else 0): the
        // shape every viewer shows without animation. Normal deltas are renormalised below.
        let (mut positions, mut normals) = (positions, normals);
        let targets = prim.targets.as_deref().unwrap_or(&[]);
        if !targets.is_empty() {
            self.morphed = true;
            let weights = weights.or(root.meshes[m].weights.as_deref());
            for (i, target) in targets.iter().enumerate() {
                let w = weights.and_then(|w| w.get(i)).copied().unwrap_or(0.0);
                if !w.is_finite() {
                    return Err(format!("morph weight {i} is not finite"));
                }
                if w == 0.0 {
                    continue;
                }
                let add = |at: usize, what: &'static str, to: &mut Vec<[f32; 4]>| {
                    let delta = read(at, what, &[Type::Vec3], f32_only)?;
                    same_count(what, &delta)?;
                    for (v, d) in to.iter_mut().zip(&delta) {
                        for c in 0..3 {
                            v[c] += w * d[c];
                        }
                    }
                    Ok::<(), String>(())
                };
                if let Some(at) = target.positions {
                    add(at.value(), "morph target POSITION", &mut positions)?;
                }
                if let (Some(at), Some(normals)) = (target.normals, normals.as_mut()) {
                    add(at.value(), "morph target NORMAL", normals)?;
                }
            }
        }
        let mut indices = match prim.indices {
            Some(at) => {
                let indices = access::read_indices(root, self.buffers, at.value())?;
                if let Some((k, &i)) = indices.iter().enumerate().find(|(_, &i)| i as usize >= n) {
                    return Err(format!(
                        "index {i} (at position {k}) is out of range: there are {n} vertices"
                    ));
                }
                indices
            }
            None => (0..n as u32).collect(),
        };
        if indices.len() % 3 != 0 {
            return Err(format!(
                "{} indices is not a whole number of triangles",
                indices.len()
            ));
        }
        self.total_vertices += n;
        if self.total_vertices > MAX_TOTAL_VERTICES {
            return Err(format!("more than {MAX_TOTAL_VERTICES} vertices in all"));
        }

        // Bake the node transform: positions by M, normals by its inverse transpose, tangents by M
        // (with w flipped where M mirrors).
        let linear = Mat3::from_mat4(world);
        let det = linear.determinant();
        if !det.is_finite() || det.abs() < 1e-12 {
            skip!("its node transform is singular (determinant {det})");
        }
        if det < 0.0 {
            // glTF: a negative determinant makes clockwise the front; the renderer's front is
            // counter-clockwise.
            for triangle in indices.chunks_exact_mut(3) {
                triangle.swap(1, 2);
            }
        }
        let normal_matrix = linear.inverse().transpose();
        let w_sign = det.signum();
        let world_positions: Vec<Vec3> = positions
            .iter()
            .map(|p| world.transform_point3(Vec3::new(p[0], p[1], p[2])))
            .collect();
        // Beyond ±1e16 an f32 scene is meaningless, and the normal and tangent generators' squared
        // lengths would overflow to infinity: refuse such data rather than feed it to them.
        let sane = |v: &[f32]| v.iter().all(|c| c.abs() <= MAX_COORDINATE);
        if let Some(i) = world_positions.iter().position(|p| !sane(&p.to_array())) {
            return Err(format!(
                "vertex {i}: its transformed position {} is beyond ±{MAX_COORDINATE:e}",
                world_positions[i]
            ));
        }
        if let Some(i) = texcoords.iter().flatten().position(|t| !sane(&t[..2])) {
            return Err(format!(
                "vertex {i}: {uv_name} is beyond ±{MAX_COORDINATE:e}"
            ));
        }
        // glTF: without normals, compute them and ignore any tangents.
        let (world_normals, tangents) = match &normals {
            Some(normals) => (
                normals
                    .iter()
                    .map(|v| {
                        normalize_robust(normal_matrix * Vec3::new(v[0], v[1], v[2]))
                            .unwrap_or(Vec3::Z)
                    })
                    .collect(),
                tangents,
            ),
            None => (area_weighted_normals(&world_positions, &indices), None),
        };
        let file_tangents = tangents.is_some();
        let vertices = (0..n)
            .map(|i| {
                let normal: Vec3 = world_normals[i];
                let tangent = match &tangents {
                    Some(t) => {
                        let [x, y, z, w] = t[i];
                        let dir = normalize_robust(linear * Vec3::new(x, y, z))
                            .unwrap_or_else(|| normal.any_orthonormal_vector());
                        let w = if w < 0.0 { -1.0 } else { 1.0 } * w_sign;
                        dir.extend(w).to_array()
                    }
                    // Unused without a normal map; filled in below where one needs it.
                    None => normal.any_orthonormal_vector().extend(1.0).to_array(),
                };
                Vertex {
                    position: world_positions[i].to_array(),
                    normal: normal.to_array(),
                    tangent,
                    texcoord: texcoords.as_ref().map_or([0.0; 2], |t| [t[i][0], t[i][1]]),
                }
            })
            .collect();
        let mut mesh = Mesh { vertices, indices };
        if normal_map.is_some() && !file_tangents {
            let (generated, ok) = generate_tangents(&mesh, self.options.tangents);
            if !ok {
                log::warn!("MikkTSpace failed on mesh {m} primitive {p}; using Lengyel's tangents");
            }
            mesh = generated;
        }
        Ok(Ok(GltfPrimitive {
            label: String::new(),
            mesh,
            base_color_factor,
            base_color,
            normal_map,
            normal_scale,
            normal_sampling,
            file_tangents,
            double_sided: material.is_some_and(|m| m.double_sided),
            lit: match material {
                Some(m) => {
                    let pbr = &m.pbr_metallic_roughness;
                    let [metal, rough] = match &pbr.metallic_roughness_texture {
                        Some(t) => self.mean_metal_rough(t.index.value())?,
                        None => [1.0, 1.0],
                    };
                    Some(blinn_phong_of(
                        pbr.metallic_factor.0 * metal,
                        pbr.roughness_factor.0 * rough,
                    ))
                }
                None => None,
            },
            unlit: material
                .and_then(|m| m.extensions.as_ref())
                .is_some_and(|e| e.others.contains_key("KHR_materials_unlit")),
            emissive,
            occlusion,
            alpha: Alpha {
                mode: match material.map(|m| (&m.alpha_mode, m.alpha_cutoff)) {
                    Some((Checked::Valid(gltf::json::material::AlphaMode::Mask), cutoff)) => {
                        AlphaMode::Mask {
                            cutoff: cutoff.map_or(0.5, |c| c.0),
                        }
                    }
                    Some((Checked::Valid(gltf::json::material::AlphaMode::Blend), _)) => {
                        AlphaMode::Blend
                    }
                    _ => AlphaMode::Opaque,
                },
                factor: base_color_factor.w,
            },
        }))
    }

    /// The decoded image of texture `t`: `Err` for a malformed file, `Ok(None)` for an image that
    /// cannot be decoded, which is warned about the first time it is asked for.
    fn texture_image(&mut self, t: usize) -> Result<DecodedImage, String> {
        let texture = self
            .root
            .textures
            .get(t)
            .ok_or_else(|| format!("texture {t} does not exist"))?;
        let i = texture.source.value();
        if let Some(done) = self.images.get(&i) {
            return Ok(done.clone());
        }
        let image = self
            .root
            .images
            .get(i)
            .ok_or_else(|| format!("texture {t}: image {i} does not exist"))?;
        let bytes = match (&image.uri, image.buffer_view) {
            (Some(uri), _) => access::resolve_uri(uri, self.base_dir, &mut self.out.files)
                .map_err(|e| format!("image {i}: {e}"))?,
            (None, Some(view)) => access::view_bytes(self.root, self.buffers, view.value())
                .map_err(|e| format!("image {i}: {e}"))?
                .to_vec(),
            (None, None) => return Err(format!("image {i} has neither uri nor bufferView")),
        };
        if let Ok((size, decoded_bytes)) = input_file::image_size(&bytes) {
            let held = crate::scene::cost::reserve_gltf_image(i, size, decoded_bytes)?;
            self.held.push(held);
        }
        let decoded = match decode_image(&bytes).map_err(|e| format!("image {i}: {e}"))? {
            Ok(image) => Some(Arc::new(image)),
            Err(why) => {
                let name = match (&image.uri, image.buffer_view) {
                    (Some(uri), _) if uri.starts_with("data:") => "a data: URI".to_string(),
                    (Some(uri), _) => input_file::quoted(uri),
                    (None, view) => format!("bufferView {}", view.map_or(0, |v| v.value())),
                };
                self.out.warnings.push(format!(
                    "image {i} ({name}) cannot be decoded: {why}; its textures are left out"
                ));
                None
            }
        };
        self.images.insert(i, decoded.clone());
        Ok(decoded)
    }

    /// The material's emission: its factor times its texture (a texture whose coordinates the
    /// primitive lacks, or an image that cannot be decoded, leaves the factor alone).
    fn emissive(
        &mut self,
        mat: &gltf::json::Material,
        has_uv: bool,
    ) -> Result<Option<BaseColorDesc>, String> {
        let factor = mat.emissive_factor.0;
        if !factor.iter().all(|c| c.is_finite()) {
            return Err("emissiveFactor is not finite".into());
        }
        if factor == [0.0; 3] {
            return Ok(None);
        }
        let texture = match &mat.emissive_texture {
            Some(info) if has_uv => {
                let t = info.index.value();
                let key = (self.image_of(t)?, factor.map(f32::to_bits));
                if let Some(done) = self.emissives.get(&key) {
                    return Ok(Some(BaseColorDesc {
                        sampling: self.sampling(t)?,
                        ..done.clone()
                    }));
                }
                match self.texture_image(t)? {
                    Some(image) => {
                        let desc = baked::emissive(factor, Some(&image.to_rgba8()));
                        self.emissives.insert(key, desc.clone());
                        return Ok(Some(BaseColorDesc {
                            sampling: self.sampling(t)?,
                            ..desc
                        }));
                    }
                    None => None,
                }
            }
            Some(info) => {
                self.out.warnings.push(format!(
                    "an emissiveTexture on TEXCOORD_{} is drawn as its factor alone",
                    info.tex_coord
                ));
                None
            }
            None => None,
        };
        Ok(Some(baked::emissive(factor, texture)))
    }

    /// The material's occlusion texture with its strength baked in (left out, with a warning,
    /// where the primitive lacks its coordinates).
    fn occlusion(
        &mut self,
        mat: &gltf::json::Material,
        has_uv: bool,
    ) -> Result<Option<BaseColorDesc>, String> {
        let Some(info) = &mat.occlusion_texture else {
            return Ok(None);
        };
        if !has_uv {
            self.out.warnings.push(format!(
                "an occlusionTexture on TEXCOORD_{} is left out",
                info.tex_coord
            ));
            return Ok(None);
        }
        let strength = info.strength.0;
        if !strength.is_finite() {
            return Err(format!(
                "occlusionTexture strength {strength} is not finite"
            ));
        }
        let t = info.index.value();
        let sampling = self.sampling(t)?;
        let key = (self.image_of(t)?, strength.to_bits());
        if let Some(done) = self.occlusions.get(&key) {
            return Ok(Some(BaseColorDesc {
                sampling,
                ..done.clone()
            }));
        }
        let Some(image) = self.texture_image(t)? else {
            return Ok(None);
        };
        let desc = baked::occlusion(strength, &image.to_rgba8());
        self.occlusions.insert(key, desc.clone());
        Ok(Some(BaseColorDesc { sampling, ..desc }))
    }

    /// Texture `t`'s image as a base colour, mip-mapped once per image.
    fn base_color(&mut self, t: usize) -> Result<Option<BaseColorDesc>, String> {
        let i = self.image_of(t)?;
        if let Some(done) = self.base_colors.get(&i) {
            return Ok(Some(done.clone()));
        }
        let Some(image) = self.texture_image(t)? else {
            return Ok(None);
        };
        // The RGBA8 copy and its mips, held while they are built (the budget's working set).
        let _working = crate::scene::cost::reserve_base_colour(t, (image.width(), image.height()))?;
        let desc = base_color_desc(&image.to_rgba8());
        self.base_colors.insert(i, desc.clone());
        Ok(Some(desc))
    }

    /// Texture `t`'s image as a normal map, its mip chain built once per image.
    fn normal_map(&mut self, t: usize) -> Result<Option<Arc<NormalMapSpec>>, String> {
        let i = self.image_of(t)?;
        if let Some(done) = self.normal_maps.get(&i) {
            return Ok(Some(done.clone()));
        }
        let Some(image) = self.texture_image(t)? else {
            return Ok(None);
        };
        let spec = Arc::new(self.normal_map_spec(i, &image)?);
        self.normal_maps.insert(i, spec.clone());
        Ok(Some(spec))
    }

    /// Texture `t`'s filters and wrap modes: its sampler's, with glTF's undefined filters as
    /// trilinear and its default wrap REPEAT.
    fn sampling(&self, t: usize) -> Result<Sampling, String> {
        use gltf::json::texture::{MagFilter, MinFilter, WrappingMode};
        let texture = self
            .root
            .textures
            .get(t)
            .ok_or_else(|| format!("texture {t} does not exist"))?;
        let Some(s) = texture.sampler.map(|s| s.value()) else {
            return Ok(Sampling::default());
        };
        let sampler = self
            .root
            .samplers
            .get(s)
            .ok_or_else(|| format!("texture {t}: sampler {s} does not exist"))?;
        let mag = match sampler.mag_filter {
            Some(Checked::Valid(MagFilter::Nearest)) => Filter::Nearest,
            _ => Filter::Linear,
        };
        let (min, mip) = match sampler.min_filter {
            Some(Checked::Valid(MinFilter::Nearest)) => (Filter::Nearest, None),
            Some(Checked::Valid(MinFilter::Linear)) => (Filter::Linear, None),
            Some(Checked::Valid(MinFilter::NearestMipmapNearest)) => {
                (Filter::Nearest, Some(Filter::Nearest))
            }
            Some(Checked::Valid(MinFilter::LinearMipmapNearest)) => {
                (Filter::Linear, Some(Filter::Nearest))
            }
            Some(Checked::Valid(MinFilter::NearestMipmapLinear)) => {
                (Filter::Nearest, Some(Filter::Linear))
            }
            _ => (Filter::Linear, Some(Filter::Linear)),
        };
        let wrap = |mode: &Checked<WrappingMode>| match mode {
            Checked::Valid(WrappingMode::ClampToEdge) => Wrap::ClampToEdge,
            Checked::Valid(WrappingMode::MirroredRepeat) => Wrap::MirroredRepeat,
            _ => Wrap::Repeat,
        };
        Ok(Sampling {
            mag,
            min,
            mip,
            wrap_u: wrap(&sampler.wrap_s),
            wrap_v: wrap(&sampler.wrap_t),
        })
    }

    /// The mean metalness (blue) and roughness (green) of texture `t`'s image, `[1, 1]` (the
    /// factors alone) where it cannot be decoded.
    fn mean_metal_rough(&mut self, t: usize) -> Result<[f32; 2], String> {
        let Some(image) = self.texture_image(t)? else {
            return Ok([1.0, 1.0]);
        };
        let rgb = image.to_rgb8();
        let (mut g, mut b) = (0u64, 0u64);
        for p in rgb.pixels() {
            g += u64::from(p[1]);
            b += u64::from(p[2]);
        }
        let n = (u64::from(rgb.width()) * u64::from(rgb.height())).max(1) as f32 * 255.0;
        Ok([b as f32 / n, g as f32 / n])
    }

    /// The image index texture `t` samples.
    fn image_of(&self, t: usize) -> Result<usize, String> {
        self.root
            .textures
            .get(t)
            .map(|texture| texture.source.value())
            .ok_or_else(|| format!("texture {t} does not exist"))
    }

    fn normal_map_spec(
        &self,
        i: usize,
        image: &image::DynamicImage,
    ) -> Result<NormalMapSpec, String> {
        // glTF normal maps are RGB (Y up, OpenGL convention): no green flip.
        let rgb;
        let image = match image {
            image::DynamicImage::ImageRgb8(_)
            | image::DynamicImage::ImageRgba8(_)
            | image::DynamicImage::ImageRgb16(_)
            | image::DynamicImage::ImageRgba16(_) => image,
            other => {
                rgb = image::DynamicImage::ImageRgb8(other.to_rgb8());
                &rgb
            }
        };
        let _working = super::normal_source::reserve_decode(
            &format!("image {i}"),
            (image.width(), image.height()),
            0,
        )?;
        let map = NormalMap::from_image(
            image,
            DecodeOptions {
                flip_green: false,
                max_dimension: MAX_IMAGE_DIMENSION,
            },
        )
        .map_err(|e| format!("normal image {i}: {e}"))?;
        Ok(NormalMapSpec {
            label: format!("image {i}"),
            source: NormalSource::Chain(MipChain::build(&map).into()),
            format: self.options.normal_format,
            strength: 1.0,
            uv_scale: glam::Vec2::ONE,
            toksvig: self.options.toksvig,
        })
    }
}

/// Decodes with size and allocation limits, so a hostile header cannot ask for gigabytes.
/// `Err`: an image beyond the size limits (the file is refused). `Ok(Err)`: an image this build
/// cannot decode, a format other than PNG and JPEG or damaged data (its textures are left out).
fn decode_image(bytes: &[u8]) -> Result<Result<image::DynamicImage, String>, String> {
    let reader = input_file::image_reader(bytes).map_err(|e| e.to_string())?;
    if reader.format().is_none() {
        // Never the bytes themselves: the file may be anything (a URI allowed outside the
        // model's directory can name any file), and its first bytes are its content.
        return Ok(Err("not an image format tessera decodes (PNG, JPEG)".into()));
    }
    match reader.decode() {
        Ok(image) => Ok(Ok(image)),
        Err(image::ImageError::Unsupported(e)) => {
            Ok(Err(format!("{e} (tessera decodes PNG and JPEG)")))
        }
        Err(e @ image::ImageError::Limits(_)) => Err(format!(
            "{e} (at most {MAX_IMAGE_DIMENSION}x{MAX_IMAGE_DIMENSION} pixels)"
        )),
        Err(e) => Ok(Err(e.to_string())),
    }
}

/// A node's local matrix: `matrix` (column-major) or translation × rotation × scale.
fn local_matrix(node: &gltf::json::Node) -> Result<Mat4, String> {
    let m = match node.matrix {
        Some(m) => Mat4::from_cols_array(&m),
        None => {
            let t = Vec3::from_array(node.translation.unwrap_or([0.0; 3]));
            let r = node.rotation.map_or([0.0, 0.0, 0.0, 1.0], |q| q.0);
            let s = Vec3::from_array(node.scale.unwrap_or([1.0; 3]));
            let q = Quat::from_array(r);
            let q = if q.length_squared() > 0.0 {
                q.normalize()
            } else {
                Quat::IDENTITY
            };
            Mat4::from_scale_rotation_translation(s, q, t)
        }
    };
    if m.is_finite() {
        Ok(m)
    } else {
        Err("the transform is not finite".into())
    }
}

/// sRGB RGBA8 pixels with a full mip chain, each level a 2×2 box filter of the one above done in
/// linear light (averaging sRGB bytes would darken edges between bright and dark texels).
/// Filtered trilinearly: how anisotropically is the device's choice, made in `prepare`.
pub fn base_color_desc(image: &image::RgbaImage) -> BaseColorDesc {
    let (mut w, mut h) = image.dimensions();
    let to_linear = |b: u8| {
        let c = f32::from(b) / 255.0;
        if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        }
    };
    let to_srgb = |c: f32| {
        let c = c.clamp(0.0, 1.0);
        let s = if c <= 0.003_130_8 {
            c * 12.92
        } else {
            1.055 * c.powf(1.0 / 2.4) - 0.055
        };
        (s * 255.0).round() as u8
    };
    let mut levels = vec![image.as_raw().clone()];
    let mut linear: Vec<[f32; 4]> = image
        .pixels()
        .map(|p| {
            [
                to_linear(p[0]),
                to_linear(p[1]),
                to_linear(p[2]),
                f32::from(p[3]) / 255.0,
            ]
        })
        .collect();
    while w > 1 || h > 1 {
        let (nw, nh) = ((w / 2).max(1), (h / 2).max(1));
        let mut next = Vec::with_capacity((nw * nh) as usize);
        for y in 0..nh {
            for x in 0..nw {
                let mut sum = [0.0f32; 4];
                let (x0, y0) = ((2 * x).min(w - 1), (2 * y).min(h - 1));
                let (x1, y1) = ((2 * x + 1).min(w - 1), (2 * y + 1).min(h - 1));
                for (sx, sy) in [(x0, y0), (x1, y0), (x0, y1), (x1, y1)] {
                    let p = linear[(sy * w + sx) as usize];
                    for c in 0..4 {
                        sum[c] += p[c] / 4.0;
                    }
                }
                next.push(sum);
            }
        }
        levels.push(
            next.iter()
                .flat_map(|p| {
                    [
                        to_srgb(p[0]),
                        to_srgb(p[1]),
                        to_srgb(p[2]),
                        (p[3] * 255.0).round() as u8,
                    ]
                })
                .collect(),
        );
        linear = next;
        (w, h) = (nw, nh);
    }
    BaseColorDesc {
        width: image.width(),
        height: image.height(),
        levels: Arc::new(levels),
        max_anisotropy: 1.0,
        sampling: Sampling::default(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base_colour_mips_average_in_linear_light() {
        // Black and white side by side: the 1×1 level is half the light, sRGB 188, not byte 128.
        let image = image::RgbaImage::from_fn(2, 1, |x, _| {
            let v = if x == 0 { 0 } else { 255 };
            image::Rgba([v, v, v, 255])
        });
        let desc = base_color_desc(&image);
        assert_eq!(desc.levels.len(), 2);
        assert_eq!(desc.levels[1], vec![188, 188, 188, 255]);
    }

    #[test]
    fn node_matrix_or_trs() {
        let node: gltf::json::Node = gltf::json::deserialize::from_str(
            r#"{"translation": [1, 2, 3], "scale": [2, 2, 2], "rotation": [0, 0, 0, 2]}"#,
        )
        .expect("node");
        let m = local_matrix(&node).expect("finite");
        // The quaternion is normalised (identity here), then T * R * S.
        assert!(m
            .transform_point3(Vec3::X)
            .abs_diff_eq(Vec3::new(3.0, 2.0, 3.0), 1e-6));
        let node: gltf::json::Node = gltf::json::deserialize::from_str(
            r#"{"matrix": [1,0,0,0, 0,1,0,0, 0,0,1,0, 5,6,7,1]}"#,
        )
        .expect("node");
        let m = local_matrix(&node).expect("finite");
        assert!(m
            .transform_point3(Vec3::ZERO)
            .abs_diff_eq(Vec3::new(5.0, 6.0, 7.0), 0.0));
    }
}
