//! The tessellator's row step: a patch row `v = v_j` as three Bézier curves in `u`.
//!
//! For a fixed `v` the patch `P(u, v) = Σ_r Σ_c B_r(v) B_c(u) P[r][c]` is the curve in `u` with
//! control points `Q[c] = Σ_r B_r(v) P[r][c]`; its `v`-derivative is the curve with control points
//! `Qv[c] = Σ_r B_r^{n−1}(v) n (P[r+1][c] − P[r][c])`; its `u`-derivative is the curve of
//! differences `ΔQ[c] = m (Q[c+1] − Q[c])`. The contraction runs in `f64` (the curves are sums
//! of up to `n + 1` terms; the vertices are `f32`) and is rounded to `f32` once.
//!
//! **Why by coordinate, four columns at a time.** The net is held as `x`, `y` and `z` arrays of
//! four columns each (`[f64; 4]`, zero-padded past the last column), so each term of a sum is one
//! 4-wide multiply and one add, a single AVX2 instruction each, for a whole bicubic row. Held as
//! 3-vectors, the same sums were twelve scalar pairs, and with the pushes and conversions around
//! them the row step cost about as much as the row's vertices at N = 16. The operations and their order are those of the scalar sums
//! (`0 + P[0][c] B_0 + P[1][c] B_1 + …`), so the bits are too.

use glam::DVec3;

use super::block_writer::{Lanes3, LANES};

/// Columns of control points per SIMD group: four `f64`s fill an AVX2 register.
const GROUP: usize = 4;
type Group = [f64; GROUP];
/// A group rounded to `f32`.
#[cfg(target_arch = "x86_64")]
type Group32 = [f32; GROUP];
/// A curve's control points in `f32` by coordinate: `x`, `y` and `z` over the columns.
pub(super) type Curve32<'a> = [&'a [f32]; 3];

/// One patch's control nets and one row's curves, reused from patch to patch and row to row.
#[derive(Default)]
pub(super) struct RowCurves {
    /// The control net by coordinate: `P[r][g·4 + i]` at `[axis][g · (n + 1) + r][i]`.
    net: [Vec<Group>; 3],
    /// The `∂P/∂v` net at unit size, `n (P[r+1][c] − P[r][c]) / size`, at `[axis][g · n + r][i]`.
    dv_net: [Vec<Group>; 3],
    /// The row's `Q[c]` and `Qv[c]` in `f64`, at `[axis][g][i]`.
    q64: [Vec<Group>; 3],
    qv64: [Vec<Group>; 3],
    /// The row's curves rounded to `f32`, by coordinate ([`RowCurves::rounded`]): `Q`, `Qv`
    /// and `ΔQ` one after the other, each as runs of `x`, `y` and `z` over the columns (padded to
    /// whole groups of four). The AVX-512 build's wide blocks read their coordinates from here,
    /// as broadcast memory operands; in one vector, a bicubic row's nine runs are constant
    /// offsets from one address.
    rounded: Vec<f32>,
    /// The same curves as the eight-lane blocks read them, each coordinate repeated across the
    /// lanes (`q[c][axis] = [Q[c][axis]; LANES]`), written by [`RowCurves::splat`].
    ///
    /// Each short-sum term is `weights × coordinate`: eight samples' weights times one number.
    /// Read from a splatted point, that number is the memory operand of the multiply-add
    /// itself; read from a plain one, it is first broadcast into a register, one more
    /// instruction per term, 33 in every bicubic block. A row writes its points splatted
    /// once for its `N / 8` blocks, or, where wide blocks take the whole row, not at all.
    pub q: Vec<Lanes3>,
    pub qv: Vec<Lanes3>,
    pub dq: Vec<Lanes3>,
}

impl RowCurves {
    /// Takes the patch's `(n + 1) × cols` control points (row-major) and builds the `∂P/∂v` net
    /// at unit size (`unit` = 1 / the patch's size: only the partials' directions are used).
    #[inline(always)]
    pub fn start_patch(&mut self, points: &[DVec3], (cols, n): (usize, usize), unit: f64) {
        let points = &points[..cols * (n + 1)];
        let groups = cols.div_ceil(GROUP);
        let dv_scale = n as f64 * unit;
        let nets = self.net.iter_mut().zip(&mut self.dv_net);
        for (axis, (net, dv)) in nets.enumerate() {
            net.clear();
            net.resize(groups * (n + 1), [0.0; GROUP]);
            dv.clear();
            dv.resize(groups * n, [0.0; GROUP]);
            for (r, row) in points.chunks_exact(cols).enumerate() {
                for (c, p) in row.iter().enumerate() {
                    net[(c / GROUP) * (n + 1) + r][c % GROUP] = p[axis];
                }
            }
            for g in 0..groups {
                let column = &net[g * (n + 1)..(g + 1) * (n + 1)];
                for (d, pair) in dv[g * n..(g + 1) * n].iter_mut().zip(column.windows(2)) {
                    for i in 0..GROUP {
                        d[i] = (pair[1][i] - pair[0][i]) * dv_scale;
                    }
                }
            }
        }
        for row in self.q64.iter_mut().chain(&mut self.qv64) {
            row.resize(groups, [0.0; GROUP]);
        }
        self.rounded.resize(9 * groups * GROUP, 0.0);
        self.q.resize(cols, [[0.0; LANES]; 3]);
        self.qv.resize(cols, [[0.0; LANES]; 3]);
        self.dq.resize(cols - 1, [[0.0; LANES]; 3]);
    }

    /// The curves of the row whose `v`-weights are `wv` (`B_r^n(v)`, `n + 1` of them) and `wv1`
    /// (`B_r^{n−1}(v)`, `n`). Returns whether the row is collapsed: all `Q[c]` equal exactly (at
    /// `v = 0` or `1` they *are* control points), as at the teapot lid's apex. There `Pu ≡ 0`
    /// along the row, and, as in `BezierPatch::normal`, the limit from inside replaces `Pu` by its
    /// inward derivative `±Puv`, the `u`-difference of the `Qv` curve: `inward` is that sign
    /// (+1 at `v = 0`, −1 at `v = 1`). `m_unit` is `m / size`. (`cols` is passed in, not read
    /// from the patch, so that for a bicubic patch it is a constant and the loops unroll.)
    ///
    /// The curves come out in `f32` ([`RowCurves::rounded`]); [`RowCurves::splat`] then repeats them
    /// across lanes where eight-lane blocks need them. With `AVX2` (true only where the CPU has
    /// AVX2 and FMA) a row of four columns rounds its points four at a time
    /// (`x86::round_group`), with the same bits.
    #[inline(always)]
    pub fn contract<const AVX2: bool>(
        &mut self,
        cols: usize,
        (wv, wv1): (&[f64], &[f64]),
        inward: f64,
        m_unit: f64,
    ) -> bool {
        let (groups, n) = (cols.div_ceil(GROUP), wv1.len());
        let [x, y, z] = &self.net;
        let net = [x, y, z].map(|axis| &axis[..groups * (n + 1)]);
        let [x, y, z] = &self.dv_net;
        let dv = [x, y, z].map(|axis| &axis[..groups * n]);
        for g in 0..groups {
            // Summed from zero in row order, so at v = 0 and v = 1 (weights exactly 1 and 0)
            // the curve's control points are the net's rows bit for bit.
            let q = sum_rows(net.map(|axis| &axis[g * (n + 1)..(g + 1) * (n + 1)]), wv);
            let qv = sum_rows(dv.map(|axis| &axis[g * n..(g + 1) * n]), wv1);
            for axis in 0..3 {
                self.q64[axis][g] = q[axis];
                self.qv64[axis][g] = qv[axis];
            }
        }
        // Sliced to their lengths first, so that (constant for a bicubic patch) the lookups below
        // need no bounds checks.
        let [x, y, z] = &self.q64;
        let q64 = [&x[..groups], &y[..groups], &z[..groups]];
        let [x, y, z] = &self.qv64;
        let qv64 = [&x[..groups], &y[..groups], &z[..groups]];
        let at = |table: &[&[Group]; 3], c: usize| {
            let (g, i) = (c / GROUP, c % GROUP);
            [table[0][g][i], table[1][g][i], table[2][g][i]]
        };
        let first = at(&q64, 0);
        let collapsed = (1..cols).all(|c| at(&q64, c) == first);
        let (pu_curve, scale) = match collapsed {
            false => (q64, m_unit),
            true => (qv64, inward * m_unit),
        };
        #[cfg(target_arch = "x86_64")]
        if AVX2 && groups == 1 {
            fn group(table: [&[Group]; 3]) -> [&Group; 3] {
                table.map(|axis| &axis[0])
            }
            let from = (group(q64), group(qv64), group(pu_curve));
            let to = runs_mut(&mut self.rounded, cols);
            // SAFETY: `AVX2` is true only where the CPU was found to support AVX2 and FMA.
            unsafe { x86::round_group(from, scale, to) };
            return collapsed;
        }
        let [q, qv, dq] = runs_mut(&mut self.rounded, cols);
        for (axis, ((q32, qv32), dq32)) in q.into_iter().zip(qv).zip(dq).enumerate() {
            let (q32, qv32, dq32) = (&mut q32[..cols], &mut qv32[..cols], &mut dq32[..cols - 1]);
            for c in 0..cols {
                q32[c] = at(&q64, c)[axis] as f32;
                qv32[c] = at(&qv64, c)[axis] as f32;
            }
            for (c, dq) in dq32.iter_mut().enumerate() {
                let (a, b) = (at(&pu_curve, c)[axis], at(&pu_curve, c + 1)[axis]);
                *dq = ((b - a) * scale) as f32;
            }
        }
        collapsed
    }

    /// The row's curves in `f32`, `[Q, Qv, ΔQ]`, each by coordinate, for a patch of `cols`
    /// columns: `cols` points (`cols − 1` for `ΔQ`) and the groups' padding.
    #[inline(always)]
    pub fn rounded(&self, cols: usize) -> [Curve32<'_>; 3] {
        runs(&self.rounded, cols)
    }

    /// Writes the row's splatted curves ([`RowCurves::q`]) from its `f32` ones, for a patch of
    /// `cols` columns.
    #[inline(always)]
    pub fn splat(&mut self, cols: usize) {
        let (q, qv, dq) = (
            &mut self.q[..cols],
            &mut self.qv[..cols],
            &mut self.dq[..cols - 1],
        );
        let [q32, qv32, dq32] = runs(&self.rounded, cols);
        for axis in 0..3 {
            let (q32, qv32, dq32) = (
                &q32[axis][..cols],
                &qv32[axis][..cols],
                &dq32[axis][..cols - 1],
            );
            for c in 0..cols {
                q[c][axis] = [q32[c]; LANES];
                qv[c][axis] = [qv32[c]; LANES];
            }
            for (dq, &x) in dq.iter_mut().zip(dq32) {
                dq[axis] = [x; LANES];
            }
        }
    }
}

/// The rounding of a row of one group of four columns (a bicubic row) in AVX2 intrinsics.
#[cfg(target_arch = "x86_64")]
mod x86 {
    use std::arch::x86_64::*;

    use super::{Group, Group32, GROUP};

    /// One unaligned load of a group.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn load(g: &Group) -> __m256d {
        // SAFETY: `g` is exactly 4 readable `f64`s.
        unsafe { _mm256_loadu_pd(g.as_ptr()) }
    }

    /// Stores `v` into the first group of `f32`s of `to`.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn store(to: &mut [f32], v: __m128) {
        let to: &mut Group32 = (&mut to[..GROUP]).try_into().expect("a group");
        // SAFETY: `to` is exactly 4 writable `f32`s.
        unsafe { _mm_storeu_ps(to.as_mut_ptr(), v) }
    }

    /// `Q` and `Qv` rounded to `f32`, and `ΔQ[c] = scale (P[c+1] − P[c])` of the row's `Pu`
    /// curve `P`, four columns to an instruction: the scalar code's conversions and `f64`
    /// operations, so its bits.
    ///
    /// # Safety
    /// The CPU must support AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    pub(super) unsafe fn round_group(
        (q64, qv64, pu_curve): ([&Group; 3], [&Group; 3], [&Group; 3]),
        scale: f64,
        [q, qv, dq]: [[&mut [f32]; 3]; 3],
    ) {
        for axis in 0..3 {
            store(q[axis], _mm256_cvtpd_ps(load(q64[axis])));
            store(qv[axis], _mm256_cvtpd_ps(load(qv64[axis])));
            // [P1 P2 P3 P3] − [P0 P1 P2 P3]: the three differences, and a zero.
            let p = load(pu_curve[axis]);
            let next = _mm256_permute4x64_pd::<0b11_11_10_01>(p);
            let d = _mm256_mul_pd(_mm256_sub_pd(next, p), _mm256_set1_pd(scale));
            store(dq[axis], _mm256_cvtpd_ps(d));
        }
    }
}

/// The nine runs of [`RowCurves::rounded`] (`[curve][axis]`) for a patch of `cols` columns.
#[inline(always)]
fn runs(rounded: &[f32], cols: usize) -> [Curve32<'_>; 3] {
    let stride = cols.div_ceil(GROUP) * GROUP;
    // Sliced to the nine runs first: one length check, and (for a constant stride) none below.
    let all = &rounded[..9 * stride];
    std::array::from_fn(|curve| {
        std::array::from_fn(|axis| &all[(3 * curve + axis) * stride..][..stride])
    })
}

/// [`runs`], writable.
#[inline(always)]
fn runs_mut(rounded: &mut [f32], cols: usize) -> [[&mut [f32]; 3]; 3] {
    let stride = cols.div_ceil(GROUP) * GROUP;
    let mut runs = rounded[..9 * stride].chunks_exact_mut(stride);
    let mut run = || runs.next().expect("nine runs: `start_patch` sized them");
    std::array::from_fn(|_| std::array::from_fn(|_| run()))
}

/// `Σ_r net[r] · w[r]` for four columns of all three coordinates at once, summed from zero in
/// order of `r`. (The coordinates inside the loop over rows, so that each weight is broadcast
/// once for the three.)
#[inline(always)]
fn sum_rows(net: [&[Group]; 3], w: &[f64]) -> [Group; 3] {
    let mut sum = [[0.0; GROUP]; 3];
    for (r, &wr) in w.iter().enumerate() {
        for (s, axis) in sum.iter_mut().zip(net) {
            for (s, &p) in s.iter_mut().zip(&axis[r]) {
                *s += p * wr;
            }
        }
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::bernstein::bernstein_all;

    /// The contraction written the plain way, one 3-vector sum per column: what the by-coordinate
    /// groups must reproduce bit for bit.
    fn plain(
        points: &[DVec3],
        (cols, n): (usize, usize),
        v: f64,
        unit: f64,
    ) -> (Vec<DVec3>, Vec<DVec3>) {
        let (wv, wv1) = (bernstein_all(n, v), bernstein_all(n.max(1) - 1, v));
        let mut q = vec![DVec3::ZERO; cols];
        let mut qv = vec![DVec3::ZERO; cols];
        for c in 0..cols {
            for r in 0..=n {
                q[c] += points[r * cols + c] * wv[r];
            }
            for r in 0..n {
                let dv = (points[(r + 1) * cols + c] - points[r * cols + c]) * (n as f64 * unit);
                qv[c] += dv * wv1[r];
            }
        }
        (q, qv)
    }

    /// `contract` in both variants where the CPU has AVX2 and FMA, which must agree bit for bit:
    /// the curves and the result of the portable one.
    fn contract_both(
        curves: &mut RowCurves,
        cols: usize,
        weights: (&[f64], &[f64]),
        inward: f64,
        m_unit: f64,
    ) -> bool {
        let collapsed = curves.contract::<false>(cols, weights, inward, m_unit);
        curves.splat(cols);
        #[cfg(target_arch = "x86_64")]
        if is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma") {
            let bits = |c: &RowCurves| {
                let lanes = |v: &[Lanes3]| -> Vec<u32> {
                    v.iter().flatten().flatten().map(|x| x.to_bits()).collect()
                };
                // The points, not the groups' padding.
                let points = |v: [&[f32]; 3], len: usize| -> Vec<u32> {
                    v.iter()
                        .flat_map(|axis| &axis[..len])
                        .map(|x| x.to_bits())
                        .collect()
                };
                let splatted = (lanes(&c.q), lanes(&c.qv), lanes(&c.dq));
                let [q, qv, dq] = c.rounded(cols);
                let rounded = (points(q, cols), points(qv, cols), points(dq, cols - 1));
                (splatted, rounded)
            };
            let portable = bits(curves);
            // Overwritten first, so that a curve the AVX2 path leaves alone cannot pass.
            curves.rounded.fill(f32::NAN);
            assert_eq!(
                curves.contract::<true>(cols, weights, inward, m_unit),
                collapsed
            );
            curves.splat(cols);
            assert!(
                bits(curves) == portable,
                "{cols} columns: the AVX2 splats differ"
            );
        }
        collapsed
    }

    #[test]
    fn the_groups_give_the_plain_sums_bits() {
        // A deterministic spread of control points with mixed signs and magnitudes.
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 * 20.0 - 10.0
        };
        // Degrees with 1 to 9 columns: one group, exactly one, and more than one with padding.
        for (m, n) in [
            (0, 2),
            (1, 1),
            (2, 5),
            (3, 3),
            (4, 1),
            (5, 0),
            (7, 3),
            (8, 2),
        ] {
            let cols = m + 1;
            let points: Vec<DVec3> = (0..cols * (n + 1))
                .map(|_| DVec3::new(next(), next(), next()))
                .collect();
            let unit = 0.0625;
            let mut curves = RowCurves::default();
            curves.start_patch(&points, (cols, n), unit);
            for j in 0..=16 {
                let v = j as f64 / 16.0;
                let (wv, wv1) = (bernstein_all(n, v), bernstein_all(n.max(1) - 1, v));
                let wv1 = &wv1[..n];
                let m_unit = m as f64 * unit;
                let collapsed = contract_both(&mut curves, cols, (&wv, wv1), 1.0, m_unit);
                let (q, qv) = plain(&points, (cols, n), v, unit);
                for c in 0..cols {
                    let (g, i) = (c / GROUP, c % GROUP);
                    for a in 0..3 {
                        // The f64 sums themselves, bit for bit (rounding to f32 would hide a
                        // reordered or fused sum most of the time).
                        assert_eq!(curves.q64[a][g][i].to_bits(), q[c][a].to_bits());
                        assert_eq!(curves.qv64[a][g][i].to_bits(), qv[c][a].to_bits());
                    }
                }
                let f32s = |p: &DVec3| p.as_vec3().to_array().map(|x| [x; LANES]);
                assert_eq!(collapsed, cols == 1, "degrees ({m}, {n}), v = {v}");
                assert_eq!(curves.q, q.iter().map(f32s).collect::<Vec<_>>());
                assert_eq!(curves.qv, qv.iter().map(f32s).collect::<Vec<_>>());
                let dq: Vec<Lanes3> = q
                    .windows(2)
                    .map(|w| f32s(&((w[1] - w[0]) * m_unit)))
                    .collect();
                assert_eq!(curves.dq, dq, "degrees ({m}, {n}), v = {v}");
            }
        }

        // A collapsed first row (the teapot lid's apex): there Pu comes from the Qv curve.
        let mut points: Vec<DVec3> = (0..16)
            .map(|_| DVec3::new(next(), next(), next()))
            .collect();
        let apex = points[0];
        points[..4].fill(apex);
        let mut curves = RowCurves::default();
        curves.start_patch(&points, (4, 3), 1.0);
        let (wv, wv1) = (bernstein_all(3, 0.0), bernstein_all(2, 0.0));
        assert!(contract_both(&mut curves, 4, (&wv, &wv1), 1.0, 3.0));
        let (_, qv) = plain(&points, (4, 3), 0.0, 1.0);
        let dq: Vec<Lanes3> = qv
            .windows(2)
            .map(|w| {
                ((w[1] - w[0]) * 3.0)
                    .as_vec3()
                    .to_array()
                    .map(|x| [x; LANES])
            })
            .collect();
        assert_eq!(curves.dq, dq);
    }
}
