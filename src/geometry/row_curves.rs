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
//! 4-wide multiply and one add, a single AVX2 instruction each, for a whole bicubic row: held as
//! 3-vectors, the same sums were twelve scalar pairs and cost as much as the row's vertices at
//! N = 16. The operations and their order are those of the scalar sums
//! (`0 + P[0][c] B_0 + P[1][c] B_1 + …`), so the bits are too.

use glam::DVec3;

/// Columns of control points per SIMD group: four `f64`s fill an AVX2 register.
const GROUP: usize = 4;
type Group = [f64; GROUP];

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
    /// The row's curves as the vertex sums read them: `Q[c]`, `Qv[c]` and `ΔQ[c]` in `f32`.
    pub q: Vec<[f32; 3]>,
    pub qv: Vec<[f32; 3]>,
    pub dq: Vec<[f32; 3]>,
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
        self.q.resize(cols, [0.0; 3]);
        self.qv.resize(cols, [0.0; 3]);
        self.dq.resize(cols - 1, [0.0; 3]);
    }

    /// The curves of the row whose `v`-weights are `wv` (`B_r^n(v)`, `n + 1` of them) and `wv1`
    /// (`B_r^{n−1}(v)`, `n`). Returns whether the row is collapsed: all `Q[c]` equal exactly (at
    /// `v = 0` or `1` they *are* control points), as at the teapot lid's apex. There `Pu ≡ 0`
    /// along the row, and, as in `BezierPatch::normal`, the limit from inside replaces `Pu` by its
    /// inward derivative `±Puv`, the `u`-difference of the `Qv` curve: `inward` is that sign
    /// (+1 at `v = 0`, −1 at `v = 1`). `m_unit` is `m / size`. (`cols` is passed in, not read
    /// from the patch, so that for a bicubic patch it is a constant and the loops unroll.)
    #[inline(always)]
    pub fn contract(
        &mut self,
        cols: usize,
        (wv, wv1): (&[f64], &[f64]),
        inward: f64,
        m_unit: f64,
    ) -> bool {
        let (groups, n) = (cols.div_ceil(GROUP), wv1.len());
        for axis in 0..3 {
            let net = &self.net[axis][..groups * (n + 1)];
            let dv = &self.dv_net[axis][..groups * n];
            for g in 0..groups {
                // Summed from zero in row order, so at v = 0 and v = 1 (weights exactly 1 and 0)
                // the curve's control points are the net's rows bit for bit.
                self.q64[axis][g] = sum_rows(&net[g * (n + 1)..(g + 1) * (n + 1)], wv);
                self.qv64[axis][g] = sum_rows(&dv[g * n..(g + 1) * n], wv1);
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
        let (q, qv, dq) = (
            &mut self.q[..cols],
            &mut self.qv[..cols],
            &mut self.dq[..cols - 1],
        );
        for c in 0..cols {
            q[c] = to_f32(at(&q64, c));
            qv[c] = to_f32(at(&qv64, c));
        }
        let (pu_curve, scale) = match collapsed {
            false => (&q64, m_unit),
            true => (&qv64, inward * m_unit),
        };
        for (c, dq) in dq.iter_mut().enumerate() {
            let (a, b) = (at(pu_curve, c), at(pu_curve, c + 1));
            *dq = to_f32([
                (b[0] - a[0]) * scale,
                (b[1] - a[1]) * scale,
                (b[2] - a[2]) * scale,
            ]);
        }
        collapsed
    }
}

/// `Σ_r net[r] · w[r]` for four columns at once, summed from zero in order of `r`.
#[inline(always)]
fn sum_rows(net: &[Group], w: &[f64]) -> Group {
    let mut sum = [0.0; GROUP];
    for (row, &wr) in net.iter().zip(w) {
        for (s, &p) in sum.iter_mut().zip(row) {
            *s += p * wr;
        }
    }
    sum
}

#[inline(always)]
fn to_f32(v: [f64; 3]) -> [f32; 3] {
    [v[0] as f32, v[1] as f32, v[2] as f32]
}
