//! Integration tests of the CPU normal-map pipeline: BC4/BC5 against the spec, encoder error bounds,
//! mips, sizes that are not multiples of 4, KTX2 round trips and every malformed KTX2 we refuse.

use glam::Vec3;
use image::{DynamicImage, GrayAlphaImage, GrayImage, RgbImage};
use tessera::texture::bc4::{self, Effort};
use tessera::texture::metrics::angle_deg;
use tessera::texture::{
    angular_error, bc5, builtin, ktx2, ktx2_read, rebuild_normal, rg8, Bc5Quality, DecodeOptions,
    Ktx2Error, MipChain, NormalFormat, NormalMap, NormalTexture, TextureError,
};

// ---------------------------------------------------------------- BC4 decoder vs the spec, by hand

/// Codes 0,1,…,7 for texels 0–7 and 7,6,…,0 for texels 8–15, packed by hand: 3 bits per texel,
/// little-endian. Texels 0–7 = octal 76543210 = 0xFAC688; texels 8–15 = octal 01234567 = 0x053977.
const INDEX_BYTES: [u8; 6] = [0x88, 0xC6, 0xFA, 0x77, 0x39, 0x05];
const CODES: [usize; 16] = [0, 1, 2, 3, 4, 5, 6, 7, 7, 6, 5, 4, 3, 2, 1, 0];

fn block(e0: u8, e1: u8) -> [u8; 8] {
    let mut b = [e0, e1, 0, 0, 0, 0, 0, 0];
    b[2..].copy_from_slice(&INDEX_BYTES);
    b
}

#[test]
fn bc4_eight_value_mode_by_hand() {
    // e0 = 200 > e1 = 100: codes 2..7 are (6·200+100)/7, (5·200+2·100)/7, … (200+6·100)/7.
    let expected: [f32; 8] = [
        200.0,
        100.0,
        1300.0 / 7.0,
        1200.0 / 7.0,
        1100.0 / 7.0,
        1000.0 / 7.0,
        900.0 / 7.0,
        800.0 / 7.0,
    ];
    let bytes: [u8; 8] = [200, 100, 186, 171, 157, 143, 129, 114];
    let b = block(200, 100);
    let f = bc4::decode_block(&b);
    let u = bc4::decode_block_u8(&b);
    for i in 0..16 {
        assert!(
            (f[i] - expected[CODES[i]] / 255.0).abs() < 1e-6,
            "texel {i}: {}",
            f[i] * 255.0
        );
        assert_eq!(u[i], bytes[CODES[i]], "texel {i}");
    }
}

#[test]
fn bc4_six_value_mode_by_hand() {
    // e0 = 50 ≤ e1 = 150: codes 2..5 are (4·50+150)/5 = 70, 90, 110, 130; code 6 = 0, code 7 = 255.
    let expected: [f32; 8] = [50.0, 150.0, 70.0, 90.0, 110.0, 130.0, 0.0, 255.0];
    let b = block(50, 150);
    let f = bc4::decode_block(&b);
    let u = bc4::decode_block_u8(&b);
    for i in 0..16 {
        assert!(
            (f[i] - expected[CODES[i]] / 255.0).abs() < 1e-6,
            "texel {i}"
        );
        assert_eq!(u[i], expected[CODES[i]] as u8, "texel {i}");
    }
    // Exact 0.0 and 1.0, not 0/255-ish approximations.
    assert_eq!(f[6], 0.0);
    assert_eq!(f[7], 1.0);
}

#[test]
fn bc4_equal_endpoints_are_six_value_mode() {
    // e0 == e1 is the "e0 ≤ e1" mode: interpolants collapse to e0, but 6 and 7 still give 0 and 255.
    let b = block(77, 77);
    let u = bc4::decode_block_u8(&b);
    assert_eq!(&u[..8], &[77, 77, 77, 77, 77, 77, 0, 255]);
    // Fractional interpolants round to nearest: (4·1 + 2)/5 = 1.2 → 1, (1 + 4·2)/5 = 1.8 → 2.
    let u = bc4::decode_block_u8(&block(1, 2));
    assert_eq!(&u[2..6], &[1, 1, 2, 2]);
}

// ------------------------------------------------------------------ encoder error bounds, per block

fn n(x: f32, y: f32) -> Vec3 {
    let z = (1.0 - x * x - y * y).max(0.0).sqrt();
    Vec3::new(x, y, z)
}

fn block_error(src: &[Vec3; 16], q: Bc5Quality) -> tessera::texture::AngularStats {
    let b = bc5::encode_block(src, q);
    let xy = bc5::decode_xy(4, 4, &b).unwrap();
    angular_error(src, &xy)
}

fn max_angle(src: &[Vec3; 16], q: Bc5Quality) -> f64 {
    block_error(src, q).max
}

#[test]
fn flat_block_is_near_exact() {
    let src = [n(0.3, -0.2); 16];
    // Sub-byte interpolants reach a flat fractional target to 1/14 of a code: ≈ 0.03°.
    assert!(max_angle(&src, Bc5Quality::Fast) < 0.05);
    // RG8 can only do half a byte step, ≈ 0.2°: compression beats plain bytes on flat data.
    let rg = rg8::decode(&rg8::encode(&src));
    assert!(angular_error(&src, &rg).max > 0.05);
}

#[test]
fn gradient_block_error_bound() {
    // x sweeps 0.2 across the block (≈ 11.5° of tilt), y a little: 16 distinct values, 8 codes. Half
    // a palette step is 0.2/7/2 in x ≈ 0.82°; a least-squares fit of a ramp does better than that.
    let src: [Vec3; 16] =
        core::array::from_fn(|i| n(-0.1 + 0.2 * i as f32 / 15.0, 0.05 * (i / 4) as f32));
    let fast = max_angle(&src, Bc5Quality::Fast);
    assert!(fast < 0.7, "{fast}");
    // High quality minimises the summed squared angle, so compare RMS, not the worst texel.
    assert!(
        block_error(&src, Bc5Quality::High).rms <= block_error(&src, Bc5Quality::Fast).rms + 1e-9
    );
}

#[test]
fn hard_edge_block_hits_both_sides() {
    // Two directions 60° apart: the endpoints land on them, so only endpoint rounding is left.
    let (a, b) = (n(-0.5, 0.0), n(0.5, 0.1));
    let src: [Vec3; 16] = core::array::from_fn(|i| if i % 4 < 2 { a } else { b });
    let e = max_angle(&src, Bc5Quality::Fast);
    assert!(e < 0.3, "{e}");
}

#[test]
fn hard_edge_endpoints_widen_past_the_edges_values() {
    // x = ±0.5 is 63.75 and 191.25 in code units. Endpoints on them round to 64 and 191, a
    // quarter code off on every texel; endpoints widened past them (38, 217: interpolants 1 and
    // 6 at 63.57 and 191.43) come within 0.18. The widened palette must be tried, and taken.
    let (a, b) = (n(-0.5, 0.0), n(0.5, 0.1));
    let src: [Vec3; 16] = core::array::from_fn(|i| if i % 4 < 2 { a } else { b });
    let block = bc5::encode_block(&src, Bc5Quality::Fast);
    // The x channel's BC4 half: 8-value mode (e0 > e1), e0 the high endpoint.
    assert_eq!((block[0], block[1]), (217, 38));
    let x = bc5::decode_xy(4, 4, &block).unwrap();
    for (d, s) in x.iter().zip(&src) {
        assert!(
            ((d[0] - s.x) * 127.5).abs() < 0.19,
            "{} against {}",
            d[0],
            s.x
        );
    }
}

#[test]
fn full_range_block_within_half_a_palette_step() {
    // BC4 alone, unweighted, targets 0..255: every texel within half the widest palette step.
    let t: [f32; 16] = core::array::from_fn(|i| 255.0 * i as f32 / 15.0);
    let d = bc4::decode_block(&bc4::encode_block(&t, &[1.0; 16], Effort::FAST));
    for i in 0..16 {
        assert!(
            (d[i] * 255.0 - t[i]).abs() <= 255.0 / 7.0 / 2.0,
            "texel {i}: {} vs {}",
            d[i] * 255.0,
            t[i]
        );
    }
    // BC5 across both rims (x from −1 to 1): the angular weights spend precision near the rims,
    // where a small error in x is a large tilt; the worst texel stays within a coarse bound.
    let src: [Vec3; 16] = core::array::from_fn(|i| n(-1.0 + 2.0 * i as f32 / 15.0, 0.0));
    let b = bc5::encode_block(&src, Bc5Quality::Fast);
    let xy = bc5::decode_xy(4, 4, &b).unwrap();
    let e = angular_error(&src, &xy);
    assert!(e.max < 12.0 && e.mean < 5.0, "{e:?}");
    assert!(xy.iter().all(|d| d[1].abs() < 1.0 / 255.0));
}

#[test]
fn narrow_byte_valued_block_is_lossless() {
    // A decoded 8-bit map: integer targets 155, 156, 157. Endpoints 155 and 157 put 156 between
    // palette entries (155 + 2k/7), and least squares settles there; only a palette stepping by
    // exactly one code (155..162) reproduces every value exactly.
    let t: [f32; 16] = core::array::from_fn(|i| (155 + i * 3 / 16) as f32);
    let b = bc4::encode_block(&t, &[1.0; 16], Effort::FAST);
    let d = bc4::decode_block(&b);
    for i in 0..16 {
        assert!(
            (d[i] * 255.0 - t[i]).abs() < 1e-4,
            "texel {i}: {} vs {}",
            d[i] * 255.0,
            t[i]
        );
    }
}

#[test]
fn narrow_byte_valued_normals_encode_losslessly() {
    // The same through the default BC5 encoder, from an 8-bit map decoded to unit normals (red
    // 155..157, green 128): the bytes come back exactly.
    let red = |i: usize| (155 + i * 3 / 16) as u8;
    let unit = |v: u8| 2.0 * f32::from(v) / 255.0 - 1.0;
    let src: [Vec3; 16] = core::array::from_fn(|i| rebuild_normal(unit(red(i)), unit(128)));
    let b = bc5::encode_block(&src, Bc5Quality::Fast);
    let decoded = bc5::decode_u8(4, 4, &b).unwrap();
    for (i, rg) in decoded.iter().enumerate() {
        assert_eq!(*rg, [red(i), 128], "texel {i}");
    }
}

/// The plain min/max encoder every BC4 tutorial starts with, to check the search improves on it.
fn min_max_error(t: &[f32; 16]) -> f32 {
    let lo = t.iter().cloned().fold(f32::MAX, f32::min).round();
    let hi = t.iter().cloned().fold(f32::MIN, f32::max).round();
    let hi = if hi <= lo { lo + 1.0 } else { hi };
    t.iter()
        .map(|&v| {
            let j = ((v - lo) / (hi - lo) * 7.0).round().clamp(0.0, 7.0);
            let d = lo + (hi - lo) * j / 7.0 - v;
            d * d
        })
        .sum()
}

#[test]
fn bc4_search_beats_min_max() {
    // Deterministic pseudo-random blocks (a small LCG) with varied spreads.
    let mut seed = 12345u32;
    let mut rnd = || {
        seed = seed.wrapping_mul(1664525).wrapping_add(1013904223);
        (seed >> 8) as f32 / (1u32 << 24) as f32
    };
    let (mut ours, mut theirs) = (0.0f32, 0.0f32);
    for k in 0..200 {
        let (base, spread) = (rnd() * 200.0, 5.0 + 50.0 * (k % 5) as f32);
        let t: [f32; 16] = core::array::from_fn(|_| (base + rnd() * spread).min(255.0));
        let b = bc4::encode_block(&t, &[1.0; 16], Effort::FAST);
        let d = bc4::decode_block(&b);
        let e: f32 = (0..16).map(|i| (d[i] * 255.0 - t[i]).powi(2)).sum();
        let mm = min_max_error(&t);
        assert!(e <= mm + 1e-2, "block {k}: {e} > min/max {mm}");
        ours += e;
        theirs += mm;
    }
    // Least squares should buy a clear margin overall, not just a tie.
    assert!(ours < 0.8 * theirs, "{ours} vs {theirs}");
}

#[test]
fn high_quality_is_not_worse_on_a_busy_map() {
    let map = builtin("high-frequency", 64).unwrap();
    let fast = bc5::encode(64, 64, &map.texels, Bc5Quality::Fast).unwrap();
    let high = bc5::encode(64, 64, &map.texels, Bc5Quality::High).unwrap();
    let ef = angular_error(&map.texels, &bc5::decode_xy(64, 64, &fast).unwrap());
    let eh = angular_error(&map.texels, &bc5::decode_xy(64, 64, &high).unwrap());
    assert!(eh.mean < ef.mean && eh.rms < ef.rms, "{eh:?} vs {ef:?}");
}

// ------------------------------------------------------------------------------------------ mips

#[test]
fn mip_of_known_two_by_two() {
    let a = Vec3::new(1.0, 0.0, 1.0).normalize();
    let b = Vec3::new(-1.0, 0.0, 1.0).normalize();
    let map = NormalMap::from_texels(2, 2, vec![a, b, Vec3::Z, Vec3::Z]).unwrap();
    let chain = MipChain::build(&map);
    assert_eq!(chain.levels.len(), 2);
    let top = &chain.levels[1];
    assert_eq!((top.width, top.height), (1, 1));
    // Mean = (0, 0, (2·√½ + 2)/4): straight up, length (2 + √2)/4 ≈ 0.8536.
    assert!(
        (top.lengths[0] - (2.0 + 2f32.sqrt()) / 4.0).abs() < 1e-6,
        "{}",
        top.lengths[0]
    );
    assert!((top.normals[0] - Vec3::Z).length() < 1e-6);
}

#[test]
fn mip_lengths_average_the_whole_footprint() {
    // One 2×2 quadrant of a 4×4 holds opposing tilts, the rest is flat: the 1×1 level's length must
    // be the mean over all 16 base normals, (2·√½ + 14)/16, not the average of renormalised children.
    let a = Vec3::new(1.0, 0.0, 1.0).normalize();
    let b = Vec3::new(-1.0, 0.0, 1.0).normalize();
    let mut t = vec![Vec3::Z; 16];
    t[0] = a;
    t[1] = b;
    let chain = MipChain::build(&NormalMap::from_texels(4, 4, t).unwrap());
    let top = &chain.levels[2];
    let expected = (2.0 * 0.5f32.sqrt() + 14.0) / 16.0;
    assert!(
        (top.lengths[0] - expected).abs() < 1e-6,
        "{} vs {expected}",
        top.lengths[0]
    );
}

#[test]
fn mips_are_unit_down_to_one_texel_on_odd_sizes() {
    let map = wavy(17, 9);
    let chain = MipChain::build(&map);
    let dims: Vec<(u32, u32)> = chain.levels.iter().map(|l| (l.width, l.height)).collect();
    assert_eq!(dims, [(17, 9), (8, 4), (4, 2), (2, 1), (1, 1)]);
    for l in &chain.levels {
        assert_eq!(l.normals.len(), (l.width * l.height) as usize);
        for (n, len) in l.normals.iter().zip(&l.lengths) {
            assert!((n.length() - 1.0).abs() < 1e-5);
            assert!((0.0..=1.0 + 1e-6).contains(len));
        }
    }
    // The wavy map disagrees with itself, so the coarsest level must report a length below 1.
    assert!(chain.levels[4].lengths[0] < 0.999);
}

// ------------------------------------------------------------------------- sizes and edge padding

/// A non-square analytic map with varied directions.
fn wavy(w: u32, h: u32) -> NormalMap {
    let texels = (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f32, (i / w) as f32);
            Vec3::new((x * 0.7).sin() * 0.5, (y * 1.3).cos() * 0.4, 1.0).normalize()
        })
        .collect();
    NormalMap::from_texels(w, h, texels).unwrap()
}

#[test]
fn odd_sizes_encode_and_decode() {
    for (w, h) in [(1, 1), (2, 2), (5, 3), (4, 4), (17, 9)] {
        let map = wavy(w, h);
        let data = bc5::encode(w, h, &map.texels, Bc5Quality::Fast).unwrap();
        assert_eq!(
            data.len(),
            (w.div_ceil(4) * h.div_ceil(4) * 16) as usize,
            "{w}x{h}"
        );
        let xy = bc5::decode_xy(w, h, &data).unwrap();
        assert_eq!(xy.len(), (w * h) as usize);
        let e = angular_error(&map.texels, &xy);
        // The wavy map tilts up to ~30° between neighbours; garbage padding would show tens of degrees.
        assert!(e.max < 5.0, "{w}x{h}: {e:?}");

        for format in [NormalFormat::Rg8, NormalFormat::Bc5] {
            let tex =
                NormalTexture::from_mips(&MipChain::build(&map), format, Bc5Quality::Fast).unwrap();
            for level in 0..tex.levels.len() {
                let (lw, lh) = tex.level_size(level);
                assert_eq!(
                    tex.decode_level_xy(level).unwrap().len(),
                    (lw * lh) as usize
                );
            }
        }
    }
    // A wrong-sized buffer is an error, not a panic.
    assert!(bc5::decode_xy(5, 3, &[0u8; 16]).is_err());
    assert!(bc5::encode(5, 3, &[Vec3::Z; 14], Bc5Quality::Fast).is_err());
}

#[test]
fn rebuild_handles_overshoot() {
    // Quantised (x, y) outside the unit disc rebuild to a rim normal, not NaN.
    let n = rebuild_normal(0.8, 0.8);
    assert!((n.length() - 1.0).abs() < 1e-6 && n.z == 0.0);
    assert!(angle_deg(n, Vec3::new(1.0, 1.0, 0.0).normalize()) < 1e-3);
}

// -------------------------------------------------------------------------------- image decoding

#[test]
fn non_rgb_images_are_rejected() {
    let grey = DynamicImage::ImageLuma8(GrayImage::new(4, 4));
    let grey_alpha = DynamicImage::ImageLumaA8(GrayAlphaImage::new(4, 4));
    for img in [grey, grey_alpha] {
        let err = NormalMap::from_image(&img, DecodeOptions::default()).unwrap_err();
        assert!(matches!(err, TextureError::NotRgb(_)), "{err}");
        assert!(err.to_string().contains("RGB"));
    }
    let rgb = DynamicImage::ImageRgb8(RgbImage::from_pixel(3, 2, image::Rgb([128, 128, 255])));
    let m = NormalMap::from_image(&rgb, DecodeOptions::default()).unwrap();
    assert_eq!((m.width, m.height), (3, 2));
    let small = DecodeOptions {
        max_dimension: 2,
        ..Default::default()
    };
    assert!(matches!(
        NormalMap::from_image(&rgb, small),
        Err(TextureError::TooLarge { .. })
    ));
    let empty = DynamicImage::ImageRgb8(RgbImage::new(0, 5));
    assert!(matches!(
        NormalMap::from_image(&empty, DecodeOptions::default()),
        Err(TextureError::ZeroSize { .. })
    ));
}

// ------------------------------------------------------------------------------------------ KTX2

fn sample_texture(format: NormalFormat) -> NormalTexture {
    NormalTexture::from_mips(&MipChain::build(&wavy(17, 9)), format, Bc5Quality::Fast).unwrap()
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(b[at..at + 4].try_into().unwrap())
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(b[at..at + 8].try_into().unwrap())
}

#[test]
fn ktx2_round_trip_and_layout() {
    for (format, vk, model, align) in [
        (NormalFormat::Rg8, 16, 1, 4),
        (NormalFormat::Bc5, 141, 132, 16),
    ] {
        let tex = sample_texture(format);
        let file = ktx2::write(&tex).unwrap();
        assert_eq!(ktx2_read::read(&file).unwrap(), tex);

        assert_eq!(&file[..12], &ktx2::IDENTIFIER);
        assert_eq!(u32_at(&file, 12), vk);
        assert_eq!(u32_at(&file, 16), 1, "typeSize");
        assert_eq!((u32_at(&file, 20), u32_at(&file, 24)), (17, 9));
        assert_eq!(u32_at(&file, 40), 5, "levelCount");
        assert_eq!(u32_at(&file, 44), 0, "supercompression");
        // Smallest level first in the file: offsets fall as the level index rises.
        let offsets: Vec<u64> = (0..5).map(|l| u64_at(&file, 80 + 24 * l)).collect();
        assert!(offsets.windows(2).all(|w| w[0] > w[1]), "{offsets:?}");
        assert!(offsets.iter().all(|o| o % align == 0));
        // DFD: total size, basic block header, colour model / BT.709 / linear, two samples R then G.
        let dfd = u32_at(&file, 48) as usize;
        assert_eq!(u32_at(&file, 52), 60);
        assert_eq!(u32_at(&file, dfd), 60);
        assert_eq!(u32_at(&file, dfd + 8), 2 | (56 << 16));
        assert_eq!(u32_at(&file, dfd + 12), model | (1 << 8) | (1 << 16));
        let (red, green) = (u32_at(&file, dfd + 28), u32_at(&file, dfd + 44));
        assert_eq!((red >> 24, green >> 24), (0, 1), "channel ids");
        if format == NormalFormat::Bc5 {
            assert_eq!(u32_at(&file, dfd + 16), 3 | (3 << 8), "4×4 blocks");
            assert_eq!(u32_at(&file, dfd + 20), 16, "bytesPlane0");
        }
    }
}

fn expect_err(file: &[u8], what: &str) -> Ktx2Error {
    let err = match ktx2_read::read(file) {
        Ok(_) => panic!("{what}: accepted a malformed file"),
        Err(e) => e,
    };
    let msg = err.to_string();
    assert!(!msg.is_empty() && !msg.contains('\n'), "{what}: {msg:?}");
    err
}

fn put_u32(b: &mut [u8], at: usize, v: u32) {
    b[at..at + 4].copy_from_slice(&v.to_le_bytes());
}

fn put_u64(b: &mut [u8], at: usize, v: u64) {
    b[at..at + 8].copy_from_slice(&v.to_le_bytes());
}

#[test]
fn ktx2_rejects_malformed_files() {
    let good = ktx2::write(&sample_texture(NormalFormat::Bc5)).unwrap();

    let mut f = good.clone();
    f[1] = b'Q';
    assert_eq!(expect_err(&f, "identifier"), Ktx2Error::BadIdentifier);

    // Every truncation, at every byte, is an error.
    for cut in 0..good.len() {
        expect_err(&good[..cut], "truncated");
    }
    assert!(matches!(
        expect_err(&good[..60], "header"),
        Ktx2Error::Truncated { .. }
    ));

    let mut f = good.clone();
    put_u32(&mut f, 12, 37); // VK_FORMAT_R8G8B8A8_UNORM
    assert_eq!(expect_err(&f, "format"), Ktx2Error::UnsupportedFormat(37));

    let mut f = good.clone();
    put_u32(&mut f, 40, 6); // 17×9 has at most 5 levels
    assert!(matches!(
        expect_err(&f, "level count"),
        Ktx2Error::LevelCount {
            count: 6,
            max: 5,
            ..
        }
    ));

    let mut f = good.clone();
    put_u32(&mut f, 20, 0);
    assert!(matches!(
        expect_err(&f, "zero width"),
        Ktx2Error::ZeroSize { .. }
    ));

    let mut f = good.clone();
    put_u64(&mut f, 80 + 8, 0);
    put_u64(&mut f, 80 + 16, 0);
    assert!(matches!(
        expect_err(&f, "zero level"),
        Ktx2Error::LevelSize { got: 0, .. }
    ));

    let mut f = good.clone();
    put_u64(&mut f, 80, good.len() as u64); // level 0 starts at end of file
    assert!(matches!(
        expect_err(&f, "lying offset"),
        Ktx2Error::OutOfBounds { .. }
    ));

    let mut f = good.clone();
    put_u64(&mut f, 80, u64::MAX - 15); // 16-aligned, and offset + length wraps
    assert!(matches!(expect_err(&f, "overflow"), Ktx2Error::Overflow(_)));

    let mut f = good.clone();
    put_u64(&mut f, 80, u64_at(&good, 80) + 4);
    assert!(matches!(
        expect_err(&f, "misaligned"),
        Ktx2Error::Misaligned { .. }
    ));

    let mut f = good.clone();
    put_u32(&mut f, 48, u32::MAX - 10); // dfd offset
    assert!(matches!(
        expect_err(&f, "dfd offset"),
        Ktx2Error::OutOfBounds { .. }
    ));

    let mut f = good.clone();
    put_u32(&mut f, 60, 1 << 30); // kvd length
    assert!(matches!(
        expect_err(&f, "kvd length"),
        Ktx2Error::OutOfBounds { .. }
    ));

    let mut f = good.clone();
    let dfd = u32_at(&good, 48) as usize;
    put_u32(&mut f, dfd + 12, 132 | (1 << 8) | (2 << 16)); // sRGB transfer
    assert!(matches!(expect_err(&f, "srgb"), Ktx2Error::BadDfd(_)));

    let mut f = good.clone();
    put_u32(&mut f, dfd + 12, 1 | (1 << 8) | (1 << 16)); // RGBSDA model on a BC5 file
    assert!(matches!(expect_err(&f, "model"), Ktx2Error::BadDfd(_)));

    // A 4G×4G header: level sizes would overflow u64 arithmetic; must be an error, not a panic.
    for format in [NormalFormat::Rg8, NormalFormat::Bc5] {
        let mut f = ktx2::write(&sample_texture(format)).unwrap();
        put_u32(&mut f, 20, u32::MAX);
        put_u32(&mut f, 24, u32::MAX);
        put_u32(&mut f, 40, 1);
        expect_err(&f, "huge size");
    }

    let mut f = good.clone();
    put_u32(&mut f, 44, 2); // Zstandard
    assert!(matches!(
        expect_err(&f, "supercompression"),
        Ktx2Error::BadField { .. }
    ));
}

#[test]
fn ktx2_writer_refuses_inconsistent_textures() {
    let mut tex = sample_texture(NormalFormat::Rg8);
    tex.levels[2].pop();
    assert!(matches!(
        ktx2::write(&tex),
        Err(Ktx2Error::LevelSize { level: 2, .. })
    ));
    tex.levels.clear();
    assert!(ktx2::write(&tex).is_err());
}

/// The 16 texels of block `(bx, by)`, edge reads clamped as the level encoder clamps them.
fn block_texels(map: &NormalMap, bx: u32, by: u32) -> [Vec3; 16] {
    std::array::from_fn(|i| {
        let x = (bx * 4 + (i as u32 & 3)).min(map.width - 1);
        let y = (by * 4 + (i as u32 >> 2)).min(map.height - 1);
        map.texels[(y * map.width + x) as usize]
    })
}

#[test]
fn a_block_encodes_alone_as_in_its_level() {
    for (map, w, h) in [
        (wavy(70, 45), 70, 45),
        (builtin("hard-edged", 64).unwrap(), 64, 64),
        (builtin("bumps", 48).unwrap(), 48, 48),
        // Its steep waves reach near 0 and 255: blocks whose 6-value search is deferred.
        (builtin("high-frequency", 64).unwrap(), 64, 64),
    ] {
        let level = bc5::encode(w, h, &map.texels, Bc5Quality::Fast).unwrap();
        let (bw, bh) = bc5::block_dims(w, h);
        for by in 0..bh {
            for bx in 0..bw {
                let alone = bc5::encode_block(&block_texels(&map, bx, by), Bc5Quality::Fast);
                let at = (by * bw + bx) as usize * bc5::BLOCK_BYTES;
                assert_eq!(alone[..], level[at..at + 16], "{w}x{h} block ({bx}, {by})");
            }
        }
    }
}

#[test]
fn levels_encode_to_the_same_bytes_on_any_thread_count() {
    for (map, w, h) in [
        (wavy(131, 37), 131, 37),
        (builtin("high-frequency", 256).unwrap(), 256, 256),
    ] {
        let serial = bc5::encode_with_threads(w, h, &map.texels, Bc5Quality::Fast, 1).unwrap();
        assert_eq!(
            serial,
            bc5::encode(w, h, &map.texels, Bc5Quality::Fast).unwrap()
        );
        for threads in [2, 3, 7, 64] {
            let split =
                bc5::encode_with_threads(w, h, &map.texels, Bc5Quality::Fast, threads).unwrap();
            assert!(split == serial, "{w}x{h} on {threads} threads");
        }
    }
    let map = wavy(23, 18);
    let serial = bc5::encode_with_threads(23, 18, &map.texels, Bc5Quality::High, 1).unwrap();
    let split = bc5::encode_with_threads(23, 18, &map.texels, Bc5Quality::High, 3).unwrap();
    assert_eq!(split, serial);
}
