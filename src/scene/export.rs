//! glTF 2.0 binary (`.glb`) export of tessellated meshes, for looking at them in any glTF viewer.
//!
//! Layout: one buffer (the GLB's BIN chunk). Each mesh gets five tightly packed buffer views, one per
//! attribute (POSITION, NORMAL, TANGENT, TEXCOORD_0) plus the indices, each view starting on a 4-byte
//! boundary, which is the component size of every accessor here (f32 and u32). Separate views are simpler
//! to get valid than interleaving and let a viewer upload each attribute with one copy.
//!
//! Up axis: tessera's world is Z-up, glTF's is Y-up. The vertex data is written unchanged, in tessera's
//! coordinates, and every node carries a rotation of −90° about X, which maps +Z to +Y (and −Y to +Z).
//! So a glTF viewer shows the teapot upright, while a reader of the raw accessors gets exactly the
//! vertices tessera renders (the tests compare them bit for bit).
//!
//! Materials are not exported: a scene's albedo and Phong parameters have no exact glTF PBR equivalent.
//! The one exception is sidedness. glTF's default material culls back faces, so a double-sided mesh
//! (a patch object's default: the teapot is an open surface) gets a material saying `doubleSided`,
//! shared by all of them. It sets `metallicFactor` 0: the default 1 would turn the mesh into a rough
//! metal, which is neither what a viewer shows without a material in tessera's terms (a diffuse
//! surface) nor what tessera draws when it loads the file back (diffuse × (1 − metallic)).

use std::collections::BTreeMap;
use std::path::Path;

use gltf::json::accessor::{ComponentType, GenericComponentType, Type};
use gltf::json::buffer::{Stride, Target};
use gltf::json::mesh::{Mode, Primitive, Semantic};
use gltf::json::scene::UnitQuaternion;
use gltf::json::validation::{Checked, USize64};
use gltf::json::{self, Index, Value};

use super::output_file::write_atomically;
use crate::geometry::Mesh;

/// Node rotation taking tessera's Z-up to glTF's Y-up: −90° about X, as a unit quaternion (x, y, z, w).
pub const Z_UP_TO_Y_UP: [f32; 4] = [
    -std::f32::consts::FRAC_1_SQRT_2,
    0.0,
    0.0,
    std::f32::consts::FRAC_1_SQRT_2,
];

/// GLB magic, version and chunk types (glTF 2.0 spec, "GLB File Format Specification").
const GLB_MAGIC: &[u8; 4] = b"glTF";
const GLB_VERSION: u32 = 2;
const CHUNK_JSON: u32 = 0x4E4F_534A;
const CHUNK_BIN: u32 = 0x004E_4942;
/// Bytes per vertex over the four attributes: 12 + 12 + 16 + 8.
const VERTEX_BYTES: u64 = 48;

/// Why an export failed. Each displays as one line.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("nothing to export: no meshes")]
    NoMeshes,
    /// glTF accessors need count ≥ 1, so an empty mesh cannot be written.
    #[error("mesh '{name}' has no triangles")]
    Empty { name: String },
    #[error("mesh '{name}': {count} indices is not a whole number of triangles")]
    NotTriangles { name: String, count: usize },
    #[error("mesh '{name}': index {index} is out of range ({vertices} vertices)")]
    IndexOutOfRange {
        name: String,
        index: u32,
        vertices: usize,
    },
    /// POSITION needs finite min/max, and JSON has no NaN or infinity.
    #[error("mesh '{name}': vertex {vertex} has a non-finite position")]
    NonFinite { name: String, vertex: usize },
    /// GLB lengths are u32.
    #[error("the export would be {bytes} bytes; a .glb holds at most 4 GiB")]
    TooLarge { bytes: u64 },
    #[error("cannot encode the glTF JSON: {0}")]
    Json(String),
    #[error("cannot write '{path}': {error}")]
    Write { path: String, error: std::io::Error },
}

/// One mesh to export: its name (of the glTF mesh and node) and sidedness.
pub struct ExportedMesh {
    pub name: String,
    pub mesh: Mesh,
    /// Both faces are drawn: written as the `doubleSided` material (see the module doc).
    pub double_sided: bool,
}

impl ExportedMesh {
    /// A mesh whose back faces are culled (glTF's default material: no material is written).
    pub fn single_sided(name: &str, mesh: Mesh) -> Self {
        Self {
            name: name.to_string(),
            mesh,
            double_sided: false,
        }
    }
}

/// Writes `meshes` as a `.glb` at `path`: one glTF mesh and one node per entry, named after it, in one
/// scene. Vertex data stays Z-up (tessera's coordinates); each node's rotation (−90° about X, see
/// [`Z_UP_TO_Y_UP`]) turns it Y-up for glTF viewers.
///
/// Nothing half-written is ever left at `path`: the file is written to a sibling temporary file that is
/// renamed over `path` only once complete, and removed if anything fails.
pub fn write_glb(meshes: &[ExportedMesh], path: &Path) -> Result<(), ExportError> {
    let bytes = glb_bytes(meshes)?;
    write_atomically(path, &bytes).map_err(|error| ExportError::Write {
        path: path.display().to_string(),
        error,
    })
}

/// The complete `.glb` file for `meshes` (see [`write_glb`]).
pub fn glb_bytes(meshes: &[ExportedMesh]) -> Result<Vec<u8>, ExportError> {
    if meshes.is_empty() {
        return Err(ExportError::NoMeshes);
    }
    let mut bin_len = 0u64;
    for ExportedMesh { name, mesh, .. } in meshes {
        check(name, mesh)?;
        bin_len += mesh.vertices.len() as u64 * VERTEX_BYTES + mesh.indices.len() as u64 * 4;
    }
    // Header + two chunk headers + a generous bound for the JSON (well under 1 KiB per mesh).
    let bound = 12 + 16 + bin_len + 1024 * (meshes.len() as u64 + 1);
    if bound > u64::from(u32::MAX) {
        return Err(ExportError::TooLarge { bytes: bound });
    }

    let mut root = json::Root {
        asset: json::Asset {
            generator: Some("tessera".to_string()),
            ..Default::default()
        },
        ..Default::default()
    };
    let mut bin = Vec::with_capacity(bin_len as usize);
    let mut nodes = Vec::with_capacity(meshes.len());
    let mut double_sided_material = None;
    for exported in meshes {
        let mut primitive = write_primitive(&mut root, &mut bin, &exported.mesh);
        if exported.double_sided {
            primitive.material = Some(*double_sided_material.get_or_insert_with(|| {
                root.push(json::Material {
                    double_sided: true,
                    pbr_metallic_roughness: json::material::PbrMetallicRoughness {
                        metallic_factor: json::material::StrengthFactor(0.0),
                        ..Default::default()
                    },
                    ..Default::default()
                })
            }));
        }
        let mesh_index = root.push(json::Mesh {
            extensions: None,
            extras: Default::default(),
            primitives: vec![primitive],
            weights: None,
        });
        nodes.push(root.push(json::Node {
            mesh: Some(mesh_index),
            rotation: Some(UnitQuaternion(Z_UP_TO_Y_UP)),
            ..Default::default()
        }));
    }
    root.buffers.push(json::Buffer {
        byte_length: USize64::from(bin.len()),
        uri: None, // None: the buffer is the GLB's BIN chunk.
        extensions: None,
        extras: Default::default(),
    });
    let scene = root.push(json::Scene {
        extensions: None,
        extras: Default::default(),
        nodes,
    });
    root.scene = Some(scene);

    let json = json_with_names(&root, meshes)?;
    Ok(assemble_glb(json, bin))
}

/// Rejects what would make an invalid file (glTF validators check all of these).
fn check(name: &str, mesh: &Mesh) -> Result<(), ExportError> {
    if mesh.indices.is_empty() || mesh.vertices.is_empty() {
        return Err(ExportError::Empty { name: name.into() });
    }
    if !mesh.indices.len().is_multiple_of(3) {
        return Err(ExportError::NotTriangles {
            name: name.into(),
            count: mesh.indices.len(),
        });
    }
    if let Some(&index) = mesh
        .indices
        .iter()
        .find(|&&i| i as usize >= mesh.vertices.len())
    {
        return Err(ExportError::IndexOutOfRange {
            name: name.into(),
            index,
            vertices: mesh.vertices.len(),
        });
    }
    if let Some(vertex) = mesh
        .vertices
        .iter()
        .position(|v| !v.position.iter().all(|c| c.is_finite()))
    {
        return Err(ExportError::NonFinite {
            name: name.into(),
            vertex,
        });
    }
    Ok(())
}

/// Appends one mesh's attribute and index data to `bin` and returns its triangle primitive.
fn write_primitive(root: &mut json::Root, bin: &mut Vec<u8>, mesh: &Mesh) -> Primitive {
    let count = mesh.vertices.len();
    let v = &mesh.vertices;
    let (min, max) = v.iter().fold(
        ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]),
        |(mut lo, mut hi), v| {
            for c in 0..3 {
                lo[c] = lo[c].min(v.position[c]);
                hi[c] = hi[c].max(v.position[c]);
            }
            (lo, hi)
        },
    );
    let position = vertex_attribute(root, bin, v.iter().map(|v| v.position), count, Type::Vec3);
    // glTF requires min and max on POSITION (viewers use them for bounds and framing).
    root.accessors[position.value()].min = Some(number_array(&min));
    root.accessors[position.value()].max = Some(number_array(&max));
    let normal = vertex_attribute(root, bin, v.iter().map(|v| v.normal), count, Type::Vec3);
    let tangent = vertex_attribute(root, bin, v.iter().map(|v| v.tangent), count, Type::Vec4);
    let texcoord = vertex_attribute(root, bin, v.iter().map(|v| v.texcoord), count, Type::Vec2);

    let view = push_view(
        root,
        bin,
        bytemuck::cast_slice(&mesh.indices),
        None, // Index views must not have a stride.
        Target::ElementArrayBuffer,
    );
    let indices = push_accessor(
        root,
        view,
        mesh.indices.len(),
        ComponentType::U32,
        Type::Scalar,
    );

    let attributes = BTreeMap::from([
        (Checked::Valid(Semantic::Positions), position),
        (Checked::Valid(Semantic::Normals), normal),
        (Checked::Valid(Semantic::Tangents), tangent),
        (Checked::Valid(Semantic::TexCoords(0)), texcoord),
    ]);
    Primitive {
        attributes,
        extensions: None,
        extras: Default::default(),
        indices: Some(indices),
        material: None,
        mode: Checked::Valid(Mode::Triangles),
        targets: None,
    }
}

/// A tightly packed f32 attribute: its own view (stride = element size) and accessor.
fn vertex_attribute<const N: usize>(
    root: &mut json::Root,
    bin: &mut Vec<u8>,
    values: impl Iterator<Item = [f32; N]>,
    count: usize,
    type_: Type,
) -> Index<json::Accessor> {
    let data: Vec<f32> = values.flat_map(|v| v.into_iter()).collect();
    let view = push_view(
        root,
        bin,
        bytemuck::cast_slice(&data),
        Some(4 * N),
        Target::ArrayBuffer,
    );
    push_accessor(root, view, count, ComponentType::F32, type_)
}

fn push_view(
    root: &mut json::Root,
    bin: &mut Vec<u8>,
    bytes: &[u8],
    stride: Option<usize>,
    target: Target,
) -> Index<json::buffer::View> {
    // Accessor offsets must be multiples of the component size (4 for f32 and u32); views start aligned
    // and accessors sit at offset 0, so that holds. Everything written is 4-byte sized, so this pads nothing
    // today, but it keeps the rule if a 1- or 2-byte attribute is ever added.
    pad_to_4(bin, 0);
    let offset = bin.len();
    bin.extend_from_slice(bytes);
    root.push(json::buffer::View {
        buffer: Index::new(0),
        byte_length: USize64::from(bytes.len()),
        byte_offset: Some(USize64::from(offset)),
        byte_stride: stride.map(Stride),
        target: Some(Checked::Valid(target)),
        extensions: None,
        extras: Default::default(),
    })
}

fn push_accessor(
    root: &mut json::Root,
    view: Index<json::buffer::View>,
    count: usize,
    component: ComponentType,
    type_: Type,
) -> Index<json::Accessor> {
    root.push(json::Accessor {
        buffer_view: Some(view),
        byte_offset: Some(USize64(0)),
        count: USize64::from(count),
        component_type: Checked::Valid(GenericComponentType(component)),
        extensions: None,
        extras: Default::default(),
        type_: Checked::Valid(type_),
        min: None,
        max: None,
        normalized: false,
        sparse: None,
    })
}

/// f32 → f64 is exact and serde_json prints the shortest text that parses back to the same f64, so a
/// reader casting back to f32 gets the identical min/max.
fn number_array(values: &[f32]) -> Value {
    Value::Array(values.iter().map(|&v| Value::from(f64::from(v))).collect())
}

/// Serialises the document, adding mesh and node names. tessera builds `gltf` without its `names`
/// feature, so the typed structs have no `name` field; the JSON value does.
fn json_with_names(root: &json::Root, meshes: &[ExportedMesh]) -> Result<Vec<u8>, ExportError> {
    let json_err = |e: json::Error| ExportError::Json(e.to_string());
    let mut value = json::serialize::to_value(root).map_err(json_err)?;
    for key in ["meshes", "nodes"] {
        if let Some(Value::Array(items)) = value.get_mut(key) {
            for (item, exported) in items.iter_mut().zip(meshes) {
                if let Value::Object(fields) = item {
                    fields.insert("name".to_string(), Value::String(exported.name.clone()));
                }
            }
        }
    }
    json::serialize::to_vec(&value).map_err(json_err)
}

/// 12-byte header, then the JSON chunk (padded with spaces, which JSON ignores) and the BIN chunk
/// (padded with zeros); every chunk length is a multiple of 4 as the GLB spec requires.
fn assemble_glb(mut json: Vec<u8>, mut bin: Vec<u8>) -> Vec<u8> {
    pad_to_4(&mut json, b' ');
    pad_to_4(&mut bin, 0);
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(GLB_MAGIC);
    // Lengths fit in u32: glb_bytes bounded the total before building anything.
    out.extend_from_slice(&GLB_VERSION.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    for (kind, data) in [(CHUNK_JSON, &json), (CHUNK_BIN, &bin)] {
        out.extend_from_slice(&(data.len() as u32).to_le_bytes());
        out.extend_from_slice(&kind.to_le_bytes());
        out.extend_from_slice(data);
    }
    out
}

fn pad_to_4(bytes: &mut Vec<u8>, fill: u8) {
    while !bytes.len().is_multiple_of(4) {
        bytes.push(fill);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Vertex;

    fn triangle() -> Mesh {
        let vertex = |x: f32, y: f32| Vertex {
            position: [x, y, 0.0],
            normal: [0.0, 0.0, 1.0],
            tangent: [1.0, 0.0, 0.0, 1.0],
            texcoord: [x, 1.0 - y],
        };
        Mesh {
            vertices: vec![vertex(0.0, 0.0), vertex(1.0, 0.0), vertex(0.0, 1.0)],
            indices: vec![0, 1, 2],
        }
    }

    #[test]
    fn rotation_maps_z_up_to_y_up() {
        let [x, y, z, w] = Z_UP_TO_Y_UP;
        let q = glam::Quat::from_xyzw(x, y, z, w);
        assert!((q * glam::Vec3::Z - glam::Vec3::Y).length() < 1e-6);
        assert!((q.length() - 1.0).abs() < 1e-6);
    }

    #[test]
    fn rejects_meshes_that_would_make_an_invalid_file() {
        let one = |mesh: Mesh| glb_bytes(&[ExportedMesh::single_sided("m", mesh)]);
        assert!(matches!(glb_bytes(&[]), Err(ExportError::NoMeshes)));
        assert!(matches!(
            one(Mesh {
                vertices: vec![],
                indices: vec![]
            }),
            Err(ExportError::Empty { .. })
        ));
        let mut m = triangle();
        m.indices.pop();
        assert!(matches!(one(m), Err(ExportError::NotTriangles { .. })));
        let mut m = triangle();
        m.indices[2] = 3;
        assert!(matches!(
            one(m),
            Err(ExportError::IndexOutOfRange { index: 3, .. })
        ));
        let mut m = triangle();
        m.vertices[1].position[2] = f32::NAN;
        assert!(matches!(
            one(m),
            Err(ExportError::NonFinite { vertex: 1, .. })
        ));
    }

    #[test]
    fn chunks_are_padded_per_spec() {
        let glb = glb_bytes(&[ExportedMesh::single_sided("tri", triangle())]).expect("export");
        assert_eq!(&glb[..4], b"glTF");
        assert_eq!(glb.len() % 4, 0);
        let json_len = u32::from_le_bytes([glb[12], glb[13], glb[14], glb[15]]) as usize;
        assert_eq!(json_len % 4, 0);
        let json = &glb[20..20 + json_len];
        let end = json.iter().rposition(|&b| b == b'}').expect("json object");
        assert!(json[end + 1..].iter().all(|&b| b == b' '));
        assert!(gltf::Gltf::from_slice(&glb).is_ok());
    }
}
