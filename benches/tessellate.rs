//! Tessellation speed, side by side: the table-driven tessellator — into an `f32` mesh with its
//! index list, and straight into the GPU's 28-byte packed vertices with no index list (a
//! `PatchGrid`, every patch drawn with one shared index pattern), which is what the renderer
//! uploads —
//! against its previous version (a frozen copy in `tessellate/baseline.rs`, whose `f32` meshes
//! it must reproduce bit for bit), the write-only floors of both vertex sizes, and the two
//! textbook ways of evaluating a patch per vertex. Run with `cargo bench --bench tessellate`;
//! prints markdown tables.
//!
//! Timings interleave the contenders: each round runs every one once, and a table cell is the
//! median over the rounds with the spread (fastest–slowest round) beside it, so noise from other
//! processes hits all of them alike; compare the ratios.
//!
//! `cargo bench --bench tessellate -- profile packed|new|old|floor|fresh N CALLS [THREADS]` runs
//! only one tessellator (`packed`: `tessellate_packed_into`; `new`: `tessellate_into`, `f32`;
//! `old`: the frozen baseline; `floor`: the packed write-only floor; `fresh`: the packed
//! tessellator on teapot × 64 into a new mesh every call), for `perf record` or
//! `valgrind --tool=callgrind` on the bench binary.
//!
//! All of them produce the same mesh (position, normal, tangent, texcoord, indices; the packed
//! grid's written-out pattern is the same index list); only the evaluation strategy differs:
//! - `tessellate`: basis tables per (degree, N), row contraction per `v`, SoA short sums per `u`;
//! - naive Bernstein: per vertex, the full double sums `Σ_r Σ_c B_r(v) B_c(u) P[r][c]` for P, Pu, Pv;
//! - de Casteljau: per vertex, repeated lerps along each row, then across rows.

use std::hint::black_box;
use std::time::{Duration, Instant};

#[path = "tessellate/baseline.rs"]
mod baseline;

use glam::DVec3;
use tessera::geometry::{
    bernstein, huge_pages, teapot, tessellate, tessellate_into, tessellate_packed,
    tessellate_packed_into, tessellate_parallel, BezierPatch, Mesh, PackedMesh, PackedVertex,
    PatchGrid, Vertex,
};

/// `d/dt B_i^n(t) = n (B_{i−1}^{n−1}(t) − B_i^{n−1}(t))`.
fn bernstein_derivative(n: usize, i: usize, t: f64) -> f64 {
    let left = if i > 0 {
        bernstein(n - 1, i - 1, t)
    } else {
        0.0
    };
    n as f64 * (left - bernstein(n - 1, i, t))
}

/// Builds the vertex from P, Pu, Pv exactly as the tessellator defines it (with its exact fallback).
fn vertex(patch: &BezierPatch, u: f64, v: f64, p: DVec3, pu: DVec3, pv: DVec3) -> Vertex {
    let cross = pu.cross(pv);
    let (n, t) = match cross.try_normalize() {
        Some(n) if cross.length() > 1e-10 * patch.size().powi(2) => {
            let t = (pu - n * n.dot(pu)).normalize_or_zero();
            (n, t)
        }
        _ => {
            let f = patch.frame(u, v);
            (f.n, f.t)
        }
    };
    let (p, n, t) = (p.as_vec3(), n.as_vec3(), t.as_vec3());
    Vertex {
        position: p.to_array(),
        normal: n.to_array(),
        tangent: [t.x, t.y, t.z, 1.0],
        texcoord: [u as f32, (1.0 - v) as f32],
    }
}

/// Shared grid walk and index generation for the per-vertex baselines.
fn per_vertex_mesh(
    patches: &[BezierPatch],
    segments: u32,
    eval: impl Fn(&BezierPatch, f64, f64) -> Vertex,
) -> Mesh {
    let n1 = segments + 1;
    let mut mesh = Mesh {
        vertices: Vec::with_capacity(patches.len() * (n1 * n1) as usize),
        indices: Vec::with_capacity(patches.len() * 6 * (segments * segments) as usize),
    };
    for patch in patches {
        let base = mesh.vertices.len() as u32;
        for j in 0..n1 {
            for k in 0..n1 {
                let (u, v) = (k as f64 / segments as f64, j as f64 / segments as f64);
                mesh.vertices.push(eval(patch, u, v));
            }
        }
        for j in 0..segments {
            for k in 0..segments {
                let a = base + j * n1 + k;
                mesh.indices
                    .extend_from_slice(&[a, a + 1, a + 1 + n1, a, a + 1 + n1, a + n1]);
            }
        }
    }
    mesh
}

/// Baseline (b): the double sums, every basis function evaluated afresh for every vertex.
fn naive_bernstein(patches: &[BezierPatch], segments: u32) -> Mesh {
    per_vertex_mesh(patches, segments, |patch, u, v| {
        let (m, n) = (patch.degree_u, patch.degree_v);
        let (mut p, mut pu, mut pv) = (DVec3::ZERO, DVec3::ZERO, DVec3::ZERO);
        for r in 0..=n {
            for c in 0..=m {
                let q = patch.point(r, c);
                let (bu, bv) = (bernstein(m, c, u), bernstein(n, r, v));
                p += q * (bu * bv);
                pu += q * (bernstein_derivative(m, c, u) * bv);
                pv += q * (bu * bernstein_derivative(n, r, v));
            }
        }
        vertex(patch, u, v, p, pu, pv)
    })
}

/// de Casteljau on a small stack buffer: the point and the tangent (`n (p_1 − p_0)` one round early).
fn de_casteljau(points: &mut [DVec3], t: f64) -> (DVec3, DVec3) {
    let n = points.len() - 1;
    for k in 1..n {
        for i in 0..=(n - k) {
            points[i] = points[i] * (1.0 - t) + points[i + 1] * t;
        }
    }
    let tangent = (points[1] - points[0]) * n as f64;
    (points[0] * (1.0 - t) + points[1] * t, tangent)
}

/// Baseline (c): the lecture's repeated lerp, per vertex: along every row in `u`, then across.
fn per_vertex_de_casteljau(patches: &[BezierPatch], segments: u32) -> Mesh {
    per_vertex_mesh(patches, segments, |patch, u, v| {
        let (m, n) = (patch.degree_u, patch.degree_v);
        let mut row = [DVec3::ZERO; 17];
        let mut at_u = [DVec3::ZERO; 17];
        let mut du_at_u = [DVec3::ZERO; 17];
        for r in 0..=n {
            row[..=m].copy_from_slice(&patch.points[r * (m + 1)..(r + 1) * (m + 1)]);
            (at_u[r], du_at_u[r]) = de_casteljau(&mut row[..=m], u);
        }
        let (p, pv) = de_casteljau(&mut at_u[..=n], v);
        let (pu, _) = de_casteljau(&mut du_at_u[..=n], v);
        vertex(patch, u, v, p, pu, pv)
    })
}

/// The floor under any tessellator: writing a mesh of the same size with trivial contents into
/// reused memory, so that the table shows how much of the time is the memory traffic itself.
fn write_only_into(patches: &[BezierPatch], segments: u32, mesh: &mut Mesh) {
    let vertices = patches.len() * Mesh::vertices_per_patch(segments);
    let indices = patches.len() * Mesh::indices_per_patch(segments);
    mesh.vertices.clear();
    mesh.indices.clear();
    mesh.vertices.extend((0..vertices).map(|k| Vertex {
        position: [k as f32, 0.0, 1.0],
        normal: [0.0, 0.0, 1.0],
        tangent: [1.0, 0.0, 0.0, 1.0],
        texcoord: [0.5, k as f32],
    }));
    mesh.indices.extend(0..indices as u32);
}

/// The same floor for what the renderer uploads: packed vertices (28 bytes instead of 48), and no
/// index list.
fn write_only_packed_into(patches: &[BezierPatch], segments: u32, grid: &mut PatchGrid) {
    let vertices = patches.len() * Mesh::vertices_per_patch(segments);
    grid.segments = segments;
    grid.vertices.clear();
    grid.vertices.extend((0..vertices).map(floor_vertex));
}

/// Vertex `k` of the packed floors: trivial contents, the packed vertex's 28 bytes.
fn floor_vertex(k: usize) -> PackedVertex {
    PackedVertex {
        position: [k as f32, 0.0, 1.0],
        frame: [0, 0, 32767, 16384],
        texcoord: [0.5, k as f32],
    }
}

/// The packed floor written by `threads` threads, each into its own half (or third…) of one
/// allocation, asked for huge pages as the tessellator's output is: the most a tessellator's
/// threads could gain where all they did was write, and, on fresh memory, what the kernel's
/// zeroing of first-touched pages allows.
fn write_only_packed_threads(
    patches: &[BezierPatch],
    segments: u32,
    threads: usize,
    grid: &mut PatchGrid,
) {
    let vertices = patches.len() * Mesh::vertices_per_patch(segments);
    grid.segments = segments;
    grid.vertices.clear();
    grid.vertices.reserve(vertices);
    huge_pages::advise(&mut grid.vertices);
    let out = &mut grid.vertices.spare_capacity_mut()[..vertices];
    let share = vertices.div_ceil(threads.max(1));
    std::thread::scope(|scope| {
        for (part, slice) in out.chunks_mut(share).enumerate() {
            scope.spawn(move || {
                for (i, v) in slice.iter_mut().enumerate() {
                    v.write(floor_vertex(part * share + i));
                }
            });
        }
    });
    // SAFETY: the threads above wrote every one of the first `vertices` elements (the chunks
    // cover `out`, which is that long), and `reserve` made the capacity at least that.
    unsafe { grid.vertices.set_len(vertices) };
}

/// Runs every contender once per round, in turn, for `rounds` rounds (after one warm-up call each);
/// returns each one's round times, sorted.
fn interleaved<T>(rounds: usize, contenders: &mut [&mut dyn FnMut() -> T]) -> Vec<Vec<Duration>> {
    for f in contenders.iter_mut() {
        black_box(f());
    }
    let mut times = vec![Vec::with_capacity(rounds); contenders.len()];
    for _ in 0..rounds {
        for (f, t) in contenders.iter_mut().zip(&mut times) {
            let start = Instant::now();
            let mesh = f();
            t.push(start.elapsed());
            black_box(mesh);
        }
    }
    for t in &mut times {
        t.sort();
    }
    times
}

fn ns_per_vertex(time: Duration, vertices: usize) -> f64 {
    time.as_nanos() as f64 / vertices as f64
}

/// `median (fastest–slowest)` in ns per vertex.
fn cell(times: &[Duration], vertices: usize) -> String {
    let ns = |d: Duration| ns_per_vertex(d, vertices);
    format!(
        "{:.2} ({:.2}–{:.2})",
        ns(times[times.len() / 2]),
        ns(times[0]),
        ns(times[times.len() - 1])
    )
}

fn median_of(times: &[Duration]) -> Duration {
    times[times.len() / 2]
}

/// Bitwise equality of two meshes (`PartialEq` on floats would let `-0.0 == 0.0` and fail on NaN).
fn identical(a: &Mesh, b: &Mesh) -> bool {
    let bits = |m: &Mesh| -> Vec<u32> { bytemuck::cast_slice(&m.vertices).to_vec() };
    a.indices == b.indices && bits(a) == bits(b)
}

/// `profile packed|new|old|floor|fresh N CALLS [THREADS]`: one tessellator only, reusing one mesh
/// (`fresh`: teapot × 64 into a new mesh every call, as the two-thread table's fresh row), for a
/// profiler.
fn profile(args: &[String]) {
    let which = args.first().map(String::as_str).unwrap_or("packed");
    let n: u32 = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(64);
    let calls: usize = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(100);
    let threads: usize = args.get(3).and_then(|a| a.parse().ok()).unwrap_or(1);
    let mut patches = teapot();
    if which == "fresh" {
        // The two-thread table's case: teapot × 64, a new mesh every call.
        patches = (0..64).flat_map(|_| patches.iter().cloned()).collect();
    }
    let (mut mesh, mut packed) = (Mesh::default(), PatchGrid::default());
    let start = Instant::now();
    for _ in 0..calls {
        match which {
            "old" => baseline::tessellate_into(black_box(&patches), n, threads, &mut mesh),
            "new" => tessellate_into(black_box(&patches), n, threads, &mut mesh),
            "floor" => write_only_packed_into(black_box(&patches), n, &mut packed),
            "fresh" => {
                packed = PatchGrid::default();
                tessellate_packed_into(black_box(&patches), n, threads, &mut packed)
            }
            _ => tessellate_packed_into(black_box(&patches), n, threads, &mut packed),
        }
        black_box((&mesh, &packed));
    }
    let vertices = calls * mesh.vertices.len().max(packed.vertices.len());
    println!(
        "{which} N = {n}, {calls} calls, {threads} thread(s): {:.3} ns/vertex",
        ns_per_vertex(start.elapsed(), vertices)
    );
}

/// Whether two packed meshes have the same positions and texture coordinates, bit for bit, and
/// normals and tangents within 3·10⁻⁴ rad (three steps of the tangent's 15-bit code).
fn same_packed_vertices(a: &PackedMesh, b: &PackedMesh) -> bool {
    let angle = |x: [f32; 3], y: [f32; 3]| {
        let (x, y) = (glam::Vec3::from(x), glam::Vec3::from(y));
        x.cross(y).length().atan2(x.dot(y))
    };
    let direction = |t: [f32; 4]| [t[0], t[1], t[2]];
    a.vertices.len() == b.vertices.len()
        && a.vertices.iter().zip(&b.vertices).all(|(u, v)| {
            let bits = |x: &[f32]| x.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
            bits(&u.position) == bits(&v.position)
                && bits(&u.texcoord) == bits(&v.texcoord)
                && angle(u.normal(), v.normal()) < 3e-4
                && angle(direction(u.tangent()), direction(v.tangent())) < 3e-4
                && u.tangent()[3] == v.tangent()[3]
        })
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if let Some(at) = args.iter().position(|a| a == "profile") {
        return profile(&args[at + 1..]);
    }
    let patches = teapot();

    // The previous tessellator must produce the same bits, serial and parallel, at every N shape
    // (block-aligned rows, a partial last block, N = 1).
    let many: Vec<BezierPatch> = (0..64).flat_map(|_| patches.iter().cloned()).collect();
    for n in [1, 2, 7, 8, 9, 15, 16, 17, 31, 32, 63, 64] {
        assert!(
            identical(&tessellate(&patches, n), &baseline::tessellate(&patches, n)),
            "N = {n}: the mesh differs from the previous tessellator's"
        );
    }
    assert!(identical(
        &tessellate_parallel(&many, 16, 2),
        &baseline::tessellate(&many, 16)
    ));
    // The packed tessellator writes the positions and texture coordinates of the f32 mesh bit for
    // bit, and frames that name its directions to the codes' resolution (it encodes the raw
    // partials' directions, not the f32 mesh's unit vectors); its shared pattern written out is
    // the f32 mesh's index list.
    for n in [1, 7, 8, 9, 16, 17, 63, 64] {
        let (direct, packed) = (
            tessellate_packed(&patches, n).to_mesh(),
            PackedMesh::from(&tessellate(&patches, n)),
        );
        assert!(
            direct.indices == packed.indices && same_packed_vertices(&direct, &packed),
            "N = {n}: the packed mesh differs from the packed f32 mesh"
        );
    }

    // The baselines must produce the same mesh, else the comparison would be meaningless.
    for n in [8, 17] {
        let fast = tessellate(&patches, n);
        for (name, other) in [
            ("naive", naive_bernstein(&patches, n)),
            ("de Casteljau", per_vertex_de_casteljau(&patches, n)),
        ] {
            assert_eq!(fast.indices, other.indices, "{name} indices");
            let worst = fast
                .vertices
                .iter()
                .zip(&other.vertices)
                .fold(0.0f32, |w, (a, b)| {
                    let fa: &[f32] = bytemuck::cast_slice(std::slice::from_ref(a));
                    let fb: &[f32] = bytemuck::cast_slice(std::slice::from_ref(b));
                    fa.iter().zip(fb).fold(w, |w, (x, y)| w.max((x - y).abs()))
                });
            assert!(worst < 1e-4, "{name} differs from tessellate by {worst}");
        }
    }
    println!(
        "Meshes bit-identical to the previous tessellator at N = 1..64 (serial and 2 threads); \
         packed meshes the packed f32 meshes (positions and texture coordinates bit for bit, frames to the codes' resolution).\n"
    );

    println!(
        "Teapot (32 bicubic patches), one thread, ns per vertex (everything each writes: the \
         packed grid's vertices, whose indices are one shared pattern; the f32 meshes' vertices \
         and 32-bit indices), median (fastest–slowest) of interleaved rounds; the output mesh is \
         reused (`tessellate_packed_into`, `tessellate_into`):\n"
    );
    println!(
        "| N | vertices | packed (uploaded) | f32 | previous (f32) | previous / packed \
         | floor, 28 B | packed / floor | floor, 48 B + indices | naive Bernstein | de Casteljau |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for (n, rounds, slow_runs) in [(8u32, 2001, 51), (32, 201, 11), (64, 101, 7)] {
        let p = black_box(&patches);
        let vertices = patches.len() * Mesh::vertices_per_patch(n);
        let (mut now, mut before, mut floor) = (Mesh::default(), Mesh::default(), Mesh::default());
        let (mut packed, mut packed_floor) = (PatchGrid::default(), PatchGrid::default());
        let times = interleaved(
            rounds,
            &mut [
                &mut || {
                    tessellate_packed_into(p, black_box(n), 1, &mut packed);
                },
                &mut || {
                    tessellate_into(p, black_box(n), 1, &mut now);
                },
                &mut || {
                    baseline::tessellate_into(p, black_box(n), 1, &mut before);
                },
                &mut || {
                    write_only_packed_into(p, black_box(n), &mut packed_floor);
                },
                &mut || {
                    write_only_into(p, black_box(n), &mut floor);
                },
            ],
        );
        let slow = interleaved(
            slow_runs,
            &mut [&mut || naive_bernstein(p, black_box(n)), &mut || {
                per_vertex_de_casteljau(p, black_box(n))
            }],
        );
        let ratio = |a: &[Duration], b: &[Duration]| {
            median_of(a).as_secs_f64() / median_of(b).as_secs_f64()
        };
        println!(
            "| {n} | {vertices} | {} | {} | {} | {:.2}× | {} | {:.2}× | {} | {:.1} | {:.1} |",
            cell(&times[0], vertices),
            cell(&times[1], vertices),
            cell(&times[2], vertices),
            ratio(&times[2], &times[0]),
            cell(&times[3], vertices),
            ratio(&times[0], &times[3]),
            cell(&times[4], vertices),
            ns_per_vertex(median_of(&slow[0]), vertices),
            ns_per_vertex(median_of(&slow[1]), vertices),
        );
    }

    let n = 32;
    // Two threads on two shared cores swing more than one does: more rounds than the single-thread
    // table's N = 64 row, so that the medians hold still.
    const ROUNDS: usize = 31;
    let vertices = many.len() * Mesh::vertices_per_patch(n);
    println!(
        "\nTeapot × 64 ({} patches) at N = {n}, {vertices} vertices, ms, median (fastest–slowest) \
         of {ROUNDS} interleaved rounds; `fresh`: a new mesh per call (its pages first touched by the \
         tessellator), `reused`: the same mesh every call; the floor rows write the packed mesh's \
         bytes and nothing else, each thread its own half:\n",
        many.len()
    );
    println!(
        "| output memory | packed, 1 thread | packed, 2 threads | speed-up \
         | f32, 1 thread | f32, 2 threads | speed-up |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|");
    let m = black_box(&many);
    let ms = |t: &[Duration]| {
        format!(
            "{:.2} ({:.2}–{:.2})",
            median_of(t).as_secs_f64() * 1e3,
            t[0].as_secs_f64() * 1e3,
            t[t.len() - 1].as_secs_f64() * 1e3
        )
    };
    let fresh_packed = |threads| {
        let mut mesh = PatchGrid::default();
        tessellate_packed_into(m, n, threads, &mut mesh);
        (Mesh::default(), mesh)
    };
    let fresh_floor = |threads| {
        let mut mesh = PatchGrid::default();
        write_only_packed_threads(m, n, threads, &mut mesh);
        (Mesh::default(), mesh)
    };
    let fresh = interleaved(
        ROUNDS,
        &mut [
            &mut || fresh_packed(1),
            &mut || fresh_packed(2),
            &mut || (tessellate_parallel(m, n, 1), PatchGrid::default()),
            &mut || (tessellate_parallel(m, n, 2), PatchGrid::default()),
            &mut || fresh_floor(1),
            &mut || fresh_floor(2),
        ],
    );
    let (mut p1, mut p2) = (PatchGrid::default(), PatchGrid::default());
    let (mut f1, mut f2) = (PatchGrid::default(), PatchGrid::default());
    let (mut r1, mut r2) = (Mesh::default(), Mesh::default());
    let none = || (Mesh::<Vertex>::default(), PatchGrid::default());
    let kept = interleaved(
        ROUNDS,
        &mut [
            &mut || {
                tessellate_packed_into(m, n, 1, &mut p1);
                none()
            },
            &mut || {
                tessellate_packed_into(m, n, 2, &mut p2);
                none()
            },
            &mut || {
                tessellate_into(m, n, 1, &mut r1);
                none()
            },
            &mut || {
                tessellate_into(m, n, 2, &mut r2);
                none()
            },
            &mut || {
                write_only_packed_threads(m, n, 1, &mut f1);
                none()
            },
            &mut || {
                write_only_packed_threads(m, n, 2, &mut f2);
                none()
            },
        ],
    );
    let speedup = |one: &[Duration], two: &[Duration]| {
        median_of(one).as_secs_f64() / median_of(two).as_secs_f64()
    };
    for (memory, t) in [("fresh", &fresh), ("reused", &kept)] {
        println!(
            "| {memory} | {} | {} | {:.2}× | {} | {} | {:.2}× |",
            ms(&t[0]),
            ms(&t[1]),
            speedup(&t[0], &t[1]),
            ms(&t[2]),
            ms(&t[3]),
            speedup(&t[2], &t[3]),
        );
    }
    for (memory, t) in [("fresh", &fresh), ("reused", &kept)] {
        println!(
            "| write-only floor, 28 B, {memory} | {} | {} | {:.2}× | – | – | – |",
            ms(&t[4]),
            ms(&t[5]),
            speedup(&t[4], &t[5]),
        );
    }
}
