//! `tessera normalmap`: convert an RGB(A) tangent-space normal map into a two-channel KTX2
//! (RG8 or BC5, with a renormalised mip chain) that the renderer loads directly.

use super::args::{KtxFormat, NormalMapArgs};
use super::render::check_output;
use anyhow::Context;
use std::time::Instant;
use tessera::scene::input_file;
use tessera::scene::output_file::write_atomically;
use tessera::texture::{
    ktx2, Bc5Quality, DecodeOptions, MipChain, NormalFormat, NormalMap, NormalTexture,
};

pub fn run(args: &NormalMapArgs) -> anyhow::Result<()> {
    let started = Instant::now();
    check_output(&args.output, "ktx2")?;
    let input = args.input.display();
    let bytes = input_file::read(&args.input).map_err(|e| anyhow::anyhow!("{input} {e}"))?;
    let image = input_file::decode_image(&bytes).map_err(|e| anyhow::anyhow!("{input} {e}"))?;
    let options = DecodeOptions {
        flip_green: args.flip_green,
        ..DecodeOptions::default()
    };
    let map = NormalMap::from_image(&image, options).with_context(|| input.to_string())?;
    let mut chain = MipChain::build(&map);
    if args.no_mips {
        chain.levels.truncate(1);
    }
    let format = match args.format {
        KtxFormat::Bc5 => NormalFormat::Bc5,
        KtxFormat::Rg8 => NormalFormat::Rg8,
    };
    let quality = if args.high_quality {
        Bc5Quality::High
    } else {
        Bc5Quality::Fast
    };
    let texture =
        NormalTexture::from_mips(&chain, format, quality).with_context(|| input.to_string())?;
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
