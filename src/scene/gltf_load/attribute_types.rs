//! What each vertex attribute may be stored as: glTF's core types, or, in a file that uses
//! `KHR_mesh_quantization`, the extension's wider set of integers.
//!
//! Quantization stores positions, normals, tangents and texture coordinates as 8- or 16-bit
//! integers. Normals and tangents are then normalized signed integers (−1..=1, renormalised where
//! the mesh is baked). Positions and texture coordinates may be plain integers as well: the file
//! scales them back, positions by their node's transform (which tessera bakes into the vertices
//! like any other) and texture coordinates by a `KHR_texture_transform` (applied per fragment).
//! So reading them as the values they are is all the extension asks of a reader.

use super::access::Integers;
use gltf::json::accessor::ComponentType::{self, F32, I16, I8, U16, U8};

/// The component types one attribute may have, and how its integers are read.
#[derive(Clone, Copy, Debug)]
pub struct Stored {
    pub components: &'static [ComponentType],
    pub integers: Integers,
}

/// The stored forms of the attributes a primitive's mesh is built from.
#[derive(Clone, Copy, Debug)]
pub struct AttributeTypes {
    pub position: Stored,
    pub normal: Stored,
    pub tangent: Stored,
    pub texcoord: Stored,
    /// A morph target's position and normal displacements.
    pub position_delta: Stored,
    pub normal_delta: Stored,
}

/// Floats only (the integers rule is then never consulted).
const FLOAT: Stored = Stored {
    components: &[F32],
    integers: Integers::Normalized,
};
/// Floats, or signed integers read as −1..=1.
const SIGNED_UNIT: Stored = Stored {
    components: &[F32, I8, I16],
    integers: Integers::Normalized,
};
/// Floats, or any 8- or 16-bit integers, normalized or not.
const ANY_SMALL: Stored = Stored {
    components: &[F32, I8, U8, I16, U16],
    integers: Integers::Either,
};

impl AttributeTypes {
    /// glTF 2.0's own: float positions, normals and tangents; texture coordinates also as
    /// normalized unsigned bytes or shorts.
    pub const CORE: Self = Self {
        position: FLOAT,
        normal: FLOAT,
        tangent: FLOAT,
        texcoord: Stored {
            components: &[F32, U8, U16],
            integers: Integers::Normalized,
        },
        position_delta: FLOAT,
        normal_delta: FLOAT,
    };

    /// `KHR_mesh_quantization`'s table of accessor types.
    pub const QUANTIZED: Self = Self {
        position: ANY_SMALL,
        normal: SIGNED_UNIT,
        tangent: SIGNED_UNIT,
        texcoord: ANY_SMALL,
        position_delta: Stored {
            components: &[F32, I8, I16],
            integers: Integers::Either,
        },
        normal_delta: SIGNED_UNIT,
    };

    /// What a file may use: the extension's set where it lists the extension as used (glTF
    /// requires a file that relies on it to list it), the core set otherwise.
    pub fn of(root: &gltf::json::Root) -> Self {
        let quantized = root
            .extensions_used
            .iter()
            .any(|e| e == "KHR_mesh_quantization");
        if quantized {
            Self::QUANTIZED
        } else {
            Self::CORE
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantization_only_widens_the_core_types() {
        let (core, q) = (AttributeTypes::CORE, AttributeTypes::QUANTIZED);
        let pairs = [
            (core.position, q.position),
            (core.normal, q.normal),
            (core.tangent, q.tangent),
            (core.texcoord, q.texcoord),
            (core.position_delta, q.position_delta),
            (core.normal_delta, q.normal_delta),
        ];
        for (core, q) in pairs {
            assert!(core.components.iter().all(|c| q.components.contains(c)));
        }
        // Directions are never plain integers: a normal of (0, 0, 127) is (0, 0, 1).
        assert_eq!(q.normal.integers, Integers::Normalized);
        assert_eq!(q.tangent.integers, Integers::Normalized);
        assert!(!q.normal.components.contains(&U8));
    }

    #[test]
    fn only_a_file_that_uses_the_extension_gets_its_types() {
        let root = |used: &str| {
            let json = format!("{{\"asset\":{{\"version\":\"2.0\"}},\"extensionsUsed\":[{used}]}}");
            gltf::json::Root::from_slice(json.as_bytes()).unwrap()
        };
        let position = |r| AttributeTypes::of(&r).position.components;
        assert_eq!(
            position(root("\"KHR_mesh_quantization\"")),
            ANY_SMALL.components
        );
        assert_eq!(
            position(root("\"KHR_texture_transform\"")),
            FLOAT.components
        );
        assert_eq!(position(root("")), FLOAT.components);
    }
}
