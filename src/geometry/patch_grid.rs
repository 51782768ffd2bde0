//! Patches tessellated for the GPU: packed vertices only, the indices implied.
//!
//! Every patch tessellated at N segments per edge is the same `(N + 1) × (N + 1)` grid of
//! samples, so every patch's triangles are the same list of grid positions. The indices of patch
//! `p` are `p · (N + 1)²` plus one fixed pattern ([`grid_indices`]), and a mesh's index list is
//! that pattern repeated with a growing base: 24 bytes a vertex (6 N² indices of 4 bytes for
//! `(N + 1)²` vertices) that say nothing the count of patches does not already say.
//!
//! A [`PatchGrid`] therefore holds the vertices alone. The renderer uploads the one pattern and
//! draws it once per patch with the patch's first vertex as the draw's `vertexOffset`, so neither
//! the tessellator nor the upload moves the 24 bytes, and the GPU keeps 28 bytes a vertex instead
//! of 52. Where a full index list is needed (a mesh for export or a test), [`PatchGrid::to_mesh`]
//! writes it out.

use super::mesh::Mesh;
use super::packed_vertex::{PackedMesh, PackedVertex};

/// One patch's triangles at `segments` (N, clamped to ≥ 1) per edge, as indices into its own
/// `(N + 1)²` vertices (row-major, `u` along a row): two triangles per grid quad,
/// counter-clockwise in `(u, v)`. Since the normal is `Pu × Pv`, a triangle that is
/// counter-clockwise in the parameter plane is counter-clockwise seen from the normal's side.
pub fn grid_indices(segments: u32) -> Vec<u32> {
    let segments = segments.max(1);
    let stride = segments + 1;
    let mut indices = Vec::with_capacity(Mesh::indices_per_patch(segments));
    for j in 0..segments {
        for a in j * stride..j * stride + segments {
            indices.extend_from_slice(&[a, a + 1, a + 1 + stride, a, a + 1 + stride, a + stride]);
        }
    }
    indices
}

/// Patches tessellated on the CPU in the GPU's vertex format: patch `p`'s `(N + 1)²` vertices
/// start at `p · (N + 1)²`, and its triangles are [`grid_indices`] added to that base.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PatchGrid {
    /// N, the segments per patch edge (≥ 1 once tessellated).
    pub segments: u32,
    /// Every patch's vertices, patch after patch.
    pub vertices: Vec<PackedVertex>,
}

impl PatchGrid {
    /// Vertices each patch holds: `(N + 1)²`.
    pub fn vertices_per_patch(&self) -> usize {
        Mesh::vertices_per_patch(self.segments)
    }

    /// How many patches the grid holds.
    pub fn patch_count(&self) -> usize {
        self.vertices.len() / self.vertices_per_patch()
    }

    /// Triangles over all patches: `2 N²` each.
    pub fn triangle_count(&self) -> usize {
        self.patch_count() * Mesh::indices_per_patch(self.segments) / 3
    }

    /// The same triangles as one indexed mesh, the pattern written out once per patch: what
    /// `tessellate` gives for the same patches, packed.
    pub fn to_mesh(&self) -> PackedMesh {
        let pattern = grid_indices(self.segments);
        let per_patch = self.vertices_per_patch() as u32;
        let indices = (0..self.patch_count() as u32)
            .flat_map(|p| pattern.iter().map(move |&i| p * per_patch + i))
            .collect();
        PackedMesh {
            vertices: self.vertices.clone(),
            indices,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pattern_covers_each_quad_with_two_counter_clockwise_triangles() {
        // On the grid in (u, v) = (column, row), each triangle's signed area is +1/2 and the
        // quads are each covered once: the pattern's area is the grid's, N².
        for segments in [1u32, 2, 5, 16] {
            let stride = segments + 1;
            let indices = grid_indices(segments);
            assert_eq!(indices.len(), 6 * (segments * segments) as usize);
            let at = |i: u32| ((i % stride) as i64, (i / stride) as i64);
            let mut twice_area = 0;
            for tri in indices.chunks_exact(3) {
                let [(x0, y0), (x1, y1), (x2, y2)] = [at(tri[0]), at(tri[1]), at(tri[2])];
                let cross = (x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0);
                assert_eq!(cross, 1, "N = {segments}: {tri:?}");
                twice_area += cross;
            }
            assert_eq!(twice_area, 2 * i64::from(segments * segments));
            assert!(indices.iter().all(|&i| i < stride * stride));
        }
    }

    #[test]
    fn the_written_out_mesh_adds_each_patch_base() {
        let grid = PatchGrid {
            segments: 2,
            vertices: vec![PackedVertex::default(); 3 * 9],
        };
        assert_eq!((grid.patch_count(), grid.triangle_count()), (3, 24));
        let mesh = grid.to_mesh();
        let pattern = grid_indices(2);
        for (p, indices) in mesh.indices.chunks_exact(pattern.len()).enumerate() {
            let shifted: Vec<u32> = pattern.iter().map(|i| i + 9 * p as u32).collect();
            assert_eq!(indices, shifted);
        }
        assert_eq!(mesh.indices.len(), 3 * pattern.len());
    }
}
