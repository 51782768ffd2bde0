//! Tensor-product Bézier patches of any degree `m × n`, and their tangent frames.
//!
//! `P(u, v) = Σ_r Σ_c B_r^n(v) B_c^m(u) P[r][c]` (docs/conventions.md): `u` runs along a row of control points,
//! `v` from row to row, so the net is stored row-major, `n + 1` rows of `m + 1` points.
//! Read the inner sum as a curve: for fixed `v`, contracting the rows with `B(v)` leaves an ordinary
//! degree-`m` Bézier curve in `u` (the lecture's "second summation is just a Bézier curve").
//!
//! Derivatives use the *difference* (hodograph) form, `∂P/∂u = m Σ_r Σ_c B_r^n(v) B_c^{m−1}(u)
//! (P[r][c+1] − P[r][c])`, rather than differentiated basis functions. The two are equal in exact
//! arithmetic, but on a collapsed edge, where a whole row of control points coincides, the differences
//! are exactly zero, so the degeneracy is detected exactly instead of drowning in rounding noise.

use glam::DVec3;

use super::bernstein::{bernstein_all, bernstein_all_into};

/// `|Pu × Pv|` at or below this fraction of `size²` (size = diagonal of the control box) is treated as
/// a degenerate point. Far above f64 rounding noise (~1e-16), far below any real surface element a
/// tessellator samples (a collapsed edge's neighbours at `v = 1/N` sit at `~1/N`).
const DEGENERATE: f64 = 1e-10;

/// How far (in parameter units) [`BezierPatch::normal`] steps inward when even the first-order limit
/// vanishes (a doubly degenerate point, e.g. two collapsed edges meeting).
const INWARD_STEP: f64 = 1e-4;

/// Runs `f` on the `n + 1` Bernstein values at `t`, on the stack for the degrees anyone uses.
fn with_basis<R>(n: usize, t: f64, f: impl FnOnce(&[f64]) -> R) -> R {
    const STACK: usize = 32;
    if n < STACK {
        let mut values = [0.0; STACK];
        bernstein_all_into(n, t, &mut values);
        f(&values[..=n])
    } else {
        f(&bernstein_all(n, t))
    }
}

/// Why a patch could not be built.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PatchError {
    /// Degree 0 in a direction would make the surface a curve (zero partial derivative everywhere).
    #[error("patch degrees must be at least 1, got {degree_u} × {degree_v}")]
    ZeroDegree { degree_u: usize, degree_v: usize },
    /// The net must have `(degree_u + 1)(degree_v + 1)` points.
    #[error("a {degree_u} × {degree_v} patch needs {expected} control points, got {got}")]
    WrongPointCount {
        degree_u: usize,
        degree_v: usize,
        expected: usize,
        got: usize,
    },
    /// NaN or infinity in the control net.
    #[error("control point {index} is not finite")]
    NonFinite { index: usize },
}

/// An orthonormal surface frame: tangent `t` (toward increasing `u`), bitangent `b = n × t` (toward
/// increasing `v`), normal `n`, and the handedness `w` a shader multiplies into `b` (+1 for patches).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TangentFrame {
    pub t: DVec3,
    pub b: DVec3,
    pub n: DVec3,
    pub w: f64,
}

/// A Bézier patch of degree `degree_u` along a row (`u`) and `degree_v` across rows (`v`).
///
/// The fields are public so a patch can be read and written literally; [`BezierPatch::new`] checks
/// them. Evaluating a patch whose `points.len()` disagrees with its degrees is a programming error
/// and panics on the out-of-range index.
#[derive(Debug, Clone, PartialEq)]
pub struct BezierPatch {
    pub degree_u: usize,
    pub degree_v: usize,
    /// Row-major: `degree_v + 1` rows of `degree_u + 1` points; `P[r][c] = points[r * (degree_u + 1) + c]`.
    pub points: Vec<DVec3>,
}

impl BezierPatch {
    /// A checked patch: degrees ≥ 1, the right number of points, all finite.
    pub fn new(degree_u: usize, degree_v: usize, points: Vec<DVec3>) -> Result<Self, PatchError> {
        if degree_u == 0 || degree_v == 0 {
            return Err(PatchError::ZeroDegree { degree_u, degree_v });
        }
        let expected = (degree_u + 1) * (degree_v + 1);
        if points.len() != expected {
            return Err(PatchError::WrongPointCount {
                degree_u,
                degree_v,
                expected,
                got: points.len(),
            });
        }
        if let Some(index) = points.iter().position(|p| !p.is_finite()) {
            return Err(PatchError::NonFinite { index });
        }
        Ok(Self {
            degree_u,
            degree_v,
            points,
        })
    }

    /// Control point `P[row][col]`.
    pub fn point(&self, row: usize, col: usize) -> DVec3 {
        self.points[row * (self.degree_u + 1) + col]
    }

    /// The axis-aligned box of the control net, `(min, max)`; the surface lies inside it.
    pub fn control_bounds(&self) -> (DVec3, DVec3) {
        let first = self.points.first().copied().unwrap_or(DVec3::ZERO);
        self.points
            .iter()
            .fold((first, first), |(lo, hi), &p| (lo.min(p), hi.max(p)))
    }

    /// The patch's size: the diagonal of its control box. Degeneracy thresholds are relative to it,
    /// so they do not depend on the model's units.
    pub fn size(&self) -> f64 {
        let (lo, hi) = self.control_bounds();
        (hi - lo).length()
    }

    /// `P(u, v)`.
    pub fn position(&self, u: f64, v: f64) -> DVec3 {
        self.derivative(0, 0, u, v)
    }

    /// `(∂P/∂u, ∂P/∂v)`.
    pub fn partials(&self, u: f64, v: f64) -> (DVec3, DVec3) {
        (self.derivative(1, 0, u, v), self.derivative(0, 1, u, v))
    }

    /// The mixed partial derivative `∂^{ku+kv} P / ∂u^{ku} ∂v^{kv}` at `(u, v)`.
    ///
    /// Differencing the net `ku` times along rows and `kv` times across them gives the control net of
    /// the derivative, a patch of degree `(m − ku) × (n − kv)` scaled by the falling factorials
    /// `m ⋯ (m − ku + 1) · n ⋯ (n − kv + 1)`, which is then evaluated as usual. The differences are
    /// formed on the fly, so evaluation allocates nothing (for degrees below 32).
    pub fn derivative(&self, ku: usize, kv: usize, u: f64, v: f64) -> DVec3 {
        let (m, n) = (self.degree_u, self.degree_v);
        if ku > m || kv > n {
            return DVec3::ZERO;
        }
        let falling = |d: usize, k: usize| (0..k).map(|i| (d - i) as f64).product::<f64>();
        let scale = falling(m, ku) * falling(n, kv);
        with_basis(m - ku, u, |bu| {
            with_basis(n - kv, v, |bv| {
                let mut sum = DVec3::ZERO;
                for (r, &wv) in bv.iter().enumerate() {
                    let mut row = DVec3::ZERO;
                    for (c, &wu) in bu.iter().enumerate() {
                        row += self.difference(ku, kv, r, c) * wu;
                    }
                    sum += row * wv;
                }
                sum * scale
            })
        })
    }

    /// The forward difference `Δu^{ku} Δv^{kv} P[r][c]`, nested (a difference of differences) rather
    /// than expanded into binomial weights: then equal control points give exactly zero.
    /// Costs `2^{ku+kv}` point reads, which is 4 at most for the orders normals and frames use.
    fn difference(&self, ku: usize, kv: usize, r: usize, c: usize) -> DVec3 {
        match (ku, kv) {
            (0, 0) => self.point(r, c),
            (_, 0) => self.difference(ku - 1, 0, r, c + 1) - self.difference(ku - 1, 0, r, c),
            _ => self.difference(ku, kv - 1, r + 1, c) - self.difference(ku, kv - 1, r, c),
        }
    }

    /// A direction in the parameter square from `(u, v)` toward the patch's centre. Used to take
    /// one-sided limits on edges: "inward" is the only side a boundary point has.
    fn inward(u: f64, v: f64) -> (f64, f64) {
        let (a, b) = (0.5 - u, 0.5 - v);
        if a == 0.0 && b == 0.0 {
            (1.0, 1.0) // the centre itself: any direction will do
        } else {
            (a, b)
        }
    }

    /// The unit normal `normalize(Pu × Pv)`; outward on `teapot.bpt`.
    ///
    /// Where `Pu × Pv` vanishes — a collapsed edge, such as the teapot lid's apex where a whole row
    /// of control points coincides — we return the **limit normal** approached from inside the patch.
    /// Step from `x = (u, v)` a small `δ` along an inward direction `d = (a, b)`; to first order
    ///
    /// `Pu × Pv (x + δd) = Pu × Pv + δ [ (a Puu + b Puv) × Pv + Pu × (a Puv + b Pvv) ] + O(δ²)`,
    ///
    /// so when the zeroth-order term is zero the bracket *is* the normal's direction (δ > 0, so its
    /// sign is right too). On a collapsed `v = 0` row `Pu ≡ 0` and `Puu ≡ 0` along the edge, and the
    /// bracket reduces to `b · Puv × Pv`: the cross product of how the row opens up with the direction
    /// leaving the apex, which is exactly the tangent plane of the surface there. This is exact, not
    /// an approximation by a nearby sample, and costs three extra derivatives only at degenerate
    /// points. If even that vanishes (a doubly degenerate point) we sample a step inward, then fall
    /// back to the diagonals of the control hull (`(P[n][m] − P[0][0]) × (P[n][0] − P[0][m])`, as
    /// OpenSubdiv does; it equals `2 Pu × Pv` for a bilinear patch), and finally to +Z for a patch that is a point.
    pub fn normal(&self, u: f64, v: f64) -> DVec3 {
        let (pu, pv) = self.partials(u, v);
        self.normal_from_partials(u, v, pu, pv)
    }

    fn normal_from_partials(&self, u: f64, v: f64, pu: DVec3, pv: DVec3) -> DVec3 {
        let tiny = DEGENERATE * self.size().powi(2);
        let n = pu.cross(pv);
        if n.length() > tiny {
            return n.normalize();
        }
        let (a, b) = Self::inward(u, v);
        let puu = self.derivative(2, 0, u, v);
        let puv = self.derivative(1, 1, u, v);
        let pvv = self.derivative(0, 2, u, v);
        let first_order = (puu * a + puv * b).cross(pv) + pu.cross(puv * a + pvv * b);
        if first_order.length() > tiny {
            return first_order.normalize();
        }
        let len = (a * a + b * b).sqrt();
        let (ui, vi) = (u + INWARD_STEP * a / len, v + INWARD_STEP * b / len);
        let (pu_in, pv_in) = self.partials(ui, vi);
        let stepped = pu_in.cross(pv_in);
        if stepped.length() > tiny {
            return stepped.normalize();
        }
        let (m, n) = (self.degree_u, self.degree_v);
        let diagonals =
            (self.point(n, m) - self.point(0, 0)).cross(self.point(n, 0) - self.point(0, m));
        diagonals.try_normalize().unwrap_or(DVec3::Z)
    }

    /// The tangent frame of docs/conventions.md: `T = normalize(Pu − N (N·Pu))`, `B = N × T`, `w = +1`.
    ///
    /// Where `Pu` vanishes (a collapsed edge) the tangent is taken the same way as the normal: from
    /// the first-order change of `Pu` stepping inward, `a Puu + b Puv`, which is the direction `Pu`
    /// has an infinitesimal step inside — a stable, finite `Pu` that matches the neighbouring samples.
    /// Further fallbacks: build `T` from `Pv` (`T = B × N` with `B ∥ Pv`), then any unit vector ⟂ N.
    pub fn frame(&self, u: f64, v: f64) -> TangentFrame {
        let (pu, pv) = self.partials(u, v);
        let n = self.normal_from_partials(u, v, pu, pv);
        let tiny = DEGENERATE * self.size();
        let project = |x: DVec3| x - n * n.dot(x);
        let mut t = project(pu);
        if t.length() <= tiny {
            let (a, b) = Self::inward(u, v);
            t = project(self.derivative(2, 0, u, v) * a + self.derivative(1, 1, u, v) * b);
        }
        if t.length() <= tiny {
            t = project(pv).cross(n);
        }
        let t = if t.length() > tiny {
            t.normalize()
        } else {
            n.any_orthonormal_vector()
        };
        TangentFrame {
            t,
            b: n.cross(t),
            n,
            w: 1.0,
        }
    }

    /// The same surface as a patch of degree `(degree_u, degree_v)`, each at least the patch's
    /// own: degree elevation, exact in real arithmetic (the same `P(u, v)` at every `(u, v)`, the
    /// same parameterisation). A curve of degree `n` becomes one of degree `n + 1` with
    /// `Q_i = P_i + i / (n + 1) · (P_{i−1} − P_i)`, written so that equal neighbours give the
    /// same point exactly (a collapsed edge stays collapsed bit for bit), and from the nearer end
    /// (the second half from `P_{i−1}`, the middle point as the mean of its two neighbours), so
    /// that a curve given backwards is raised to the same points backwards, bit for bit: two
    /// patches sharing an edge the opposite way round still share it exactly once raised, which
    /// the tessellation stages' crack-free edges rely on. Rows are raised first, then columns.
    pub fn elevated(&self, degree_u: usize, degree_v: usize) -> BezierPatch {
        assert!(degree_u >= self.degree_u && degree_v >= self.degree_v);
        let raise = |points: &[DVec3]| -> Vec<DVec3> {
            let n = points.len() - 1;
            let steps = n + 1;
            (0..=steps)
                .map(|i| match i {
                    0 => points[0],
                    _ if i == steps => points[n],
                    _ if 2 * i == steps => (points[i - 1] + points[i]) * 0.5,
                    _ if 2 * i < steps => {
                        let f = i as f64 / steps as f64;
                        points[i] + (points[i - 1] - points[i]) * f
                    }
                    _ => {
                        let f = (steps - i) as f64 / steps as f64;
                        points[i - 1] + (points[i] - points[i - 1]) * f
                    }
                })
                .collect()
        };
        // Rows (u): each row raised to degree_u.
        let mut rows: Vec<Vec<DVec3>> = (0..=self.degree_v)
            .map(|r| {
                let mut row: Vec<DVec3> = (0..=self.degree_u).map(|c| self.point(r, c)).collect();
                while row.len() < degree_u + 1 {
                    row = raise(&row);
                }
                row
            })
            .collect();
        // Columns (v): each column raised to degree_v.
        let columns: Vec<Vec<DVec3>> = (0..=degree_u)
            .map(|c| {
                let mut column: Vec<DVec3> = rows.iter().map(|row| row[c]).collect();
                while column.len() < degree_v + 1 {
                    column = raise(&column);
                }
                column
            })
            .collect();
        rows = (0..=degree_v)
            .map(|r| columns.iter().map(|column| column[r]).collect())
            .collect();
        BezierPatch {
            degree_u,
            degree_v,
            points: rows.into_iter().flatten().collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_elevated_patch_is_the_same_surface() {
        // A twisted biquadratic-by-linear patch with a collapsed v = 0 row, raised to bicubic:
        // the same points and partials everywhere (to rounding), and the collapsed row still one
        // point, exactly.
        let apex = DVec3::new(0.3, -0.2, 1.7);
        let points = vec![
            apex,
            apex,
            apex,
            DVec3::new(-1.0, 0.5, 0.0),
            DVec3::new(0.2, 1.5, 0.4),
            DVec3::new(1.3, 0.1, -0.3),
        ];
        let patch = BezierPatch::new(2, 1, points).expect("a patch");
        let raised = patch.elevated(3, 3);
        assert_eq!((raised.degree_u, raised.degree_v), (3, 3));
        for i in 0..=10 {
            for j in 0..=10 {
                let (u, v) = (i as f64 / 10.0, j as f64 / 10.0);
                let d = (patch.position(u, v) - raised.position(u, v)).length();
                assert!(d < 1e-14, "P({u}, {v}) moved by {d}");
                let (pu, pv) = patch.partials(u, v);
                let (qu, qv) = raised.partials(u, v);
                assert!((pu - qu).length() < 1e-13 && (pv - qv).length() < 1e-13);
            }
        }
        assert!((0..4).all(|c| raised.point(0, c) == apex));
        // Raising to its own degree changes nothing.
        assert_eq!(patch.elevated(2, 1).points, patch.points);
    }

    #[test]
    fn an_edge_given_backwards_is_raised_to_the_same_points_backwards() {
        // Two patches sharing the edge (a, b, c), one of them running it the other way round:
        // raised from degree 2 (and 1) to 3, their edge points agree bit for bit, reversed.
        let (a, b, c) = (
            DVec3::new(0.1, 0.7, -0.3),
            DVec3::new(1.3, 0.9, 0.2),
            DVec3::new(2.9, 0.2, 0.6),
        );
        let (d, e) = (DVec3::new(0.3, 2.0, 0.1), DVec3::new(2.2, 1.9, 0.4));
        let ahead = BezierPatch::new(2, 1, vec![a, b, c, d, d, e]).expect("a patch");
        let back = BezierPatch::new(2, 1, vec![c, b, a, e, e, d]).expect("a patch");
        let (ahead, back) = (ahead.elevated(3, 3), back.elevated(3, 3));
        let edge = |p: &BezierPatch| -> Vec<DVec3> { (0..4).map(|k| p.point(0, k)).collect() };
        let mut reversed = edge(&back);
        reversed.reverse();
        assert_eq!(edge(&ahead), reversed);
        // And an edge that is a column in one patch and a row in the other.
        let column = BezierPatch::new(1, 2, vec![a, d, b, d, c, e]).expect("a patch");
        let column = column.elevated(3, 3);
        let as_column: Vec<DVec3> = (0..4).map(|r| column.point(r, 0)).collect();
        assert_eq!(as_column, edge(&ahead));
    }

    fn bilinear() -> BezierPatch {
        // A unit square in the z = 0 plane, u along +x, v along +y: normal +z.
        BezierPatch::new(
            1,
            1,
            vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::new(1.0, 1.0, 0.0)],
        )
        .expect("valid")
    }

    #[test]
    fn constructor_checks_its_input() {
        assert!(matches!(
            BezierPatch::new(0, 3, vec![DVec3::ZERO; 4]),
            Err(PatchError::ZeroDegree { .. })
        ));
        assert!(matches!(
            BezierPatch::new(3, 3, vec![DVec3::ZERO; 15]),
            Err(PatchError::WrongPointCount {
                expected: 16,
                got: 15,
                ..
            })
        ));
        let mut pts = vec![DVec3::ZERO; 4];
        pts[2].y = f64::NAN;
        assert_eq!(
            BezierPatch::new(1, 1, pts),
            Err(PatchError::NonFinite { index: 2 })
        );
    }

    #[test]
    fn bilinear_patch_is_the_lecture_formula() {
        // (1−u)(1−v) p00 + u(1−v) p01 + (1−u) v p10 + u v p11 (with the erratum fixed).
        let p = bilinear();
        let (u, v) = (0.3, 0.8);
        let expect = p.point(0, 0) * ((1.0 - u) * (1.0 - v))
            + p.point(0, 1) * (u * (1.0 - v))
            + p.point(1, 0) * ((1.0 - u) * v)
            + p.point(1, 1) * (u * v);
        assert!((p.position(u, v) - expect).length() < 1e-15);
        let f = p.frame(u, v);
        assert_eq!((f.t, f.b, f.n, f.w), (DVec3::X, DVec3::Y, DVec3::Z, 1.0));
    }

    #[test]
    fn collapsed_row_has_the_limit_normal() {
        // A cone-like quadratic × linear patch: row 0 collapses to the apex, row 1 is an arc in z = 0.
        let apex = DVec3::new(0.0, 0.0, 1.0);
        let p = BezierPatch::new(
            2,
            1,
            vec![
                apex,
                apex,
                apex,
                DVec3::new(1.0, 0.0, 0.0),
                DVec3::new(1.0, 1.0, 0.0),
                DVec3::new(0.0, 1.0, 0.0),
            ],
        )
        .expect("valid");
        for &u in &[0.0, 0.25, 0.5, 1.0] {
            let n = p.normal(u, 0.0);
            let near = p.normal(u, 1e-7);
            assert!(n.is_finite() && (n.length() - 1.0).abs() < 1e-12);
            assert!(
                (n - near).length() < 1e-5,
                "u={u}: limit {n} vs nearby {near}"
            );
            let f = p.frame(u, 0.0);
            assert!(
                f.t.is_finite() && f.t.dot(f.n).abs() < 1e-12 && (f.t.length() - 1.0).abs() < 1e-12
            );
            let (pu_near, _) = p.partials(u, 1e-7);
            assert!(
                f.t.dot(pu_near.normalize()) > 0.999,
                "tangent must continue Pu from inside"
            );
        }
    }

    #[test]
    fn derivatives_match_differentiated_basis() {
        use crate::geometry::bernstein::bernstein_derivatives;
        // A lumpy 4 × 3 net from a fixed formula.
        let points = (0..20)
            .map(|i| {
                let i = i as f64;
                DVec3::new(
                    i.sin() * 3.0,
                    (i * 0.7).cos() * 2.0 + i * 0.1,
                    (i * 1.3).sin(),
                )
            })
            .collect();
        let p = BezierPatch::new(4, 3, points).expect("valid");
        let (u, v) = (0.37, 0.81);
        for ku in 0..=5 {
            for kv in 0..=4 {
                let (du, dv) = (
                    bernstein_derivatives(4, ku, u),
                    bernstein_derivatives(3, kv, v),
                );
                let mut expect = DVec3::ZERO;
                for (r, &wv) in dv.iter().enumerate() {
                    for (c, &wu) in du.iter().enumerate() {
                        expect += p.point(r, c) * (wv * wu);
                    }
                }
                let got = p.derivative(ku, kv, u, v);
                assert!(
                    (got - expect).length() < 1e-10 * (1.0 + expect.length()),
                    "{ku},{kv}: {got} vs {expect}"
                );
            }
        }
    }

    #[test]
    fn point_patch_still_has_a_unit_frame() {
        let p = BezierPatch::new(1, 1, vec![DVec3::ONE; 4]).expect("valid");
        let f = p.frame(0.5, 0.5);
        assert_eq!(f.n, DVec3::Z);
        assert!((f.t.length() - 1.0).abs() < 1e-12 && f.t.dot(f.n).abs() < 1e-12);
    }
}
