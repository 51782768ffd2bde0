//! Tessellation: Bézier patches → an indexed triangle mesh ready for a vertex buffer.
//!
//! Each patch is sampled on a regular `(N + 1) × (N + 1)` grid, `u_k = k / N` along rows and
//! `v_j = j / N` across them. The per-vertex work is arranged so that almost nothing is recomputed:
//!
//! 1. **Basis tables, once per (degree, N).** `B_i^d(t_k)` and the lowered `B_i^{d−1}(t_k)` for every
//!    sample `k`. Every patch of that degree shares them; no vertex ever evaluates a polynomial.
//! 2. **Row contraction, once per `v_j`.** For a fixed `v` the patch is a Bézier *curve* in `u`
//!    whose control points are `Q[c] = Σ_r B_r(v) P[r][c]`; likewise `∂P/∂v` is the curve with
//!    control points `Qv[c] = Σ_r B_r^{n−1}(v) n (P[r+1][c] − P[r][c])`, and `∂P/∂u` is the curve of
//!    differences `m (Q[c+1] − Q[c])`. That is `O(m n)` work per row instead of per vertex, in
//!    `f64` and by coordinate (`row_curves`).
//! 3. **Short sums, per vertex.** `P = Σ_c B_c(u) Q[c]`, `Pu = Σ_c B_c^{m−1}(u) ΔQ[c]`,
//!    `Pv = Σ_c B_c(u) Qv[c]`: `3m + 2` multiply-adds per coordinate.
//!
//! The samples of a row are processed `LANES` (8) at a time in structure-of-arrays form (`px[l]`,
//! `py[l]`, … for `l < LANES`): every operation is the same on all lanes, so the compiler maps each
//! to one SIMD instruction, and the nine accumulators of a block stay in registers across the
//! degree loop, whatever the degree. The vertex math runs in `f32` — the precision of the vertex
//! buffer — while the tables and the row contraction stay in `f64`. On x86-64 CPUs with AVX2 and
//! FMA the same code is also compiled for those (chosen at run time), doubling the SIMD width.
//!
//! The GPU's packed vertex needs no unit vectors (its octahedral code depends on a direction
//! only), so for it the frame is the raw `Pu × Pv` and `Pu`, without square roots or divisions;
//! the AVX2 build computes that block in intrinsics (`block_sums_avx2`), with the operations of
//! the lane-by-lane code in the same order, so that the whole block stays in registers from its
//! sums to its stores. On CPUs with AVX-512 a third build writes a row's full pairs of blocks as
//! blocks of sixteen samples (`wide_rows`) and the rows' samples `u = 1` as a column of them
//! (`end_column`), again with the same operations, so the same bits.
//!
//! When N is a multiple of 8 a row's last block holds the single sample `u = 1`, where the sums
//! reduce exactly to the curves' last points; it skips them (`end_of_row`). Where a mesh wants its
//! indices written out ([`tessellate`]), a patch's go out one band of quads between its rows, so
//! that their stores drain while the next row computes; what the renderer uploads
//! ([`tessellate_packed`]) is vertices only, every patch sharing one index pattern
//! (`patch_grid`).
//!
//! The parts, one file each: the sampled bases and what else every patch shares (`tables`), one
//! block of eight samples from its sums to its stores (`blocks`), the AVX-512 rows (`wide_rows`,
//! `end_column`); this file holds the patch's row loop and the calls that run it.
//!
//! Degenerate samples need care. A collapsed row (a whole row of control points in one place, as at
//! the teapot lid's apex) is detected exactly and gets the limit normal of [`BezierPatch::normal`]
//! through the same SIMD path. Any other sample with `Pu × Pv ≈ 0` (relative to the patch size) is
//! recomputed with [`BezierPatch::frame`] in `f64`. So no NaN reaches the mesh.

use std::mem::MaybeUninit;
use std::sync::{Mutex, PoisonError};

#[cfg(target_arch = "x86_64")]
use super::block_writer::has_avx512;
use super::block_writer::{VertexLayout, LANES};
use super::huge_pages;
use super::mesh::Mesh;
use super::patch::BezierPatch;
use super::patch_grid::PatchGrid;
use super::row_curves::RowCurves;

mod blocks;
#[cfg(target_arch = "x86_64")]
mod end_column;
mod tables;
mod wide_rows;

use blocks::{block, end_of_row, finish_block, row_end, RowInputs, RowState};
use tables::Tables;

use wide_rows::write_wide_blocks;

/// Chunks of patches per thread in [`tessellate_parallel`]: enough that the threads finish
/// within a chunk of each other, few enough that taking one (a lock) costs nothing.
const CHUNKS_PER_THREAD: usize = 8;

/// `|Pu × Pv|` below this (partials of the patch scaled to unit size, so a fraction of `size²`)
/// sends a sample to the exact `f64` fallback. Generous
/// compared to `f32` rounding (~1e-7) so noise never passes for a normal; the fallback is exact, so
/// a false alarm costs time, never accuracy.
const FALLBACK_NORMAL: f32 = 1e-5;
/// Same for the tangent's length `|Pu|` at unit size (a fraction of `size`).
const FALLBACK_TANGENT: f32 = 1e-5;

/// A patch's degrees in `u` and `v`, either fixed at compile time or read at run time. The row
/// contraction is generic over it: with [`Bicubic`] (the teapot's, and the common case) its loops
/// over control points have constant trip counts and unroll, their bounds checks vanish, and the
/// `f64` accumulators stay in registers instead of on the stack. Both kinds run the same
/// operations in the same order, so they produce the same bits.
trait Degrees: Copy {
    fn u(self) -> usize;
    fn v(self) -> usize;
}

/// Degree 3 in both directions.
#[derive(Clone, Copy)]
struct Bicubic;

impl Degrees for Bicubic {
    #[inline(always)]
    fn u(self) -> usize {
        3
    }
    #[inline(always)]
    fn v(self) -> usize {
        3
    }
}

/// Any degrees, read from the patch.
#[derive(Clone, Copy)]
struct AnyDegrees {
    u: usize,
    v: usize,
}

impl Degrees for AnyDegrees {
    #[inline(always)]
    fn u(self) -> usize {
        self.u
    }
    #[inline(always)]
    fn v(self) -> usize {
        self.v
    }
}

/// Per-patch and per-row working storage, allocated once per thread and reused.
#[derive(Default)]
struct Scratch {
    /// The patch's nets and the current row's curves.
    curves: RowCurves,
    /// The rows' samples `u = 1`, where the build writes them as a column.
    #[cfg(target_arch = "x86_64")]
    ends: end_column::EndColumn,
}

/// Tessellates one patch into its `(N + 1)²` vertices and, where `indices` is given, its `6 N²`
/// indices; `base` is the index of its first vertex in the whole mesh.
#[inline(always)]
fn tessellate_patch<const AVX2: bool, const WIDE: bool, D: Degrees, V: VertexLayout>(
    degrees: D,
    patch: &BezierPatch,
    tables: &Tables,
    s: &mut Scratch,
    base: u32,
    vertices: &mut [MaybeUninit<V>],
    indices: Option<&mut [MaybeUninit<u32>]>,
) {
    let segments = tables.segments;
    let samples = segments + 1;
    let (m, n) = (degrees.u(), degrees.v());
    debug_assert_eq!((m, n), (patch.degree_u, patch.degree_v));
    let cols = m + 1;
    assert_eq!(
        patch.points.len(),
        cols * (n + 1),
        "BezierPatch with inconsistent fields (use BezierPatch::new)"
    );
    let points = &patch.points[..cols * (n + 1)];
    let bu = tables.basis(m);
    let bv = tables.basis(n);

    // Only the partials' directions are used, so they are computed for the patch scaled to
    // unit size: |Pu × Pv|² is then about 1 whether the patch spans 1e-12 or 1e12 units, where
    // at scale it would underflow or overflow f32 (the teapot at 1e12 gave zero normals), and
    // the fallback thresholds are plain constants.
    let size = patch.size();
    let unit = if size > 0.0 { 1.0 / size } else { 1.0 };
    let floors = (
        FALLBACK_NORMAL * FALLBACK_NORMAL,
        FALLBACK_TANGENT * FALLBACK_TANGENT,
    );

    s.curves.start_patch(points, (cols, n), unit);
    let m_unit = m as f64 * unit;
    // On AVX-512 the rows are written in wide blocks, and their samples u = 1 gathered and written
    // as a column every sixteen rows (`end_column`).
    #[cfg(target_arch = "x86_64")]
    let wide_rows = WIDE && V::WIDE_AVX512;
    #[cfg(not(target_arch = "x86_64"))]
    let wide_rows = false;
    #[cfg(target_arch = "x86_64")]
    s.ends.clear();

    // The indices go out one band of quads at a time, between the rows, so that their stores
    // spread among the rows' arithmetic: written in one 24-bytes-a-vertex burst after the patch's
    // vertices, they drew a fifth of perf's samples, between rows a tenth.
    let band = 6 * segments;
    let mut bands = indices.map(|indices| {
        indices
            .chunks_exact_mut(band)
            .zip(tables.quad_indices.chunks_exact(band))
    });
    let params = &tables.params;
    // By index, not `chunks_exact_mut`: the column of samples u = 1 writes into earlier rows.
    for j in 0..samples {
        let row = &mut vertices[j * samples..][..samples];
        if let Some((slots, pattern)) = bands.as_mut().filter(|_| j > 0).and_then(Iterator::next) {
            for (slot, &i) in slots.iter_mut().zip(pattern) {
                slot.write(base + i);
            }
        }
        let inward = if 2 * j < segments { 1.0 } else { -1.0 };
        let weights = (
            &bv.by_sample[j * (n + 1)..(j + 1) * (n + 1)],
            &bv.lowered_by_sample[j * n..(j + 1) * n],
        );
        let collapsed = s.curves.contract::<AVX2>(cols, weights, inward, m_unit);

        let v = j as f64 / segments as f64;
        let state = RowState {
            patch,
            params,
            segments,
            v,
            tex_t: (1.0 - v) as f32,
            apex: collapsed.then(|| s.curves.rounded(cols)[0].map(|axis| axis[0])),
        };
        // On AVX-512 the wide blocks first; then the (other) full blocks, their weights taken in
        // step with them: no index, no bounds checks. The eight-lane blocks read the curves
        // splatted, which a row of wide blocks and a column sample need not write.
        let wide = match wide_rows {
            true => write_wide_blocks::<WIDE, V>(
                row,
                RowInputs::new(bu, &s.curves, m),
                &state,
                m,
                floors,
            ),
            false => 0,
        };
        // What the wide blocks left: nothing, or the sample u = 1 that goes to the column.
        let left = samples - wide;
        let wide_row_done = left == 0 || (left == 1 && bu.ends_exactly);
        if !(wide_rows && wide_row_done) {
            s.curves.splat(cols);
        }
        let inputs = RowInputs::new(bu, &s.curves, m);
        let (row, first) = (&mut row[wide..], wide / LANES);
        let mut full = row.chunks_exact_mut(LANES);
        let (width, lowered_width) = (m + 1, m.max(1));
        let weights = (inputs.weights[first * width..].chunks_exact(width))
            .zip(inputs.lowered[first * lowered_width..].chunks_exact(lowered_width));
        for (i, (out, w)) in (&mut full).zip(weights).enumerate() {
            let b = first + i;
            finish_block::<AVX2, V>(out, block::<AVX2, V>(inputs, w, m, b, floors), &state, b);
        }
        // The row's short last block, where N + 1 is not a multiple of 8; a block of one is the
        // sample u = 1. Each kind of block gets its own copy of `finish_block`: merged into
        // one, they would meet in memory instead of registers.
        let (rest, b) = (full.into_remainder(), samples / LANES);
        if rest.len() == 1 && bu.ends_exactly {
            #[cfg(target_arch = "x86_64")]
            if wide_rows {
                if s.ends.push(row_end(inputs), state.tex_t, state.apex) {
                    let ends = &mut s.ends;
                    // SAFETY: `WIDE` is true only in `tessellate_range_avx512`, which runs after
                    // the CPU was found to support AVX-512 F, DQ and VL, AVX2 and FMA.
                    unsafe { end_column::write(vertices, ends, patch, params, segments, floors) };
                }
                continue;
            }
            finish_block::<AVX2, V>(rest, end_of_row::<AVX2, V>(inputs, floors), &state, b);
        } else if !rest.is_empty() {
            let w = inputs.block_weights(b, m);
            finish_block::<AVX2, V>(rest, block::<AVX2, V>(inputs, w, m, b, floors), &state, b);
        }
    }

    debug_assert!(
        bands.is_none_or(|mut rest| rest.next().is_none()),
        "a band of quads between each pair of rows"
    );
    // The column's last rows, fewer than sixteen.
    #[cfg(target_arch = "x86_64")]
    if wide_rows && !s.ends.is_empty() {
        let ends = &mut s.ends;
        // SAFETY: as in the rows' loop.
        unsafe { end_column::write(vertices, ends, patch, params, segments, floors) };
    }
}

/// Tessellates consecutive patches into the given (uninitialised) slices, which must hold exactly
/// their vertices and, where given, their indices; every element is written.
#[inline(always)]
fn tessellate_range_with<const AVX2: bool, const WIDE: bool, V: VertexLayout>(
    patches: &[BezierPatch],
    tables: &Tables,
    first_vertex: u32,
    vertices: &mut [MaybeUninit<V>],
    mut indices: Option<&mut [MaybeUninit<u32>]>,
) {
    let segments = tables.segments as u32;
    let (per_v, per_i) = (
        Mesh::vertices_per_patch(segments),
        Mesh::indices_per_patch(segments),
    );
    assert_eq!(vertices.len(), patches.len() * per_v);
    assert!(indices
        .as_ref()
        .is_none_or(|i| i.len() == patches.len() * per_i));
    let mut scratch = Scratch::default();
    for (i, (patch, v)) in patches
        .iter()
        .zip(vertices.chunks_exact_mut(per_v))
        .enumerate()
    {
        let base = first_vertex + (i * per_v) as u32;
        let ix = indices
            .as_deref_mut()
            .map(|ix| &mut ix[i * per_i..(i + 1) * per_i]);
        match (patch.degree_u, patch.degree_v) {
            (3, 3) => tessellate_patch::<AVX2, WIDE, _, V>(
                Bicubic,
                patch,
                tables,
                &mut scratch,
                base,
                v,
                ix,
            ),
            (u, v_deg) => {
                let degrees = AnyDegrees { u, v: v_deg };
                tessellate_patch::<AVX2, WIDE, _, V>(
                    degrees,
                    patch,
                    tables,
                    &mut scratch,
                    base,
                    v,
                    ix,
                )
            }
        }
    }
}

/// The same code compiled for AVX2 + FMA: 8-wide registers and fused multiply-adds.
///
/// # Safety
/// The CPU must support AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn tessellate_range_avx2<V: VertexLayout>(
    patches: &[BezierPatch],
    tables: &Tables,
    first_vertex: u32,
    vertices: &mut [MaybeUninit<V>],
    indices: Option<&mut [MaybeUninit<u32>]>,
) {
    tessellate_range_with::<true, false, V>(patches, tables, first_vertex, vertices, indices)
}

/// The same code compiled for AVX-512 (F, DQ, VL), AVX2 and FMA: the AVX2 build, with its rows'
/// full wide blocks of sixteen samples in 512-bit registers where the layout has a wide writer.
///
/// # Safety
/// The CPU must support AVX-512 F, DQ and VL, AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2,fma")]
unsafe fn tessellate_range_avx512<V: VertexLayout>(
    patches: &[BezierPatch],
    tables: &Tables,
    first_vertex: u32,
    vertices: &mut [MaybeUninit<V>],
    indices: Option<&mut [MaybeUninit<u32>]>,
) {
    tessellate_range_with::<true, true, V>(patches, tables, first_vertex, vertices, indices)
}

/// Which compiled variant of the inner loops to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Variant {
    /// The widest this CPU supports. The choice depends only on the CPU, so serial and parallel
    /// tessellation on one machine always use the same arithmetic.
    Best,
    /// AVX2 and FMA where the CPU has them, even if it has AVX-512 (to test the wide blocks
    /// against the blocks they replace).
    #[cfg_attr(not(test), allow(dead_code))]
    Avx2,
    /// Baseline instructions only (to test the path other CPUs take).
    #[cfg_attr(not(test), allow(dead_code))]
    Portable,
}

fn tessellate_range<V: VertexLayout>(
    patches: &[BezierPatch],
    tables: &Tables,
    first_vertex: u32,
    vertices: &mut [MaybeUninit<V>],
    indices: Option<&mut [MaybeUninit<u32>]>,
    variant: Variant,
) {
    #[cfg(target_arch = "x86_64")]
    {
        let avx2 = is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma");
        if variant == Variant::Best && has_avx512() {
            // SAFETY: all five features were just detected on this CPU.
            return unsafe {
                tessellate_range_avx512(patches, tables, first_vertex, vertices, indices)
            };
        }
        if variant != Variant::Portable && avx2 {
            // SAFETY: both features were just detected on this CPU.
            return unsafe {
                tessellate_range_avx2(patches, tables, first_vertex, vertices, indices)
            };
        }
    }
    let _ = variant; // only x86-64 has a choice
    tessellate_range_with::<false, false, V>(patches, tables, first_vertex, vertices, indices)
}

/// Vertices for `patches` at `segments`, checking the mesh is addressable with `u32` indices.
fn vertex_count(patches: &[BezierPatch], segments: u32) -> usize {
    let vertices = patches
        .len()
        .checked_mul(Mesh::vertices_per_patch(segments));
    let vertices = vertices.filter(|&v| v <= u32::MAX as usize + 1);
    vertices.unwrap_or_else(|| {
        panic!(
            "{} patches at N = {segments} exceed u32 indices",
            patches.len()
        )
    })
}

/// Tessellates every patch at `segments` (N, clamped to ≥ 1) per edge: `(N + 1)²` vertices and
/// `2 N²` triangles per patch, in patch order, triangles CCW seen from the normal side.
///
/// # Panics
/// If the mesh would need more than 2³² vertices, or a patch's fields are inconsistent.
pub fn tessellate(patches: &[BezierPatch], segments: u32) -> Mesh {
    tessellate_parallel(patches, segments, 1)
}

/// [`tessellate`] on `threads` scoped threads (the caller's among them), which take contiguous
/// chunks of patches in turn. Every chunk writes its own disjoint part of the output, so the
/// result is bit-identical to `tessellate` (same code, same arithmetic per patch) and nothing is
/// copied afterwards.
pub fn tessellate_parallel(patches: &[BezierPatch], segments: u32, threads: usize) -> Mesh {
    let mut mesh = Mesh::default();
    tessellate_into(patches, segments, threads, &mut mesh);
    mesh
}

/// [`tessellate_parallel`] into an existing mesh, reusing its allocations: for re-tessellating
/// every frame (a level-of-detail change, an animated control net) without fresh memory, whose
/// first touch costs a page fault per 4 KiB — more than the tessellation itself for big meshes.
pub fn tessellate_into(patches: &[BezierPatch], segments: u32, threads: usize, mesh: &mut Mesh) {
    let Mesh { vertices, indices } = mesh;
    tessellate_with(
        patches,
        segments,
        threads,
        Variant::Best,
        vertices,
        Some(indices),
    );
}

/// [`tessellate`] straight into what the renderer uploads: the GPU's vertex format, and no index
/// list (every patch's triangles are one shared pattern, see [`PatchGrid`]), without the `f32`
/// mesh in between. Its vertices are those of `PackedMesh::from(&tessellate(patches, segments))`:
/// positions and texture coordinates bit for bit, and frames whose octahedral codes may round
/// the other way near a tie (they encode the raw directions `Pu × Pv` and `Pu`, not the `f32`
/// mesh's unit vectors). [`PatchGrid::to_mesh`] gives that mesh's indices.
pub fn tessellate_packed(patches: &[BezierPatch], segments: u32) -> PatchGrid {
    let mut grid = PatchGrid::default();
    tessellate_packed_into(patches, segments, 1, &mut grid);
    grid
}

/// [`tessellate_into`] for a [`PatchGrid`]: `threads` groups, the allocation reused.
pub fn tessellate_packed_into(
    patches: &[BezierPatch],
    segments: u32,
    threads: usize,
    grid: &mut PatchGrid,
) {
    grid.segments = segments.max(1);
    tessellate_with(
        patches,
        segments,
        threads,
        Variant::Best,
        &mut grid.vertices,
        None,
    );
}

/// Fills `vertices` (and `indices`, where given) with the tessellation of `patches`, replacing
/// what they held but reusing their allocations.
fn tessellate_with<V: VertexLayout>(
    patches: &[BezierPatch],
    segments: u32,
    threads: usize,
    variant: Variant,
    vertices: &mut Vec<V>,
    mut indices: Option<&mut Vec<u32>>,
) {
    let segments = segments.max(1);
    let tables = Tables::new(patches, segments as usize, indices.is_some());
    let (per_v, per_i) = (
        Mesh::vertices_per_patch(segments),
        Mesh::indices_per_patch(segments),
    );
    let total_v = vertex_count(patches, segments);
    let total_i = patches.len() * per_i;
    vertices.clear();
    vertices.reserve(total_v);
    huge_pages::advise(vertices);
    if let Some(indices) = indices.as_deref_mut() {
        indices.clear();
        indices.reserve(total_i);
        huge_pages::advise(indices);
    }

    // The patches go in chunks, handed out in order to whichever thread is free. On cores that
    // other programs share, a thread that loses its core for a while then does less of the work
    // instead of keeping the others waiting at the end, as one fixed share per thread did. Each
    // chunk still writes its own slice of the output, so the bits are the same whoever
    // computes what.
    let threads = threads.max(1);
    let chunk = match threads {
        1 => patches.len(),
        _ => patches.len().div_ceil(threads * CHUNKS_PER_THREAD),
    }
    .max(1);
    let v_out = &mut vertices.spare_capacity_mut()[..total_v];
    let mut i_chunks = indices
        .as_deref_mut()
        .map(|indices| indices.spare_capacity_mut()[..total_i].chunks_mut(chunk * per_i));
    let work = patches
        .chunks(chunk)
        .zip(v_out.chunks_mut(chunk * per_v))
        .map(move |(group, v)| {
            // As many index chunks as vertex chunks: both cover `chunk` patches at a time.
            let i = i_chunks.as_mut().and_then(Iterator::next);
            (group, (v, i))
        });
    let first_vertex = |c: usize| (c * chunk * per_v) as u32;
    if threads == 1 {
        for (c, (group, (v, i))) in work.enumerate() {
            tessellate_range(group, &tables, first_vertex(c), v, i, variant);
        }
    } else {
        let chunks = patches.len().div_ceil(chunk);
        let work = Mutex::new(work.enumerate());
        // A poisoned lock means another worker panicked; the scope re-raises that panic.
        let next = || work.lock().unwrap_or_else(PoisonError::into_inner).next();
        let worker = || {
            while let Some((c, (group, (v, i)))) = next() {
                tessellate_range(group, &tables, first_vertex(c), v, i, variant);
            }
        };
        std::thread::scope(|scope| {
            // The calling thread works too rather than waiting idle: one spawn fewer.
            for _ in 1..threads.min(chunks) {
                scope.spawn(worker);
            }
            worker();
        });
    }
    // SAFETY: `tessellate_range` writes every element of the slices it is handed (it asserts their
    // lengths match its patches, and each patch writes exactly `per_v` vertices and, where asked,
    // `per_i` indices through `chunks_exact_mut`); the chunks above cover `..total_v` and
    // `..total_i` exactly, and every chunk is taken by some worker before the scope ends. A
    // panicking thread propagates out of `scope` before we get here, with the lengths still 0.
    unsafe {
        vertices.set_len(total_v);
        if let Some(indices) = indices {
            indices.set_len(total_i);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::blocks::block_lanes;
    use super::*;
    use crate::geometry::block_writer::Lanes3;
    use crate::geometry::{teapot, PackedMesh, PackedVertex, Vertex};

    #[test]
    fn portable_and_best_variants_agree() {
        // On a machine with AVX2 the tests above exercise only that path; this checks the
        // baseline one (which other CPUs run) against it. FMA rounds differently, so not bitwise.
        let patches = teapot();
        for segments in [1, 7, 8, 9, 16] {
            let best = tessellate(&patches, segments);
            let mut portable: Mesh = Mesh::default();
            let Mesh { vertices, indices } = &mut portable;
            tessellate_with(
                &patches,
                segments,
                2,
                Variant::Portable,
                vertices,
                Some(indices),
            );
            assert_eq!(best.indices, portable.indices);
            for (a, b) in best.vertices.iter().zip(&portable.vertices) {
                let (fa, fb): (&[f32], &[f32]) = (
                    bytemuck::cast_ref::<_, [f32; 12]>(a),
                    bytemuck::cast_ref::<_, [f32; 12]>(b),
                );
                let worst = fa
                    .iter()
                    .zip(fb)
                    .map(|(x, y)| (x - y).abs())
                    .fold(0.0, f32::max);
                assert!(worst < 2e-6, "N={segments}: {a:?} vs {b:?}");
            }
        }
    }

    #[test]
    fn packed_tessellation_is_the_packed_f32_mesh_to_the_codes_resolution() {
        // Both variants, serial and parallel, every block shape (full, partial, N = 1). Positions
        // and texture coordinates must be the f32 mesh's bits, and the grid's shared pattern
        // exactly its indices. The frame's octahedral codes come from the raw directions, not the
        // unit vectors the f32 mesh holds, so they may round the other way, rarely.
        let patches = teapot();
        let (mut frames, mut differ) = (0usize, 0usize);
        for segments in [1, 7, 8, 9, 16, 17, 64] {
            for variant in [Variant::Best, Variant::Portable] {
                let mut f32_mesh: Mesh = Mesh::default();
                let Mesh { vertices, indices } = &mut f32_mesh;
                tessellate_with(&patches, segments, 1, variant, vertices, Some(indices));
                let want = PackedMesh::from(&f32_mesh);
                for threads in [1, 2, 3] {
                    let mut grid = PatchGrid {
                        segments,
                        vertices: Vec::new(),
                    };
                    tessellate_with(
                        &patches,
                        segments,
                        threads,
                        variant,
                        &mut grid.vertices,
                        None,
                    );
                    let packed = grid.to_mesh();
                    assert_eq!(packed.indices, want.indices);
                    let at = format!("N = {segments}, {variant:?}, {threads} thread(s)");
                    assert_eq!(packed.vertices.len(), want.vertices.len(), "{at}");
                    for (got, want) in packed.vertices.iter().zip(&want.vertices) {
                        let bits = |x: [f32; 2]| x.map(f32::to_bits);
                        assert_eq!(
                            got.position.map(f32::to_bits),
                            want.position.map(f32::to_bits)
                        );
                        assert_eq!(bits(got.texcoord), bits(want.texcoord), "{at}");
                        // Both codes must name the same direction, to the codes' resolution
                        // (1.1e-4 rad for the tangent's 15-bit v): a code on the octahedral
                        // square's edge may also come out as its mirror twin across the seam.
                        let angle = |a: [f32; 3], b: [f32; 3]| {
                            let (a, b) = (glam::Vec3::from(a), glam::Vec3::from(b));
                            a.cross(b).length().atan2(a.dot(b))
                        };
                        let tangent = |v: &PackedVertex| {
                            let [x, y, z, _] = v.tangent();
                            [x, y, z]
                        };
                        let (dn, dt) = (
                            angle(got.normal(), want.normal()),
                            angle(tangent(got), tangent(want)),
                        );
                        let (g, w) = (got.frame, want.frame);
                        assert!(dn < 3e-4 && dt < 3e-4, "{at}: {g:?} vs {w:?}");
                        assert_eq!(got.tangent()[3], want.tangent()[3], "{at}: {g:?} vs {w:?}");
                        frames += 1;
                        differ += usize::from(got.frame != want.frame);
                    }
                }
            }
        }
        // Rounding the other way is a near tie: 2.5 % of the frames (about 0.6 % of the codes).
        assert!(differ * 20 < frames, "{differ} of {frames} frames differ");
    }

    /// Every block of the teapot's rows at `segments`, through the given block function.
    #[cfg(target_arch = "x86_64")]
    fn every_block(segments: usize, mut each: impl FnMut(RowInputs, usize, usize)) {
        let patches = teapot();
        let tables = Tables::new(&patches, segments, false);
        let mut s = Scratch::default();
        for patch in &patches {
            let (m, n) = (patch.degree_u, patch.degree_v);
            let unit = 1.0 / patch.size();
            s.curves.start_patch(&patch.points, (m + 1, n), unit);
            let (bu, bv) = (tables.basis(m), tables.basis(n));
            for j in 0..=segments {
                let weights = (
                    &bv.by_sample[j * (n + 1)..(j + 1) * (n + 1)],
                    &bv.lowered_by_sample[j * n..(j + 1) * n],
                );
                let inward = if 2 * j < segments { 1.0 } else { -1.0 };
                s.curves
                    .contract::<false>(m + 1, weights, inward, m as f64 * unit);
                s.curves.splat(m + 1);
                for b in 0..(segments + 1).div_ceil(LANES) {
                    each(RowInputs::new(bu, &s.curves, m), m, b);
                }
            }
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_avx2_block_is_the_lane_by_lane_block_bit_for_bit() {
        if !(is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")) {
            eprintln!("no AVX2 and FMA on this CPU: the intrinsics block never runs here");
            return;
        }
        let floors = (
            FALLBACK_NORMAL * FALLBACK_NORMAL,
            FALLBACK_TANGENT * FALLBACK_TANGENT,
        );
        let bits = |x: &Lanes3| x.map(|axis| axis.map(f32::to_bits));
        let mut blocks = 0;
        // Full blocks, a short last block (N = 9: 8 + 2), the zero-padded lanes included.
        for segments in [9, 16] {
            every_block(segments, |row, m, b| {
                // The AVX2 build's lane-by-lane code, fused like the intrinsics (`mul_add`).
                let want = block_lanes::<true, PackedVertex>(row, b, floors);
                let got = block::<true, PackedVertex>(row, row.block_weights(b, m), m, b, floors);
                assert_eq!(bits(&got.p), bits(&want.p));
                assert_eq!(bits(&got.n), bits(&want.n));
                assert_eq!(bits(&got.t), bits(&want.t));
                assert_eq!(got.degenerate, want.degenerate);
                blocks += 1;
            });
        }
        assert_eq!(blocks, 32 * (10 * 2 + 17 * 3));
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_wide_blocks_are_the_avx2_blocks_bit_for_bit() {
        if !has_avx512() {
            eprintln!("no AVX-512 on this CPU: the wide blocks never run here");
            return;
        }
        // The teapot (its lid's collapsed rows and the degenerate lanes of its bottom go block by
        // block) and patches of other degrees, at every count of wide blocks a row can hold and
        // every kind of remainder after them.
        let mut patches = teapot();
        let wavy = |m: usize, n: usize| {
            let points = (0..=n)
                .flat_map(|r| {
                    (0..=m).map(move |c| {
                        let (x, y) = (c as f64 / m as f64, r as f64 / n as f64);
                        glam::DVec3::new(x, y, (3.0 * x + 2.0 * y).sin() * 0.3)
                    })
                })
                .collect();
            BezierPatch::new(m, n, points).unwrap()
        };
        patches.extend([(1, 1), (2, 5), (4, 1), (7, 3)].map(|(m, n)| wavy(m, n)));
        // A patch whose edge u = 1 is one point: every row's last sample is degenerate, and the
        // column of row ends has to write it again exactly.
        let mut cone = wavy(3, 3);
        let tip = cone.points[3];
        for row in cone.points.chunks_exact_mut(4) {
            row[3] = tip;
        }
        patches.push(cone);
        for segments in [1, 7, 15, 16, 17, 24, 31, 32, 33, 47, 64] {
            let grid = |variant| {
                let mut vertices: Vec<PackedVertex> = Vec::new();
                tessellate_with(&patches, segments, 2, variant, &mut vertices, None);
                bytemuck::cast_slice::<_, u8>(&vertices).to_vec()
            };
            assert!(grid(Variant::Best) == grid(Variant::Avx2), "N = {segments}");
        }
    }

    #[test]
    fn the_packed_grid_reuses_its_allocation_and_records_its_level() {
        let patches = teapot();
        let mut grid = tessellate_packed(&patches, 16);
        assert_eq!((grid.segments, grid.patch_count()), (16, 32));
        let capacity = grid.vertices.capacity();
        tessellate_packed_into(&patches, 8, 2, &mut grid);
        assert_eq!((grid.segments, grid.patch_count()), (8, 32));
        assert_eq!(grid.vertices.capacity(), capacity);
        assert_eq!(
            grid.triangle_count(),
            tessellate(&patches, 8).triangle_count()
        );
        assert_eq!(tessellate_packed(&patches, 0).segments, 1);
    }

    /// One patch through `tessellate_patch` with the given degree handling: vertex bits, indices.
    fn one_patch<D: Degrees>(
        degrees: D,
        patch: &BezierPatch,
        segments: usize,
    ) -> (Vec<u32>, Vec<u32>) {
        let tables = Tables::new(std::slice::from_ref(patch), segments, true);
        let n = segments as u32;
        let mut v = vec![MaybeUninit::<Vertex>::uninit(); Mesh::vertices_per_patch(n)];
        let mut i = vec![MaybeUninit::<u32>::uninit(); Mesh::indices_per_patch(n)];
        let mut scratch = Scratch::default();
        tessellate_patch::<false, false, D, Vertex>(
            degrees,
            patch,
            &tables,
            &mut scratch,
            7,
            &mut v,
            Some(&mut i),
        );
        // SAFETY: `tessellate_patch` writes every element of both slices (see `tessellate_with`).
        let (v, i): (Vec<Vertex>, Vec<u32>) = unsafe {
            (
                v.into_iter().map(|x| x.assume_init()).collect(),
                i.into_iter().map(|x| x.assume_init()).collect(),
            )
        };
        (bytemuck::cast_slice(&v).to_vec(), i)
    }

    #[test]
    fn bicubic_specialisation_matches_the_generic_path_bit_for_bit() {
        // The unrolled row contraction must be an optimisation only: same operations, same order.
        for patch in teapot().iter().step_by(3) {
            for segments in [1, 7, 8, 9, 16] {
                let generic = one_patch(AnyDegrees { u: 3, v: 3 }, patch, segments);
                assert_eq!(
                    one_patch(Bicubic, patch, segments),
                    generic,
                    "N = {segments}"
                );
            }
        }
    }
}
