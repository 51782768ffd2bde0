//! The vertex as the GPU reads it: 28 bytes instead of [`Vertex`]'s 48.
//!
//! | bytes | field | format | decoded in mesh.vert |
//! |---|---|---|---|
//! | 0..12 | position | `f32 × 3` | as it is |
//! | 12..20 | normal, tangent, handedness | `i16 × 4` | two octahedral directions |
//! | 20..28 | texture coordinate | `f32 × 2` | as it is |
//!
//! **Why octahedral.** A unit vector has two degrees of freedom, so three floats waste one and
//! most of the others' range. The octahedral map (Meyer et al. 2010; Cigolle et al., "A Survey of
//! Efficient Representations for Independent Unit Vectors", JCGT 2014) projects the sphere onto
//! the octahedron `|x| + |y| + |z| = 1` and unfolds its lower half over the upper one into the
//! square `[−1, 1]²`; two 16-bit integers on that square keep a direction to 7·10⁻⁵ rad
//! (0.004°), far below what 8-bit colour can show. Encoding is a division and a fold, decoding
//! a fold and a normalisation: cheap on both sides.
//!
//! **Where the handedness goes.** The tangent's `w` is ±1. Its octahedral `v` gives up one of
//! its 16 bits for it: `v ∈ [−1, 1]` is stored as `±(16384 + round(16383 v))`, a magnitude in
//! `1..=32767` whose sign is `w`. Fifteen bits still hold the direction to 1.1·10⁻⁴ rad (0.006°).
//!
//! **Why the texture coordinate stays `f32`.** Half floats have 11 significant bits: a glTF
//! coordinate that tiles a texture eight times (`s ∈ [0, 8]`) would snap to 1/128, several texels
//! of a 1024² map; UNORM16 cannot hold coordinates outside `[0, 1]` at all.
//!
//! The encoding is exact integer arithmetic after one rounding per component, written once
//! ([`encode_octahedral`]) and used both by [`PackedVertex::pack`] and by the tessellator's
//! direct writer, so both give the same bits (tested).

use super::mesh::{Mesh, Vertex};

/// One mesh vertex as mesh.vert reads it from binding 0 (locations 0..2), 28 bytes, no padding.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct PackedVertex {
    /// Bit for bit [`Vertex::position`].
    pub position: [f32; 3],
    /// `[n_u, n_v, t_u, ±t_v]`: the normal's and the tangent's octahedral coordinates, the last
    /// carrying the handedness (see the module documentation).
    pub frame: [i16; 4],
    /// Bit for bit [`Vertex::texcoord`].
    pub texcoord: [f32; 2],
}

/// A mesh in the GPU's vertex format.
pub type PackedMesh = Mesh<PackedVertex>;

/// Full scale of a 16-bit octahedral coordinate: `[−1, 1]` ↦ `[−32767, 32767]`.
pub(super) const SCALE: f32 = 32767.0;
/// The tangent's `v` with the handedness beside it: `[−1, 1]` ↦ `OFFSET + [−TANGENT_HALF, TANGENT_HALF]`.
pub(super) const TANGENT_HALF: f32 = 16383.0;
pub(super) const OFFSET: f32 = 16384.0;

/// Octahedral coordinates `(u, v) ∈ [−1, 1]²` of the unit vector `(x, y, z)`.
///
/// Upper half (`z ≥ 0`): the point where the ray meets the octahedron, `(x, y) / (|x|+|y|+|z|)`.
/// Lower half: the same point reflected across the square's diagonals, `(1 − |v|, 1 − |u|)` with
/// the signs of `(u, v)`. Branch-free (a select), so eight lanes run it as SIMD.
#[inline(always)]
pub fn encode_octahedral(x: f32, y: f32, z: f32) -> (f32, f32) {
    let inv = 1.0 / (x.abs() + y.abs() + z.abs());
    let (u, v) = (x * inv, y * inv);
    let folded = ((1.0 - v.abs()).copysign(u), (1.0 - u.abs()).copysign(v));
    if z < 0.0 {
        folded
    } else {
        (u, v)
    }
}

/// The unit vector at octahedral coordinates `(u, v)`: the inverse of [`encode_octahedral`]
/// (mesh.vert's `octahedral_decode`, the same steps).
pub fn decode_octahedral(u: f32, v: f32) -> [f32; 3] {
    let z = 1.0 - u.abs() - v.abs();
    let fold = (-z).max(0.0);
    let x = u + if u >= 0.0 { -fold } else { fold };
    let y = v + if v >= 0.0 { -fold } else { fold };
    let len = (x * x + y * y + z * z).sqrt();
    [x / len, y / len, z / len]
}

/// Rounds `x · scale` to the nearest integer, ties to even, as SIMD rounding does, for
/// `|x · scale| < 2²²` (here at most 32767).
///
/// Adding and subtracting 1.5·2²³ leaves no fraction bits, so the addition rounds to an integer
/// in the current rounding mode, nearest-even. `round_ties_even` would give the same integer,
/// but without SSE4.1 it is a call to `rintf` per value (a fifth of the baseline x86-64 build's
/// time in the tessellator); this is two additions, and vectorises. (Only the sign of a zero can
/// differ, which the conversion to `i16` does not see.)
#[inline(always)]
fn quantize(x: f32, scale: f32) -> f32 {
    const ROUND: f32 = 12_582_912.0;
    (x * scale + ROUND) - ROUND
}

/// The four `i16`s of [`PackedVertex::frame`], as floats holding integers (the tessellator's
/// SIMD writer converts eight lanes at once; `as i16` here).
#[inline(always)]
pub(super) fn frame_lanes(normal: [f32; 3], tangent: [f32; 3], handedness: f32) -> [f32; 4] {
    let (nu, nv) = encode_octahedral(normal[0], normal[1], normal[2]);
    let (tu, tv) = encode_octahedral(tangent[0], tangent[1], tangent[2]);
    let tv = (OFFSET + quantize(tv, TANGENT_HALF)).copysign(handedness);
    [
        quantize(nu, SCALE),
        quantize(nv, SCALE),
        quantize(tu, SCALE),
        tv,
    ]
}

impl PackedVertex {
    /// `vertex` in the GPU's format: position and texture coordinate as they are, normal and
    /// tangent octahedral. The handedness is the sign of `tangent[3]` (glTF's ±1).
    pub fn pack(vertex: &Vertex) -> Self {
        let [tx, ty, tz, w] = vertex.tangent;
        let frame = frame_lanes(vertex.normal, [tx, ty, tz], w);
        Self {
            position: vertex.position,
            frame: frame.map(|q| q as i16),
            texcoord: vertex.texcoord,
        }
    }

    /// The unit normal mesh.vert decodes.
    pub fn normal(&self) -> [f32; 3] {
        let [u, v, _, _] = self.frame;
        decode_octahedral(f32::from(u) / SCALE, f32::from(v) / SCALE)
    }

    /// The unit tangent and handedness (`xyzw`) mesh.vert decodes.
    pub fn tangent(&self) -> [f32; 4] {
        let [_, _, u, signed_v] = self.frame;
        let v = (f32::from(signed_v).abs() - OFFSET) / TANGENT_HALF;
        let [x, y, z] = decode_octahedral(f32::from(u) / SCALE, v);
        [x, y, z, if signed_v < 0 { -1.0 } else { 1.0 }]
    }
}

impl From<&Mesh> for PackedMesh {
    /// Packs every vertex; the indices are copied. For meshes that arrive as [`Vertex`] (glTF);
    /// patches are tessellated straight into this format (`tessellate_packed`).
    fn from(mesh: &Mesh) -> Self {
        Self {
            vertices: mesh.vertices.iter().map(PackedVertex::pack).collect(),
            indices: mesh.indices.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn angle(a: [f32; 3], b: [f32; 3]) -> f64 {
        let dot: f64 = (0..3).map(|i| f64::from(a[i]) * f64::from(b[i])).sum();
        let len = |v: [f32; 3]| v.iter().map(|&x| f64::from(x).powi(2)).sum::<f64>().sqrt();
        (dot / (len(a) * len(b))).clamp(-1.0, 1.0).acos()
    }

    /// Directions spread over the whole sphere (a Fibonacci lattice), the axes, the octahedron's
    /// edges and vertices, and signed zeros.
    fn directions() -> Vec<[f32; 3]> {
        let mut out: Vec<[f32; 3]> = (0..4000)
            .map(|i| {
                let z = 1.0 - (2 * i + 1) as f64 / 4000.0;
                let r = (1.0 - z * z).sqrt();
                let phi = i as f64 * std::f64::consts::PI * (3.0 - 5f64.sqrt());
                [(r * phi.cos()) as f32, (r * phi.sin()) as f32, z as f32]
            })
            .collect();
        let h = std::f32::consts::FRAC_1_SQRT_2;
        for s in [1.0f32, -1.0] {
            out.extend([[s, 0.0, 0.0], [0.0, s, 0.0], [0.0, 0.0, s], [-0.0, 0.0, s]]);
            out.extend([[h * s, 0.0, -h], [0.0, h * s, -h], [h * s, h, 0.0]]);
        }
        out
    }

    #[test]
    fn octahedral_round_trip_is_within_its_quantisation() {
        // Rounding moves (u, v) by up to half a step, 1/65534, each; at a face's centre, where
        // the octahedron is nearest the origin (1/√3), the direction then turns by at most
        // √3 · |(du, dv, du + dv)| = √3 · √6 / 65534 ≈ 6.5e-5 rad. The tangent's v has half the
        // resolution: √3 · √14 / 65534 ≈ 9.9e-5 rad. (Cigolle et al. 2014 get 2.4e-5 for the
        // normal by searching the four neighbouring codes: a cost per vertex, for no visible gain.)
        for d in directions() {
            for w in [1.0, -1.0] {
                let vertex = Vertex {
                    position: [1.0, 2.0, 3.0],
                    normal: d,
                    tangent: [d[1], d[2], d[0], w],
                    texcoord: [-3.5, 7.25],
                };
                let packed = PackedVertex::pack(&vertex);
                assert_eq!(packed.position, vertex.position);
                assert_eq!(packed.texcoord, vertex.texcoord);
                let n = packed.normal();
                assert!(angle(n, d) < 7e-5, "normal {d:?} → {n:?}");
                let t = packed.tangent();
                assert_eq!(t[3], w);
                let want = [d[1], d[2], d[0]];
                assert!(
                    angle([t[0], t[1], t[2]], want) < 1.1e-4,
                    "tangent {want:?} → {t:?}"
                );
            }
        }
    }

    #[test]
    fn the_handedness_never_meets_zero() {
        // The tangent's stored v has magnitude ≥ 1 for every v in [−1, 1], so its sign always
        // exists; the extremes land exactly on 1 and 32767.
        for (v, w, want) in [
            (-1.0, 1.0, 1),
            (1.0, 1.0, 32767),
            (-1.0, -1.0, -1),
            (1.0, -1.0, -32767),
        ] {
            let tv = (OFFSET + quantize(v, TANGENT_HALF)).copysign(w);
            assert_eq!(tv as i16, want);
        }
    }

    #[test]
    fn a_packed_vertex_is_28_bytes_without_padding() {
        assert_eq!(std::mem::size_of::<PackedVertex>(), 28);
        assert_eq!(std::mem::offset_of!(PackedVertex, frame), 12);
        assert_eq!(std::mem::offset_of!(PackedVertex, texcoord), 20);
    }
}
