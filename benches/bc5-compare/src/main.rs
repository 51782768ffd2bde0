//! BC5 normal-map encoders side by side: tessera (fast default and high quality), texpresso and
//! intel_tex_2, on four procedural 1024² maps of different character. Prints a markdown table of
//! angular error (source unit normal vs decoded, z-rebuilt, renormalised normal) and single-thread
//! throughput. Every encoder's output is decoded by the same spec-exact BC4 decoder, and that decoder
//! is cross-checked against texpresso's.
//!
//! Speed is measured side by side: every round runs every encoder once on the same map, in turn,
//! and the table gives each encoder's median over the rounds and the spread (min–max), so a noisy
//! neighbour on a shared machine hits all of them alike.
//!
//! Run: `cargo run --release` in this directory. Optional args: map size (default 1024), rounds
//! (default 7).

use std::time::{Duration, Instant};

use glam::Vec3;
use tessera::texture::bc4::{self, Effort};
use tessera::texture::{
    angular_error, bc5, builtin, rebuild_normal, rg8, rg_psnr, AngularStats, Bc5Quality,
};

struct Row {
    map: &'static str,
    encoder: &'static str,
    stats: AngularStats,
    psnr: f64,
    /// Median, fastest and slowest round in Mpix/s.
    mpix_s: Option<(f64, f64, f64)>,
}

/// The previous default encoder, one block at a time with SIMD across its 16 texels: BC4's
/// `Effort::FAST` search per channel (public pieces of `tessera::texture::bc4`), kept here as the
/// baseline the batched encoder is measured against.
fn per_block_fast(size: u32, normals: &[Vec3]) -> Vec<u8> {
    let (bw, bh) = bc5::block_dims(size, size);
    let mut out = Vec::with_capacity(bw as usize * bh as usize * bc5::BLOCK_BYTES);
    for by in 0..bh {
        for bx in 0..bw {
            let (mut tx, mut ty, mut wx, mut wy) = ([0.0f32; 16], [0.0; 16], [0.0; 16], [0.0; 16]);
            for i in 0..16u32 {
                let x = (bx * 4 + (i & 3)).min(size - 1);
                let y = (by * 4 + (i >> 2)).min(size - 1);
                let n = normals[(y * size + x) as usize];
                let k = i as usize;
                tx[k] = bc5::to_code_units(n.x);
                ty[k] = bc5::to_code_units(n.y);
                let inv_z2 = 1.0 / (n.z * n.z).max(0.05);
                wx[k] = 1.0 + n.x * n.x * inv_z2;
                wy[k] = 1.0 + n.y * n.y * inv_z2;
            }
            let fx = bc4::fit_block(&tx, &wx, Effort::FAST);
            let fy = bc4::fit_block(&ty, &wy, Effort::FAST);
            out.extend_from_slice(&bc4::pack_fit(&tx, &fx));
            out.extend_from_slice(&bc4::pack_fit(&ty, &fy));
        }
    }
    out
}

/// An encoder under test: a name and a closure producing its BC5 bytes.
type Encoder<'a> = (&'static str, Box<dyn Fn() -> Vec<u8> + 'a>);

/// Runs every encoder once per round, in turn, for `rounds` rounds; returns each one's output and
/// its round times sorted.
fn interleaved(encoders: &[Encoder], rounds: usize) -> Vec<(Vec<u8>, Vec<Duration>)> {
    let mut results: Vec<(Vec<u8>, Vec<Duration>)> = encoders
        .iter()
        .map(|(_, f)| (f(), Vec::new())) // warm-up, and the output that is measured
        .collect();
    for _ in 0..rounds {
        for ((_, f), (_, times)) in encoders.iter().zip(&mut results) {
            let t = Instant::now();
            std::hint::black_box(f());
            times.push(t.elapsed());
        }
    }
    for (_, times) in &mut results {
        times.sort();
    }
    results
}

/// One encoder's name, its encoded level, and its timed rounds (none for the untimed ones).
type EncoderRun = (&'static str, Vec<u8>, Option<Vec<Duration>>);

/// `profile MAP SIZE new|old CALLS`: one encoder only, for `perf record` or callgrind. Prints
/// the rate, an FNV-1a hash of the encoded level and its angular errors (mean, p99, max), so a
/// change meant for speed shows at once whether it kept the bytes, and if not, what it cost.
fn profile(args: &[String]) -> Result<(), Box<dyn std::error::Error>> {
    let map_name = args.first().map_or("bumps", String::as_str);
    let size: u32 = args.get(1).map_or(Ok(1024), |s| s.parse())?;
    let which = args.get(2).map_or("new", String::as_str);
    let calls: u32 = args.get(3).map_or(Ok(1), |s| s.parse())?;
    let map = builtin(map_name, size)?;
    let start = Instant::now();
    let mut bytes = Vec::new();
    for _ in 0..calls {
        let out = match which {
            "old" => per_block_fast(size, &map.texels),
            _ => bc5::encode_with_threads(size, size, &map.texels, Bc5Quality::Fast, 1)?,
        };
        bytes = std::hint::black_box(out);
    }
    let mpix = f64::from(size) * f64::from(size) * f64::from(calls) / 1e6;
    // FNV-1a of the encoded level: a change meant only for speed must leave it as it was.
    let fnv = bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    });
    let rate = mpix / start.elapsed().as_secs_f64();
    let e = angular_error(&map.texels, &bc5::decode_xy(size, size, &bytes)?);
    println!(
        "{which} on {map_name} {size}²: {rate:.1} Mpix/s, bytes {fnv:016x}, error mean {:.4} p99 {:.4} max {:.3}",
        e.mean, e.p99, e.max
    );
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("profile") {
        return profile(&args[1..]);
    }
    let size: u32 = match args.first() {
        Some(s) => s.parse()?,
        None => 1024,
    };
    let rounds: usize = match args.get(1) {
        Some(s) => s.parse()?,
        None => 7,
    };
    let pixels = f64::from(size) * f64::from(size);
    let mut rows = Vec::new();
    let mut decoder_max_diff = 0i32;
    let mut decoder_exact_when_truncating = true;

    for map_name in ["smooth", "high-frequency", "hard-edged", "bumps"] {
        let map = builtin(map_name, size)?;
        // The peers take bytes: RG8 rounded to nearest, the best 8-bit input they can get.
        let rg = rg8::encode(&map.texels);
        let rgba: Vec<u8> = rg
            .chunks_exact(2)
            .flat_map(|p| [p[0], p[1], 0, 255])
            .collect();

        rows.push(Row {
            map: map_name,
            encoder: "RG8 (uncompressed reference)",
            stats: angular_error(&map.texels, &rg8::decode(&rg)),
            psnr: rg_psnr(&map.texels, &rg8::decode(&rg)),
            mpix_s: None,
        });

        // Same bytes the peers get, so the search itself is compared on equal input.
        let from_bytes: Vec<_> = rg8::decode(&rg)
            .iter()
            .map(|&[x, y]| rebuild_normal(x, y))
            .collect();
        let texels = &map.texels;
        let timed: Vec<Encoder> = vec![
            (
                "tessera (default)",
                Box::new(|| {
                    bc5::encode_with_threads(size, size, texels, Bc5Quality::Fast, 1).unwrap()
                }),
            ),
            (
                "tessera (previous default, per block)",
                Box::new(|| per_block_fast(size, texels)),
            ),
            (
                "tessera (default, 8-bit RG input)",
                Box::new(|| {
                    bc5::encode_with_threads(size, size, &from_bytes, Bc5Quality::Fast, 1).unwrap()
                }),
            ),
            (
                "texpresso 2.0",
                Box::new(|| {
                    let mut out = vec![
                        0u8;
                        texpresso::Format::Bc5
                            .compressed_size(size as usize, size as usize)
                    ];
                    texpresso::Format::Bc5.compress(
                        &rgba,
                        size as usize,
                        size as usize,
                        texpresso::Params::default(),
                        &mut out,
                    );
                    out
                }),
            ),
            (
                "intel_tex_2 0.5",
                Box::new(|| {
                    intel_tex_2::bc5::compress_blocks(&intel_tex_2::RgSurface {
                        data: &rg,
                        width: size,
                        height: size,
                        stride: size * 2,
                    })
                }),
            ),
        ];
        let mut outputs: Vec<EncoderRun> = timed
            .iter()
            .zip(interleaved(&timed, rounds))
            .map(|((name, _), (data, times))| (*name, data, Some(times)))
            .collect();
        // High quality is far slower: one untimed run, for its error figures only.
        let hq = bc5::encode(size, size, &map.texels, Bc5Quality::High)?;
        outputs.insert(3, ("tessera (high quality)", hq, None));

        for (name, data, times) in outputs {
            let xy = bc5::decode_xy(size, size, &data)?;
            // Cross-check our decoder against texpresso's (which truncates instead of rounding).
            let ours = bc5::decode_u8(size, size, &data)?;
            let mut theirs = vec![0u8; size as usize * size as usize * 4];
            texpresso::Format::Bc5.decompress(&data, size as usize, size as usize, &mut theirs);
            for (a, b) in ours.iter().zip(theirs.chunks_exact(4)) {
                for c in 0..2 {
                    decoder_max_diff =
                        decoder_max_diff.max((i32::from(a[c]) - i32::from(b[c])).abs());
                }
            }
            let unorm = bc5::decode_unorm(size, size, &data)?;
            for (a, b) in unorm.iter().zip(theirs.chunks_exact(4)) {
                for c in 0..2 {
                    if (a[c] * 255.0 + 1e-3).floor() as i32 != i32::from(b[c]) {
                        decoder_exact_when_truncating = false;
                    }
                }
            }
            rows.push(Row {
                map: map_name,
                encoder: name,
                stats: angular_error(&map.texels, &xy),
                psnr: rg_psnr(&map.texels, &xy),
                mpix_s: times.map(|t| {
                    let rate = |d: Duration| pixels / d.as_secs_f64() / 1e6;
                    (rate(t[t.len() / 2]), rate(t[0]), rate(t[t.len() - 1]))
                }),
            });
        }
    }

    println!("BC5 normal-map encoders, {size}×{size} procedural maps, single thread, angular error in degrees;");
    println!("speed: median of {rounds} interleaved rounds (slowest–fastest round)\n");
    println!("| map | encoder | mean | RMS | p99 | max | RG PSNR (dB) | Mpix/s |");
    println!("|---|---|---:|---:|---:|---:|---:|---:|");
    for r in &rows {
        let speed = r.mpix_s.map_or("–".to_string(), |(median, fast, slow)| {
            format!("{median:.1} ({slow:.0}–{fast:.0})")
        });
        println!(
            "| {} | {} | {:.4} | {:.4} | {:.4} | {:.3} | {:.2} | {} |",
            r.map, r.encoder, r.stats.mean, r.stats.rms, r.stats.p99, r.stats.max, r.psnr, speed
        );
    }
    println!(
        "\nDecoder cross-check vs texpresso: max byte difference {decoder_max_diff}; identical after truncation: {decoder_exact_when_truncating}"
    );
    Ok(())
}
