//! Generated tangent frames for a normal texture that reads its own coordinates.
//!
//! A tangent is the direction in which the normal texture's u grows, so glTF's rule (tangents
//! belong to the normal texture's UV set) extends to its `KHR_texture_transform`: a rotated or
//! mirrored texture has a rotated or mirrored frame. MikkTSpace (or Lengyel) therefore runs on
//! the coordinates the normal texture is sampled at — its set, transformed — and the mesh keeps
//! its own `TEXCOORD_0` afterwards, since the other textures read that.

use crate::geometry::tangents::{generate_tangents, TangentMethod};
use crate::geometry::Mesh;
use crate::render::texture_coords::UvReading;
use glam::Vec2;

/// A mesh with generated tangents, and where each of its vertices came from.
pub(super) struct Generated {
    pub mesh: Mesh,
    /// False where MikkTSpace gave up and Lengyel's frames were used.
    pub mikktspace_ok: bool,
    /// Per vertex of `mesh`, the vertex of the input mesh it copies (the generator splits
    /// vertices whose corners disagree, and drops vertices no triangle uses).
    origin: Vec<u32>,
}

/// `mesh` with tangents generated on the coordinates `normal` reads (`second_uvs` is the
/// mesh's TEXCOORD_1, where it has one).
pub(super) fn generate_on(
    mesh: &Mesh,
    normal: UvReading,
    second_uvs: Option<&[[f32; 2]]>,
    method: TangentMethod,
) -> Generated {
    let (generated, mikktspace_ok) = if normal == UvReading::IDENTITY {
        generate_tangents(mesh, method)
    } else {
        let mut on_normal_uvs = mesh.clone();
        for (i, v) in on_normal_uvs.vertices.iter_mut().enumerate() {
            let uv1 = second_uvs.map_or(Vec2::ZERO, |uvs| Vec2::from_array(uvs[i]));
            v.texcoord = normal.apply(Vec2::from_array(v.texcoord), uv1).to_array();
        }
        generate_tangents(&on_normal_uvs, method)
    };
    // The generator keeps the triangle corners in order: corner k of the output is corner k
    // of the input.
    let mut origin = vec![0; generated.vertices.len()];
    for (&new, &old) in generated.indices.iter().zip(&mesh.indices) {
        origin[new as usize] = old;
    }
    let mut generated = Generated {
        mesh: generated,
        mikktspace_ok,
        origin,
    };
    let texcoords: Vec<[f32; 2]> = mesh.vertices.iter().map(|v| v.texcoord).collect();
    let texcoords = generated.follow_split(&texcoords);
    for (v, uv) in generated.mesh.vertices.iter_mut().zip(texcoords) {
        v.texcoord = uv;
    }
    generated
}

impl Generated {
    /// A per-vertex attribute of the input mesh, for the output's vertices.
    pub fn follow_split<T: Copy>(&self, per_vertex: &[T]) -> Vec<T> {
        self.origin
            .iter()
            .map(|&i| per_vertex[i as usize])
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Vertex;
    use glam::{Affine2, Vec3};

    /// A unit quad in z = 0 with TEXCOORD_0 = (x, 1 − y) (u along +x) and TEXCOORD_1 rotated
    /// a quarter turn: u along +y.
    fn quad() -> (Mesh, Vec<[f32; 2]>) {
        let corners = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let vertices = corners
            .iter()
            .map(|&[x, y]| Vertex {
                position: [x, y, 0.0],
                normal: [0.0, 0.0, 1.0],
                tangent: [1.0, 0.0, 0.0, 1.0],
                texcoord: [x, 1.0 - y],
            })
            .collect();
        let second = corners.iter().map(|&[x, y]| [y, x]).collect();
        (
            Mesh {
                vertices,
                indices: vec![0, 1, 2, 0, 2, 3],
            },
            second,
        )
    }

    #[test]
    fn tangents_follow_the_normal_textures_set_and_the_mesh_keeps_its_own() {
        let (mesh, second) = quad();
        for (reading, want) in [
            (UvReading::IDENTITY, Vec3::X),
            (
                UvReading {
                    set: 1,
                    transform: Affine2::IDENTITY,
                },
                Vec3::Y,
            ),
            // Set 0 with u negated: the tangent points the other way.
            (
                UvReading {
                    set: 0,
                    transform: Affine2::from_scale(Vec2::new(-1.0, 1.0)),
                },
                -Vec3::X,
            ),
        ] {
            let generated = generate_on(&mesh, reading, Some(&second), TangentMethod::MikkTSpace);
            assert!(generated.mikktspace_ok);
            for v in &generated.mesh.vertices {
                let t = Vec3::from_slice(&v.tangent[..3]);
                assert!((t - want).length() < 1e-5, "{reading:?}: {t}");
                let [x, y, _] = v.position;
                assert_eq!(v.texcoord, [x, 1.0 - y], "TEXCOORD_0 kept");
            }
            let uvs = generated.follow_split(&second);
            for (v, uv) in generated.mesh.vertices.iter().zip(uvs) {
                assert_eq!(uv, [v.position[1], v.position[0]], "TEXCOORD_1 follows");
            }
        }
    }
}
