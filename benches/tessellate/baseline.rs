//! The tessellator as it was before the current one (commit ca9a01e), frozen so that the bench
//! can run old and new side by side in one process and check that their meshes are bit-identical.
//! Only the imports changed; it is not maintained, and nothing but the bench uses it.
#![allow(dead_code)]

use std::mem::MaybeUninit;

use glam::DVec3;
use tessera::geometry::bernstein::bernstein_all;
use tessera::geometry::{BezierPatch, Mesh, Vertex};

/// Samples per SIMD block. 8 × f32 fills an AVX register, or two SSE ones.
const LANES: usize = 8;

/// `|Pu × Pv|` below this (partials of the patch scaled to unit size, so a fraction of `size²`)
/// sends a sample to the exact `f64` fallback. Generous
/// compared to `f32` rounding (~1e-7) so noise never passes for a normal; the fallback is exact, so
/// a false alarm costs time, never accuracy.
const FALLBACK_NORMAL: f32 = 1e-5;
/// Same for the tangent's length `|Pu|` at unit size (a fraction of `size`).
const FALLBACK_TANGENT: f32 = 1e-5;

/// Bernstein polynomials of one degree sampled at `t_k = k / N`, `k = 0..=N`.
struct SampledBasis {
    degree: usize,
    /// `B_i^d(t_k)` at `[k * (d + 1) + i]`: one sample's weights together (for contracting rows).
    by_sample: Vec<f64>,
    /// `B_i^{d−1}(t_k)` at `[k * d + i]`.
    lowered_by_sample: Vec<f64>,
    /// Per block of [`LANES`] samples, per basis function, the lanes' values:
    /// `B_i^d(t_{b·LANES + l})` at `[b][i][l]`, zero-padded past `k = N`. One block's weights are
    /// contiguous, and the loop over `i` reads them in order.
    blocks: Vec<[f32; LANES]>,
    /// The same for the lowered degree `d − 1`, at `[b][i][l]`.
    lowered_blocks: Vec<[f32; LANES]>,
}

impl SampledBasis {
    fn new(degree: usize, segments: usize) -> Self {
        let samples = segments + 1;
        let t = |k: usize| k as f64 / segments as f64;
        let by_sample: Vec<f64> = (0..samples)
            .flat_map(|k| bernstein_all(degree, t(k)))
            .collect();
        let lowered_by_sample: Vec<f64> = match degree {
            0 => Vec::new(), // a constant has no derivative terms
            d => (0..samples)
                .flat_map(|k| bernstein_all(d - 1, t(k)))
                .collect(),
        };
        let to_blocks = |table: &[f64], width: usize| -> Vec<[f32; LANES]> {
            let lane = |k: usize, i: usize| {
                if k < samples {
                    table[k * width + i] as f32
                } else {
                    0.0
                }
            };
            (0..samples.div_ceil(LANES))
                .flat_map(|b| {
                    (0..width).map(move |i| std::array::from_fn(|l| lane(b * LANES + l, i)))
                })
                .collect()
        };
        Self {
            degree,
            blocks: to_blocks(&by_sample, degree + 1),
            lowered_blocks: to_blocks(&lowered_by_sample, degree),
            by_sample,
            lowered_by_sample,
        }
    }
}

/// Everything shared by all patches of one `tessellate` call (read-only, so threads share it).
struct Tables {
    segments: usize,
    /// `u_k = k / N` as stored in the texture coordinate, in blocks like the basis.
    params: Vec<[f32; LANES]>,
    bases: Vec<SampledBasis>,
    /// One patch's indices relative to its first vertex; every patch adds its base.
    quad_indices: Vec<u32>,
}

impl Tables {
    fn new(patches: &[BezierPatch], segments: usize) -> Self {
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
        // Two triangles per grid quad, counter-clockwise in (u, v). Since N ∝ Pu × Pv, a triangle
        // that is CCW in the parameter plane is CCW seen from the normal side in space.
        let stride = samples as u32;
        let mut quad_indices = Vec::with_capacity(6 * segments * segments);
        for j in 0..segments as u32 {
            for a in j * stride..j * stride + segments as u32 {
                quad_indices.extend_from_slice(&[
                    a,
                    a + 1,
                    a + 1 + stride,
                    a,
                    a + 1 + stride,
                    a + stride,
                ]);
            }
        }
        Self {
            segments,
            params,
            bases,
            quad_indices,
        }
    }

    fn basis(&self, degree: usize) -> &SampledBasis {
        // Every degree in the patch list got a table in `new`; a miss is a bug in this file.
        self.bases
            .iter()
            .find(|b| b.degree == degree)
            .expect("basis table built for every degree present")
    }
}

/// Per-patch and per-row working storage, allocated once per thread and reused.
#[derive(Default)]
struct Scratch {
    /// The patch's `∂P/∂v` control net `n (P[r+1][c] − P[r][c])`.
    dv_net: Vec<DVec3>,
    /// The row's curve control points `Q[c]` and `Qv[c]` in `f64`.
    q64: Vec<DVec3>,
    qv64: Vec<DVec3>,
    /// The row's curves as `f32`: `Q[c]`, `Qv[c]` and the `∂P/∂u` curve `ΔQ[c]`.
    q: Vec<[f32; 3]>,
    qv: Vec<[f32; 3]>,
    dq: Vec<[f32; 3]>,
}

/// Three coordinates × [`LANES`] samples.
type Lanes3 = [[f32; LANES]; 3];

/// `a · b + c`, fused in the AVX2 + FMA build (one rounding, one instruction), else plain (a
/// software `mul_add` would be far slower than two instructions).
#[inline(always)]
fn madd<const AVX2: bool>(a: f32, b: f32, c: f32) -> f32 {
    if AVX2 {
        a.mul_add(b, c)
    } else {
        a * b + c
    }
}

/// `acc[x][l] += w[l] · q[x]` for all three coordinates and all lanes: the short sums' inner step.
#[inline(always)]
fn accumulate<const AVX2: bool>(acc: &mut Lanes3, w: &[f32; LANES], q: [f32; 3]) {
    for (axis, &qx) in acc.iter_mut().zip(&q) {
        for (a, &wl) in axis.iter_mut().zip(w) {
            *a = madd::<AVX2>(wl, qx, *a);
        }
    }
}

/// The vertex quantities of one block of samples.
struct Block {
    p: Lanes3,
    n: Lanes3,
    t: Lanes3,
    /// Lanes whose normal or tangent is too short to trust (bit `l` for lane `l`).
    degenerate: u32,
}

/// Position, partials, normal and tangent for block `b` of the current row: everything per vertex.
#[inline(always)]
fn block<const AVX2: bool>(s: &Scratch, bu: &SampledBasis, b: usize, floors: (f32, f32)) -> Block {
    let d = bu.degree;
    let weights = &bu.blocks[b * (d + 1)..(b + 1) * (d + 1)];
    let lowered = &bu.lowered_blocks[b * d..(b + 1) * d];
    let (mut p, mut pu, mut pv) = ([[0.0; LANES]; 3], [[0.0; LANES]; 3], [[0.0; LANES]; 3]);
    for ((w, &q), &qv) in weights.iter().zip(&s.q).zip(&s.qv) {
        accumulate::<AVX2>(&mut p, w, q);
        accumulate::<AVX2>(&mut pv, w, qv);
    }
    for (w, &dq) in lowered.iter().zip(&s.dq) {
        accumulate::<AVX2>(&mut pu, w, dq);
    }

    // N = normalize(Pu × Pv), T = normalize(Pu − N (N·Pu)), lane by lane (SIMD across lanes).
    // N ⟂ Pu by construction, so N·Pu is only rounding noise (~1e-7 |Pu|) and the projected
    // vector's length is |Pu| to ~1e-14: taking the tangent's scale from |Pu| lets both square
    // roots and divisions run side by side instead of one waiting on the other.
    let (mut n, mut t) = ([[0.0; LANES]; 3], [[0.0; LANES]; 3]);
    let mut degenerate = 0;
    for l in 0..LANES {
        let (a, b, c) = (pu[0][l], pu[1][l], pu[2][l]);
        let (x, y, z) = (pv[0][l], pv[1][l], pv[2][l]);
        let (cx, cy, cz) = (b * z - c * y, c * x - a * z, a * y - b * x);
        let n2 = cx * cx + cy * cy + cz * cz;
        let t2 = a * a + b * b + c * c;
        let inv = 1.0 / n2.sqrt();
        let inv_t = 1.0 / t2.sqrt();
        let (nx, ny, nz) = (cx * inv, cy * inv, cz * inv);
        let dot = nx * a + ny * b + nz * c;
        let (ex, ey, ez) = (a - nx * dot, b - ny * dot, c - nz * dot);
        (n[0][l], n[1][l], n[2][l]) = (nx, ny, nz);
        (t[0][l], t[1][l], t[2][l]) = (ex * inv_t, ey * inv_t, ez * inv_t);
        // `!(x > floor)` is also true for NaN.
        degenerate |= u32::from(!(n2 > floors.0 && t2 > floors.1)) << l;
    }
    Block {
        p,
        n,
        t,
        degenerate,
    }
}

/// Tessellates one patch into its `(N + 1)²` vertices and `6 N²` indices; `base` is the index of its
/// first vertex in the whole mesh.
#[inline(always)]
fn tessellate_patch<const AVX2: bool>(
    patch: &BezierPatch,
    tables: &Tables,
    s: &mut Scratch,
    base: u32,
    vertices: &mut [MaybeUninit<Vertex>],
    indices: &mut [MaybeUninit<u32>],
) {
    let segments = tables.segments;
    let samples = segments + 1;
    let (m, n) = (patch.degree_u, patch.degree_v);
    let cols = m + 1;
    assert_eq!(
        patch.points.len(),
        cols * (n + 1),
        "BezierPatch with inconsistent fields (use BezierPatch::new)"
    );
    let bu = tables.basis(m);
    let bv = tables.basis(n);

    // Only the partials' directions are used, so they are computed for the patch scaled to
    // unit size: |Pu × Pv|² is then about 1 whether the patch spans 1e-12 or 1e12 units, where
    // at scale it would underflow or overflow f32 (the teapot at 1e12 gave zero normals), and
    // the fallback thresholds are plain constants.
    let size = patch.size();
    let unit = if size > 0.0 { 1.0 / size } else { 1.0 };
    let floors = (
        FALLBACK_NORMAL * FALLBACK_NORMAL,
        FALLBACK_TANGENT * FALLBACK_TANGENT,
    );

    // The control net of ∂P/∂v (at unit size), once per patch: n (P[r+1][c] − P[r][c]).
    s.dv_net.clear();
    s.dv_net.extend(
        (0..n * cols).map(|i| (patch.points[i + cols] - patch.points[i]) * (n as f64 * unit)),
    );
    let to_f32 = |p: DVec3| p.as_vec3().to_array();

    for (j, row) in vertices.chunks_exact_mut(samples).enumerate() {
        // Row contraction in f64: this row's curve in u, and its v-derivative curve.
        let wv = &bv.by_sample[j * (n + 1)..(j + 1) * (n + 1)];
        let wv1 = &bv.lowered_by_sample[j * n..(j + 1) * n];
        s.q64.clear();
        s.qv64.clear();
        for c in 0..cols {
            // Summed from zero in row order, so at v = 0 and v = 1 (weights exactly 1 and 0) the
            // curve's control points are the net's rows bit for bit.
            let mut q = DVec3::ZERO;
            for (r, &w) in wv.iter().enumerate() {
                q += patch.points[r * cols + c] * w;
            }
            let mut qv = DVec3::ZERO;
            for (r, &w) in wv1.iter().enumerate() {
                qv += s.dv_net[r * cols + c] * w;
            }
            s.q64.push(q);
            s.qv64.push(qv);
        }
        s.q.clear();
        s.q.extend(s.q64.iter().map(|&p| to_f32(p)));
        s.qv.clear();
        s.qv.extend(s.qv64.iter().map(|&p| to_f32(p)));

        // A collapsed row (all Q[c] equal, exactly: at v = 0 or 1 they *are* control points) has
        // Pu ≡ 0 and Puu ≡ 0 along it. As in `BezierPatch::normal`, the limit from inside replaces
        // Pu by its inward derivative ±Puv, whose curve is the u-difference of the Qv curve; the
        // block math then yields the limit normal and tangent for the whole row at full speed.
        let collapsed = s.q64.windows(2).all(|pair| pair[0] == pair[1]);
        let (pu_curve, sign) = match collapsed {
            false => (&s.q64, 1.0),
            true => (&s.qv64, if 2 * j < segments { 1.0 } else { -1.0 }),
        };
        s.dq.clear();
        s.dq.extend(
            pu_curve
                .windows(2)
                .map(|pair| to_f32((pair[1] - pair[0]) * (sign * m as f64 * unit))),
        );

        let v = j as f64 / segments as f64;
        let tex_t = (1.0 - v) as f32;
        for (b, out) in row.chunks_mut(LANES).enumerate() {
            let mut blk = block::<AVX2>(s, bu, b, floors);
            if collapsed {
                // One point, bit for bit, so the edge's triangles have exactly zero area.
                for (axis, &x) in blk.p.iter_mut().zip(&s.q[0]) {
                    *axis = [x; LANES];
                }
            }
            // The rare remaining degenerate samples (a collapsed column's end, a doubly degenerate
            // corner): recompute exactly in f64, position included, so that all copies of a
            // degenerate point round to the same f32 (the f32 sum Σ B_c q is q only to an ulp).
            let live = (1u32 << out.len()) - 1;
            let mut fix = blk.degenerate & live;
            while fix != 0 {
                let l = fix.trailing_zeros() as usize;
                fix &= fix - 1;
                let u = (b * LANES + l) as f64 / segments as f64;
                let f = patch.frame(u, v);
                let lanes = [
                    (&mut blk.p, patch.position(u, v)),
                    (&mut blk.n, f.n),
                    (&mut blk.t, f.t),
                ];
                for (target, value) in lanes {
                    (target[0][l], target[1][l], target[2][l]) =
                        (value.x as f32, value.y as f32, value.z as f32);
                }
            }
            // Interleave the lanes into the vertex layout. A full block is written through a
            // fixed-size array: with constant lane indices the compiler can turn the transpose
            // into register shuffles and wide stores instead of 96 scalar stores.
            let s_coord = &tables.params[b];
            let vertex = |l: usize| Vertex {
                position: [blk.p[0][l], blk.p[1][l], blk.p[2][l]],
                normal: [blk.n[0][l], blk.n[1][l], blk.n[2][l]],
                tangent: [blk.t[0][l], blk.t[1][l], blk.t[2][l], 1.0],
                texcoord: [s_coord[l], tex_t],
            };
            match <&mut [MaybeUninit<Vertex>; LANES]>::try_from(&mut *out) {
                #[cfg(target_arch = "x86_64")]
                // SAFETY: `AVX2` is true only in `tessellate_range_avx2`, which runs after the CPU
                // was found to support AVX2 and FMA.
                Ok(full) if AVX2 => unsafe { x86::write_block(full, &blk, s_coord, tex_t) },
                Ok(full) => {
                    for (l, slot) in full.iter_mut().enumerate() {
                        slot.write(vertex(l));
                    }
                }
                Err(_) => {
                    for (l, slot) in out.iter_mut().enumerate() {
                        slot.write(vertex(l));
                    }
                }
            }
        }
    }

    for (slot, &i) in indices.iter_mut().zip(&tables.quad_indices) {
        slot.write(base + i);
    }
}

/// Tessellates consecutive patches into the given (uninitialised) slices, which must hold exactly
/// their vertices and indices; every element is written.
#[inline(always)]
fn tessellate_range_with<const AVX2: bool>(
    patches: &[BezierPatch],
    tables: &Tables,
    first_vertex: u32,
    vertices: &mut [MaybeUninit<Vertex>],
    indices: &mut [MaybeUninit<u32>],
) {
    let segments = tables.segments as u32;
    let (per_v, per_i) = (
        Mesh::vertices_per_patch(segments),
        Mesh::indices_per_patch(segments),
    );
    assert_eq!(
        (vertices.len(), indices.len()),
        (patches.len() * per_v, patches.len() * per_i)
    );
    let mut scratch = Scratch::default();
    let chunks = vertices
        .chunks_exact_mut(per_v)
        .zip(indices.chunks_exact_mut(per_i));
    for (i, (patch, (v, ix))) in patches.iter().zip(chunks).enumerate() {
        let base = first_vertex + (i * per_v) as u32;
        tessellate_patch::<AVX2>(patch, tables, &mut scratch, base, v, ix);
    }
}

/// Hand-written x86-64 pieces the compiler does not find by itself.
#[cfg(target_arch = "x86_64")]
mod x86 {
    use std::arch::x86_64::*;
    use std::mem::MaybeUninit;

    use super::{Block, Vertex, LANES};

    /// Writes a full block of 8 vertices: an 8 × 12 → 12 × 8 transpose in registers.
    ///
    /// A vertex is three 4-float quads, `(px py pz nx) (ny nz tx ty) (tz w s t)`. For each quad, the
    /// four 8-lane inputs are transposed with the classic unpack/shuffle pattern, which leaves
    /// vertex `l`'s quad in the low 128 bits of register `l % 4` for `l < 4` and in its high 128
    /// bits for `l ≥ 4`; the first two quads of a vertex then go out as one 32-byte store, the
    /// third as a 16-byte store. About 60 instructions instead of 96 scalar stores and their loads.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    pub(super) unsafe fn write_block(
        out: &mut [MaybeUninit<Vertex>; LANES],
        blk: &Block,
        s: &[f32; LANES],
        t: f32,
    ) {
        /// Four 8-lane vectors → for each `l < 4`, `[a_l b_l c_l d_l | a_{l+4} b_{l+4} c_{l+4} d_{l+4}]`.
        // (Helpers carry the target feature themselves, so they are compiled, and inlined, as AVX.)
        #[target_feature(enable = "avx2,fma")]
        #[inline]
        unsafe fn transpose(a: __m256, b: __m256, c: __m256, d: __m256) -> [__m256; 4] {
            let (ab_lo, ab_hi) = (_mm256_unpacklo_ps(a, b), _mm256_unpackhi_ps(a, b));
            let (cd_lo, cd_hi) = (_mm256_unpacklo_ps(c, d), _mm256_unpackhi_ps(c, d));
            [
                _mm256_shuffle_ps::<0x44>(ab_lo, cd_lo),
                _mm256_shuffle_ps::<0xEE>(ab_lo, cd_lo),
                _mm256_shuffle_ps::<0x44>(ab_hi, cd_hi),
                _mm256_shuffle_ps::<0xEE>(ab_hi, cd_hi),
            ]
        }
        /// One unaligned 8-lane load of a lane array.
        #[target_feature(enable = "avx2,fma")]
        #[inline]
        unsafe fn load(x: &[f32; LANES]) -> __m256 {
            // SAFETY: `x` is exactly 8 readable floats.
            unsafe { _mm256_loadu_ps(x.as_ptr()) }
        }
        let [p, n, tg] = [&blk.p, &blk.n, &blk.t];
        let q0 = transpose(load(&p[0]), load(&p[1]), load(&p[2]), load(&n[0]));
        let q1 = transpose(load(&n[1]), load(&n[2]), load(&tg[0]), load(&tg[1]));
        let q2 = transpose(
            load(&tg[2]),
            _mm256_set1_ps(1.0),
            load(s),
            _mm256_set1_ps(t),
        );
        // `Vertex` is `repr(C)`, 12 `f32`s with no padding: the block is 96 consecutive floats.
        let dst = out.as_mut_ptr().cast::<f32>();
        for l in 0..4 {
            // SAFETY: vertices `l` and `l + 4` span floats `12 l .. 12 l + 12` and
            // `12 (l + 4) .. 12 (l + 4) + 12` of the 96 this block owns; unaligned stores.
            unsafe {
                let (lo, hi) = (dst.add(12 * l), dst.add(12 * (l + 4)));
                _mm256_storeu_ps(lo, _mm256_permute2f128_ps::<0x20>(q0[l], q1[l]));
                _mm256_storeu_ps(hi, _mm256_permute2f128_ps::<0x31>(q0[l], q1[l]));
                _mm_storeu_ps(lo.add(8), _mm256_castps256_ps128(q2[l]));
                _mm_storeu_ps(hi.add(8), _mm256_extractf128_ps::<1>(q2[l]));
            }
        }
    }
}

/// The same code compiled for AVX2 + FMA: 8-wide registers and fused multiply-adds.
///
/// # Safety
/// The CPU must support AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn tessellate_range_avx2(
    patches: &[BezierPatch],
    tables: &Tables,
    first_vertex: u32,
    vertices: &mut [MaybeUninit<Vertex>],
    indices: &mut [MaybeUninit<u32>],
) {
    tessellate_range_with::<true>(patches, tables, first_vertex, vertices, indices)
}

/// Which compiled variant of the inner loops to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Variant {
    /// The widest this CPU supports. The choice depends only on the CPU, so serial and parallel
    /// tessellation on one machine always use the same arithmetic.
    Best,
    /// Baseline instructions only (to test the path other CPUs take).
    #[cfg_attr(not(test), allow(dead_code))]
    Portable,
}

fn tessellate_range(
    patches: &[BezierPatch],
    tables: &Tables,
    first_vertex: u32,
    vertices: &mut [MaybeUninit<Vertex>],
    indices: &mut [MaybeUninit<u32>],
    variant: Variant,
) {
    #[cfg(target_arch = "x86_64")]
    if variant == Variant::Best
        && is_x86_feature_detected!("avx2")
        && is_x86_feature_detected!("fma")
    {
        // SAFETY: both features were just detected on this CPU.
        return unsafe { tessellate_range_avx2(patches, tables, first_vertex, vertices, indices) };
    }
    let _ = variant; // only x86-64 has a choice
    tessellate_range_with::<false>(patches, tables, first_vertex, vertices, indices)
}

/// Output sizes for `patches` at `segments`, checking the mesh is addressable with `u32` indices.
fn mesh_size(patches: &[BezierPatch], segments: u32) -> (usize, usize) {
    let vertices = patches
        .len()
        .checked_mul(Mesh::vertices_per_patch(segments));
    let vertices = vertices.filter(|&v| v <= u32::MAX as usize + 1);
    let vertices = vertices.unwrap_or_else(|| {
        panic!(
            "{} patches at N = {segments} exceed u32 indices",
            patches.len()
        )
    });
    (vertices, patches.len() * Mesh::indices_per_patch(segments))
}

/// Tessellates every patch at `segments` (N, clamped to ≥ 1) per edge: `(N + 1)²` vertices and
/// `2 N²` triangles per patch, in patch order, triangles CCW seen from the normal side.
///
/// # Panics
/// If the mesh would need more than 2³² vertices, or a patch's fields are inconsistent.
pub fn tessellate(patches: &[BezierPatch], segments: u32) -> Mesh {
    tessellate_parallel(patches, segments, 1)
}

/// [`tessellate`] with the patches split into `threads` contiguous groups, one scoped thread each.
/// Every thread writes its own disjoint part of the output, so the result is bit-identical to
/// `tessellate` (same code, same order, same arithmetic) and nothing is copied afterwards.
pub fn tessellate_parallel(patches: &[BezierPatch], segments: u32, threads: usize) -> Mesh {
    let mut mesh = Mesh::default();
    tessellate_into(patches, segments, threads, &mut mesh);
    mesh
}

/// [`tessellate_parallel`] into an existing mesh, reusing its allocations: for re-tessellating
/// every frame (a level-of-detail change, an animated control net) without fresh memory, whose
/// first touch costs a page fault per 4 KiB — more than the tessellation itself for big meshes.
pub fn tessellate_into(patches: &[BezierPatch], segments: u32, threads: usize, mesh: &mut Mesh) {
    tessellate_with(patches, segments, threads, Variant::Best, mesh);
}

fn tessellate_with(
    patches: &[BezierPatch],
    segments: u32,
    threads: usize,
    variant: Variant,
    mesh: &mut Mesh,
) {
    let segments = segments.max(1);
    let tables = Tables::new(patches, segments as usize);
    let (total_v, total_i) = mesh_size(patches, segments);
    let Mesh { vertices, indices } = mesh;
    vertices.clear();
    indices.clear();
    vertices.reserve(total_v);
    indices.reserve(total_i);

    let per_thread = patches.len().div_ceil(threads.max(1)).max(1);
    let (per_v, per_i) = (
        Mesh::vertices_per_patch(segments),
        Mesh::indices_per_patch(segments),
    );
    let v_out = &mut vertices.spare_capacity_mut()[..total_v];
    let i_out = &mut indices.spare_capacity_mut()[..total_i];
    let work = patches.chunks(per_thread).zip(
        v_out
            .chunks_mut(per_thread * per_v)
            .zip(i_out.chunks_mut(per_thread * per_i)),
    );
    let first_vertex = |group: usize| (group * per_thread * per_v) as u32;
    if threads <= 1 {
        for (g, (group, (v, i))) in work.enumerate() {
            tessellate_range(group, &tables, first_vertex(g), v, i, variant);
        }
    } else {
        std::thread::scope(|scope| {
            for (g, (group, (v, i))) in work.enumerate() {
                let tables = &tables;
                let first = first_vertex(g);
                scope.spawn(move || tessellate_range(group, tables, first, v, i, variant));
            }
        });
    }
    // SAFETY: `tessellate_range` writes every element of the slices it is handed (it asserts their
    // lengths match its patches, and each patch writes exactly `per_v` vertices and `per_i` indices
    // through `chunks_exact_mut`); the chunks above cover `..total_v` and `..total_i` exactly. A
    // panicking thread propagates out of `scope` before we get here, with the lengths still 0.
    unsafe {
        vertices.set_len(total_v);
        indices.set_len(total_i);
    }
}
