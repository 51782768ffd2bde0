//! `EXT_mesh_gpu_instancing`: one node drawing its mesh many times, each copy placed by its own
//! translation, rotation and scale.
//!
//! The extension gives a node per-instance `TRANSLATION`, `ROTATION` and `SCALE` accessors, all
//! optional, all of one `count`. Copy `i` is drawn at `NodeWorld · T_i · R_i · S_i` (the
//! extension's "Transformation Order", instance transform first), and the node's mesh is not
//! drawn on its own. The mesh is baked once, in its own space, and every copy is one
//! `render::mesh::Instance` of one draw: a forest of ten thousand trees is one tree's vertices
//! and ten thousand 48-byte transforms. The node walk (`nodes.rs`) splits the copies that
//! mirror from those that do not, since one draw has one front face.

use super::access::{self, Expect, Integers};
use super::access_error::AccessorError;
use glam::{Mat4, Quat, Vec3};
use gltf::json::accessor::{ComponentType, Type};
use gltf::json::{self, Root};

/// The extension's name, as files spell it.
pub const EXTENSION: &str = "EXT_mesh_gpu_instancing";

/// Most copies one node may ask for: 2²⁰, 112 MB of transforms (64 bytes each as they are read,
/// 48 on the GPU), checked before any is read. What the copies draw counts against the scene's
/// frame budget (`scene::cost`) as that many meshes would.
pub const MAX_INSTANCES: u64 = 1 << 20;

/// What is wrong with a node's `EXT_mesh_gpu_instancing`.
#[derive(Debug, thiserror::Error)]
pub enum InstancingError {
    #[error("attributes is not an object of accessor indices")]
    NotAttributes,
    #[error("no attributes: the number of copies is not given")]
    NoAttributes,
    #[error(
        "attribute {} does not name an accessor",
        crate::scene::input_file::quoted(.0)
    )]
    NotAnIndex(String),
    #[error(
        "attribute {} has {count} elements, {} has {first}",
        crate::scene::input_file::quoted(.name), crate::scene::input_file::quoted(.first_name)
    )]
    Counts {
        name: String,
        count: u64,
        first_name: String,
        first: u64,
    },
    #[error("{0} copies (at most {MAX_INSTANCES})")]
    TooMany(u64),
    #[error("copy {0} places the mesh beyond ±1e16")]
    TooFar(usize),
    #[error(transparent)]
    Accessor(#[from] AccessorError),
}

/// The per-copy transforms of `node`'s `EXT_mesh_gpu_instancing` (`None`: it has none), each to
/// be applied before the node's world transform.
pub fn instance_transforms(
    root: &Root,
    buffers: &[Vec<u8>],
    node: &json::Node,
) -> Result<Option<Vec<Mat4>>, InstancingError> {
    let Some(extension) = node
        .extensions
        .as_ref()
        .and_then(|e| e.others.get(EXTENSION))
    else {
        return Ok(None);
    };
    let attributes = extension
        .get("attributes")
        .and_then(|a| a.as_object())
        .ok_or(InstancingError::NotAttributes)?;
    // Every attribute, the application's own ("_ID") included, must have the one count.
    let mut count: Option<(&str, u64)> = None;
    let mut indices = Vec::with_capacity(attributes.len());
    for (name, value) in attributes {
        let index = value
            .as_u64()
            .and_then(|i| usize::try_from(i).ok())
            .ok_or_else(|| InstancingError::NotAnIndex(name.clone()))?;
        let accessor = root.accessors.get(index).ok_or(AccessorError::Missing {
            what: "instance attribute",
            index,
        })?;
        indices.push((name.as_str(), index));
        let n = accessor.count.0;
        match count {
            None => count = Some((name, n)),
            Some((first_name, first)) if first != n => {
                return Err(InstancingError::Counts {
                    name: name.clone(),
                    count: n,
                    first_name: first_name.to_owned(),
                    first,
                })
            }
            Some(_) => {}
        }
    }
    let (_, count) = count.ok_or(InstancingError::NoAttributes)?;
    if count > MAX_INSTANCES {
        return Err(InstancingError::TooMany(count));
    }
    let count = count as usize;
    // The transform's attributes, each named by its `Expect`, where the node has them.
    let read = |expect: &Expect| -> Result<Option<Vec<[f32; 4]>>, InstancingError> {
        let Some(&(_, index)) = indices.iter().find(|(name, _)| *name == expect.what) else {
            return Ok(None);
        };
        Ok(Some(access::read_accessor(root, buffers, index, expect)?))
    };
    let translations = read(&TRANSLATION)?;
    let rotations = read(&ROTATION)?;
    let scales = read(&SCALE)?;
    // Finite values (the accessor reader refuses others) and a unit rotation give a finite
    // matrix; the baked vertices are checked for range as any node's are.
    let copies = (0..count)
        .map(|i| {
            let at =
                |values: &Option<Vec<[f32; 4]>>| values.as_ref().and_then(|v| v.get(i).copied());
            let t = at(&translations).map_or(Vec3::ZERO, |[x, y, z, _]| Vec3::new(x, y, z));
            let s = at(&scales).map_or(Vec3::ONE, |[x, y, z, _]| Vec3::new(x, y, z));
            let r = at(&rotations).map_or(Quat::IDENTITY, |q| {
                super::unit_quaternion(Quat::from_array(q))
            });
            Mat4::from_scale_rotation_translation(s, r, t)
        })
        .collect();
    Ok(Some(copies))
}

/// The extension's accessor types: float translations and scales; float rotations, or normalized
/// signed bytes or shorts.
const TRANSLATION: Expect = Expect {
    what: "TRANSLATION",
    types: &[Type::Vec3],
    components: &[ComponentType::F32],
    integers: Integers::Normalized,
};
const ROTATION: Expect = Expect {
    what: "ROTATION",
    types: &[Type::Vec4],
    components: &[ComponentType::F32, ComponentType::I8, ComponentType::I16],
    integers: Integers::Normalized,
};
const SCALE: Expect = Expect {
    what: "SCALE",
    types: &[Type::Vec3],
    components: &[ComponentType::F32],
    integers: Integers::Normalized,
};

#[cfg(test)]
mod tests {
    use super::*;

    /// A file with one buffer of `bytes` and node 0 carrying `extension` (JSON).
    fn file(accessors: &str, extension: &str, bytes: usize) -> Root {
        let json = format!(
            r#"{{"asset": {{"version": "2.0"}}, "buffers": [{{"byteLength": {bytes}}}],
                "bufferViews": [{{"buffer": 0, "byteLength": {bytes}}}],
                "accessors": [{accessors}],
                "nodes": [{{"mesh": 0, "extensions": {{"EXT_mesh_gpu_instancing": {extension}}}}}]}}"#
        );
        Root::from_slice(json.as_bytes()).expect("valid JSON")
    }

    fn transforms(root: &Root, buffers: &[Vec<u8>]) -> Result<Option<Vec<Mat4>>, InstancingError> {
        instance_transforms(root, buffers, &root.nodes[0])
    }

    /// Two copies: translations and scales as floats, rotations as normalized shorts (as gltfpack
    /// writes them); each copy's matrix moves a point as translate · rotate · scale, composed here
    /// by hand.
    #[test]
    fn each_copy_is_its_translation_rotation_and_scale() {
        let mut bytes = Vec::new();
        for v in [1.0f32, 2.0, 3.0, -4.0, 0.0, 0.5] {
            bytes.extend(v.to_le_bytes()); // TRANSLATION at 0
        }
        // ROTATION at 24: identity, and 90° about +Z as (0, 0, sin 45°, cos 45°) in shorts.
        let s45 = (32767.0 * std::f32::consts::FRAC_1_SQRT_2).round() as i16;
        for q in [[0i16, 0, 0, 32767], [0, 0, s45, s45]] {
            for c in q {
                bytes.extend(c.to_le_bytes());
            }
        }
        for v in [2.0f32, 2.0, 2.0, 1.0, 3.0, 1.0] {
            bytes.extend(v.to_le_bytes()); // SCALE at 40
        }
        let root = file(
            r#"{"bufferView": 0, "componentType": 5126, "count": 2, "type": "VEC3"},
               {"bufferView": 0, "byteOffset": 24, "componentType": 5122, "normalized": true,
                "count": 2, "type": "VEC4"},
               {"bufferView": 0, "byteOffset": 40, "componentType": 5126, "count": 2, "type": "VEC3"}"#,
            r#"{"attributes": {"TRANSLATION": 0, "ROTATION": 1, "SCALE": 2, "_ID": 0}}"#,
            bytes.len(),
        );
        let copies = transforms(&root, &[bytes]).unwrap().expect("instanced");
        assert_eq!(copies.len(), 2);
        let p = Vec3::new(1.0, 1.0, 1.0);
        // Copy 0: scale 2, no turn, then + (1, 2, 3).
        assert!(copies[0]
            .transform_point3(p)
            .abs_diff_eq(Vec3::new(3.0, 4.0, 5.0), 1e-6));
        // Copy 1: scale (1, 3, 1) → (1, 3, 1); 90° about Z → (−3, 1, 1); + (−4, 0, 0.5).
        assert!(copies[1]
            .transform_point3(p)
            .abs_diff_eq(Vec3::new(-7.0, 1.0, 1.5), 1e-4));
    }

    #[test]
    fn a_node_without_the_extension_has_no_copies() {
        let root = Root::from_slice(br#"{"asset": {"version": "2.0"}, "nodes": [{"mesh": 0}]}"#)
            .expect("valid JSON");
        assert!(transforms(&root, &[]).unwrap().is_none());
    }

    /// Each malformed extension is refused in one line naming the problem, and the number of
    /// copies is checked before anything is read: a count of four billion allocates nothing.
    #[test]
    fn malformed_instancing_is_refused_by_its_rule() {
        let float3 = |count: u64| {
            format!(
                r#"{{"bufferView": 0, "componentType": 5126, "count": {count}, "type": "VEC3"}}"#
            )
        };
        let refused = |accessors: &str, extension: &str| {
            let root = file(accessors, extension, 24);
            transforms(&root, &[vec![0; 24]]).unwrap_err().to_string()
        };
        let two = float3(2);
        assert_eq!(
            refused(&two, r#"{"attributes": []}"#),
            "attributes is not an object of accessor indices"
        );
        assert_eq!(
            refused(&two, r#"{"attributes": {}}"#),
            "no attributes: the number of copies is not given"
        );
        assert_eq!(
            refused(&two, r#"{"attributes": {"SCALE": "0"}}"#),
            "attribute 'SCALE' does not name an accessor"
        );
        assert_eq!(
            refused(&two, r#"{"attributes": {"SCALE": 7}}"#),
            "instance attribute: accessor 7 does not exist"
        );
        assert_eq!(
            refused(
                &format!("{two}, {}", float3(1)),
                r#"{"attributes": {"SCALE": 0, "TRANSLATION": 1}}"#
            ),
            "attribute 'TRANSLATION' has 1 elements, 'SCALE' has 2"
        );
        assert_eq!(
            refused(&float3(4_000_000_000), r#"{"attributes": {"SCALE": 0}}"#),
            format!("4000000000 copies (at most {MAX_INSTANCES})")
        );
        assert!(refused(
            r#"{"bufferView": 0, "componentType": 5121, "normalized": true, "count": 2, "type": "VEC4"}"#,
            r#"{"attributes": {"ROTATION": 0}}"#
        )
        .starts_with("ROTATION (accessor 0): "));
        // A float rotation of components near f32::MAX is still the rotation it names (its
        // length would overflow): half a turn about (1, 1, 0), which takes +X to +Y.
        let mut bytes = Vec::new();
        for c in [3e38f32, 3e38, 0.0, 0.0] {
            bytes.extend(c.to_le_bytes());
        }
        let root = file(
            r#"{"bufferView": 0, "componentType": 5126, "count": 1, "type": "VEC4"}"#,
            r#"{"attributes": {"ROTATION": 0}}"#,
            16,
        );
        let copies = transforms(&root, &[bytes]).unwrap().expect("instanced");
        assert!(copies[0]
            .transform_point3(Vec3::X)
            .abs_diff_eq(Vec3::Y, 1e-6));
    }
}
