//! Numeric robustness of the geometry: nets whose points coincide, patches with no area, and
//! coordinates far from 1 (1e6 and 1e-6) tessellate to finite positions and unit, finite
//! frames — and where the shape is only scaled or moved, to the same normals as at scale 1.

use glam::DVec3;
use tessera::geometry::{teapot, tessellate, BezierPatch, Mesh};

/// Segments per patch edge: odd, so no sample sits exactly on a patch's centre lines.
const SEGMENTS: u32 = 7;

/// Every vertex finite, with unit normal and tangent, tangent ⟂ normal.
fn assert_sane(mesh: &Mesh, what: &str) {
    for (i, v) in mesh.vertices.iter().enumerate() {
        let values = v.position.iter().chain(&v.normal).chain(&v.tangent);
        assert!(
            values.clone().all(|x| x.is_finite()),
            "{what} vertex {i}: {v:?}"
        );
        let n = glam::Vec3::from(v.normal);
        let t = glam::Vec3::from_slice(&v.tangent[..3]);
        assert!(
            (n.length() - 1.0).abs() < 1e-4,
            "{what} vertex {i}: |n| = {}",
            n.length()
        );
        assert!(
            (t.length() - 1.0).abs() < 1e-4,
            "{what} vertex {i}: |t| = {}",
            t.length()
        );
        assert!(
            n.dot(t).abs() < 1e-3,
            "{what} vertex {i}: n·t = {}",
            n.dot(t)
        );
    }
}

fn bicubic(points: impl Fn(usize, usize) -> DVec3) -> BezierPatch {
    let net = (0..4).flat_map(|r| (0..4).map(move |c| (r, c)));
    BezierPatch::new(3, 3, net.map(|(r, c)| points(r, c)).collect()).expect("a 4×4 net")
}

/// A curved, non-degenerate bicubic patch about one unit across.
fn dome() -> BezierPatch {
    bicubic(|r, c| {
        let (x, y) = (c as f64 / 3.0, r as f64 / 3.0);
        DVec3::new(x, y, 0.3 * (x * (1.0 - x) + y * (1.0 - y)) + 0.1 * x * y)
    })
}

fn transformed(patch: &BezierPatch, scale: f64, offset: DVec3) -> BezierPatch {
    let points = patch.points.iter().map(|&p| p * scale + offset).collect();
    BezierPatch::new(patch.degree_u, patch.degree_v, points).unwrap()
}

#[test]
fn coincident_and_zero_area_nets_give_finite_unit_frames() {
    let at = DVec3::new(0.25, -2.0, 7.0);
    let cases = [
        ("all 16 points coincide", bicubic(|_, _| at)),
        ("all 16 points coincide far out", bicubic(|_, _| at * 1e6)),
        (
            "net on a line (no area)",
            bicubic(|r, c| at + DVec3::new(1.0, 2.0, 3.0) * (r + c) as f64),
        ),
        (
            "rows coincide (Pv = 0)",
            bicubic(|_, c| DVec3::new(c as f64, 0.0, 0.0)),
        ),
        (
            "columns coincide (Pu = 0)",
            bicubic(|r, _| DVec3::new(0.0, r as f64, 0.0)),
        ),
        (
            "flat with a collapsed edge",
            bicubic(|r, c| DVec3::new(c as f64 * r as f64 / 3.0, r as f64, 0.0)),
        ),
        (
            "two coincident corners",
            bicubic(|r, c| match (r, c) {
                (0, 0) | (3, 3) => DVec3::ZERO,
                _ => DVec3::new(c as f64, r as f64, (r * c) as f64 / 9.0),
            }),
        ),
    ];
    for (what, patch) in &cases {
        assert_sane(&tessellate(std::slice::from_ref(patch), SEGMENTS), what);
        for k in 0..=10 {
            let (u, v) = (k as f64 / 10.0, (10 - k) as f64 / 10.0);
            let f = patch.frame(u, v);
            assert!(
                f.n.is_finite() && (f.n.length() - 1.0).abs() < 1e-9,
                "{what} ({u}, {v})"
            );
            assert!(
                f.t.is_finite() && (f.t.length() - 1.0).abs() < 1e-9,
                "{what} ({u}, {v})"
            );
        }
    }
}

/// Normals of `scaled` against `reference`, vertex by vertex: the largest angle, degrees. From
/// the chord |a − b| in f64 (an f32 `acos` near 1 cannot resolve less than ~0.02°).
fn max_normal_angle(reference: &Mesh, scaled: &Mesh) -> f64 {
    reference
        .vertices
        .iter()
        .zip(&scaled.vertices)
        .map(|(a, b)| {
            let (a, b) = (glam::Vec3::from(a.normal), glam::Vec3::from(b.normal));
            let chord = (a.as_dvec3().normalize() - b.as_dvec3().normalize()).length();
            (2.0 * (chord / 2.0).min(1.0).asin()).to_degrees()
        })
        .fold(0.0, f64::max)
}

#[test]
fn huge_and_tiny_coordinates_keep_their_normals() {
    let shapes = [("dome", vec![dome()]), ("teapot", teapot())];
    for (name, patches) in &shapes {
        let reference = tessellate(patches, SEGMENTS);
        assert_sane(&reference, name);
        for (scale, offset) in [
            (1e6, DVec3::ZERO),
            (1e-6, DVec3::ZERO),
            (1.0, DVec3::splat(1e6)),
            (1e6, DVec3::new(1e6, -1e6, 1e6)),
            (1e-6, DVec3::splat(1e-6)),
            (1e12, DVec3::ZERO),
            (1e-12, DVec3::ZERO),
        ] {
            let moved: Vec<_> = patches
                .iter()
                .map(|p| transformed(p, scale, offset))
                .collect();
            let what = format!("{name} × {scale:e} + {offset}");
            let mesh = tessellate(&moved, SEGMENTS);
            assert_sane(&mesh, &what);
            let angle = max_normal_angle(&reference, &mesh);
            // f32 positions 1e6 from the origin round to ~0.06: the *normals* come from the
            // f64 net, so they must not notice.
            assert!(angle < 0.01, "{what}: normals moved by up to {angle}°");
            println!("{what}: max normal change {angle:.2e}°");
        }
    }
}
