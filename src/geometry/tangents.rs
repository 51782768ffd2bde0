//! Tangent frames for arbitrary triangle meshes (glTF models), pure math.
//!
//! - [`lengyel_tangents`]: the lecture's method (Lengyel, "Computing Tangent Space Basis Vectors for an
//!   Arbitrary Mesh"): per triangle solve `Q1 = Δs1 T + Δt1 B`, `Q2 = Δs2 T + Δt2 B` for the directions of
//!   increasing s and t, sum them per vertex, Gram–Schmidt T against N, and take the handedness from
//!   which side of `N × T` the summed B lies on.
//! - [`mikktspace_tangents`]: MikkTSpace (through `bevy_mikktspace`), which glTF requires for meshes
//!   without TANGENT, so tessera's frames match the ones the normal map was baked against.
//!
//! Texture-coordinate convention. Normal maps are OpenGL/glTF style: their Y is *up in the image*
//! (docs/conventions.md), while a glTF `t` grows *down* the image. Both generators are therefore fed
//! `(s, 1 − t)`, so the bitangent they build points up the image and `B = cross(N, T.xyz) · w` is the
//! map's Y. (Feeding raw `t` would flip every `w`; three.js's `negateSign` does the same fix.)
//!
//! Mirrored UVs. Where a vertex is shared by triangles of opposite handedness (a mirror seam), one
//! tangent cannot serve both sides. Both generators give a tangent per triangle corner and
//! [`with_corner_tangents`] splits a vertex wherever its corners disagree: the mesh grows by the seam's
//! vertices and each side keeps its own `w`. Lengyel's per-vertex sums are kept apart by handedness for
//! the same reason (summing a `+T` and a `−T` would cancel to nothing).

use super::mesh::{Mesh, Vertex};
use glam::{Vec2, Vec3};
use std::collections::HashMap;

/// `v / |v|`, or None for a zero or non-finite `v`. Unlike `Vec3::try_normalize` it scales `v` by
/// its largest component first, so a tiny vector (whose squared length is subnormal and keeps few
/// bits, or underflows) or a huge one (whose squared length overflows) still comes out unit length:
/// glTF files can hold such normals, and fuzzing found one that came out 0.785 long.
pub fn normalize_robust(v: Vec3) -> Option<Vec3> {
    let largest = v.abs().max_element();
    if !(largest.is_finite() && largest > 0.0) {
        return None;
    }
    (v / largest).try_normalize()
}

/// Which tangent generator to use for a mesh that has a normal map but no TANGENT attribute.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TangentMethod {
    /// MikkTSpace, glTF's required algorithm.
    MikkTSpace,
    /// The lecture's method (Lengyel).
    Lengyel,
}

/// Gives `mesh` tangents with `method`, splitting vertices where corners disagree (mirror seams).
/// The mesh's normals and texture coordinates must be set; indices must be valid triangles.
/// Returns false where MikkTSpace gave up (it then leaves Lengyel's frames, which never fail).
pub fn generate_tangents(mesh: &Mesh, method: TangentMethod) -> (Mesh, bool) {
    let lengyel = || with_corner_tangents(mesh, &lengyel_tangents(mesh));
    match method {
        TangentMethod::Lengyel => (lengyel(), true),
        TangentMethod::MikkTSpace => match mikktspace_tangents(mesh) {
            Some(corners) => (with_corner_tangents(mesh, &corners), true),
            None => (lengyel(), false),
        },
    }
}

/// `(s, 1 − t)`: texture coordinates with v up the image (see the module doc).
fn uv_up(v: &Vertex) -> Vec2 {
    Vec2::new(v.texcoord[0], 1.0 - v.texcoord[1])
}

/// Lengyel's tangents, one per triangle corner (`mesh.indices.len()` entries), `[x, y, z, w]`.
pub fn lengyel_tangents(mesh: &Mesh) -> Vec<[f32; 4]> {
    let v = &mesh.vertices;
    // Per vertex and handedness (0: w = +1, 1: w = −1): summed s- and t-directions.
    let mut sums = vec![[(Vec3::ZERO, Vec3::ZERO); 2]; v.len()];
    let mut corner_side = Vec::with_capacity(mesh.indices.len());
    for tri in mesh.indices.chunks_exact(3) {
        let [a, b, c] = [tri[0], tri[1], tri[2]].map(|i| i as usize);
        let [p0, p1, p2] = [a, b, c].map(|i| Vec3::from_array(v[i].position));
        let [w0, w1, w2] = [a, b, c].map(|i| uv_up(&v[i]));
        let (q1, q2) = (p1 - p0, p2 - p0);
        let (d1, d2) = (w1 - w0, w2 - w0);
        // Solve [Q1 Q2] = [T B] [d1 d2]: T = (Δt2 Q1 − Δt1 Q2) / det, B = (Δs1 Q2 − Δs2 Q1) / det.
        // The sign of det is the triangle's UV orientation; dividing by |det| would only rescale, and
        // scaling by 1/det weights triangles by UV density as Lengyel does.
        let det = d1.x * d2.y - d2.x * d1.y;
        let (sdir, tdir) = if det.abs() > f32::MIN_POSITIVE && det.is_finite() {
            let r = 1.0 / det;
            ((q1 * d2.y - q2 * d1.y) * r, (q2 * d1.x - q1 * d2.x) * r)
        } else {
            (Vec3::ZERO, Vec3::ZERO)
        };
        let face_n = q1.cross(q2);
        // Handedness of this triangle's UV map: does B lie on the N × T side?
        let side = usize::from(face_n.cross(sdir).dot(tdir) < 0.0);
        for i in [a, b, c] {
            if sdir.is_finite() && tdir.is_finite() {
                sums[i][side].0 += sdir;
                sums[i][side].1 += tdir;
            }
            corner_side.push(side);
        }
    }
    mesh.indices
        .iter()
        .zip(corner_side)
        .map(|(&i, side)| {
            let vertex = &v[i as usize];
            let n = Vec3::from_array(vertex.normal);
            let (t, b) = sums[i as usize][side];
            frame(n, t, b, if side == 0 { 1.0 } else { -1.0 })
        })
        .collect()
}

/// Gram–Schmidt `t` against `n`; `w` from the side `b` lies on (or `default_w` if `b` says nothing).
/// A degenerate `t` (no UV gradient) becomes any unit vector perpendicular to `n`.
fn frame(n: Vec3, t: Vec3, b: Vec3, default_w: f32) -> [f32; 4] {
    let t = normalize_robust(t - n * n.dot(t)).unwrap_or_else(|| n.any_orthonormal_vector());
    let side = n.cross(t).dot(b);
    let w = if side > 0.0 {
        1.0
    } else if side < 0.0 {
        -1.0
    } else {
        default_w
    };
    [t.x, t.y, t.z, w]
}

/// MikkTSpace tangents, one per triangle corner, or None if the library reports failure.
pub fn mikktspace_tangents(mesh: &Mesh) -> Option<Vec<[f32; 4]>> {
    struct Corners<'a> {
        mesh: &'a Mesh,
        out: Vec<[f32; 4]>,
    }
    impl Corners<'_> {
        fn vertex(&self, face: usize, vert: usize) -> &Vertex {
            &self.mesh.vertices[self.mesh.indices[face * 3 + vert] as usize]
        }
    }
    impl bevy_mikktspace::Geometry for Corners<'_> {
        fn num_faces(&self) -> usize {
            self.mesh.indices.len() / 3
        }
        fn num_vertices_of_face(&self, _face: usize) -> usize {
            3
        }
        fn position(&self, face: usize, vert: usize) -> [f32; 3] {
            self.vertex(face, vert).position
        }
        fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
            self.vertex(face, vert).normal
        }
        fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
            uv_up(self.vertex(face, vert)).to_array()
        }
        fn set_tangent(
            &mut self,
            tangent_space: Option<bevy_mikktspace::TangentSpace>,
            face: usize,
            vert: usize,
        ) {
            // `None` marks a corner MikkTSpace could not give a frame; it keeps the zero below.
            if let Some(space) = tangent_space {
                self.out[face * 3 + vert] = space.tangent_encoded();
            }
        }
    }
    let mut corners = Corners {
        mesh,
        // A corner MikkTSpace skips (degenerate triangle) keeps this, and gets fixed up below.
        out: vec![[0.0, 0.0, 0.0, 0.0]; mesh.indices.len()],
    };
    bevy_mikktspace::generate_tangents(&mut corners).ok()?;
    let mut out = corners.out;
    for (t, &i) in out.iter_mut().zip(&mesh.indices) {
        let n = Vec3::from_array(mesh.vertices[i as usize].normal);
        let w = if t[3] < 0.0 { -1.0 } else { 1.0 };
        // Re-orthonormalise (MikkTSpace's output is unit but only nearly perpendicular after welding)
        // and replace any degenerate or non-finite result.
        let dir = Vec3::new(t[0], t[1], t[2]);
        let dir = if dir.is_finite() { dir } else { Vec3::ZERO };
        *t = frame(n, dir, n.cross(dir) * w, w);
    }
    Some(out)
}

/// A copy of `mesh` with `corner_tangents[k]` on the vertex of corner `k`: corners of one vertex that
/// agree share it, corners that disagree get their own copies. Vertices no triangle uses are dropped.
pub fn with_corner_tangents(mesh: &Mesh, corner_tangents: &[[f32; 4]]) -> Mesh {
    let mut map: HashMap<(u32, [u32; 4]), u32> = HashMap::with_capacity(mesh.vertices.len());
    let mut vertices = Vec::with_capacity(mesh.vertices.len());
    let indices = mesh
        .indices
        .iter()
        .zip(corner_tangents)
        .map(|(&i, t)| {
            *map.entry((i, t.map(f32::to_bits))).or_insert_with(|| {
                vertices.push(Vertex {
                    tangent: *t,
                    ..mesh.vertices[i as usize]
                });
                (vertices.len() - 1) as u32
            })
        })
        .collect();
    Mesh { vertices, indices }
}

/// The angle in degrees between two tangent directions (their xyz).
pub fn angle_deg(a: [f32; 4], b: [f32; 4]) -> f32 {
    let (a, b) = (Vec3::new(a[0], a[1], a[2]), Vec3::new(b[0], b[1], b[2]));
    a.angle_between(b).to_degrees()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalize_robust_is_unit_for_tiny_and_huge_vectors() {
        for v in [
            Vec3::new(0.0, 1.4e-22, 1e-30),
            Vec3::new(3e-45, 0.0, 0.0),
            Vec3::splat(1e30),
            Vec3::new(-2.0, 0.5, 1.0),
        ] {
            let n = normalize_robust(v).expect("non-zero");
            assert!((n.length() - 1.0).abs() < 1e-6, "{v} -> {n}");
            assert!(n.dot(v) > 0.0, "{v} -> {n}");
        }
        assert_eq!(normalize_robust(Vec3::ZERO), None);
        assert_eq!(normalize_robust(Vec3::new(f32::INFINITY, 0.0, 0.0)), None);
        assert_eq!(normalize_robust(Vec3::new(f32::NAN, 1.0, 0.0)), None);
    }

    fn vertex(p: [f32; 3], uv: [f32; 2]) -> Vertex {
        Vertex {
            position: p,
            normal: [0.0, 0.0, 1.0],
            tangent: [0.0; 4],
            texcoord: uv,
        }
    }

    /// Two quads in z = 0 sharing the seam x = 0; the right one's s runs backwards (mirrored).
    fn mirrored_pair() -> Mesh {
        let vertices = vec![
            vertex([-1.0, -1.0, 0.0], [0.0, 1.0]),
            vertex([0.0, -1.0, 0.0], [1.0, 1.0]),
            vertex([0.0, 1.0, 0.0], [1.0, 0.0]),
            vertex([-1.0, 1.0, 0.0], [0.0, 0.0]),
            vertex([1.0, -1.0, 0.0], [0.0, 1.0]),
            vertex([1.0, 1.0, 0.0], [0.0, 0.0]),
        ];
        Mesh {
            vertices,
            indices: vec![0, 1, 2, 0, 2, 3, 1, 4, 5, 1, 5, 2],
        }
    }

    #[test]
    fn both_methods_split_the_mirror_seam_and_flip_w() {
        for method in [TangentMethod::MikkTSpace, TangentMethod::Lengyel] {
            let (mesh, ok) = generate_tangents(&mirrored_pair(), method);
            assert!(ok);
            assert_eq!(mesh.vertices.len(), 8, "{method:?}: seam vertices split");
            for v in &mesh.vertices {
                let t = Vec3::new(v.tangent[0], v.tangent[1], v.tangent[2]);
                let b = Vec3::Z.cross(t) * v.tangent[3];
                let right = v.position[0] > 0.0 || (v.position[0] == 0.0 && v.tangent[0] < 0.0);
                let want_t = if right { -Vec3::X } else { Vec3::X };
                assert!((t - want_t).length() < 1e-5, "{method:?} {v:?}");
                // B points up the image (t decreasing), which is +y here on both halves.
                assert!((b - Vec3::Y).length() < 1e-5, "{method:?} {v:?}");
            }
        }
    }

    #[test]
    fn degenerate_uvs_still_give_unit_perpendicular_tangents() {
        let mut m = mirrored_pair();
        for v in &mut m.vertices {
            v.texcoord = [0.5, 0.5];
        }
        for corner in lengyel_tangents(&m) {
            let t = Vec3::new(corner[0], corner[1], corner[2]);
            assert!((t.length() - 1.0).abs() < 1e-5 && t.z.abs() < 1e-5);
        }
    }
}
