//! `tessera normalmap`: convert an RGB(A) tangent-space normal map into a two-channel KTX2
//! (RG8 or BC5, with a renormalised mip chain) that the renderer loads directly.

use super::args::{KtxFormat, NormalMapArgs};
use super::render::check_output;
use anyhow::Context;
use std::time::Instant;
use tessera::scene::output_file::write_atomically;
use tessera::scene::{budget, input_file};
use tessera::texture::mips::{level_count, level_size};
use tessera::texture::normal_map::for_each_row;
use tessera::texture::{ktx2, Bc5Quality, DecodeOptions, NormalFormat, NormalTexture};

pub fn run(args: &NormalMapArgs) -> anyhow::Result<()> {
    let started = Instant::now();
    check_output(&args.output, "ktx2")?;
    let input = args.input.display();
    let bytes = input_file::read(&args.input).map_err(|e| anyhow::anyhow!("{input} {e}"))?;
    let format = match args.format {
        KtxFormat::Bc5 => NormalFormat::Bc5,
        KtxFormat::Rg8 => NormalFormat::Rg8,
    };
    let quality = if args.high_quality {
        Bc5Quality::High
    } else {
        Bc5Quality::Fast
    };
    // The decoded pixels and the encoded levels are all that is ever whole in memory (the mips
    // are built from a few rows at a time); then the pixels go and the file's bytes come.
    let ((width, height), pixel_bytes) =
        input_file::image_size(&bytes).map_err(|e| anyhow::anyhow!("{input} {e}"))?;
    let levels = if args.no_mips {
        1
    } else {
        level_count(width, height)
    };
    let level_bytes: u64 = (0..levels)
        .map(|level| {
            let (w, h) = level_size(width, height, level);
            format.level_bytes(w, h)
        })
        .sum();
    let what = format!("{input} ({width}x{height})");
    let reserve = |bytes: u64, of: &'static str| {
        budget::process().reserve_for(bytes, &what, of, "use a smaller map")
    };
    drop(reserve(
        pixel_bytes + level_bytes,
        "decoded pixels and encoded levels",
    )?);
    let pixels_reserved = reserve(pixel_bytes, "decoded pixels")?;
    let _levels_reserved = reserve(level_bytes, "encoded levels")?;
    let image = input_file::decode_image(&bytes).map_err(|e| anyhow::anyhow!("{input} {e}"))?;
    let options = DecodeOptions {
        flip_green: args.flip_green,
        ..DecodeOptions::default()
    };
    let texture = NormalTexture::from_rows(width, height, format, quality, !args.no_mips, |push| {
        for_each_row(&image, options, |row| push(row))
    })
    .with_context(|| input.to_string())?;
    drop(image);
    drop(pixels_reserved);
    let _file_reserved = reserve(level_bytes, "KTX2 bytes")?;
    let bytes = ktx2::write(&texture).with_context(|| args.output.display().to_string())?;
    write_atomically(&args.output, &bytes)
        .with_context(|| format!("{}: cannot write", args.output.display()))?;
    println!(
        "wrote {} ({}x{}, {:?}, {} levels, {} bytes) in {:.3} s",
        args.output.display(),
        texture.width,
        texture.height,
        format,
        texture.levels.len(),
        bytes.len(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}
