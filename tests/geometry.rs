//! Properties of the geometry layer: the Bernstein basis, curves, patches, the tessellated teapot
//! and the `.bpt` parser. Random inputs come from a fixed-seed xorshift so failures reproduce.

use glam::{DVec2, DVec3, Vec3};
use tessera::geometry::bpt::BptErrorKind;
use tessera::geometry::camera_path::{CameraPath, PathMode, PathOptions};
use tessera::geometry::curve::ControlPoint;
use tessera::geometry::{
    bernstein, binomial, parse_bpt, teapot, tessellate, tessellate_into, tessellate_parallel,
    BezierCurve, BezierPatch, BptError, Mesh, Vertex,
};

/// xorshift64*: tiny, deterministic, good enough to spread test points around.
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Self {
        Self(seed.max(1))
    }
    fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [-r, r).
    fn signed(&mut self, r: f64) -> f64 {
        (2.0 * self.unit() - 1.0) * r
    }
}

/// Random points of each dimension, for the generic curve tests.
trait RandomPoint: ControlPoint {
    fn random(rng: &mut Rng) -> Self;
    fn distance(self, other: Self) -> f64;
    fn size(self) -> f64;
    fn within(self, lo: Self, hi: Self, tol: f64) -> bool;
}

impl RandomPoint for f64 {
    fn random(rng: &mut Rng) -> Self {
        rng.signed(10.0)
    }
    fn distance(self, other: Self) -> f64 {
        (self - other).abs()
    }
    fn size(self) -> f64 {
        self.abs()
    }
    fn within(self, lo: Self, hi: Self, tol: f64) -> bool {
        self >= lo - tol && self <= hi + tol
    }
}

impl RandomPoint for DVec2 {
    fn random(rng: &mut Rng) -> Self {
        DVec2::new(rng.signed(10.0), rng.signed(10.0))
    }
    fn distance(self, other: Self) -> f64 {
        (self - other).length()
    }
    fn size(self) -> f64 {
        self.length()
    }
    fn within(self, lo: Self, hi: Self, tol: f64) -> bool {
        self.cmpge(lo - tol).all() && self.cmple(hi + tol).all()
    }
}

impl RandomPoint for DVec3 {
    fn random(rng: &mut Rng) -> Self {
        DVec3::new(rng.signed(10.0), rng.signed(10.0), rng.signed(10.0))
    }
    fn distance(self, other: Self) -> f64 {
        (self - other).length()
    }
    fn size(self) -> f64 {
        self.length()
    }
    fn within(self, lo: Self, hi: Self, tol: f64) -> bool {
        self.cmpge(lo - tol).all() && self.cmple(hi + tol).all()
    }
}

fn random_curve<P: RandomPoint>(rng: &mut Rng, degree: usize) -> BezierCurve<P> {
    BezierCurve::new((0..=degree).map(|_| P::random(rng)).collect()).expect("non-empty")
}

/// Parameters to probe: both ends, the middle and random interior points.
fn params(rng: &mut Rng, random: usize) -> Vec<f64> {
    let mut t = vec![0.0, 1.0, 0.5];
    t.extend((0..random).map(|_| rng.unit()));
    t
}

// ---------------------------------------------------------------------------------------------
// Bernstein basis

#[test]
fn basis_is_a_non_negative_partition_of_unity() {
    let mut rng = Rng::new(1);
    for n in 0..=30 {
        for t in params(&mut rng, 40) {
            let values: Vec<f64> = (0..=n).map(|i| bernstein(n, i, t)).collect();
            assert!(values.iter().all(|&b| b >= 0.0), "n={n} t={t}: {values:?}");
            let sum: f64 = values.iter().sum();
            assert!((sum - 1.0).abs() < 1e-13, "n={n} t={t}: sum {sum}");
        }
    }
}

#[test]
fn basis_interpolates_at_the_ends_and_vanishes_out_of_range() {
    for n in 0..=20 {
        for i in 0..=n {
            assert_eq!(bernstein(n, i, 0.0), if i == 0 { 1.0 } else { 0.0 });
            assert_eq!(bernstein(n, i, 1.0), if i == n { 1.0 } else { 0.0 });
        }
        assert_eq!(bernstein(n, n + 1, 0.5), 0.0);
    }
    assert_eq!(binomial(10, 3), 120.0);
    assert_eq!(binomial(52, 5), 2_598_960.0);
    assert_eq!(binomial(3, 4), 0.0);
}

// ---------------------------------------------------------------------------------------------
// Curves, in 1D, 2D and 3D

fn check_curves<P: RandomPoint>(seed: u64) {
    let mut rng = Rng::new(seed);
    for degree in 1..=10 {
        for _ in 0..8 {
            let curve: BezierCurve<P> = random_curve(&mut rng, degree);
            let pts = curve.points();
            let scale = pts.iter().map(|p| p.size()).fold(1.0, f64::max);

            // End-point interpolation, exactly.
            assert_eq!(curve.eval_de_casteljau(0.0), pts[0]);
            assert_eq!(curve.eval_de_casteljau(1.0), pts[degree]);
            assert_eq!(curve.eval_bernstein(0.0), pts[0]);
            assert_eq!(curve.eval_bernstein(1.0), pts[degree]);

            let hodograph = curve.derivative();
            assert_eq!(hodograph.degree(), degree - 1);
            let (lo, hi) = curve.control_bounds();
            let split_at = 0.1 + 0.8 * rng.unit();
            let (left, right) = curve.split(split_at);
            assert_eq!((left.degree(), right.degree()), (degree, degree));

            for t in params(&mut rng, 12) {
                let p = curve.eval_de_casteljau(t);
                // de Casteljau and the Bernstein sum are the same polynomial.
                let d = p.distance(curve.eval_bernstein(t));
                assert!(
                    d < 1e-12 * scale,
                    "degree {degree} t={t}: de Casteljau vs Bernstein differ by {d}"
                );
                // Convex hull ⇒ inside the control box.
                assert!(
                    p.within(lo, hi, 1e-12 * scale),
                    "degree {degree} t={t}: {p:?} outside {lo:?}..{hi:?}"
                );

                // Derivative: the hodograph, the early-stopped de Casteljau and a central difference agree.
                let tangent = curve.tangent(t);
                assert!(tangent.distance(hodograph.eval(t)) < 1e-11 * scale * degree as f64);
                let h = 1e-6;
                let (a, b) = ((t - h).max(0.0), (t + h).min(1.0));
                let fd = (curve.eval(b) - curve.eval(a)) * (1.0 / (b - a));
                let tol = 1e-5 * scale * (degree * degree) as f64;
                assert!(
                    tangent.distance(fd) < tol,
                    "degree {degree} t={t}: {tangent:?} vs FD {fd:?}"
                );

                // Split halves reproduce the curve, each reparameterised onto [0, 1].
                let on_left = left.eval(t);
                let on_right = right.eval(t);
                assert!(on_left.distance(curve.eval(split_at * t)) < 1e-12 * scale);
                assert!(
                    on_right.distance(curve.eval(split_at + (1.0 - split_at) * t)) < 1e-12 * scale
                );
            }
            // The halves meet at the split point, exactly the same value.
            assert_eq!(left.points()[degree], right.points()[0]);
        }
    }
}

#[test]
fn curves_1d() {
    check_curves::<f64>(11);
}

#[test]
fn curves_2d() {
    check_curves::<DVec2>(12);
}

#[test]
fn curves_3d() {
    check_curves::<DVec3>(13);
}

#[test]
fn derivative_control_points_are_scaled_differences() {
    let mut rng = Rng::new(5);
    let curve: BezierCurve<DVec3> = random_curve(&mut rng, 5);
    let d = curve.derivative();
    for (i, q) in d.points().iter().enumerate() {
        assert_eq!(*q, (curve.points()[i + 1] - curve.points()[i]) * 5.0);
    }
}

// ---------------------------------------------------------------------------------------------
// Patches

fn random_patch(rng: &mut Rng, degree_u: usize, degree_v: usize) -> BezierPatch {
    // A perturbed grid, so the surface is not wildly self-intersecting (keeps Pu × Pv ≠ 0 mostly).
    let points = (0..=degree_v)
        .flat_map(|r| (0..=degree_u).map(move |c| (r, c)))
        .map(|(r, c)| {
            DVec3::new(c as f64, r as f64, 0.0)
                + DVec3::new(rng.signed(0.3), rng.signed(0.3), rng.signed(1.0))
        })
        .collect();
    BezierPatch::new(degree_u, degree_v, points).expect("valid")
}

/// The definition, term by term: `Σ_r Σ_c B_r(v) B_c(u) P[r][c]`.
fn patch_by_definition(p: &BezierPatch, u: f64, v: f64) -> DVec3 {
    let mut sum = DVec3::ZERO;
    for r in 0..=p.degree_v {
        for c in 0..=p.degree_u {
            sum += p.point(r, c) * (bernstein(p.degree_v, r, v) * bernstein(p.degree_u, c, u));
        }
    }
    sum
}

#[test]
fn patches_match_definition_bounds_and_finite_differences() {
    let mut rng = Rng::new(21);
    for degree_u in 1..=6 {
        for degree_v in 1..=6 {
            let patch = random_patch(&mut rng, degree_u, degree_v);
            let (lo, hi) = patch.control_bounds();
            // Corners interpolate the corner control points exactly.
            assert_eq!(patch.position(0.0, 0.0), patch.point(0, 0));
            assert_eq!(patch.position(1.0, 0.0), patch.point(0, degree_u));
            assert_eq!(patch.position(0.0, 1.0), patch.point(degree_v, 0));
            assert_eq!(patch.position(1.0, 1.0), patch.point(degree_v, degree_u));
            for _ in 0..20 {
                let (u, v) = (rng.unit(), rng.unit());
                let p = patch.position(u, v);
                assert!((p - patch_by_definition(&patch, u, v)).length() < 1e-12);
                assert!(p.within(lo, hi, 1e-12), "{p} outside {lo}..{hi}");

                let (pu, pv) = patch.partials(u, v);
                let h = 1e-6;
                let fd_u = (patch.position(u + h, v) - patch.position(u - h, v)) / (2.0 * h);
                let fd_v = (patch.position(u, v + h) - patch.position(u, v - h)) / (2.0 * h);
                assert!(
                    (pu - fd_u).length() < 1e-6 * (1.0 + pu.length()),
                    "Pu {pu} vs FD {fd_u}"
                );
                assert!(
                    (pv - fd_v).length() < 1e-6 * (1.0 + pv.length()),
                    "Pv {pv} vs FD {fd_v}"
                );

                let n = patch.normal(u, v);
                let cross = pu.cross(pv);
                if cross.length() > 1e-6 {
                    assert!((n - cross.normalize()).length() < 1e-12);
                }
                let f = patch.frame(u, v);
                assert!((f.t.length() - 1.0).abs() < 1e-12 && f.t.dot(f.n).abs() < 1e-12);
                assert!((f.b - f.n.cross(f.t)).length() < 1e-15 && f.w == 1.0);
                // T follows Pu, B follows Pv (B points toward increasing v, docs/conventions.md).
                assert!(f.t.dot(pu) > 0.0 && f.b.dot(pv) > 0.0);
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The teapot

fn to_d(a: [f32; 3]) -> DVec3 {
    Vec3::from_array(a).as_dvec3()
}

#[test]
fn teapot_has_32_bicubic_patches_in_the_documented_box() {
    let patches = teapot();
    assert_eq!(patches.len(), 32);
    assert!(patches
        .iter()
        .all(|p| p.degree_u == 3 && p.degree_v == 3 && p.points.len() == 16));
    let (lo, hi) = patches.iter().map(BezierPatch::control_bounds).fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), (a, b)| (lo.min(a), hi.max(b)),
    );
    assert_eq!(lo, DVec3::new(-3.0, -2.0, 0.0));
    assert_eq!(hi, DVec3::new(3.525, 2.0, 3.15));
}

/// Patches of the teapot with a whole row of control points in one spot (lid top, bottom centre).
fn collapsed_rows(patches: &[BezierPatch]) -> Vec<(usize, usize)> {
    let mut found = Vec::new();
    for (i, p) in patches.iter().enumerate() {
        for r in [0, p.degree_v] {
            if (0..=p.degree_u).all(|c| p.point(r, c) == p.point(r, 0)) {
                found.push((i, r));
            }
        }
    }
    found
}

#[test]
fn teapot_collapsed_edges_have_vertical_limit_normals() {
    let patches = teapot();
    let collapsed = collapsed_rows(&patches);
    assert!(
        collapsed.len() >= 8,
        "expected lid-top and bottom apexes, found {collapsed:?}"
    );
    for (i, r) in collapsed {
        let p = &patches[i];
        let v = if r == 0 { 0.0 } else { 1.0 };
        let apex = p.point(r, 0);
        // Surfaces of revolution with a horizontal tangent plane at the axis: normal ±Z, +Z on top.
        let expected = if apex.z > 1.0 { DVec3::Z } else { -DVec3::Z };
        for k in 0..=10 {
            let u = k as f64 / 10.0;
            let n = p.normal(u, v);
            assert!(
                (n - expected).length() < 1e-12,
                "patch {i} row {r} u={u}: {n}"
            );
            // And it is the limit of the regular normal from inside.
            let inside = p.normal(u, if r == 0 { 1e-6 } else { 1.0 - 1e-6 });
            assert!(
                (n - inside).length() < 1e-4,
                "patch {i} u={u}: {n} vs {inside}"
            );
            let f = p.frame(u, v);
            assert!(
                f.t.is_finite() && (f.t.length() - 1.0).abs() < 1e-12 && f.t.dot(n).abs() < 1e-12
            );
        }
    }
}

const SEGMENTS: [u32; 5] = [1, 2, 8, 17, 64];

fn check_frame(v: &Vertex, what: &str) {
    let n = Vec3::from_array(v.normal);
    let t = Vec3::new(v.tangent[0], v.tangent[1], v.tangent[2]);
    assert!(
        v.position
            .iter()
            .chain(&v.normal)
            .chain(&v.tangent)
            .chain(&v.texcoord)
            .all(|x| x.is_finite()),
        "{what}: {v:?}"
    );
    assert!(
        (n.length() - 1.0).abs() < 1e-5,
        "{what}: |n| = {}",
        n.length()
    );
    assert!(
        (t.length() - 1.0).abs() < 1e-5,
        "{what}: |t| = {}",
        t.length()
    );
    assert!(n.dot(t).abs() < 1e-5, "{what}: n·t = {}", n.dot(t));
    assert!(
        v.tangent[3] == 1.0 || v.tangent[3] == -1.0,
        "{what}: w = {}",
        v.tangent[3]
    );
}

#[test]
fn teapot_mesh_frames_are_unit_orthogonal_and_finite() {
    let patches = teapot();
    for n in SEGMENTS {
        let mesh = tessellate(&patches, n);
        for (i, v) in mesh.vertices.iter().enumerate() {
            check_frame(v, &format!("N={n} vertex {i}"));
        }
    }
}

#[test]
fn mesh_vertices_match_the_f64_patch() {
    let patches = teapot();
    for n in SEGMENTS {
        let mesh = tessellate(&patches, n);
        let per = Mesh::vertices_per_patch(n);
        for (p, patch) in patches.iter().enumerate() {
            for j in 0..=n as usize {
                for k in 0..=n as usize {
                    let (u, v) = (k as f64 / n as f64, j as f64 / n as f64);
                    let vert = &mesh.vertices[p * per + j * (n as usize + 1) + k];
                    let what = format!("N={n} patch {p} (u, v) = ({u}, {v})");
                    assert!(
                        (to_d(vert.position) - patch.position(u, v)).length() < 2e-6,
                        "{what}"
                    );
                    let f = patch.frame(u, v);
                    assert!(
                        (to_d(vert.normal) - f.n).length() < 1e-5,
                        "{what}: {:?} vs {}",
                        vert.normal,
                        f.n
                    );
                    let t = DVec3::new(
                        vert.tangent[0] as f64,
                        vert.tangent[1] as f64,
                        vert.tangent[2] as f64,
                    );
                    assert!((t - f.t).length() < 1e-5, "{what}: tangent {t} vs {}", f.t);
                    assert_eq!(vert.texcoord, [u as f32, (1.0 - v) as f32], "{what}");
                }
            }
        }
    }
}

/// `Σ (a · (b × c)) / 6` over the triangles: the enclosed volume, positive when the triangles are
/// counter-clockwise seen from outside.
fn signed_volume(mesh: &Mesh) -> f64 {
    mesh.indices
        .chunks_exact(3)
        .map(|t| {
            let [a, b, c] = [0, 1, 2].map(|i| to_d(mesh.vertices[t[i] as usize].position));
            a.dot(b.cross(c)) / 6.0
        })
        .sum()
}

#[test]
fn teapot_normals_point_outward() {
    let patches = teapot();
    let fine = signed_volume(&tessellate(&patches, 64));
    // The surface is not closed (lid/body gap, open spout and handle ends), so the number is only
    // roughly the enclosed volume, but its sign says which way the triangles face.
    assert!(
        fine > 20.0 && fine < 30.0,
        "signed volume at N = 64: {fine}"
    );
    for n in SEGMENTS {
        let volume = signed_volume(&tessellate(&patches, n));
        assert!(volume > 0.0, "N={n}: volume {volume}");
        // Chords cut inside a convex surface, so coarse meshes hold less; by N = 8 it has converged.
        if n >= 8 {
            assert!(
                (volume - fine).abs() < 0.02 * fine,
                "N={n}: volume {volume} vs {fine}"
            );
        }
    }
}

#[test]
fn triangle_winding_agrees_with_vertex_normals() {
    let patches = teapot();
    for n in [8, 17, 64] {
        let mesh = tessellate(&patches, n);
        let mut checked = 0;
        let mut degenerate = 0;
        for (i, t) in mesh.indices.chunks_exact(3).enumerate() {
            let vs = [0, 1, 2].map(|k| &mesh.vertices[t[k] as usize]);
            let [a, b, c] = vs.map(|v| to_d(v.position));
            let geometric = (b - a).cross(c - a);
            let edge = (b - a).length().max((c - a).length());
            if geometric.length() <= 1e-6 * edge * edge {
                degenerate += 1; // collapsed-edge triangle: no geometric normal to compare
                continue;
            }
            let g = geometric.normalize();
            for v in vs {
                let d = g.dot(to_d(v.normal));
                assert!(d > 0.0, "N={n} triangle {i}: geometric·vertex normal = {d}");
            }
            checked += 1;
        }
        // The collapsed rows contribute one zero-area triangle per quad along the edge, nothing more.
        assert_eq!(
            degenerate,
            collapsed_rows(&patches).len() * n as usize,
            "N={n}"
        );
        assert!(checked > 0);
    }
}

/// A patch's net with its rows reversed (`v → 1 − v`) or columns reversed (`u → 1 − u`) or
/// transposed (`u ↔ v`): the same surface, with its collapsed edge moved to another side.
fn reorient(p: &BezierPatch, flip_rows: bool, flip_cols: bool, transpose: bool) -> BezierPatch {
    let (m, n) = (p.degree_u, p.degree_v);
    let at = |r: usize, c: usize| {
        let r = if flip_rows { n - r } else { r };
        let c = if flip_cols { m - c } else { c };
        p.point(r, c)
    };
    let points = if transpose {
        (0..=m)
            .flat_map(|c| (0..=n).map(move |r| (r, c)))
            .map(|(r, c)| at(r, c))
            .collect()
    } else {
        (0..=n)
            .flat_map(|r| (0..=m).map(move |c| (r, c)))
            .map(|(r, c)| at(r, c))
            .collect()
    };
    let (du, dv) = if transpose { (n, m) } else { (m, n) };
    BezierPatch::new(du, dv, points).expect("same net, reordered")
}

#[test]
fn collapsed_edges_on_every_side_match_the_f64_frame() {
    // The teapot's apexes all sit on v = 0; move them to v = 1, and onto u = 0 / u = 1 (a
    // collapsed column), and check the fast path still gives the exact limit frame.
    let lid = &teapot()[20];
    for (flip_rows, flip_cols, transpose) in [
        (true, false, false),
        (false, true, false),
        (false, false, true),
        (true, true, true),
    ] {
        let patch = reorient(lid, flip_rows, flip_cols, transpose);
        let n = 8u32;
        let mesh = tessellate(std::slice::from_ref(&patch), n);
        for j in 0..=n as usize {
            for k in 0..=n as usize {
                let (u, v) = (k as f64 / n as f64, j as f64 / n as f64);
                let vert = &mesh.vertices[j * (n as usize + 1) + k];
                let what = format!("flip_rows={flip_rows} flip_cols={flip_cols} transpose={transpose} (u, v) = ({u}, {v})");
                check_frame(vert, &what);
                let f = patch.frame(u, v);
                assert!(
                    (to_d(vert.normal) - f.n).length() < 1e-5,
                    "{what}: {:?} vs {}",
                    vert.normal,
                    f.n
                );
                let t = DVec3::new(
                    vert.tangent[0] as f64,
                    vert.tangent[1] as f64,
                    vert.tangent[2] as f64,
                );
                assert!((t - f.t).length() < 1e-5, "{what}: tangent {t} vs {}", f.t);
                // Reorienting does not move the surface; the apex normal is still up (or, with
                // one flip, the orientation reverses and so does the normal).
                if (v == 0.0 || v == 1.0 || u == 0.0 || u == 1.0)
                    && (to_d(vert.position) - lid.point(0, 0)).length() < 1e-6
                {
                    let flips = [flip_rows, flip_cols, transpose]
                        .iter()
                        .filter(|&&f| f)
                        .count();
                    let up = if flips % 2 == 0 { DVec3::Z } else { -DVec3::Z };
                    assert!((f.n - up).length() < 1e-12, "{what}: apex normal {}", f.n);
                }
            }
        }
    }
}

#[test]
fn mesh_sizes_follow_the_formulas() {
    let patches = teapot();
    for n in [1u32, 2, 3, 8, 64] {
        let mesh = tessellate(&patches, n);
        let n1 = (n + 1) as usize;
        assert_eq!(mesh.vertices.len(), 32 * n1 * n1);
        assert_eq!(mesh.indices.len(), 32 * 6 * (n * n) as usize);
        assert_eq!(mesh.triangle_count(), 32 * 2 * (n * n) as usize);
        assert!(mesh
            .indices
            .iter()
            .all(|&i| (i as usize) < mesh.vertices.len()));
        // Every vertex is used by some triangle.
        let mut used = vec![false; mesh.vertices.len()];
        mesh.indices.iter().for_each(|&i| used[i as usize] = true);
        assert!(used.iter().all(|&u| u));
    }
    // N = 0 is clamped to 1; no patches, no mesh.
    assert_eq!(tessellate(&patches, 0), tessellate(&patches, 1));
    assert_eq!(tessellate(&[], 8), Mesh::default());
    assert_eq!(std::mem::size_of::<Vertex>(), 48);
}

#[test]
fn vertex_layout_is_what_the_shader_reads() {
    let v = Vertex {
        position: [1.0, 2.0, 3.0],
        normal: [4.0, 5.0, 6.0],
        tangent: [7.0, 8.0, 9.0, 10.0],
        texcoord: [11.0, 12.0],
    };
    let floats: &[f32] = bytemuck::cast_slice(std::slice::from_ref(&v));
    assert_eq!(
        floats,
        &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0, 12.0]
    );
}

#[test]
fn parallel_tessellation_is_identical() {
    let patches = teapot();
    for n in [1, 5, 16] {
        let serial = tessellate(&patches, n);
        for threads in [0, 1, 2, 3, 7, 32, 100] {
            assert!(
                tessellate_parallel(&patches, n, threads) == serial,
                "N={n} threads={threads}"
            );
        }
        // Into a reused mesh that held something bigger: same result, old contents gone.
        let mut reused = tessellate(&patches, 40);
        tessellate_into(&patches, n, 2, &mut reused);
        assert!(reused == serial, "N={n} reused");
    }
}

#[test]
fn tessellates_any_degree() {
    let mut rng = Rng::new(77);
    let patches: Vec<BezierPatch> = [(1, 1), (2, 5), (4, 1), (7, 3)]
        .iter()
        .map(|&(m, n)| random_patch(&mut rng, m, n))
        .collect();
    // N = 9 ends each row with a two-sample block; N = 8 with the lone sample at u = 1, which the
    // tessellator takes apart from the SIMD blocks: every sample of that column is checked.
    for n in [9usize, 8] {
        let mesh = tessellate(&patches, n as u32);
        assert!(tessellate_parallel(&patches, n as u32, 2) == mesh);
        let samples = n + 1;
        let last_column = (0..=n).map(|j| (j, n));
        let spots = [(0, 0), (3, 7), (5, 0)].into_iter().chain(last_column);
        for (j, k) in spots {
            for (p, patch) in patches.iter().enumerate() {
                let vert = &mesh.vertices[p * samples * samples + j * samples + k];
                let (u, v) = (k as f64 / n as f64, j as f64 / n as f64);
                let frame = patch.frame(u, v);
                let tangent = DVec3::new(
                    vert.tangent[0].into(),
                    vert.tangent[1].into(),
                    vert.tangent[2].into(),
                );
                assert!((to_d(vert.position) - patch.position(u, v)).length() < 1e-5);
                assert!((to_d(vert.normal) - patch.normal(u, v)).length() < 1e-4);
                assert!((tangent - frame.t).length() < 1e-4, "N = {n}, ({u}, {v})");
            }
        }
    }
}

/// What the renderer uploads, for patches of mixed degrees (linear ones among them): the
/// f32 mesh's positions and texture coordinates bit for bit, its normals and tangents to the
/// octahedral codes' resolution, through the AVX2 block, the short last block and the lone
/// sample at u = 1.
#[test]
fn the_packed_grid_tessellates_any_degree() {
    use tessera::geometry::{tessellate_packed, PackedMesh};
    let mut rng = Rng::new(78);
    let patches: Vec<BezierPatch> = [(1, 2), (1, 1), (2, 5), (3, 1), (4, 1), (7, 3)]
        .iter()
        .map(|&(m, n)| random_patch(&mut rng, m, n))
        .collect();
    let angle = |a: [f32; 3], b: [f32; 3]| {
        let (a, b) = (Vec3::from(a), Vec3::from(b));
        a.cross(b).length().atan2(a.dot(b))
    };
    let direction = |t: [f32; 4]| [t[0], t[1], t[2]];
    for n in [8, 9, 16] {
        let want = PackedMesh::from(&tessellate(&patches, n));
        let grid = tessellate_packed(&patches, n);
        assert_eq!(grid.vertices.len(), want.vertices.len());
        for (got, want) in grid.vertices.iter().zip(&want.vertices) {
            assert_eq!(
                got.position.map(f32::to_bits),
                want.position.map(f32::to_bits)
            );
            assert_eq!(
                got.texcoord.map(f32::to_bits),
                want.texcoord.map(f32::to_bits)
            );
            let dn = angle(got.normal(), want.normal());
            let dt = angle(direction(got.tangent()), direction(want.tangent()));
            assert!(dn < 3e-4 && dt < 3e-4, "N = {n}: {got:?} vs {want:?}");
            assert_eq!(got.tangent()[3], want.tangent()[3]);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// .bpt parsing

fn parse_error(text: &str) -> BptError {
    match parse_bpt(text) {
        Ok(p) => panic!(
            "expected an error, parsed {} patches from {text:?}",
            p.len()
        ),
        Err(e) => e,
    }
}

/// A one-patch file body (bilinear), lines 2..=6.
const PATCH: &str = "1 1\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n";

#[test]
fn bpt_errors_name_the_right_line() {
    use BptErrorKind::*;
    let cases: Vec<(String, usize, BptErrorKind)> = vec![
        ("".into(), 1, Empty),
        ("\n  \n\r\n".into(), 1, Empty),
        (
            format!("x\n{PATCH}"),
            1,
            NotAWholeNumber {
                what: "the number of patches",
                token: "x".into(),
            },
        ),
        (
            format!("-1\n{PATCH}"),
            1,
            NotAWholeNumber {
                what: "the number of patches",
                token: "-1".into(),
            },
        ),
        (
            format!("1.5\n{PATCH}"),
            1,
            NotAWholeNumber {
                what: "the number of patches",
                token: "1.5".into(),
            },
        ),
        (
            format!("1 1\n{PATCH}"),
            1,
            WrongCount {
                what: "the number of patches",
                expected: 1,
                found: 2,
            },
        ),
        (format!("0\n{PATCH}"), 1, NoPatches),
        // Degree lines.
        (
            "1\n3\n".into(),
            2,
            WrongCount {
                what: "the degrees in u and v",
                expected: 2,
                found: 1,
            },
        ),
        (
            "1\n3 3 3\n".into(),
            2,
            WrongCount {
                what: "the degrees in u and v",
                expected: 2,
                found: 3,
            },
        ),
        (
            "1\n\n3 a\n".into(),
            3,
            NotAWholeNumber {
                what: "a degree",
                token: "a".into(),
            },
        ),
        ("1\n0 3\n".into(), 2, BadDegree { degree: 0 }),
        ("1\n3 17\n".into(), 2, BadDegree { degree: 17 }),
        // Point lines.
        (
            "1\n1 1\n0 0 0\n1 0\n".into(),
            4,
            WrongCount {
                what: "x y z",
                expected: 3,
                found: 2,
            },
        ),
        (
            "1\n1 1\n0 0 0 0\n".into(),
            3,
            WrongCount {
                what: "x y z",
                expected: 3,
                found: 4,
            },
        ),
        (
            "1\n1 1\n0 0 0\n1 0 0\n0 one 0\n".into(),
            5,
            NotANumber {
                token: "one".into(),
            },
        ),
        (
            "1\n1 1\n0 0 0\n1 0 0\n0 1 0\n1 1 NaN\n".into(),
            6,
            NotFinite {
                token: "NaN".into(),
            },
        ),
        (
            "1\n1 1\ninf 0 0\n".into(),
            3,
            NotFinite {
                token: "inf".into(),
            },
        ),
        (
            "1\n1 1\n0 -infinity 0\n".into(),
            3,
            NotFinite {
                token: "-infinity".into(),
            },
        ),
        (
            "1\n1 1\n0 0 1e999\n".into(),
            3,
            NotFinite {
                token: "1e999".into(),
            },
        ),
        // Truncation: end-of-file errors name the line after the last.
        (
            "1\n1 1\n0 0 0\n1 0 0\n".into(),
            5,
            Truncated {
                patch: 1,
                point: 3,
                points: 4,
            },
        ),
        (
            "1\n1 1\n0 0 0\n1 0 0\n\n\n".into(),
            7,
            Truncated {
                patch: 1,
                point: 3,
                points: 4,
            },
        ),
        (
            "1\n".into(),
            2,
            MissingPatches {
                announced: 1,
                found: 0,
            },
        ),
        (
            format!("3\n{PATCH}{PATCH}"),
            12,
            MissingPatches {
                announced: 3,
                found: 2,
            },
        ),
        // Too much.
        (
            format!("1\n{PATCH}junk\n"),
            7,
            TrailingContent { announced: 1 },
        ),
        (
            format!("1\n{PATCH}\n\n2 2 2\n"),
            9,
            TrailingContent { announced: 1 },
        ),
        (
            format!("1\n{PATCH}{PATCH}"),
            7,
            TrailingContent { announced: 1 },
        ),
    ];
    for (text, line, kind) in cases {
        let e = parse_error(&text);
        assert_eq!(e, BptError { line, kind }, "input {text:?}");
        let shown = e.to_string();
        assert!(
            shown.starts_with(&format!("line {line}: ")) && !shown.contains('\n'),
            "{shown}"
        );
    }
}

#[test]
fn bpt_accepts_what_it_should() {
    let crlf = format!(
        "2\r\n{}{}",
        PATCH.replace('\n', "\r\n"),
        PATCH.replace('\n', " \t\r\n\r\n")
    );
    let patches = parse_bpt(&crlf).expect("CRLF, blank lines and trailing whitespace are fine");
    assert_eq!(patches.len(), 2);
    assert_eq!(patches[0], patches[1]);
    let highest = format!("1\n16 1\n{}", "0 0 0\n".repeat(34));
    assert_eq!(
        parse_bpt(&highest).expect("degree 16 is allowed")[0].degree_u,
        16
    );
    // Scientific notation and signs are numbers.
    let sci = "1\n1 1\n1e-3 -2.5E+1 +0.5\n0 0 0\n0 0 0\n0 0 0\n";
    assert_eq!(
        parse_bpt(sci).expect("valid")[0].points[0],
        DVec3::new(1e-3, -25.0, 0.5)
    );
}

#[test]
fn bpt_error_deep_inside_the_teapot() {
    let text = include_str!("../assets/teapot.bpt");
    let mut lines: Vec<&str> = text.lines().collect();
    // Line 300 (1-based) is a control point of patch 18; damage it.
    lines[299] = "1.0 2.0";
    let e = parse_error(&lines.join("\n"));
    assert_eq!(e.line, 300);
    assert!(
        matches!(
            e.kind,
            BptErrorKind::WrongCount {
                expected: 3,
                found: 2,
                ..
            }
        ),
        "{e}"
    );
    // And a round trip of the real file gives the built-in teapot.
    assert_eq!(parse_bpt(text).expect("teapot parses"), teapot());
}

// ---------------------------------------------------------------------------------------------
// Camera paths

fn random_keys(rng: &mut Rng, count: usize) -> Vec<DVec3> {
    (0..count).map(|_| DVec3::random(rng)).collect()
}

/// Every combination the path supports, on one set of keys.
fn path_variants(rng: &mut Rng, keys: &[DVec3]) -> Vec<(String, CameraPath)> {
    let mut paths = Vec::new();
    for mode in [
        PathMode::Linear,
        PathMode::CatmullRom,
        PathMode::Centripetal,
    ] {
        for closed in [false, true] {
            for timed in [false, true] {
                let count = if closed { keys.len() + 1 } else { keys.len() };
                let times = timed.then(|| {
                    let mut t = 0.5;
                    (0..count)
                        .map(|_| {
                            t += 0.2 + 2.0 * rng.unit();
                            t
                        })
                        .collect()
                });
                let options = PathOptions {
                    mode,
                    closed,
                    times,
                };
                let path = CameraPath::new(keys, &options).expect("valid path");
                paths.push((format!("{options:?}"), path));
            }
        }
    }
    paths
}

#[test]
fn camera_path_passes_through_keys_with_c1_joints() {
    let mut rng = Rng::new(31);
    let keys = random_keys(&mut rng, 8);
    for (what, path) in path_variants(&mut rng, &keys) {
        let times = path.times();
        for (i, &t) in times.iter().enumerate() {
            let key = keys[i % keys.len()];
            assert!(
                (path.position(t) - key).length() < 1e-12 * 10.0,
                "{what}: key {i}"
            );
        }
        let segs = path.segments();
        let joints = if what.contains("closed: true") {
            segs.len()
        } else {
            segs.len() - 1
        };
        for i in 0..joints {
            let j = (i + 1) % segs.len();
            let (a, b) = (&segs[i], &segs[j]);
            // C0: both sides are the same key, bit for bit.
            assert_eq!(a.eval(1.0), b.eval(0.0), "{what}: joint {i}");
            // C1 in time: d/dt = (d/ds) / segment duration, equal on both sides.
            let (h0, h1) = (times[i + 1] - times[i], times[j + 1] - times[j]);
            let (v0, v1) = (a.tangent(1.0) / h0, b.tangent(0.0) / h1);
            let jump = (v0 - v1).length() / v0.length().max(v1.length());
            if what.contains("Linear") {
                // The lecture's C0 path jerks at the keys (random keys are never collinear).
                assert!(jump > 1e-3, "{what}: joint {i} should have a velocity jump");
            } else {
                assert!(jump < 1e-9, "{what}: joint {i}: velocity {v0} vs {v1}");
            }
        }
    }
}

/// `Σ |p(s_{k+1}) − p(s_k)|` over `n` chords per segment.
fn chord_length(path: &CameraPath, n: usize) -> f64 {
    path.segments()
        .iter()
        .map(|c| {
            (0..n)
                .map(|k| (c.eval((k + 1) as f64 / n as f64) - c.eval(k as f64 / n as f64)).length())
                .sum::<f64>()
        })
        .sum()
}

#[test]
fn camera_path_arc_length_matches_a_dense_reference() {
    let mut rng = Rng::new(32);
    let keys = random_keys(&mut rng, 6);
    for (what, path) in path_variants(&mut rng, &keys) {
        // Chord sums converge as 1/n²; Richardson extrapolation removes that term.
        let (coarse, fine) = (chord_length(&path, 4000), chord_length(&path, 8000));
        let reference = (4.0 * fine - coarse) / 3.0;
        assert!(
            (path.length() - reference).abs() < 1e-6,
            "{what}: {} vs {reference}",
            path.length()
        );
    }
}

#[test]
fn camera_path_moves_at_constant_speed_by_arc_length() {
    let mut rng = Rng::new(33);
    // Unevenly spaced keys, so that moving uniformly in *time* is visibly not constant speed.
    let keys = vec![
        DVec3::ZERO,
        DVec3::new(0.3, 0.1, 0.0),
        DVec3::new(5.0, 2.0, 1.0),
        DVec3::new(6.0, -3.0, 2.0),
        DVec3::new(-2.0, -4.0, 0.5),
    ];
    for (what, path) in path_variants(&mut rng, &keys) {
        // Speed per unit distance by central differences, small enough to follow the tight turn
        // a uniform Catmull–Rom spline makes between close keys.
        let (length, samples) = (path.length(), 2000);
        let h = 1e-6 * length;
        let worst = (1..samples)
            .map(|k| {
                let d = length * k as f64 / samples as f64;
                let speed = (path.position_at_distance(d + h) - path.position_at_distance(d - h))
                    .length()
                    / (2.0 * h);
                (speed - 1.0).abs()
            })
            .fold(0.0, f64::max);
        // (On a linear path a difference straddling a key cuts the corner: check the others.)
        if !what.contains("Linear") {
            assert!(worst < 0.005, "{what}: speed deviates by {worst}");
        }
        if !what.contains("Linear") {
            let (t0, d) = (path.times()[0], path.duration());
            let by_time: Vec<DVec3> = (0..=samples)
                .map(|k| path.position(t0 + d * k as f64 / samples as f64))
                .collect();
            let speeds: Vec<f64> = by_time.windows(2).map(|w| (w[1] - w[0]).length()).collect();
            let (lo, hi) = speeds.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &s| {
                (lo.min(s), hi.max(s))
            });
            assert!(
                hi > 1.5 * lo,
                "{what}: key-time parameterisation unexpectedly uniform"
            );
        }
    }
}

#[test]
fn camera_path_shape_does_not_depend_on_the_time_unit() {
    // Key times that are an affine image of the natural ones (t' = 3t + 5) describe the same
    // flight, three times slower: same positions, velocities divided by 3.
    let mut rng = Rng::new(35);
    let keys = random_keys(&mut rng, 7);
    for mode in [
        PathMode::Linear,
        PathMode::CatmullRom,
        PathMode::Centripetal,
    ] {
        for closed in [false, true] {
            let natural = CameraPath::new(
                &keys,
                &PathOptions {
                    mode,
                    closed,
                    times: None,
                },
            )
            .expect("valid");
            let times = natural.times().iter().map(|t| 3.0 * t + 5.0).collect();
            let scaled = CameraPath::new(
                &keys,
                &PathOptions {
                    mode,
                    closed,
                    times: Some(times),
                },
            )
            .expect("valid");
            for k in 0..=100 {
                let t = natural.duration() * k as f64 / 100.0;
                let (p, q) = (natural.position(t), scaled.position(3.0 * t + 5.0));
                assert!(
                    (p - q).length() < 1e-9,
                    "{mode:?} closed={closed} t={t}: {p} vs {q}"
                );
                let (v, w) = (natural.velocity(t), scaled.velocity(3.0 * t + 5.0) * 3.0);
                assert!(
                    (v - w).length() < 1e-9 * (1.0 + v.length()),
                    "{mode:?} closed={closed} t={t}: {v} vs {w}"
                );
            }
            assert!((natural.length() - scaled.length()).abs() < 1e-9);
        }
    }
}

#[test]
fn camera_path_survives_single_and_repeated_keys() {
    let a = DVec3::new(1.0, 2.0, 3.0);
    let single = CameraPath::new(&[a], &PathOptions::default()).expect("one key is a path");
    assert_eq!((single.length(), single.duration()), (0.0, 0.0));
    assert_eq!(single.position(5.0), a);
    assert_eq!(single.position_at_fraction(0.5), a);
    assert_eq!(single.velocity(0.0), DVec3::ZERO);

    let mut rng = Rng::new(34);
    let (b, c) = (DVec3::new(4.0, 0.0, 1.0), DVec3::new(0.0, -3.0, 2.0));
    for keys in [
        vec![a, a, b, b, b, c],
        vec![a, a, a],
        vec![a, b, b],
        vec![a, a],
    ] {
        for (what, path) in path_variants(&mut rng, &keys) {
            assert!(path.length().is_finite(), "{what}");
            let (t0, d) = (path.times()[0], path.duration());
            for k in 0..=200 {
                let u = k as f64 / 200.0;
                let finite = [
                    path.position(t0 + u * d),
                    path.velocity(t0 + u * d),
                    path.position_at_fraction(u),
                ];
                assert!(
                    finite.iter().all(|p| p.is_finite()),
                    "{what} {keys:?} u={u}: {finite:?}"
                );
            }
            for (i, &t) in path.times().iter().enumerate() {
                assert!(
                    (path.position(t) - keys[i % keys.len()]).length() < 1e-9,
                    "{what} {keys:?}: key {i}"
                );
            }
            if keys.iter().all(|&k| k == a) {
                assert_eq!(path.length(), 0.0, "{what}");
            }
        }
    }
}
