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

impl<V> Mesh<V> {
    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }
}
