//! KTX 2.0 checked against an implementation we did not write: the npm package `ktx-parse`,
//! driven by tests/ktx2_parse.js (found through `NODE_PATH`; .ci/run installs it).
//!
//! Both directions, RG8 and BC5, with and without mips:
//! - every field tessera writes, as ktx-parse reads it, against values computed here from the
//!   Vulkan and KTX 2.0 specifications (vkFormat numbers, block sizes, `lcm(block, 4)` alignment);
//! - files ktx-parse writes from the same level data read back through tessera's reader.
//!
//! Skipped, saying so, where node or the package is missing; a failure where CI is set.

#[path = "support/run.rs"]
mod run;

use run::{scratch, tessera};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use tessera::texture::{
    ktx2, ktx2_read, Bc5Quality, MipChain, NormalFormat, NormalMap, NormalTexture,
};

/// `VK_FORMAT_R8G8_UNORM` and `VK_FORMAT_BC5_UNORM_BLOCK` in the Vulkan registry (vk.xml).
const VK_FORMAT_R8G8_UNORM: u64 = 16;
const VK_FORMAT_BC5_UNORM_BLOCK: u64 = 141;
/// Khronos Data Format 1.3: colour models, primaries, transfer, channel ids.
const KHR_DF_MODEL_RGBSDA: u64 = 1;
const KHR_DF_MODEL_BC5: u64 = 132;
const KHR_DF_PRIMARIES_BT709: u64 = 1;
const KHR_DF_TRANSFER_LINEAR: u64 = 1;

/// What the specifications say a format's file must hold.
struct Expected {
    vk_format: u64,
    color_model: u64,
    /// texelBlockDimension0..3 as stored (dimension − 1).
    block_dimension: &'static str,
    block_bytes: u64,
    block_texels: u32,
    /// Per sample: bitOffset, bitLength as stored (bits − 1), sampleUpper.
    samples: [(u64, u64, u64); 2],
}

fn expected(format: NormalFormat) -> Expected {
    match format {
        NormalFormat::Rg8 => Expected {
            vk_format: VK_FORMAT_R8G8_UNORM,
            color_model: KHR_DF_MODEL_RGBSDA,
            block_dimension: "0,0,0,0",
            block_bytes: 2,
            block_texels: 1,
            samples: [(0, 7, 255), (8, 7, 255)],
        },
        NormalFormat::Bc5 => Expected {
            vk_format: VK_FORMAT_BC5_UNORM_BLOCK,
            color_model: KHR_DF_MODEL_BC5,
            block_dimension: "3,3,0,0",
            block_bytes: 16,
            block_texels: 4,
            samples: [(0, 63, u32::MAX as u64), (64, 63, u32::MAX as u64)],
        },
    }
}

/// Whether ktx-parse can be run; panics under CI, where skipping would hide a failure.
fn ktx_parse_available() -> bool {
    let probe = Command::new("node")
        .args(["-e", "require.resolve('ktx-parse')"])
        .output();
    if probe.is_ok_and(|o| o.status.success()) {
        return true;
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "CI is set but ktx-parse is not installed"
    );
    eprintln!(
        "skipping ktx-parse checks: install it with `npm install ktx-parse` and set NODE_PATH to its node_modules"
    );
    false
}

fn script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/ktx2_parse.js")
}

/// ktx-parse's view of a file, one `name=value` per field.
fn describe(file: &Path) -> HashMap<String, String> {
    let output = Command::new("node")
        .arg(script())
        .arg("describe")
        .arg(file)
        .output()
        .expect("run node");
    assert!(
        output.status.success(),
        "ktx-parse refused {}: {}",
        file.display(),
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8_lossy(&output.stdout)
        .lines()
        .filter_map(|l| l.split_once('='))
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect()
}

fn number(fields: &HashMap<String, String>, key: &str) -> u64 {
    fields
        .get(key)
        .unwrap_or_else(|| panic!("ktx-parse reported no {key}"))
        .parse()
        .unwrap_or_else(|e| panic!("{key}: {e}"))
}

/// A smooth, non-trivial normal field (both channels vary), `w × h`.
fn wavy(w: u32, h: u32) -> NormalMap {
    let texels = (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f32, (i / w) as f32);
            glam::Vec3::new((x * 0.7).sin() * 0.5, (y * 1.3).cos() * 0.4, 1.0).normalize()
        })
        .collect();
    NormalMap::from_texels(w, h, texels).unwrap()
}

/// The four cases: each format, with the full mip chain and with level 0 only. 17 × 9 is not a
/// multiple of the BC5 block, so partial edge blocks are exercised on every level.
fn cases() -> Vec<(String, NormalTexture)> {
    let chain = MipChain::build(&wavy(17, 9));
    let mut out = Vec::new();
    for format in [NormalFormat::Rg8, NormalFormat::Bc5] {
        let full = NormalTexture::from_mips(&chain, format, Bc5Quality::Fast).unwrap();
        assert_eq!(full.levels.len(), 5, "17×9 has 5 levels");
        let mut single = full.clone();
        single.levels.truncate(1);
        out.push((format!("{format:?}-mips"), full));
        out.push((format!("{format:?}-nomips"), single));
    }
    out
}

/// Checks every field of `file` as ktx-parse reads it against the specifications, and that each
/// level's bytes are `texture`'s.
fn check_fields(case: &str, file: &Path, texture: &NormalTexture) {
    let bytes = std::fs::read(file).unwrap();
    let f = describe(file);
    let e = expected(texture.format);
    let levels = texture.levels.len() as u64;
    for (key, want) in [
        ("vkFormat", e.vk_format),
        ("typeSize", 1),
        ("pixelWidth", u64::from(texture.width)),
        ("pixelHeight", u64::from(texture.height)),
        ("pixelDepth", 0),
        ("layerCount", 0),
        ("faceCount", 1),
        ("levelCount", levels),
        ("supercompressionScheme", 0),
        ("dfdBlocks", 1),
        ("dfd.vendorId", 0),
        ("dfd.descriptorType", 0),
        ("dfd.versionNumber", 2),
        ("dfd.colorModel", e.color_model),
        ("dfd.colorPrimaries", KHR_DF_PRIMARIES_BT709),
        ("dfd.transferFunction", KHR_DF_TRANSFER_LINEAR),
        ("dfd.flags", 0),
        ("dfd.samples", 2),
        ("levels", levels),
    ] {
        assert_eq!(number(&f, key), want, "{case}: {key}");
    }
    assert_eq!(
        f["dfd.texelBlockDimension"], e.block_dimension,
        "{case}: texelBlockDimension"
    );
    assert_eq!(
        f["dfd.bytesPlane"],
        format!("{},0,0,0,0,0,0,0", e.block_bytes),
        "{case}: bytesPlane"
    );
    for (i, (offset, bits, upper)) in e.samples.iter().enumerate() {
        let s = |k: &str| number(&f, &format!("sample{i}.{k}"));
        assert_eq!(s("bitOffset"), *offset, "{case}: sample {i} bitOffset");
        assert_eq!(s("bitLength"), *bits, "{case}: sample {i} bitLength");
        // Channel 0 is red, 1 green, in both the RGBSDA and the BC5 model; no qualifier bits.
        assert_eq!(s("channelType"), i as u64, "{case}: sample {i} channel");
        assert_eq!(s("sampleLower"), 0, "{case}: sample {i} lower");
        assert_eq!(s("sampleUpper"), *upper, "{case}: sample {i} upper");
    }

    // Levels: sizes from the block arithmetic, offsets aligned to lcm(block bytes, 4), smallest
    // level first in the file, inside the file, and holding exactly the texture's bytes.
    let align = e.block_bytes.max(4); // lcm(2, 4) = 4, lcm(16, 4) = 16
    let mut previous_offset = u64::MAX;
    for level in 0..texture.levels.len() {
        let (w, h) = (
            (texture.width >> level).max(1),
            (texture.height >> level).max(1),
        );
        let blocks = u64::from(w.div_ceil(e.block_texels) * h.div_ceil(e.block_texels));
        let l = |k: &str| number(&f, &format!("level{level}.{k}"));
        let (offset, length) = (l("byteOffset"), l("byteLength"));
        assert_eq!(length, blocks * e.block_bytes, "{case}: level {level} size");
        assert_eq!(
            l("uncompressedByteLength"),
            length,
            "{case}: level {level} uncompressed size"
        );
        assert_eq!(offset % align, 0, "{case}: level {level} offset {offset}");
        assert!(
            offset < previous_offset,
            "{case}: level {level} not before level {}",
            level.saturating_sub(1)
        );
        previous_offset = offset;
        let data = &bytes[offset as usize..(offset + length) as usize];
        assert!(
            data == texture.levels[level].as_slice(),
            "{case}: level {level} bytes differ"
        );
    }
    assert_eq!(f["keys"], "KTXwriter", "{case}: key/value data");
}

#[test]
fn ktx_parse_reads_every_field_tessera_writes() {
    if !ktx_parse_available() {
        return;
    }
    let dir = scratch("ktx2-independent-read");
    for (case, texture) in cases() {
        let file = dir.join(format!("{case}.ktx2"));
        std::fs::write(&file, ktx2::write(&texture).unwrap()).unwrap();
        check_fields(&case, &file, &texture);
    }
}

#[test]
fn tessera_reads_what_ktx_parse_writes() {
    if !ktx_parse_available() {
        return;
    }
    let dir = scratch("ktx2-independent-write");
    for (case, texture) in cases() {
        let mut command = Command::new("node");
        let file = dir.join(format!("{case}.ktx2"));
        command
            .arg(script())
            .arg("write")
            .arg(&file)
            .arg(expected(texture.format).vk_format.to_string())
            .arg(texture.width.to_string())
            .arg(texture.height.to_string());
        for (level, data) in texture.levels.iter().enumerate() {
            let raw = dir.join(format!("{case}-level{level}.bin"));
            std::fs::write(&raw, data).unwrap();
            command.arg(raw);
        }
        let output = command.output().expect("run node");
        assert!(
            output.status.success(),
            "{case}: ktx-parse write: {}",
            String::from_utf8_lossy(&output.stderr)
        );
        let read = ktx2_read::read(&std::fs::read(&file).unwrap())
            .unwrap_or_else(|e| panic!("{case}: tessera refuses ktx-parse's file: {e}"));
        assert_eq!(read, texture, "{case}: the texture changed on the way");
    }
}

/// The command a user runs: `tessera normalmap --format bc5|rg8 [--no-mips]`, its file read by
/// ktx-parse (this is where vkFormat 143 instead of 141 was found).
#[test]
fn normalmap_command_files_pass_ktx_parse() {
    if !ktx_parse_available() {
        return;
    }
    let dir = scratch("ktx2-independent-cli");
    let mut source = image::RgbImage::new(20, 12);
    for (x, y, p) in source.enumerate_pixels_mut() {
        *p = image::Rgb([(100 + x * 5) as u8, (110 + y * 6) as u8, 230]);
    }
    let png = dir.join("tilt.png");
    source.save(&png).unwrap();
    for (format, mips) in [("bc5", true), ("bc5", false), ("rg8", true), ("rg8", false)] {
        let out = dir.join(format!("tilt-{format}-{mips}.ktx2"));
        let mut command = tessera();
        command
            .arg("normalmap")
            .arg(&png)
            .arg("-o")
            .arg(&out)
            .args(["--format", format]);
        if !mips {
            command.arg("--no-mips");
        }
        let output = command.output().unwrap();
        assert!(
            output.status.success(),
            "stderr: {}",
            String::from_utf8_lossy(&output.stderr)
        );
        let texture = ktx2_read::read(&std::fs::read(&out).unwrap()).unwrap();
        assert_eq!(texture.levels.len(), if mips { 5 } else { 1 });
        check_fields(&format!("normalmap {format} mips={mips}"), &out, &texture);
    }
}
