//! Errors of the texture layer: one line each, naming the value that was wrong, because the usual
//! reader is someone looking at a CLI message about a file they did not write.

use thiserror::Error;

/// Errors from decoding, encoding and mip generation.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum TextureError {
    /// Normal maps need three channels (x, y, z); grey or grey+alpha images carry no direction.
    #[error("normal map must be RGB or RGBA, got {0}")]
    NotRgb(String),
    #[error("normal map has zero size ({width}x{height})")]
    ZeroSize { width: u32, height: u32 },
    #[error("normal map is {width}x{height}, above the maximum dimension {max}")]
    TooLarge { width: u32, height: u32, max: u32 },
    #[error(
        "pixel data holds {got} values, {width}x{height} with {channels} channels needs {expected}"
    )]
    DataLength {
        width: u32,
        height: u32,
        channels: usize,
        expected: usize,
        got: usize,
    },
    #[error("texel data holds {got} texels, {width}x{height} needs {expected}")]
    TexelCount {
        width: u32,
        height: u32,
        expected: usize,
        got: usize,
    },
    #[error("unknown built-in normal map {0:?} (known: {1})")]
    UnknownBuiltin(String, String),
    #[error("{0}")]
    Ktx2(#[from] Ktx2Error),
}

/// Errors from reading a KTX 2.0 file; each names the field and the numbers that disagree.
#[derive(Debug, Error, Clone, PartialEq, Eq)]
pub enum Ktx2Error {
    #[error("not a KTX 2.0 file: wrong identifier")]
    BadIdentifier,
    #[error("KTX2 file truncated: {what} needs {need} bytes, file has {have}")]
    Truncated {
        what: &'static str,
        need: u64,
        have: u64,
    },
    #[error("KTX2 vkFormat {0} is not supported (only R8G8_UNORM = 16 and BC5_UNORM_BLOCK = 141)")]
    UnsupportedFormat(u32),
    #[error("KTX2 {what} is {value}, expected {expected}")]
    BadField {
        what: &'static str,
        value: u64,
        expected: String,
    },
    #[error("KTX2 has zero size ({width}x{height})")]
    ZeroSize { width: u32, height: u32 },
    #[error("KTX2 levelCount {count} is more than a {width}x{height} image can have ({max})")]
    LevelCount {
        count: u32,
        width: u32,
        height: u32,
        max: u32,
    },
    #[error("KTX2 {what}: offset {offset} + length {length} runs past the end of the file ({file_len} bytes)")]
    OutOfBounds {
        what: String,
        offset: u64,
        length: u64,
        file_len: u64,
    },
    #[error("KTX2 level {level} holds {got} bytes, a {width}x{height} level needs {expected}")]
    LevelSize {
        level: usize,
        width: u32,
        height: u32,
        expected: u64,
        got: u64,
    },
    #[error("KTX2 level {level} offset {offset} is not aligned to {align} bytes")]
    Misaligned {
        level: usize,
        offset: u64,
        align: u64,
    },
    #[error("KTX2 {0} overflows")]
    Overflow(&'static str),
    #[error("KTX2 data format descriptor: {0}")]
    BadDfd(String),
    #[error("texture has {levels} levels, a {width}x{height} image needs between 1 and {max}")]
    BadLevels {
        levels: usize,
        width: u32,
        height: u32,
        max: u32,
    },
}
