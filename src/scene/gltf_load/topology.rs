//! glTF's seven primitive modes as the lists the renderer draws, and the flat normals glTF asks
//! for where a triangle primitive has none.
//!
//! Vulkan draws strips and fans too, but each primitive of a draw would then need a restart
//! index, and lines or points of another topology class need a pipeline of their own anyway:
//! tessera turns every mode into a *list* of its class once, at load, so one index buffer and one
//! pipeline per class draw them all. The rules are glTF's (§3.7.2.1), with `v` the primitive's
//! indices (or `0..count` without them) and `i` counting from 0:
//!
//! | mode | primitive `i` |
//! |---|---|
//! | `TRIANGLES` | `v[3i], v[3i+1], v[3i+2]` |
//! | `TRIANGLE_STRIP` | `v[i], v[i + 1 + i%2], v[i + 2 − i%2]`: every other triangle swaps its last two corners, so all keep the first one's winding |
//! | `TRIANGLE_FAN` | `v[i+1], v[i+2], v[0]` |
//! | `LINES` | `v[2i], v[2i+1]` |
//! | `LINE_STRIP` | `v[i], v[i+1]` |
//! | `LINE_LOOP` | as a strip, and the closing `v[last], v[0]` |
//! | `POINTS` | `v[i]` |

use super::GltfError;
use crate::geometry::tangents::normalize_robust;
use crate::render::mesh::Topology;
use glam::Vec3;
use gltf::json::mesh::Mode;

/// The class of `mode`: the list it is drawn as.
pub fn class_of(mode: Mode) -> Topology {
    match mode {
        Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan => Topology::Triangles,
        Mode::Lines | Mode::LineStrip | Mode::LineLoop => Topology::Lines,
        Mode::Points => Topology::Points,
    }
}

/// How many indices the list form of `count` indices in `mode` has (for sizing the work before
/// any of it is read; a count the mode refuses gives what [`as_list`] would not reach).
pub fn list_len(mode: Mode, count: u64) -> u64 {
    match mode {
        Mode::Triangles | Mode::Lines | Mode::Points => count,
        Mode::TriangleStrip | Mode::TriangleFan => count.saturating_sub(2).saturating_mul(3),
        Mode::LineStrip => count.saturating_sub(1).saturating_mul(2),
        Mode::LineLoop if count >= 2 => count.saturating_mul(2),
        Mode::LineLoop => 0,
    }
}

/// `indices`, read in `mode`, as a list of its class. A list mode whose count is not a whole
/// number of primitives is malformed (glTF requires it); a strip, fan or loop too short for one
/// primitive has none.
pub fn as_list(mode: Mode, indices: Vec<u32>) -> Result<Vec<u32>, GltfError> {
    let v = &indices;
    let n = v.len();
    Ok(match mode {
        Mode::Triangles | Mode::Lines | Mode::Points => {
            let corners = class_of(mode).corners();
            if !n.is_multiple_of(corners) {
                return Err(GltfError::NotWholePrimitives {
                    indices: n,
                    mode: mode_name(mode),
                });
            }
            indices
        }
        Mode::TriangleStrip => (0..n.saturating_sub(2))
            .flat_map(|i| [v[i], v[i + 1 + i % 2], v[i + 2 - i % 2]])
            .collect(),
        Mode::TriangleFan => (0..n.saturating_sub(2))
            .flat_map(|i| [v[i + 1], v[i + 2], v[0]])
            .collect(),
        Mode::LineStrip => v.windows(2).flatten().copied().collect(),
        Mode::LineLoop if n >= 2 => {
            let closing = [v[n - 1], v[0]];
            v.windows(2).flatten().chain(&closing).copied().collect()
        }
        Mode::LineLoop => Vec::new(),
    })
}

/// glTF's name for a mode, as errors and skip reasons print it.
pub fn mode_name(mode: Mode) -> &'static str {
    match mode {
        Mode::Points => "POINTS",
        Mode::Lines => "LINES",
        Mode::LineLoop => "LINE_LOOP",
        Mode::LineStrip => "LINE_STRIP",
        Mode::Triangles => "TRIANGLES",
        Mode::TriangleStrip => "TRIANGLE_STRIP",
        Mode::TriangleFan => "TRIANGLE_FAN",
    }
}

/// "When normals are not specified, client implementations MUST calculate flat normals" (glTF
/// §3.7.2.1): every triangle is one plane of uniform shading, so a vertex two triangles share
/// needs two normals. A triangle list is unwelded by making corner `k` vertex `k`: each
/// per-vertex stream becomes `remap(stream, &indices)`, and the indices `0..indices.len()`.
pub fn remap<T: Copy>(values: &[T], corners: &[u32]) -> Vec<T> {
    corners.iter().map(|&i| values[i as usize]).collect()
}

/// The unit normal of each triangle of an unwelded list (three consecutive positions per
/// triangle, counter-clockwise the front), repeated on its three corners: `(b − a) × (c − a)`
/// normalised. A degenerate triangle covers no pixel; it gets +Z so every normal is finite.
pub fn flat_normals(positions: &[Vec3]) -> Vec<Vec3> {
    positions
        .chunks_exact(3)
        .flat_map(|t| {
            let n = normalize_robust((t[1] - t[0]).cross(t[2] - t[0])).unwrap_or(Vec3::Z);
            [n; 3]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Twice the signed area of triangle `t` of a list over `p` (positive: counter-clockwise).
    fn winding(p: &[[f32; 2]], t: &[u32]) -> f32 {
        let [a, b, c] = [t[0], t[1], t[2]].map(|i| p[i as usize]);
        (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    }

    #[test]
    fn strips_and_fans_keep_the_first_triangles_winding() {
        // A zig-zag strip along x (even vertices on top, odd below), and a fan around a centre: every triangle of the
        // lists must be counter-clockwise, as their first is.
        let strip_points: Vec<[f32; 2]> = (0..6)
            .map(|i| [(i / 2) as f32, ((i + 1) % 2) as f32])
            .collect();
        let strip = as_list(Mode::TriangleStrip, (0..6).collect()).unwrap();
        assert_eq!(strip, [0, 1, 2, 1, 3, 2, 2, 3, 4, 3, 5, 4]);
        let fan_points: Vec<[f32; 2]> = std::iter::once([0.0, 0.0])
            .chain((0..5).map(|k| {
                let a = k as f32 * 0.5;
                [a.cos(), a.sin()]
            }))
            .collect();
        let fan = as_list(Mode::TriangleFan, (0..6).collect()).unwrap();
        assert_eq!(fan, [1, 2, 0, 2, 3, 0, 3, 4, 0, 4, 5, 0]);
        for (points, list) in [(&strip_points, &strip), (&fan_points, &fan)] {
            for t in list.chunks_exact(3) {
                assert!(winding(points, t) > 0.0, "{t:?}");
            }
        }
        // Indices are followed, not positions: a strip over [5, 7, 9, 11].
        let strip = as_list(Mode::TriangleStrip, vec![5, 7, 9, 11]).unwrap();
        assert_eq!(strip, [5, 7, 9, 7, 11, 9]);
        assert_eq!(list_len(Mode::TriangleStrip, 4), strip.len() as u64);
    }

    #[test]
    fn lines_strips_loops_and_short_counts() {
        let v = vec![3, 1, 4, 1];
        assert_eq!(
            as_list(Mode::LineStrip, v.clone()).unwrap(),
            [3, 1, 1, 4, 4, 1]
        );
        assert_eq!(
            as_list(Mode::LineLoop, v.clone()).unwrap(),
            [3, 1, 1, 4, 4, 1, 1, 3]
        );
        assert_eq!(as_list(Mode::Lines, v.clone()).unwrap(), v);
        for mode in [
            Mode::Points,
            Mode::Lines,
            Mode::LineLoop,
            Mode::LineStrip,
            Mode::Triangles,
            Mode::TriangleStrip,
            Mode::TriangleFan,
        ] {
            for count in 0..7u32 {
                if let Ok(list) = as_list(mode, (0..count).collect()) {
                    assert_eq!(list.len() as u64, list_len(mode, count as u64), "{mode:?}");
                    assert!(list.len().is_multiple_of(class_of(mode).corners()));
                }
            }
        }
        // Too short for one primitive: none. Not whole primitives in a list mode: malformed.
        assert!(as_list(Mode::TriangleFan, vec![0, 1]).unwrap().is_empty());
        assert!(as_list(Mode::LineLoop, vec![0]).unwrap().is_empty());
        let e = as_list(Mode::Lines, vec![0, 1, 2]).unwrap_err().to_string();
        assert_eq!(e, "3 indices is not a whole number of LINES");
    }

    #[test]
    fn unwelded_quad_gets_one_normal_per_face() {
        // A folded quad: two triangles sharing the edge 0–2, one in z = 0, one in x = 0.
        let p = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z];
        let positions = remap(&p, &[0, 1, 2, 0, 2, 3]);
        let n = flat_normals(&positions);
        assert_eq!(n[..3], [Vec3::Z; 3]);
        assert_eq!(n[3..], [Vec3::X; 3]);
        // Shared vertices 0 and 2 now carry each face's own normal; a degenerate triangle +Z.
        assert_eq!(flat_normals(&[Vec3::X; 3]), [Vec3::Z; 3]);
    }
}
