//! One block of a row: the short sums of eight samples `u_k` on the row's curves, their frames,
//! the exact fallback for degenerate samples, and the writes into the vertex slots.

use std::mem::MaybeUninit;

#[cfg(target_arch = "x86_64")]
use super::super::block_sums_avx2;
use super::super::block_writer::{Lanes3, Samples, VertexLayout, LANES};
use super::super::patch::BezierPatch;
use super::super::row_curves::{Curve32, RowCurves};
use super::tables::SampledBasis;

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
pub(super) struct Block {
    pub(super) p: Lanes3,
    /// The normal's and the tangent's directions, unit vectors where the layout asks for them
    /// ([`VertexLayout::UNIT_FRAME`]).
    pub(super) n: Lanes3,
    pub(super) t: Lanes3,
    /// Lanes whose normal or tangent is too short to trust (bit `l` for lane `l`).
    pub(super) degenerate: u32,
}

/// What the blocks of one row read: the `u` basis and its blocks, and the row's curves, sliced
/// once per row. Taken apart in every block instead, the vectors' lengths were reloaded and
/// checked again in every block (its stores might have changed them, for all LLVM knows).
#[derive(Clone, Copy)]
pub(super) struct RowInputs<'a> {
    pub(super) bu: &'a SampledBasis,
    /// `bu.blocks` and `bu.lowered_blocks`.
    pub(super) weights: &'a [[f32; LANES]],
    pub(super) lowered: &'a [[f32; LANES]],
    /// `Q` and `Qv` (`m + 1` points) and `ΔQ` (`m`), splatted ([`RowCurves::q`]): valid only
    /// once the row has splatted them ([`RowCurves::splat`]).
    pub(super) q: &'a [Lanes3],
    pub(super) qv: &'a [Lanes3],
    pub(super) dq: &'a [Lanes3],
    /// The same curves in `f32` by coordinate ([`RowCurves::rounded`]).
    pub(super) q32: Curve32<'a>,
    pub(super) qv32: Curve32<'a>,
    pub(super) dq32: Curve32<'a>,
}

impl<'a> RowInputs<'a> {
    /// The inputs of a row of a patch of degree `m` in `u`, whose curves are `curves`.
    #[inline(always)]
    pub(super) fn new(bu: &'a SampledBasis, curves: &'a RowCurves, m: usize) -> Self {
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
    pub(super) fn block_weights(&self, b: usize, m: usize) -> BlockWeights<'a> {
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
pub(super) fn block<const AVX2: bool, V: VertexLayout>(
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
pub(super) fn block_lanes<const AVX2: bool, V: VertexLayout>(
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
/// [`PackedVertex`]: super::super::packed_vertex::PackedVertex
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
pub(super) fn end_of_row<const AVX2: bool, V: VertexLayout>(
    row: RowInputs,
    floors: (f32, f32),
) -> Block {
    end_block::<AVX2, V>(row_end(row), floors)
}

/// `P`, `Pu` and `Pv` at the row's sample `u = 1`, as [`end_of_row`] sums them.
#[inline(always)]
pub(super) fn row_end(row: RowInputs) -> [[f32; 3]; 3] {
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
pub(super) fn end_block<const AVX2: bool, V: VertexLayout>(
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
pub(super) struct RowState<'a> {
    pub(super) patch: &'a BezierPatch,
    /// `u_k` in blocks, as [`Tables::params`](super::tables::Tables::params).
    pub(super) params: &'a [[f32; LANES]],
    pub(super) segments: usize,
    pub(super) v: f64,
    /// The texture coordinate `t = 1 − v`.
    pub(super) tex_t: f32,
    /// For a collapsed row, its one point.
    pub(super) apex: Option<[f32; 3]>,
}

/// Writes `blk`, block `b` of a row, or, where the row is collapsed or some of its lanes are
/// degenerate, hands it to [`write_fixed_block`].
#[inline(always)]
pub(super) fn finish_block<const AVX2: bool, V: VertexLayout>(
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
