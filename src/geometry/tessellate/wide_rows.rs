//! A row's wide blocks: on AVX-512, sixteen samples at a time from the row's start, for layouts
//! with a wide writer ([`VertexLayout::WIDE_AVX512`]).

use std::mem::MaybeUninit;

#[cfg(target_arch = "x86_64")]
use super::super::block_sums_avx512;
use super::super::block_writer::VertexLayout;
#[cfg(target_arch = "x86_64")]
use super::super::block_writer::{WideOut, WIDE_LANES};
use super::blocks::{RowInputs, RowState};

/// Writes the row's full wide blocks of [`WIDE_LANES`] samples from its start, where `WIDE` (the
/// AVX-512 build) and the layout has a wide writer; returns how many samples that was (none
/// elsewhere). It stops short of a wide block with a degenerate lane, and writes none on a
/// collapsed row: those go out block by block, with the same bits.
#[inline(always)]
pub(super) fn write_wide_blocks<const WIDE: bool, V: VertexLayout>(
    row: &mut [MaybeUninit<V>],
    inputs: RowInputs,
    state: &RowState,
    m: usize,
    floors: (f32, f32),
) -> usize {
    #[cfg(target_arch = "x86_64")]
    if let (true, None) = (WIDE && V::WIDE_AVX512, state.apex) {
        debug_assert!(!V::UNIT_FRAME, "a wide block holds raw frame directions");
        let (width, lowered_width) = (m + 1, m.max(1));
        let weights = (inputs.bu.wide_blocks.chunks_exact(width))
            .zip(inputs.bu.wide_lowered_blocks.chunks_exact(lowered_width));
        let (params, _) = state.params.as_flattened().as_chunks::<WIDE_LANES>();
        // Sliced by the constant `m`, so that the intrinsics' loops unroll.
        let curves = (
            inputs.q32.map(|axis| &axis[..m + 1]),
            inputs.qv32.map(|axis| &axis[..m + 1]),
            inputs.dq32.map(|axis| &axis[..m]),
        );
        let (wide, _) = row.as_chunks_mut::<WIDE_LANES>();
        let t = [state.tex_t; WIDE_LANES];
        let mut written = 0;
        for ((out, (weights, lowered)), s) in wide.iter_mut().zip(weights).zip(params) {
            let (weights, lowered) = (&weights[..m + 1], &lowered[..m]);
            // SAFETY: `WIDE` is true only in `tessellate_range_avx512`, which runs after the CPU
            // was found to support AVX-512 F, DQ and VL, AVX2 and FMA (also for the call below).
            let sums =
                unsafe { block_sums_avx512::raw_wide_block(weights, lowered, curves, floors) };
            let (block, degenerate) = sums;
            if degenerate != 0 {
                break;
            }
            // SAFETY: as above.
            unsafe { V::write_wide_avx512(WideOut::Run(out), &block, (s, &t)) };
            written += WIDE_LANES;
        }
        return written;
    }
    let _ = (row, inputs, state, m, floors);
    0
}
