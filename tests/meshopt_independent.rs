//! `EXT_` and `KHR_meshopt_compression` against meshoptimizer itself: tessera's decoder
//! (written from the extensions' specifications) must give back exactly what meshoptimizer's
//! own decoder gives (the lossy filters within one unit),
//! on streams written by meshoptimizer's own encoder (the npm package `meshoptimizer`, run by
//! tests/meshopt_reference.js) and on the compressed views of files gltfpack wrote
//! (tests/assets/meshopt, see tests/assets/README.md).
//!
//! Skipped, saying so, where node or the package is missing; a failure where CI is set.

#[path = "support/scratch.rs"]
mod scratch_dir;

use scratch_dir::ScratchDir;
use std::path::{Path, PathBuf};
use std::process::Command;
use tessera::scene::gltf_load::buffers;
use tessera::scene::gltf_load::meshopt::{compressed_views, Compressed, Extension, Filter, Mode};

fn reference_available() -> bool {
    let probe = Command::new("node")
        .args(["-e", "require.resolve('meshoptimizer/encoder')"])
        .output();
    if probe.is_ok_and(|o| o.status.success()) {
        return true;
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "CI is set but the npm package meshoptimizer is not installed"
    );
    eprintln!(
        "skipping meshoptimizer checks: install it with `npm install meshoptimizer` and set NODE_PATH to its node_modules"
    );
    false
}

/// One stream for the reference: `raw` to encode (or `None`: `encoded` is given), how.
struct Case {
    name: String,
    mode: &'static str,
    filter: &'static str,
    count: usize,
    stride: usize,
    bits: u32,
    /// The vertex codec's version: 0 (`EXT_meshopt_compression`) or 1 (`KHR_` only).
    version: u32,
    /// The encoder's compression level for attributes: 2 (what glTF files get), or 3, where
    /// version 1 also tries XOR deltas.
    level: u32,
    raw: Option<Vec<u8>>,
    encoded: Option<Vec<u8>>,
}

/// Runs the reference on `cases` in `dir`: returns each case's encoded stream and the
/// reference decoder's bytes.
fn run_reference(dir: &Path, cases: &[Case]) -> Vec<(Vec<u8>, Vec<u8>)> {
    let manifest: Vec<String> = cases
        .iter()
        .map(|c| {
            format!(
                "{{\"name\":\"{}\",\"mode\":\"{}\",\"filter\":\"{}\",\"count\":{},\"stride\":{},\"bits\":{},\"version\":{},\"level\":{},\"encode\":{}}}",
                c.name,
                c.mode,
                c.filter,
                c.count,
                c.stride,
                c.bits,
                c.version,
                c.level,
                c.raw.is_some()
            )
        })
        .collect();
    std::fs::write(
        dir.join("manifest.json"),
        format!("[{}]", manifest.join(",")),
    )
    .unwrap();
    for c in cases {
        if let Some(raw) = &c.raw {
            std::fs::write(dir.join(format!("{}.raw", c.name)), raw).unwrap();
        }
        if let Some(encoded) = &c.encoded {
            std::fs::write(dir.join(format!("{}.enc", c.name)), encoded).unwrap();
        }
    }
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/meshopt_reference.js");
    let output = Command::new("node")
        .arg(script)
        .arg(dir)
        .output()
        .expect("run node");
    assert!(
        output.status.success(),
        "meshopt_reference.js: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    cases
        .iter()
        .map(|c| {
            let read = |ext: &str| std::fs::read(dir.join(format!("{}.{ext}", c.name))).unwrap();
            (read("enc"), read("ref"))
        })
        .collect()
}

/// A small deterministic generator (xorshift64*), so every run tests the same streams.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    fn unit(&mut self) -> f32 {
        (self.next() >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// Element bytes whose lanes change by steps of every size the codec tells apart: none (zero
/// groups), within ±1 (2-bit codes), within ±7 (4-bit codes), any (whole bytes), with escapes
/// mixed in. Each run of 40 elements picks one kind per lane.
fn attribute_bytes(rng: &mut Rng, count: usize, stride: usize) -> Vec<u8> {
    let mut out = vec![0u8; count * stride];
    let mut lanes = vec![0u8; stride];
    for e in 0..count {
        for (k, lane) in lanes.iter_mut().enumerate() {
            let kind = (e / 40 + k) % 5;
            let r = rng.next();
            let step = match kind {
                0 => 0,
                1 => (r % 3) as u8,
                2 => (r % 15) as u8,
                3 => r as u8,
                _ => {
                    if r.is_multiple_of(8) {
                        (r >> 8) as u8
                    } else {
                        (r % 3) as u8
                    }
                }
            };
            *lane = lane.wrapping_add(step.wrapping_sub(if kind == 2 { 7 } else { 1 }));
            out[e * stride + k] = *lane;
        }
    }
    out
}

fn floats(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

fn index_bytes(indices: &[u32], stride: usize) -> Vec<u8> {
    indices
        .iter()
        .flat_map(|&i| {
            if stride == 2 {
                (i as u16).to_le_bytes().to_vec()
            } else {
                i.to_le_bytes().to_vec()
            }
        })
        .collect()
}

/// A grid's triangle list (the locality the codec is made for), with a run of random triangles
/// and an index above 2¹⁶ where the indices are 32-bit (explicit codes, long varints).
fn triangle_list(rng: &mut Rng, n: u32, wide: bool) -> Vec<u32> {
    let mut out = Vec::new();
    for y in 0..n {
        for x in 0..n {
            let v = y * (n + 1) + x;
            out.extend([v, v + 1, v + n + 1, v + 1, v + n + 2, v + n + 1]);
        }
    }
    let vertices = (n + 1) * (n + 1);
    for _ in 0..50 {
        let pick = |rng: &mut Rng| (rng.next() % u64::from(vertices)) as u32;
        out.extend([pick(rng), pick(rng), pick(rng)]);
    }
    if wide {
        out.extend([70_000, 3, 123_456]);
    }
    out
}

fn cases(rng: &mut Rng) -> Vec<Case> {
    let case = |name: String, mode, filter, count, stride, bits, raw| Case {
        name,
        mode,
        filter,
        count,
        stride,
        bits,
        version: 0,
        level: 2,
        raw: Some(raw),
        encoded: None,
    };
    let mut out = Vec::new();
    // Attributes: strides from 4 to 256; counts around the 16-element groups and the 256-element
    // blocks (a stride of 64 or more makes blocks shorter: 8192 / stride, in sixteens); in
    // both codec versions.
    for version in [0, 1] {
        for stride in [4, 8, 12, 20, 64, 100, 256] {
            for count in [1, 15, 16, 17, 255, 256, 257, 1000] {
                let raw = attribute_bytes(rng, count, stride);
                out.push(Case {
                    version,
                    ..case(
                        format!("attr-v{version}-{stride}-{count}"),
                        "ATTRIBUTES",
                        "NONE",
                        count,
                        stride,
                        0,
                        raw,
                    )
                });
            }
        }
        // Version 1's channel modes: 16-bit values that change smoothly (16-bit deltas) and
        // floats (XOR deltas).
        let count = 700;
        let shorts: Vec<u8> = (0..count * 4)
            .map(|i| ((i as f32 * 0.37).sin() * 20000.0) as i16 as u16)
            .flat_map(u16::to_le_bytes)
            .collect();
        let reals: Vec<f32> = (0..count * 3)
            .map(|i| (i as f32 * 0.01).cos() * 3.0 + rng.unit() * 1e-3)
            .collect();
        out.push(Case {
            version,
            ..case(
                format!("shorts-v{version}"),
                "ATTRIBUTES",
                "NONE",
                count,
                8,
                0,
                shorts,
            )
        });
        out.push(Case {
            version,
            ..case(
                format!("floats-v{version}"),
                "ATTRIBUTES",
                "NONE",
                count,
                12,
                0,
                floats(&reals),
            )
        });
    }
    // XOR deltas (version 1, level 3): floats that flip sign, and words whose top bits change.
    let count = 1000;
    let flips: Vec<f32> = (0..count * 3)
        .map(|i| if i % 2 == 1 { -1.0 } else { 1.0 } * (1.0 + (i % 5) as f32 * 1e-7))
        .collect();
    let tops: Vec<u8> = (0..count as u32)
        .flat_map(|i: u32| ((((i * 13) % 16) << 27) | 0x1234).to_le_bytes())
        .collect();
    for (name, stride, raw) in [("xor-floats", 12, floats(&flips)), ("xor-words", 4, tops)] {
        out.push(Case {
            version: 1,
            level: 3,
            ..case(
                name.to_string(),
                "ATTRIBUTES",
                "NONE",
                count,
                stride,
                0,
                raw,
            )
        });
    }
    // The colour filter (KHR only), 8- and 16-bit.
    for (stride, bits) in [(4, 8), (4, 6), (8, 12), (8, 16)] {
        let count = 300;
        let rgba: Vec<f32> = (0..count * 4).map(|_| rng.unit()).collect();
        out.push(Case {
            version: 1,
            ..case(
                format!("color-{stride}-{bits}"),
                "ATTRIBUTES",
                "COLOR",
                count,
                stride,
                bits,
                floats(&rgba),
            )
        });
    }
    // Filters on random unit vectors (w passed through), unit quaternions, and floats.
    for (stride, bits) in [(4, 8), (8, 12), (8, 16)] {
        let count = 500;
        let mut v = Vec::new();
        for _ in 0..count {
            let d = [rng.unit() - 0.5, rng.unit() - 0.5, rng.unit() - 0.5];
            let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt().max(1e-3);
            v.extend([
                d[0] / l,
                d[1] / l,
                d[2] / l,
                if rng.unit() < 0.5 { -1.0 } else { 1.0 },
            ]);
        }
        out.push(case(
            format!("oct-{stride}-{bits}"),
            "ATTRIBUTES",
            "OCTAHEDRAL",
            count,
            stride,
            bits,
            floats(&v),
        ));
    }
    for bits in [9, 12, 16] {
        let count = 500;
        let mut q = Vec::new();
        for _ in 0..count {
            let d = [0; 4].map(|_| rng.unit() - 0.5);
            let l = d.iter().map(|c| c * c).sum::<f32>().sqrt().max(1e-3);
            q.extend(d.map(|c| c / l));
        }
        out.push(case(
            format!("quat-{bits}"),
            "ATTRIBUTES",
            "QUATERNION",
            count,
            8,
            bits,
            floats(&q),
        ));
    }
    for bits in [10, 23] {
        let count = 400;
        let values: Vec<f32> = (0..count * 3)
            .map(|i| (rng.unit() - 0.5) * 10f32.powi(i as i32 % 7 - 3))
            .collect();
        out.push(case(
            format!("exp-{bits}"),
            "ATTRIBUTES",
            "EXPONENTIAL",
            count,
            12,
            bits,
            floats(&values),
        ));
    }
    // Triangles and other index lists, 16- and 32-bit.
    for stride in [2, 4] {
        let list = triangle_list(rng, 20, stride == 4);
        out.push(case(
            format!("tri-{stride}"),
            "TRIANGLES",
            "NONE",
            list.len(),
            stride,
            0,
            index_bytes(&list, stride),
        ));
        let mut lines: Vec<u32> = (0..300).flat_map(|i| [i, i + 1]).collect();
        lines.extend((0..40).map(|_| (rng.next() % 60_000) as u32));
        out.push(case(
            format!("idx-{stride}"),
            "INDICES",
            "NONE",
            lines.len(),
            stride,
            0,
            index_bytes(&lines, stride),
        ));
    }
    out
}

/// tessera's decoding of `case`'s stream.
fn decode(case: &Case, encoded: &[u8]) -> Vec<u8> {
    let compressed = Compressed {
        // The KHR extension reads both versions and every filter.
        extension: Extension::Khr,
        buffer: 0,
        byte_offset: 0,
        byte_length: encoded.len(),
        byte_stride: case.stride,
        count: case.count,
        mode: Mode::ALL
            .into_iter()
            .find(|m| m.name() == case.mode)
            .unwrap(),
        filter: Filter::ALL
            .into_iter()
            .find(|f| f.name() == case.filter)
            .unwrap(),
    };
    compressed
        .decode(encoded)
        .unwrap_or_else(|e| panic!("{}: {e}", case.name))
}

/// The largest difference between components of `size` bytes of `a` and `b`, each read by `value`.
fn largest_gap(a: &[u8], b: &[u8], value: impl Fn(&[u8]) -> i32, size: usize) -> i32 {
    a.chunks_exact(size)
        .zip(b.chunks_exact(size))
        .map(|(a, b)| (value(a) - value(b)).abs())
        .max()
        .unwrap_or(0)
}

/// Compares tessera's bytes with the reference's: exactly, or for the lossy filters
/// (octahedral, quaternion, colour) within one unit of each component (the specifications allow
/// one unit in the last place).
fn assert_same(case: &Case, ours: &[u8], reference: &[u8]) {
    assert_eq!(ours.len(), reference.len(), "{}", case.name);
    // The lossy filters' components: signed bytes or shorts (octahedral, quaternion), unsigned
    // ones (colour).
    let off_by = match (case.filter, case.stride) {
        ("OCTAHEDRAL", 4) => largest_gap(ours, reference, |c| i32::from(c[0] as i8), 1),
        ("COLOR", 4) => largest_gap(ours, reference, |c| i32::from(c[0]), 1),
        ("COLOR", _) => largest_gap(
            ours,
            reference,
            |c| i32::from(u16::from_le_bytes([c[0], c[1]])),
            2,
        ),
        ("OCTAHEDRAL" | "QUATERNION", _) => largest_gap(
            ours,
            reference,
            |c| i32::from(i16::from_le_bytes([c[0], c[1]])),
            2,
        ),
        _ => {
            if let Some(i) = ours.iter().zip(reference).position(|(a, b)| a != b) {
                panic!(
                    "{}: byte {i} is {:#04x}, meshoptimizer's decoder gives {:#04x}",
                    case.name, ours[i], reference[i]
                );
            }
            0
        }
    };
    assert!(off_by <= 1, "{}: off by {off_by}", case.name);
}

#[test]
fn tessera_decodes_what_meshoptimizer_encodes() {
    if !reference_available() {
        return;
    }
    let dir = ScratchDir::new("meshopt-reference");
    let cases = cases(&mut Rng(0x9e37_79b9_7f4a_7c15));
    let results = run_reference(&dir, &cases);
    for (case, (encoded, reference)) in cases.iter().zip(&results) {
        let ours = decode(case, encoded);
        assert_same(case, &ours, reference);
        // Lossless modes give back their input: attributes and index sequences exactly,
        // triangles each with its corners maybe rotated (the codec may start a triangle at
        // another corner; the winding stays).
        let raw = case.raw.as_deref().unwrap();
        match (case.mode, case.filter) {
            ("ATTRIBUTES", "NONE") | ("INDICES", _) => assert_eq!(ours, raw, "{}", case.name),
            ("TRIANGLES", _) => {
                let read = |b: &[u8]| -> Vec<u32> {
                    b.chunks_exact(case.stride)
                        .map(|c| match case.stride {
                            2 => u32::from(u16::from_le_bytes([c[0], c[1]])),
                            _ => u32::from_le_bytes([c[0], c[1], c[2], c[3]]),
                        })
                        .collect()
                };
                let (ours, raw) = (read(&ours), read(raw));
                for (t, (a, b)) in ours.chunks_exact(3).zip(raw.chunks_exact(3)).enumerate() {
                    let rotations = [[b[0], b[1], b[2]], [b[1], b[2], b[0]], [b[2], b[0], b[1]]];
                    assert!(
                        rotations.contains(&[a[0], a[1], a[2]]),
                        "{}: triangle {t}",
                        case.name
                    );
                }
            }
            _ => {}
        }
    }
    println!("{} streams decoded alike", cases.len());
}

fn asset(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/assets/meshopt")
        .join(name)
}

#[test]
fn gltfpacks_compressed_views_decode_as_meshoptimizer_decodes_them() {
    if !reference_available() {
        return;
    }
    let dir = ScratchDir::new("meshopt-gltfpack");
    let mut cases = Vec::new();
    for file in [
        "VertexColorTest.glb",
        "MetalRoughSpheresNoTextures.glb",
        "VertexColorTest-khr.glb",
    ] {
        let bytes = std::fs::read(asset(file)).unwrap();
        let container = buffers::container(&bytes).unwrap();
        let root = gltf::json::Root::from_slice(container.json).unwrap();
        let bin = container.bin.unwrap();
        for (view, extension, json) in compressed_views(&root) {
            let c = Compressed::from_json(extension, json).unwrap();
            let encoded = bin[c.byte_offset..c.byte_offset + c.byte_length].to_vec();
            cases.push(Case {
                name: format!("{}-view-{view}", file.trim_end_matches(".glb")),
                mode: c.mode.name(),
                filter: c.filter.name(),
                count: c.count,
                stride: c.byte_stride,
                bits: 0,
                version: 0,
                level: 2,
                raw: None,
                encoded: Some(encoded),
            });
        }
    }
    // Vertex colours, quantized positions and texture coordinates, octahedral normals, and
    // triangle lists of 108 and 36,621 indices; the KHR file's in version 1, its colours
    // through the colour filter.
    assert_eq!(cases.len(), 13);
    assert!(cases.iter().any(|c| c.filter == "OCTAHEDRAL"));
    assert!(cases.iter().any(|c| c.filter == "COLOR"));
    assert!(cases
        .iter()
        .any(|c| c.mode == "TRIANGLES" && c.count > 30_000));
    let results = run_reference(&dir, &cases);
    for (case, (encoded, reference)) in cases.iter().zip(&results) {
        assert_same(case, &decode(case, encoded), reference);
    }
    println!("{} compressed views decoded alike", cases.len());
}

/// Hostile values in a compressed view (its JSON and its bytes) are one-line errors naming the
/// view, never a panic and never an allocation the stream merely claims: the asset-generator
/// quad as gltfpack compresses it (tests/assets/meshopt/quad.gltf), edited.
#[test]
fn hostile_compressed_views_are_one_line_errors() {
    let dir = ScratchDir::new("meshopt-hostile");
    let json = std::fs::read_to_string(asset("quad.gltf")).unwrap();
    let bin = std::fs::read(asset("quad.bin")).unwrap();
    std::fs::write(dir.join("quad.bin"), &bin).unwrap();
    let options = tessera::scene::gltf_load::GltfOptions {
        tangents: tessera::geometry::tangents::TangentMethod::MikkTSpace,
        normal_format: tessera::scene::normal_source::StorageFormat::Rg8,
        toksvig: false,
    };
    let load = |json: &str| tessera::scene::gltf_load::load_bytes(json.as_bytes(), &dir, &options);
    let model = load(&json).expect("the quad loads");
    assert_eq!(model.primitives.len(), 1);
    assert_eq!(model.primitives[0].mesh.indices.len(), 6);
    let edits = [
        (
            "\"count\":4}",
            "\"count\":4000000000}",
            "decoded vertex and index data",
        ),
        (
            "\"count\":4}",
            "\"count\":5}",
            "count × byteStride is 40 bytes",
        ),
        ("\"byteLength\":60,", "\"byteLength\":600,", "past buffer 0"),
        (
            "\"mode\":\"ATTRIBUTES\"",
            "\"mode\":\"VERTICES\"",
            "mode \"VERTICES\"",
        ),
        (
            "\"byteStride\":8,\"mode\"",
            "\"byteStride\":6,\"mode\"",
            "byteStride 6",
        ),
        (
            "\"byteLength\":60,",
            "\"byteLength\":20,",
            "ATTRIBUTES stream ends",
        ),
        (
            "\"mode\":\"TRIANGLES\",\"count\":6",
            "\"mode\":\"TRIANGLES\",\"count\":7",
            "is 14 bytes",
        ),
    ];
    for (from, to, needle) in edits {
        assert!(json.contains(from), "{from}");
        let e = load(&json.replacen(from, to, 1)).unwrap_err().to_string();
        assert!(
            e.contains(needle) && !e.contains('\n'),
            "{from} → {to}: {e}"
        );
    }
    // Damaged streams: every truncation and thousands of byte flips of each compressed range
    // decode or fail, without a panic.
    let root = gltf::json::Root::from_str(&json).unwrap();
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let (mut decoded, mut refused) = (0, 0);
    for (_, extension, value) in compressed_views(&root) {
        let c = Compressed::from_json(extension, value).unwrap();
        let stream = &bin[c.byte_offset..c.byte_offset + c.byte_length];
        for len in 0..stream.len() {
            refused += usize::from(c.decode(&stream[..len]).is_err());
        }
        for _ in 0..3000 {
            let mut bytes = stream.to_vec();
            for _ in 0..1 + next() % 3 {
                let at = (next() % bytes.len() as u64) as usize;
                bytes[at] = next() as u8;
            }
            match c.decode(&bytes) {
                Ok(_) => decoded += 1,
                Err(_) => refused += 1,
            }
        }
    }
    println!("damaged streams: {decoded} decoded, {refused} refused");
}
