//! Tangent frames for a normal texture that reads its own coordinates.
//!
//! A tangent is the direction in which the normal texture's u grows, so glTF's rule (tangents
//! belong to the normal texture's UV set) extends to its `KHR_texture_transform`: a rotated or
//! mirrored texture has a rotated or mirrored frame. Generated frames: MikkTSpace (or Lengyel)
//! runs on the coordinates the normal texture is sampled at — its set, transformed — and the
//! mesh keeps its own `TEXCOORD_0` afterwards, since the other textures read that. Frames read
//! from the file belong to the untransformed set, and [`follow_transform`] turns them with the
//! transform.

use crate::geometry::tangents::{generate_tangents, TangentMethod};
use crate::geometry::Mesh;
use crate::render::texture_coords::UvReading;
use glam::{Affine2, Vec2, Vec3};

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

/// File tangents (`TANGENT`, which glTF gives for the normal texture's set as it is) turned to
/// follow the normal texture's transform `uv' = L uv + c`.
///
/// The frame says where the set's coordinates grow: T along ∂P/∂s and B = w (N × T) along
/// −∂P/∂t, since t grows down the image and the map's Y up (docs/conventions.md). By the chain
/// rule ∂P/∂s' = a ∂P/∂s + c ∂P/∂t, with `L⁻¹ = [[a, b], [c, d]]`, so T' = normalize(a T − c B);
/// and B' ∝ −(b ∂P/∂s + d ∂P/∂t) = d B − b T, which is on the side of N × T' that
/// w' = w · sign(det L) says. A file frame carries directions, not the lengths of ∂P/∂s and
/// ∂P/∂t: they are taken equal (a texture mapped without stretch), which makes this exact for
/// transforms without rotation and for any transform on such a mapping.
pub(super) fn follow_transform(mesh: &mut Mesh, transform: Affine2) {
    let linear = transform.matrix2;
    if linear == glam::Mat2::IDENTITY {
        return;
    }
    let inverse = linear.inverse();
    // Column-major: `inverse.x_axis` is (a, c), `inverse.y_axis` is (b, d).
    let (a, c) = (inverse.x_axis.x, inverse.x_axis.y);
    let flip = if linear.determinant() < 0.0 {
        -1.0
    } else {
        1.0
    };
    for v in &mut mesh.vertices {
        let [x, y, z, w] = v.tangent;
        let (n, t) = (Vec3::from_array(v.normal), Vec3::new(x, y, z));
        let b = n.cross(t) * w;
        let turned = (t * a - b * c).try_normalize().unwrap_or(t);
        v.tangent = turned.extend(w * flip).to_array();
    }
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
    use glam::Vec4;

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

    #[test]
    fn file_tangents_follow_a_transform_as_generated_ones_do() {
        // The generator on the transformed coordinates is the independent account of where the
        // frame must turn: the quad's mapping has no stretch, so the two agree exactly.
        let (mesh, _) = quad();
        let untransformed =
            generate_on(&mesh, UvReading::IDENTITY, None, TangentMethod::MikkTSpace);
        for transform in [
            Affine2::from_angle(0.5),
            Affine2::from_scale_angle_translation(Vec2::splat(3.0), -2.0, Vec2::new(0.25, 0.5)),
            Affine2::from_scale(Vec2::new(-1.0, 1.0)),
            Affine2::from_scale(Vec2::new(1.0, -2.0)) * Affine2::from_angle(1.0),
        ] {
            let reading = UvReading { set: 0, transform };
            let generated = generate_on(&mesh, reading, None, TangentMethod::MikkTSpace);
            let mut turned = untransformed.mesh.clone();
            follow_transform(&mut turned, transform);
            for (got, want) in turned.vertices.iter().zip(&generated.mesh.vertices) {
                assert_eq!(got.position, want.position);
                let (g, e) = (
                    Vec4::from_array(got.tangent),
                    Vec4::from_array(want.tangent),
                );
                assert!((g - e).length() < 1e-5, "{transform:?}: {g} against {e}");
            }
        }
    }
}
