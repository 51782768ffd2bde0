//! geometry layer: Bernstein polynomials, Bézier curves and patches, tessellation, `.bpt` parsing.
//!
//! Pure math, no Vulkan: everything here is testable on any machine. Read in this order:
//! [`bernstein`](mod@bernstein) (the basis), [`curve`] (curves by de Casteljau and by Bernstein
//! sums), [`patch`] (tensor-product surfaces, normals, tangent frames), [`mesh`](mod@mesh) (the
//! triangle mesh), [`tessellate`](mod@tessellate) (fast sampling into a mesh), [`packed_vertex`]
//! (the 28-byte vertex the GPU reads, which the tessellator writes directly), [`patch_grid`]
//! (what the renderer uploads: those vertices, and one index pattern for every patch), [`bpt`] (the file
//! format), and
//! [`camera_path`] (the lecture's camera flight through keys).
//! Conventions (Z-up, `u` along a row, `(s, t) = (u, 1 − v)`) are in docs/conventions.md.

pub mod bernstein;
#[cfg(target_arch = "x86_64")]
mod block_sums_avx2;
#[cfg(target_arch = "x86_64")]
mod block_sums_avx512;
mod block_writer;
pub mod bpt;
pub mod camera_path;
pub mod curve;
pub mod huge_pages;
pub mod mesh;
pub mod packed_vertex;
pub mod patch;
pub mod patch_grid;
mod row_curves;
pub mod tangents;
pub mod tessellate;

pub use bernstein::{bernstein, binomial};
pub use bpt::{parse_bpt, BptError};
pub use camera_path::{CameraPath, PathMode, PathOptions};
pub use curve::BezierCurve;
pub use mesh::{box_corners, placed_box, Mesh, Vertex};
pub use packed_vertex::{PackedMesh, PackedVertex};
pub use patch::{BezierPatch, TangentFrame};
pub use patch_grid::{grid_indices, PatchGrid};
pub use tessellate::{
    tessellate, tessellate_into, tessellate_packed, tessellate_packed_into, tessellate_parallel,
};

/// Newell's teapot (`builtin:teapot`): 32 bicubic patches, Z-up, normals outward.
const TEAPOT_BPT: &str = include_str!("../../assets/teapot.bpt");

/// The built-in teapot, parsed from the embedded `assets/teapot.bpt`.
pub fn teapot() -> Vec<BezierPatch> {
    // The text is part of the binary and covered by the test suite, so this cannot fail at run time.
    parse_bpt(TEAPOT_BPT).expect("embedded teapot.bpt is valid")
}
