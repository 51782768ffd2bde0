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
//! Degenerate samples need care. A collapsed row (a whole row of control points in one place, as at
//! the teapot lid's apex) is detected exactly and gets the limit normal of [`BezierPatch::normal`]
//! through the same SIMD path. Any other sample with `Pu × Pv ≈ 0` (relative to the patch size) is
//! recomputed with [`BezierPatch::frame`] in `f64`. So no NaN reaches the mesh.

use std::mem::MaybeUninit;
use std::sync::{Mutex, PoisonError};

use super::bernstein::bernstein_all_into;
#[cfg(target_arch = "x86_64")]
use super::block_sums_avx2;
#[cfg(target_arch = "x86_64")]
use super::block_writer::has_avx512;
use super::block_writer::{Lanes3, Samples, VertexLayout, LANES, WIDE_LANES};
use super::huge_pages;
use super::mesh::Mesh;
use super::patch::BezierPatch;
use super::patch_grid::{grid_indices, PatchGrid};
use super::row_curves::{Curve32, RowCurves};

#[cfg(target_arch = "x86_64")]
mod end_column;
mod wide_rows;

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

/// Bernstein polynomials of one degree sampled at `t_k = k / N`, `k = 0..=N`.
struct SampledBasis {
    degree: usize,
    /// `B_i^d(t_k)` at `[k * (d + 1) + i]`: one sample's weights together (for contracting rows).
    by_sample: Vec<f64>,
    /// `B_i^{d−1}(t_k)` at `[k * d + i]`.
    lowered_by_sample: Vec<f64>,
    /// Per block of [`LANES`] samples, per basis function, the lanes' values:
    /// `B_i^d(t_{b·LANES + l})` at `[b][i][l]`, zero-padded past `k = N`. One block's weights are
    /// contiguous, and the loop over `i` reads them in order.
    blocks: Vec<[f32; LANES]>,
    /// The same for the lowered degree `d − 1`, at `[b][i][l]` (for `d = 0`, one zero weight a
    /// block).
    lowered_blocks: Vec<[f32; LANES]>,
    /// `blocks` and `lowered_blocks` for wide blocks of [`WIDE_LANES`] samples, the row's full
    /// ones only: `B_i(t_{w·WIDE_LANES + l})` at `[w][i][l]`.
    wide_blocks: Vec<[f32; WIDE_LANES]>,
    wide_lowered_blocks: Vec<[f32; WIDE_LANES]>,
    /// Whether both tables' `f32` weights at `t = 1` are exactly `[0, …, 0, 1]` (they are: the
    /// recurrence multiplies by `1 − t = 0`), which [`end_of_row`] relies on.
    ends_exactly: bool,
}

impl SampledBasis {
    fn new(degree: usize, segments: usize) -> Self {
        let samples = segments + 1;
        // Plain loops into preallocated tables: built per call, these ran through per-sample
        // `Vec`s and iterator chains at ~28 000 instructions a call, 4 % of a call at N = 16.
        let sampled = |d: usize| {
            let mut table = vec![0.0; samples * (d + 1)];
            for (k, weights) in table.chunks_exact_mut(d + 1).enumerate() {
                bernstein_all_into(d, k as f64 / segments as f64, weights);
            }
            table
        };
        let by_sample = sampled(degree);
        let lowered_by_sample = match degree {
            0 => Vec::new(), // a constant has no derivative terms
            d => sampled(d - 1),
        };
        let to_blocks = |table: &[f64], width: usize| -> Vec<[f32; LANES]> {
            // Zero-padded past the last sample.
            let mut blocks = vec![[0.0; LANES]; samples.div_ceil(LANES) * width];
            if width > 0 {
                for (k, weights) in table.chunks_exact(width).enumerate() {
                    let (b, l) = (k / LANES, k % LANES);
                    for (i, &w) in weights.iter().enumerate() {
                        blocks[b * width + i][l] = w as f32;
                    }
                }
            }
            blocks
        };
        let blocks = to_blocks(&by_sample, degree + 1);
        // Degree 0 (which `BezierPatch::new` refuses, but the fields are public) has no lowered
        // basis; one zero weight a block keeps the blocks' weights in step all the same
        // (`tessellate_patch` walks them in chunks).
        let lowered_blocks = match degree {
            0 => vec![[0.0; LANES]; samples.div_ceil(LANES)],
            d => to_blocks(&lowered_by_sample, d),
        };
        // A wide block is two blocks' lanes side by side.
        let to_wide = |blocks: &[[f32; LANES]], width: usize| -> Vec<[f32; WIDE_LANES]> {
            let wide = samples / WIDE_LANES;
            let pairs = blocks.chunks_exact(2 * width).take(wide);
            let mut out = Vec::with_capacity(wide * width);
            for pair in pairs {
                let (first, second) = pair.split_at(width);
                for (a, b) in first.iter().zip(second) {
                    out.push(std::array::from_fn(|l| {
                        if l < LANES {
                            a[l]
                        } else {
                            b[l - LANES]
                        }
                    }));
                }
            }
            out
        };
        let ends_at_one = |table: &[[f32; LANES]], width: usize| {
            let (b, l) = (segments / LANES, segments % LANES);
            (0..width).all(|i| table[b * width + i][l] == if i + 1 == width { 1.0 } else { 0.0 })
        };
        Self {
            degree,
            ends_exactly: ends_at_one(&blocks, degree + 1) && ends_at_one(&lowered_blocks, degree),
            wide_blocks: to_wide(&blocks, degree + 1),
            wide_lowered_blocks: to_wide(&lowered_blocks, degree.max(1)),
            blocks,
            lowered_blocks,
            by_sample,
            lowered_by_sample,
        }
    }
}

/// Everything shared by all patches of one `tessellate` call (read-only, so threads share it).
struct Tables {
    segments: usize,
    /// `u_k = k / N` as stored in the texture coordinate, in blocks like the basis.
    params: Vec<[f32; LANES]>,
    bases: Vec<SampledBasis>,
    /// One patch's indices relative to its first vertex; every patch adds its base. Empty where
    /// the call writes no indices (a `PatchGrid`): built for nothing, they were 3 % of the packed
    /// tessellation's time at N = 64.
    quad_indices: Vec<u32>,
}

impl Tables {
    fn new(patches: &[BezierPatch], segments: usize, with_indices: bool) -> Self {
        let mut bases: Vec<SampledBasis> = Vec::new();
        for p in patches {
            for degree in [p.degree_u, p.degree_v] {
                if !bases.iter().any(|b| b.degree == degree) {
                    bases.push(SampledBasis::new(degree, segments));
                }
            }
        }
        let samples = segments + 1;
        let params = (0..samples.div_ceil(LANES))
            .map(|b| std::array::from_fn(|l| ((b * LANES + l) as f64 / segments as f64) as f32))
            .collect();
        Self {
            segments,
            params,
            bases,
            quad_indices: match with_indices {
                true => grid_indices(segments as u32),
                false => Vec::new(),
            },
        }
    }

    fn basis(&self, degree: usize) -> &SampledBasis {
        // Every degree in the patch list got a table in `new`; a miss is a bug in this file.
        self.bases
            .iter()
            .find(|b| b.degree == degree)
            .expect("basis table built for every degree present")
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

/// `a · b + c`, fused in the AVX2 + FMA build (one rounding, one instruction), else plain (a
/// software `mul_add` would be far slower than two instructions).
#[inline(always)]
fn madd<const AVX2: bool>(a: f32, b: f32, c: f32) -> f32 {
    if AVX2 {
        a.mul_add(b, c)
    } else {
        a * b + c
    }
}

/// `acc[x][l] += w[l] · q[x][l]` for all three coordinates and all lanes: the short sums' inner
/// step, `q` splatted (every lane the same).
#[inline(always)]
fn accumulate<const AVX2: bool>(acc: &mut Lanes3, w: &[f32; LANES], q: &Lanes3) {
    for (axis, qx) in acc.iter_mut().zip(q) {
        for ((a, &wl), &ql) in axis.iter_mut().zip(w).zip(qx) {
            *a = madd::<AVX2>(wl, ql, *a);
        }
    }
}

/// The vertex quantities of one block of samples.
struct Block {
    p: Lanes3,
    /// The normal's and the tangent's directions, unit vectors where the layout asks for them
    /// ([`VertexLayout::UNIT_FRAME`]).
    n: Lanes3,
    t: Lanes3,
    /// Lanes whose normal or tangent is too short to trust (bit `l` for lane `l`).
    degenerate: u32,
}

/// What the blocks of one row read: the `u` basis and its blocks, and the row's curves, sliced
/// once per row. Taken apart in every block instead, the vectors' lengths were reloaded and
/// checked again in every block (its stores might have changed them, for all LLVM knows).
#[derive(Clone, Copy)]
struct RowInputs<'a> {
    bu: &'a SampledBasis,
    /// `bu.blocks` and `bu.lowered_blocks`.
    weights: &'a [[f32; LANES]],
    lowered: &'a [[f32; LANES]],
    /// `Q` and `Qv` (`m + 1` points) and `ΔQ` (`m`), splatted ([`RowCurves::q`]): valid only
    /// once the row has splatted them ([`RowCurves::splat`]).
    q: &'a [Lanes3],
    qv: &'a [Lanes3],
    dq: &'a [Lanes3],
    /// The same curves in `f32` by coordinate ([`RowCurves::rounded`]).
    q32: Curve32<'a>,
    qv32: Curve32<'a>,
    dq32: Curve32<'a>,
}

impl<'a> RowInputs<'a> {
    /// The inputs of a row of a patch of degree `m` in `u`, whose curves are `curves`.
    #[inline(always)]
    fn new(bu: &'a SampledBasis, curves: &'a RowCurves, m: usize) -> Self {
        let [q32, qv32, dq32] = curves.rounded(m + 1);
        Self {
            bu,
            weights: &bu.blocks,
            lowered: &bu.lowered_blocks,
            q: &curves.q[..m + 1],
            qv: &curves.qv[..m + 1],
            dq: &curves.dq[..m],
            q32: q32.map(|axis| &axis[..m + 1]),
            qv32: qv32.map(|axis| &axis[..m + 1]),
            dq32: dq32.map(|axis| &axis[..m]),
        }
    }

    /// Block `b`'s weights for a patch of degree `m` in `u`.
    #[inline(always)]
    fn block_weights(&self, b: usize, m: usize) -> BlockWeights<'a> {
        let (width, lowered_width) = (m + 1, m.max(1));
        (
            &self.weights[b * width..][..width],
            &self.lowered[b * lowered_width..][..lowered_width],
        )
    }
}

/// Position, normal and tangent for block `b` of the current row: everything per vertex. `m` is
/// the patch's degree in `u`, a constant for a bicubic patch.
#[inline(always)]
fn block<const AVX2: bool, V: VertexLayout>(
    row: RowInputs,
    (weights, lowered): BlockWeights,
    m: usize,
    b: usize,
    floors: (f32, f32),
) -> Block {
    #[cfg(target_arch = "x86_64")]
    if raw_frame::<AVX2, V>() {
        // Sliced by the constant `m`, so that the intrinsics' loops unroll.
        let (weights, lowered) = (&weights[..m + 1], &lowered[..m]);
        let curves = (&row.q[..m + 1], &row.qv[..m + 1], &row.dq[..m]);
        // SAFETY: `AVX2` is true only in `tessellate_range_avx2`, which runs after the CPU was
        // found to support AVX2 and FMA.
        let raw = unsafe { block_sums_avx2::raw_block(weights, lowered, curves, floors) };
        return Block {
            p: raw.p,
            n: raw.n,
            t: raw.t,
            degenerate: raw.degenerate,
        };
    }
    // The lane-by-lane code slices its own weights at the table's run-time degree: given these,
    // whose length is a constant, it unrolls and vectorises worse (1.6 more instructions a vertex
    // for the f32 layout at N = 64).
    let _ = (weights, lowered);
    block_lanes::<AVX2, V>(row, b, floors)
}

/// Block `b`'s basis weights, `B_c(u)` and `B_c^{m−1}(u)` per lane: `m + 1` and `max(m, 1)`
/// entries of [`SampledBasis::blocks`] and [`SampledBasis::lowered_blocks`].
type BlockWeights<'a> = (&'a [[f32; LANES]], &'a [[f32; LANES]]);

/// [`block`] stated lane by lane, for any layout and CPU.
#[inline(always)]
fn block_lanes<const AVX2: bool, V: VertexLayout>(
    row: RowInputs,
    b: usize,
    floors: (f32, f32),
) -> Block {
    // The degree comes from the table, at run time even where the caller knows it: with a constant
    // trip count LLVM unrolls these loops and then vectorises the unrolled sums badly (scalar FMAs
    // on single lanes), while the rolled loops run one 8-lane FMA per step.
    let d = row.bu.degree;
    let weights = &row.weights[b * (d + 1)..(b + 1) * (d + 1)];
    let lowered = &row.lowered[b * d..(b + 1) * d];
    let (mut p, mut pu, mut pv) = ([[0.0; LANES]; 3], [[0.0; LANES]; 3], [[0.0; LANES]; 3]);
    for ((w, q), qv) in weights.iter().zip(row.q).zip(row.qv) {
        accumulate::<AVX2>(&mut p, w, q);
        accumulate::<AVX2>(&mut pv, w, qv);
    }
    for (w, dq) in lowered.iter().zip(row.dq) {
        accumulate::<AVX2>(&mut pu, w, dq);
    }

    let (mut n, mut t) = ([[0.0; LANES]; 3], [[0.0; LANES]; 3]);
    let mut degenerate = 0;
    for l in 0..LANES {
        let lane = |x: &Lanes3| [x[0][l], x[1][l], x[2][l]];
        let f = frame(lane(&pu), lane(&pv), floors, raw_frame::<AVX2, V>());
        (n[0][l], n[1][l], n[2][l]) = (f.n[0], f.n[1], f.n[2]);
        (t[0][l], t[1][l], t[2][l]) = (f.t[0], f.t[1], f.t[2]);
        degenerate |= u32::from(f.degenerate) << l;
    }
    Block {
        p,
        n,
        t,
        degenerate,
    }
}

/// Whether blocks carry the raw frame directions: where the layout takes them and the build is
/// AVX2's, whose blocks [`block_sums_avx2`] computes. Lane by lane, LLVM compiles the raw frame
/// worse than the unit one (the baseline SSE2 build of the packed teapot at N = 64 took 1.3× the
/// instructions), so the portable build normalises, and its codes may differ from AVX2's by a
/// rounding, as its fused and unfused sums already make them.
#[inline(always)]
const fn raw_frame<const AVX2: bool, V: VertexLayout>() -> bool {
    AVX2 && !V::UNIT_FRAME
}

/// One sample's normal and tangent directions, and whether they are too short to trust.
struct Frame {
    n: [f32; 3],
    t: [f32; 3],
    degenerate: bool,
}

/// N = Pu × Pv and T = Pu − N (N·Pu) for one sample, as unit vectors or, with `raw`, as the
/// directions `Pu × Pv` and `Pu`. [`block_lanes`] runs it on all lanes at once (SIMD across
/// lanes), [`end_of_row`] on one sample, with the same bits.
///
/// N ⟂ Pu by construction, so N·Pu is only rounding noise (~1e-7 |Pu|) and the projected vector's
/// length is |Pu| to ~1e-14: taking the tangent's scale from |Pu| lets both square roots and
/// divisions run side by side instead of one waiting on the other. For the same reason the
/// tangent's *direction* is Pu's to ~1e-7 rad, which is what a layout without unit vectors can
/// take: the octahedral code depends on a direction only, so [`PackedVertex`] skips both
/// normalisations, two square roots and four divisions on a block's longest dependency chain.
///
/// [`PackedVertex`]: super::packed_vertex::PackedVertex
#[inline(always)]
fn frame([a, b, c]: [f32; 3], [x, y, z]: [f32; 3], floors: (f32, f32), raw: bool) -> Frame {
    let (cx, cy, cz) = (b * z - c * y, c * x - a * z, a * y - b * x);
    let n2 = cx * cx + cy * cy + cz * cz;
    let t2 = a * a + b * b + c * c;
    // `!(x > floor)` is also true for NaN.
    let degenerate = !(n2 > floors.0 && t2 > floors.1);
    if raw {
        return Frame {
            n: [cx, cy, cz],
            t: [a, b, c],
            degenerate,
        };
    }
    let inv = 1.0 / n2.sqrt();
    let inv_t = 1.0 / t2.sqrt();
    let (nx, ny, nz) = (cx * inv, cy * inv, cz * inv);
    let dot = nx * a + ny * b + nz * c;
    let (ex, ey, ez) = (a - nx * dot, b - ny * dot, c - nz * dot);
    Frame {
        n: [nx, ny, nz],
        t: [ex * inv_t, ey * inv_t, ez * inv_t],
        degenerate,
    }
}

/// The row's sample at `u = 1` alone, in lane 0 of a block.
///
/// When N is a multiple of 8 (N = 8, 16, 32, 64, …) a row has N + 1 samples, so its last block
/// holds this one sample, and eight lanes of sums would be spent on it (skipping them saves 6 % of
/// the instructions at N = 16, 0.5 % at N = 64). At `u = 1` the weights are exactly
/// `B_c(1) = [0, …, 0, 1]` (checked when the table is built), and the sums
/// `(((0 + 0·q_0) + 0·q_1) + …) + 1·q_m` come to `q_m + 0` bit for bit — whether fused or not,
/// since `0·q` is a signed zero and `±0 + 0 = +0` — so the position and partials are the curves'
/// last points, and the frame is [`frame`]: the block's bits.
#[inline(always)]
fn end_of_row<const AVX2: bool, V: VertexLayout>(row: RowInputs, floors: (f32, f32)) -> Block {
    end_block::<AVX2, V>(row_end(row), floors)
}

/// `P`, `Pu` and `Pv` at the row's sample `u = 1`, as [`end_of_row`] sums them.
#[inline(always)]
fn row_end(row: RowInputs) -> [[f32; 3]; 3] {
    // By index, from lengths that are constants for a bicubic patch: `last()` left a branch per
    // coordinate.
    let m = row.dq32[0].len();
    let point = |curve: Curve32, c: usize| curve.map(|axis| axis[c] + 0.0);
    // Degree 0 in u has no Pu terms: zero.
    let pu = if m > 0 {
        point(row.dq32, m - 1)
    } else {
        [0.0; 3]
    };
    [point(row.q32, m), pu, point(row.qv32, m)]
}

/// The block of one sample, in lane 0, from its `P`, `Pu` and `Pv`.
#[inline(always)]
fn end_block<const AVX2: bool, V: VertexLayout>(
    [p, pu, pv]: [[f32; 3]; 3],
    floors: (f32, f32),
) -> Block {
    let f = frame(pu, pv, floors, raw_frame::<AVX2, V>());
    let mut blk = Block {
        p: [[0.0; LANES]; 3],
        n: [[0.0; LANES]; 3],
        t: [[0.0; LANES]; 3],
        degenerate: u32::from(f.degenerate),
    };
    for (lanes, x) in [(&mut blk.p, p), (&mut blk.n, f.n), (&mut blk.t, f.t)] {
        (lanes[0][0], lanes[1][0], lanes[2][0]) = (x[0], x[1], x[2]);
    }
    blk
}

/// The lanes in `fix` (bit `l` for lane `l`) of block `b` on row `v`, computed exactly in `f64`,
/// position included, so that all copies of a degenerate point round to the same `f32` (the `f32`
/// sum `Σ B_c q` is `q` only to an ulp). The frame is unit, which every layout accepts; lanes not
/// in `fix` are zero.
#[cold]
#[inline(never)]
fn exact_lanes(mut fix: u32, patch: &BezierPatch, b: usize, v: f64, segments: usize) -> Block {
    let mut exact = Block {
        p: [[0.0; LANES]; 3],
        n: [[0.0; LANES]; 3],
        t: [[0.0; LANES]; 3],
        degenerate: 0,
    };
    while fix != 0 {
        let l = fix.trailing_zeros() as usize;
        fix &= fix - 1;
        let u = (b * LANES + l) as f64 / segments as f64;
        let f = patch.frame(u, v);
        let lanes = [
            (&mut exact.p, patch.position(u, v)),
            (&mut exact.n, f.n),
            (&mut exact.t, f.t),
        ];
        for (target, value) in lanes {
            (target[0][l], target[1][l], target[2][l]) =
                (value.x as f32, value.y as f32, value.z as f32);
        }
    }
    exact
}

/// What the blocks of one row share when they are written.
struct RowState<'a> {
    patch: &'a BezierPatch,
    /// `u_k` in blocks, as [`Tables::params`].
    params: &'a [[f32; LANES]],
    segments: usize,
    v: f64,
    /// The texture coordinate `t = 1 − v`.
    tex_t: f32,
    /// For a collapsed row, its one point.
    apex: Option<[f32; 3]>,
}

/// Writes `blk`, block `b` of a row, or, where the row is collapsed or some of its lanes are
/// degenerate, hands it to [`write_fixed_block`].
#[inline(always)]
fn finish_block<const AVX2: bool, V: VertexLayout>(
    out: &mut [MaybeUninit<V>],
    blk: Block,
    row: &RowState,
    b: usize,
) {
    let fix = blk.degenerate & ((1u32 << out.len()) - 1);
    if fix == 0 && row.apex.is_none() {
        write_block::<AVX2, V>(out, &blk, &row.params[b], row.tex_t);
    } else {
        write_fixed_block::<AVX2, V>(out, blk, row, b, fix);
    }
}

/// Writes block `b` of a row that needs fixing: the row is collapsed, or the lanes in `fix` (bit
/// `l` for lane `l`) are degenerate.
///
/// Out of line, and given the block by value: handed a reference to the block, the call made
/// it addressable memory, and the register allocator then kept every block, the common ones
/// too, in memory.
#[cold]
#[inline(never)]
fn write_fixed_block<const AVX2: bool, V: VertexLayout>(
    out: &mut [MaybeUninit<V>],
    blk: Block,
    row: &RowState,
    b: usize,
    fix: u32,
) {
    #[cfg(target_arch = "x86_64")]
    if AVX2 {
        // SAFETY: `AVX2` is true only in `tessellate_range_avx2`, which runs after the CPU was
        // found to support AVX2 and FMA.
        return unsafe { write_fixed_block_avx2(out, blk, row, b, fix) };
    }
    write_fixed_block_with::<AVX2, V>(out, blk, row, b, fix)
}

/// [`write_fixed_block`] compiled for AVX2 (its interleave).
///
/// # Safety
/// The CPU must support AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn write_fixed_block_avx2<V: VertexLayout>(
    out: &mut [MaybeUninit<V>],
    blk: Block,
    row: &RowState,
    b: usize,
    fix: u32,
) {
    write_fixed_block_with::<true, V>(out, blk, row, b, fix)
}

/// The body of [`write_fixed_block`], for either build.
#[inline(always)]
fn write_fixed_block_with<const AVX2: bool, V: VertexLayout>(
    out: &mut [MaybeUninit<V>],
    mut blk: Block,
    row: &RowState,
    b: usize,
    fix: u32,
) {
    if let Some(apex) = row.apex {
        // One point, bit for bit, so the edge's triangles have exactly zero area.
        blk.p = apex.map(|x| [x; LANES]);
    }
    // The remaining degenerate samples (a collapsed column's end, a doubly degenerate corner)
    // are recomputed exactly.
    if fix != 0 {
        let exact = exact_lanes(fix, row.patch, b, row.v, row.segments);
        for l in (0..LANES).filter(|l| fix & (1 << l) != 0) {
            for (to, from) in [
                (&mut blk.p, &exact.p),
                (&mut blk.n, &exact.n),
                (&mut blk.t, &exact.t),
            ] {
                for axis in 0..3 {
                    to[axis][l] = from[axis][l];
                }
            }
        }
    }
    write_block::<AVX2, V>(out, &blk, &row.params[b], row.tex_t);
}

/// Interleaves a block's lanes into `out`, the row's vertices `b · LANES ..`, in the layout `V`.
#[inline(always)]
fn write_block<const AVX2: bool, V: VertexLayout>(
    out: &mut [MaybeUninit<V>],
    blk: &Block,
    params: &[f32; LANES],
    tex_t: f32,
) {
    let samples = Samples {
        position: &blk.p,
        normal: &blk.n,
        tangent: &blk.t,
        s: params,
        t: tex_t,
    };
    if let [lone] = out {
        // A block of one (a row's sample `u = 1` when N is a multiple of 8): its lane alone.
        lone.write(V::lane(&samples, 0));
        return;
    }
    match <&mut [MaybeUninit<V>; LANES]>::try_from(&mut *out) {
        Ok(full) => write_full_block::<AVX2, V>(full, &samples),
        Err(_) => {
            // Another short last block goes out whole into a block of scratch first. Written lane
            // by lane at a variable index instead, the block would have to live in memory, and
            // the register allocator would put every block there.
            let mut whole = [MaybeUninit::uninit(); LANES];
            write_full_block::<AVX2, V>(&mut whole, &samples);
            out.copy_from_slice(&whole[..out.len()]);
        }
    }
}

/// All eight lanes of `samples` into `out`, in the layout `V`. Through a fixed-size array, with
/// constant lane indices, the layout can turn the interleave into register shuffles and wide
/// stores instead of one scalar store per component.
#[inline(always)]
fn write_full_block<const AVX2: bool, V: VertexLayout>(
    out: &mut [MaybeUninit<V>; LANES],
    samples: &Samples,
) {
    #[cfg(target_arch = "x86_64")]
    if AVX2 {
        // SAFETY: `AVX2` is true only in `tessellate_range_avx2`, which runs after the CPU was
        // found to support AVX2 and FMA.
        return unsafe { V::write_block_avx2(out, samples) };
    }
    for (l, slot) in out.iter_mut().enumerate() {
        slot.write(V::lane(samples, l));
    }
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
    use super::*;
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

    #[test]
    fn basis_blocks_are_padded_with_zeros() {
        let basis = SampledBasis::new(3, 8); // 9 samples: one full block and one with one live lane
        assert_eq!(basis.blocks.len(), 2 * 4);
        assert_eq!(basis.blocks[4][0], 0.0); // B_0^3(1) = 0
        assert_eq!(basis.blocks[7][0], 1.0); // B_3^3(1) = 1
        assert!(basis.blocks[4..]
            .iter()
            .all(|lanes| lanes[1..].iter().all(|&x| x == 0.0)));
    }
}
