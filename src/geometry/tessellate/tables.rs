//! What every patch of a call shares: the Bernstein bases sampled at `t_k = k / N`, in the
//! layouts the row contraction, the blocks and the wide blocks read, and the texture parameters
//! and index pattern of the grid.

use super::super::bernstein::bernstein_all_into;
use super::super::block_writer::{LANES, WIDE_LANES};
use super::super::patch::BezierPatch;
use super::super::patch_grid::grid_indices;

/// Bernstein polynomials of one degree sampled at `t_k = k / N`, `k = 0..=N`.
pub(super) struct SampledBasis {
    pub(super) degree: usize,
    /// `B_i^d(t_k)` at `[k * (d + 1) + i]`: one sample's weights together (for contracting rows).
    pub(super) by_sample: Vec<f64>,
    /// `B_i^{d−1}(t_k)` at `[k * d + i]`.
    pub(super) lowered_by_sample: Vec<f64>,
    /// Per block of [`LANES`] samples, per basis function, the lanes' values:
    /// `B_i^d(t_{b·LANES + l})` at `[b][i][l]`, zero-padded past `k = N`. One block's weights are
    /// contiguous, and the loop over `i` reads them in order.
    pub(super) blocks: Vec<[f32; LANES]>,
    /// The same for the lowered degree `d − 1`, at `[b][i][l]` (for `d = 0`, one zero weight a
    /// block).
    pub(super) lowered_blocks: Vec<[f32; LANES]>,
    /// `blocks` and `lowered_blocks` for wide blocks of [`WIDE_LANES`] samples, the row's full
    /// ones only: `B_i(t_{w·WIDE_LANES + l})` at `[w][i][l]`.
    pub(super) wide_blocks: Vec<[f32; WIDE_LANES]>,
    pub(super) wide_lowered_blocks: Vec<[f32; WIDE_LANES]>,
    /// Whether both tables' `f32` weights at `t = 1` are exactly `[0, …, 0, 1]` (they are: the
    /// recurrence multiplies by `1 − t = 0`), which [`end_of_row`](super::blocks::end_of_row) relies on.
    pub(super) ends_exactly: bool,
}

impl SampledBasis {
    pub(super) fn new(degree: usize, segments: usize) -> Self {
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
pub(super) struct Tables {
    pub(super) segments: usize,
    /// `u_k = k / N` as stored in the texture coordinate, in blocks like the basis.
    pub(super) params: Vec<[f32; LANES]>,
    pub(super) bases: Vec<SampledBasis>,
    /// One patch's indices relative to its first vertex; every patch adds its base. Empty where
    /// the call writes no indices (a `PatchGrid`): built for nothing, they were 3 % of the packed
    /// tessellation's time at N = 64.
    pub(super) quad_indices: Vec<u32>,
}

impl Tables {
    pub(super) fn new(patches: &[BezierPatch], segments: usize, with_indices: bool) -> Self {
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

    pub(super) fn basis(&self, degree: usize) -> &SampledBasis {
        // Every degree in the patch list got a table in `new`; a miss is a bug in this file.
        self.bases
            .iter()
            .find(|b| b.degree == degree)
            .expect("basis table built for every degree present")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
