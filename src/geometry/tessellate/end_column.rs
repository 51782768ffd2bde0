//! The samples `u = 1` of a patch's rows, written as one column of wide blocks.
//!
//! When N is a multiple of 8 each row ends in a block of one sample ([`end_of_row`]). Written
//! with its row, that one sample cost the row about 150 instructions of scalar code, a fifth of
//! the row's own work at N = 64 and more at smaller N. On AVX-512 the rows instead leave its `P`,
//! `Pu` and `Pv` here ([`EndColumn::push`]), and every sixteen rows (and after the patch's last)
//! the column goes out through the layout's wide writer, with strided stores. The arithmetic
//! is [`end_of_row`]'s on sixteen lanes, so the vertices have the bits the rows would have
//! written; samples with a degenerate frame, and those of collapsed rows, are then written again
//! one at a time, exactly as the rows would have.
//!
//! [`end_of_row`]: super::blocks::end_of_row

use std::mem::MaybeUninit;

use super::super::block_sums_avx512::raw_frame;
use super::super::block_writer::avx512::load16;
use super::super::block_writer::{VertexLayout, WideOut, LANES, WIDE_LANES};
use super::super::patch::BezierPatch;
use super::blocks::{end_block, finish_block, RowState};

/// Up to sixteen consecutive rows' samples `u = 1`, by coordinate, in row order.
#[derive(Default)]
pub(super) struct EndColumn {
    /// The first of the rows.
    first_row: usize,
    /// How many rows it holds.
    len: usize,
    p: [[f32; WIDE_LANES]; 3],
    pu: [[f32; WIDE_LANES]; 3],
    pv: [[f32; WIDE_LANES]; 3],
    /// Each row's texture coordinate `t`.
    tex_t: [f32; WIDE_LANES],
    /// Each row's one point, where it is collapsed.
    apex: [Option<[f32; 3]>; WIDE_LANES],
}

impl EndColumn {
    /// Starts a patch: its first row comes next.
    pub fn clear(&mut self) {
        (self.first_row, self.len) = (0, 0);
    }

    /// Row `first_row + len`'s sample: `P`, `Pu` and `Pv` there (`row_end`), the row's `t`, and
    /// its point where it is collapsed. Returns whether the column now holds sixteen rows.
    #[inline(always)]
    pub fn push(&mut self, [p, pu, pv]: [[f32; 3]; 3], tex_t: f32, apex: Option<[f32; 3]>) -> bool {
        let lane = self.len;
        for (column, x) in [(&mut self.p, p), (&mut self.pu, pu), (&mut self.pv, pv)] {
            for (axis, value) in column.iter_mut().zip(x) {
                axis[lane] = value;
            }
        }
        (self.tex_t[lane], self.apex[lane]) = (tex_t, apex);
        self.len += 1;
        self.len == WIDE_LANES
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Lane `l`'s `P`, `Pu` and `Pv`.
    fn lane(&self, l: usize) -> [[f32; 3]; 3] {
        [&self.p, &self.pu, &self.pv].map(|column| column.map(|axis| axis[l]))
    }
}

/// Writes vertex `N` (N = `segments`) of the rows the column holds, of a patch's `vertices`
/// (rows of `N + 1`), through the layout's wide writer, and empties the column for the rows
/// after them. Written every sixteen rows, while those rows' cache lines are still in L1:
/// written once after the patch's last row instead, the strided stores missed L1 and made the
/// column cost more than the scalar samples it replaces.
///
/// # Safety
/// The CPU must support AVX-512 F, DQ and VL, AVX2 and FMA.
#[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2,fma")]
#[inline]
pub(super) unsafe fn write<V: VertexLayout>(
    vertices: &mut [MaybeUninit<V>],
    column: &mut EndColumn,
    patch: &BezierPatch,
    params: &[[f32; LANES]],
    segments: usize,
    floors: (f32, f32),
) {
    let (first_row, len, samples) = (column.first_row, column.len, segments + 1);
    let load = |x: &[[f32; WIDE_LANES]; 3]| x.each_ref().map(|axis| load16(axis));
    let (p, pu, pv) = (load(&column.p), load(&column.pu), load(&column.pv));
    // SAFETY: the caller's contract (AVX-512 F, DQ and VL).
    let (block, degenerate) = unsafe { raw_frame(p, pu, pv, floors) };
    // Lanes past `len` hold earlier rows' values; the strided stores end at the slice's end.
    let end = (first_row + len - 1) * samples + segments + 1;
    let out = WideOut::Column {
        vertices: &mut vertices[first_row * samples + segments..end],
        stride: samples,
    };
    let s = [params.as_flattened()[segments]; WIDE_LANES];
    // SAFETY: the caller's contract (AVX-512 F, DQ and VL).
    unsafe { V::write_wide_avx512(out, &block, (&s, &column.tex_t)) };
    // The samples that need fixing, again, one at a time as their rows would write them.
    for lane in 0..len {
        if degenerate & (1 << lane) == 0 && column.apex[lane].is_none() {
            continue;
        }
        let j = first_row + lane;
        let v = j as f64 / segments as f64;
        let state = RowState {
            patch,
            params,
            segments,
            v,
            tex_t: column.tex_t[lane],
            apex: column.apex[lane],
        };
        let sample = &mut vertices[j * samples + segments..][..1];
        let blk = end_block::<true, V>(column.lane(lane), floors);
        finish_block::<true, V>(sample, blk, &state, samples / LANES);
    }
    (column.first_row, column.len) = (first_row + len, 0);
}
