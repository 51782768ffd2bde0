//! Procedural normal maps, derived analytically from height fields (exact gradients, no finite
//! differences), so the app has a map without any asset and the benchmark has maps of known
//! character: smooth, high-frequency and hard-edged.
//!
//! A height `h(u, v)` over image coordinates (`u` right, `v` down, both 0..1 across the image, in the
//! same length unit as h) gives the tangent-space normal `normalize(−∂h/∂u, +∂h/∂v, 1)`: Y is up in
//! our convention while v runs down, hence the sign flip on the second component.

use std::f32::consts::TAU;

use glam::Vec3;

use super::error::TextureError;
use super::normal_map::NormalMap;
use super::parallel::{self, RowSlice};

/// Names accepted by [`builtin`] (and by the CLI as `builtin:NAME`).
pub const BUILTIN_NAMES: [&str; 5] = ["bumps", "smooth", "high-frequency", "hard-edged", "flat"];

/// Largest accepted size, so a typo cannot allocate gigabytes.
pub const MAX_BUILTIN_SIZE: u32 = 8192;

/// A square map by name: see [`BUILTIN_NAMES`].
pub fn builtin(name: &str, size: u32) -> Result<NormalMap, TextureError> {
    let gradient: fn(f32, f32) -> (f32, f32) = match name {
        "bumps" => dimples,
        "smooth" => smooth,
        "high-frequency" => high_frequency,
        "hard-edged" => hard_edged,
        "flat" => |_, _| (0.0, 0.0),
        other => {
            return Err(TextureError::UnknownBuiltin(
                other.to_string(),
                BUILTIN_NAMES.join(", "),
            ))
        }
    };
    from_gradient(size, gradient)
}

/// An 8×8 grid of spherical-cap dimples with a crisp rim: pleasant under a moving light, and its
/// slopes reach ~53°, enough to show Toksvig and two-channel errors.
pub fn builtin_bumps(size: u32) -> NormalMap {
    // Only a zero or oversized `size` can fail; fall back to the smallest valid map then.
    from_gradient(size.clamp(1, MAX_BUILTIN_SIZE), dimples).unwrap_or_else(|_| NormalMap {
        width: 1,
        height: 1,
        texels: vec![Vec3::Z],
    })
}

fn from_gradient(
    size: u32,
    gradient: fn(f32, f32) -> (f32, f32),
) -> Result<NormalMap, TextureError> {
    if size == 0 {
        return Err(TextureError::ZeroSize {
            width: 0,
            height: 0,
        });
    }
    if size > MAX_BUILTIN_SIZE {
        return Err(TextureError::TooLarge {
            width: size,
            height: size,
            max: MAX_BUILTIN_SIZE,
        });
    }
    let inv = 1.0 / size as f32;
    let n = size as usize;
    let mut texels = vec![Vec3::Z; n * n];
    // Rows in bands across threads: the built-in scene makes its map at every start.
    let threads = parallel::threads_for(n, 4 * n, parallel::max_threads());
    parallel::fill_rows(RowSlice::new(&mut texels, n), n, threads, |first, band| {
        for (r, row) in band.data.chunks_exact_mut(n).enumerate() {
            let y = (first + r) as f32;
            for (x, texel) in row.iter_mut().enumerate() {
                // Texel centres, so the pattern is symmetric and independent of edge conventions.
                let (u, v) = ((x as f32 + 0.5) * inv, (y + 0.5) * inv);
                let (hu, hv) = gradient(u, v);
                *texel = Vec3::new(-hu, hv, 1.0).normalize();
            }
        }
    });
    NormalMap::from_texels(size, size, texels)
}

/// `x.fract()` for `0 ≤ x < 2³¹`, through the truncating conversion: `f32::fract` is a libm call
/// on baseline x86-64 and was half the cost of making a map. Same value, bit for bit.
#[inline]
fn fract(x: f32) -> f32 {
    x - x as i32 as f32
}

/// Spherical caps of sphere radius `R = 1.25 r` pressed into the surface, `r = 0.38` cell.
fn dimples(u: f32, v: f32) -> (f32, f32) {
    const CELLS: f32 = 8.0;
    const R_CAP: f32 = 0.38;
    const R_SPHERE: f32 = 1.25 * R_CAP;
    let (cu, cv) = (fract(u * CELLS) - 0.5, fract(v * CELLS) - 0.5);
    let d2 = cu * cu + cv * cv;
    if d2 >= R_CAP * R_CAP {
        return (0.0, 0.0);
    }
    // h = −(sqrt(R² − d²) − const) in cell units; ∂h/∂cu = cu / sqrt(R² − d²), and the cell scale
    // cancels between height and position.
    let s = (R_SPHERE * R_SPHERE - d2).sqrt();
    (cu / s, cv / s)
}

/// Two gentle, low-frequency waves: slopes up to ~35°, a block rarely spans much of the range.
fn smooth(u: f32, v: f32) -> (f32, f32) {
    // h = a·sin(2π·2u)·cos(2π·3v) + b·sin(2π·1.5(u+v))
    let (a, b) = (0.02, 0.03);
    let (pu, pv) = (TAU * 2.0 * u, TAU * 3.0 * v);
    let w = TAU * 1.5 * (u + v);
    let hu = a * TAU * 2.0 * pu.cos() * pv.cos() + b * TAU * 1.5 * w.cos();
    let hv = -a * TAU * 3.0 * pu.sin() * pv.sin() + b * TAU * 1.5 * w.cos();
    (hu, hv)
}

/// Sum of oblique waves with periods of 3–40 texels at 1024²: every block sees a wide range of
/// directions, steep slopes (up to ~65°) included.
fn high_frequency(u: f32, v: f32) -> (f32, f32) {
    // (frequency u, frequency v, phase, peak slope)
    const WAVES: [(f32, f32, f32, f32); 6] = [
        (97.0, 31.0, 0.3, 0.9),
        (-41.0, 173.0, 1.7, 0.7),
        (211.0, -157.0, 2.9, 0.5),
        (29.0, 23.0, 0.9, 0.6),
        (-263.0, 89.0, 4.1, 0.35),
        (13.0, -61.0, 5.3, 0.5),
    ];
    let (mut hu, mut hv) = (0.0, 0.0);
    for (fu, fv, phase, slope) in WAVES {
        // h = A sin(2π(fu·u + fv·v) + φ) with A chosen so the peak slope is `slope`.
        let f = (fu * fu + fv * fv).sqrt();
        let c = (TAU * (fu * u + fv * v) + phase).cos() * slope / f;
        hu += c * fu;
        hv += c * fv;
    }
    (hu, hv)
}

/// A 16×16 grid of bevelled tiles: flat tops, four 50° facets, mortar lines. The normal jumps
/// at every crease, which is what block compression finds hardest.
fn hard_edged(u: f32, v: f32) -> (f32, f32) {
    const TILES: f32 = 16.0;
    const TOP: f32 = 0.28;
    const MORTAR: f32 = 0.46;
    let slope = 50f32.to_radians().tan();
    let (cu, cv) = (fract(u * TILES) - 0.5, fract(v * TILES) - 0.5);
    let m = cu.abs().max(cv.abs());
    if !(TOP..=MORTAR).contains(&m) {
        return (0.0, 0.0);
    }
    // On the facet facing ±u the height falls as |u| grows.
    if cu.abs() >= cv.abs() {
        (-slope * cu.signum(), 0.0)
    } else {
        (0.0, -slope * cv.signum())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_builtins_are_unit_and_sized() {
        for name in BUILTIN_NAMES {
            let m = builtin(name, 37).unwrap();
            assert_eq!((m.width, m.height, m.texels.len()), (37, 37, 37 * 37));
            for n in &m.texels {
                assert!((n.length() - 1.0).abs() < 1e-5 && n.z > 0.0, "{name}: {n}");
            }
        }
        assert!(matches!(
            builtin("nope", 4),
            Err(TextureError::UnknownBuiltin(..))
        ));
        assert!(builtin("flat", 0).is_err());
    }

    #[test]
    fn dimple_normals_point_inward() {
        // Right of a dimple's centre the floor rises to the right, so the normal leans left (−x);
        // below the centre (image down) it leans up (+y).
        let m = builtin_bumps(64); // 8-texel cells; dimple centre between texels 3 and 4
        let right = m.texels[(3 * 64 + 5) as usize];
        let below = m.texels[(5 * 64 + 3) as usize];
        assert!(right.x < -0.1, "{right}");
        assert!(below.y > 0.1, "{below}");
    }
}
