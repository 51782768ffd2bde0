//! The triangle mesh geometry produces: [`Vertex`] in `f32` and an indexed triangle list over
//! any vertex type ([`Mesh`]; the GPU's format is `packed_vertex::PackedMesh`).

/// One mesh vertex in `f32`, 48 bytes, no padding: the mesh as geometry works with it (tangent
/// generation, export, tests). The GPU reads [`super::PackedVertex`], 28 bytes.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Vertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    /// Unit tangent `xyz` and handedness `w` (`B = w · N × T`); `w = +1` for patches.
    pub tangent: [f32; 4],
    /// `(s, t) = (u, 1 − v)`: `t = 0` is the image's top row (glTF).
    pub texcoord: [f32; 2],
}

/// An indexed triangle list; triangles are counter-clockwise seen from the side the normals face.
/// The vertices are [`Vertex`] unless said otherwise ([`super::PackedMesh`] for the GPU's format).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh<V = Vertex> {
    pub vertices: Vec<V>,
    pub indices: Vec<u32>,
}

impl Mesh {
    /// Vertices per patch at `segments` per edge: `(N + 1)²`.
    pub fn vertices_per_patch(segments: u32) -> usize {
        let n1 = segments.max(1) as usize + 1;
        n1 * n1
    }

    /// Indices per patch: `N²` quads, two triangles each, `6 N²`.
    pub fn indices_per_patch(segments: u32) -> usize {
        let n = segments.max(1) as usize;
        6 * n * n
    }
}

/// The eight corners of the axis-aligned box `lo..=hi`.
pub fn box_corners(lo: glam::Vec3, hi: glam::Vec3) -> [glam::Vec3; 8] {
    std::array::from_fn(|k| {
        glam::Vec3::select(glam::BVec3::new(k & 1 != 0, k & 2 != 0, k & 4 != 0), hi, lo)
    })
}

/// The axis-aligned box around the box `lo..=hi` moved by each of `transforms` (the box around
/// its eight corners at each): it contains whatever the box contains, moved the same way.
/// `None` without transforms.
pub fn placed_box(
    lo: glam::Vec3,
    hi: glam::Vec3,
    transforms: impl IntoIterator<Item = glam::Mat4>,
) -> Option<(glam::Vec3, glam::Vec3)> {
    let corners = box_corners(lo, hi);
    let (lo, hi) = transforms.into_iter().fold(
        (glam::Vec3::INFINITY, glam::Vec3::NEG_INFINITY),
        |(lo, hi), m| {
            corners.iter().fold((lo, hi), |(lo, hi), &c| {
                let p = m.transform_point3(c);
                (lo.min(p), hi.max(p))
            })
        },
    );
    (lo.x <= hi.x).then_some((lo, hi))
}

impl Mesh {
    /// The axis-aligned box around the vertices' positions (`None` for a mesh without any).
    pub fn bounds(&self) -> Option<(glam::Vec3, glam::Vec3)> {
        let (lo, hi) = self.vertices.iter().fold(
            (glam::Vec3::INFINITY, glam::Vec3::NEG_INFINITY),
            |(lo, hi), v| {
                let p = glam::Vec3::from(v.position);
                (lo.min(p), hi.max(p))
            },
        );
        (lo.x <= hi.x).then_some((lo, hi))
    }

    /// The mesh moved by the affine `m`, whose linear part `L` must not mirror (a positive
    /// determinant, so the winding stays the front's): positions by `m`, tangents by `L`,
    /// normals by `L`'s cofactor matrix (`det L · L⁻ᵀ`, which keeps them perpendicular to the
    /// moved surface), both made unit length again; handedness and indices as they are. What
    /// mesh.vert does to an instanced mesh's vertices, for the CPU's uses of the copies.
    pub fn transformed(&self, m: glam::Mat4) -> Mesh {
        use glam::{Mat3, Vec3};
        let linear = Mat3::from_mat4(m);
        debug_assert!(linear.determinant() > 0.0, "a mirroring transform");
        let cofactor = Mat3::from_cols(
            linear.y_axis.cross(linear.z_axis),
            linear.z_axis.cross(linear.x_axis),
            linear.x_axis.cross(linear.y_axis),
        );
        let unit = |v: Vec3, fallback: Vec3| v.try_normalize().unwrap_or(fallback);
        let vertices = self
            .vertices
            .iter()
            .map(|v| {
                let n = Vec3::from(v.normal);
                let [x, y, z, w] = v.tangent;
                let t = Vec3::new(x, y, z);
                Vertex {
                    position: m.transform_point3(Vec3::from(v.position)).to_array(),
                    normal: unit(cofactor * n, n).to_array(),
                    tangent: unit(linear * t, t).extend(w).to_array(),
                    texcoord: v.texcoord,
                }
            })
            .collect();
        Mesh {
            vertices,
            indices: self.indices.clone(),
        }
    }
}

impl<V> Mesh<V> {
    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{Mat4, Quat, Vec3};

    #[test]
    fn a_placed_box_holds_the_box_at_every_transform() {
        // The unit cube about the origin turned 45° about z: its corners reach ±√2/2 in x and
        // y; shifted by +3 in x, a second copy widens the box to 3 + √2/2.
        let turn = Mat4::from_rotation_z(std::f32::consts::FRAC_PI_4);
        let moved = Mat4::from_translation(Vec3::X * 3.0) * turn;
        let (lo, hi) =
            placed_box(Vec3::splat(-0.5), Vec3::splat(0.5), [turn, moved]).expect("two transforms");
        let r = std::f32::consts::FRAC_1_SQRT_2;
        assert!(lo.abs_diff_eq(Vec3::new(-r, -r, -0.5), 1e-6), "{lo}");
        assert!(hi.abs_diff_eq(Vec3::new(3.0 + r, r, 0.5), 1e-6), "{hi}");
        assert!(placed_box(Vec3::ZERO, Vec3::ONE, []).is_none());
    }

    #[test]
    fn a_transformed_mesh_keeps_its_normals_on_its_surface() {
        // One triangle in the plane z = 0 with its normal +z and tangent +x, moved by a
        // non-uniform scale, a rotation and a translation: the normal must stay perpendicular to
        // the moved edges (an inverse-transpose property a plain `L · n` breaks), the tangent
        // follow the moved x edge, and the winding's face normal agree with the normal.
        let vertex = |p: [f32; 3]| Vertex {
            position: p,
            normal: [0.0, 0.0, 1.0],
            tangent: [1.0, 0.0, 0.0, -1.0],
            texcoord: [p[0], p[1]],
        };
        let mesh = Mesh {
            vertices: vec![
                vertex([0.0, 0.0, 0.0]),
                vertex([1.0, 0.0, 0.0]),
                vertex([0.0, 1.0, 0.0]),
            ],
            indices: vec![0, 1, 2],
        };
        let m = Mat4::from_scale_rotation_translation(
            Vec3::new(3.0, 0.5, 2.0),
            Quat::from_euler(glam::EulerRot::XYZ, 0.4, -1.1, 0.3),
            Vec3::new(5.0, -2.0, 7.0),
        ) * Mat4::from_cols_array(&[
            1.0, 0.0, 0.0, 0.0, 0.7, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
        ]); // and a shear
        let moved = mesh.transformed(m);
        let p = |i: usize| Vec3::from(moved.vertices[i].position);
        let (e1, e2) = (p(1) - p(0), p(2) - p(0));
        for v in &moved.vertices {
            let n = Vec3::from(v.normal);
            assert!((n.length() - 1.0).abs() < 1e-6);
            assert!(
                n.dot(e1).abs() < 1e-5 && n.dot(e2).abs() < 1e-5,
                "{n} against {e1}, {e2}"
            );
            assert!(n.dot(e1.cross(e2)) > 0.0, "the normal faces the front");
            let t = Vec3::new(v.tangent[0], v.tangent[1], v.tangent[2]);
            assert!(t.abs_diff_eq(e1.normalize(), 1e-6), "{t} against {e1}");
            assert_eq!(v.tangent[3], -1.0);
        }
        assert!(p(0).abs_diff_eq(m.transform_point3(Vec3::ZERO), 0.0));
        assert_eq!(moved.indices, mesh.indices);
        assert_eq!(mesh.transformed(Mat4::IDENTITY), mesh);
    }
}
