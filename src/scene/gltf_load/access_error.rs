//! Why [`access`](super::access) could not read the untrusted part of a file: the GLB container,
//! a buffer's or image's URI, a bufferView, an accessor. Each renders as the loader's one-line
//! sentence; text quoted from the file (URIs) goes through [`quoted`], so it cannot break the line.

use super::{MAX_ACCESSOR_COUNT, MAX_ZERO_ACCESSOR_COUNT};
use crate::scene::asset_path::Outside;
use crate::scene::input_file::{display_path, quoted, InputError};
use gltf::json::accessor::{ComponentType, Type};
use std::path::PathBuf;

/// A `.glb` whose header or chunks do not add up (or a file that is neither GLB nor JSON).
#[derive(Debug, thiserror::Error)]
pub enum ContainerError {
    #[error("not a glTF file (no 'glTF' magic and not JSON)")]
    NotGltf,
    #[error("truncated .glb: {what} ({len} bytes in the file)")]
    Truncated { what: Truncation, len: usize },
    #[error("unsupported .glb version {0} (only glTF 2.0)")]
    Version(u32),
    #[error("malformed .glb: chunks out of order")]
    ChunksOutOfOrder,
    #[error("malformed .glb: no JSON chunk")]
    NoJsonChunk,
}

/// Where a `.glb` ends before its lengths say it should.
#[derive(Debug, thiserror::Error)]
pub enum Truncation {
    #[error("no header")]
    NoHeader,
    #[error("the header says {0} bytes")]
    HeaderSays(usize),
    #[error("a chunk header is cut off")]
    ChunkHeader,
    #[error("a chunk of {0} bytes runs past the end")]
    ChunkPastEnd(usize),
}

/// A buffer's or image's `uri` that gives no bytes.
#[derive(Debug, thiserror::Error)]
pub enum UriError {
    #[error("only base64 data: URIs are supported")]
    NotBase64,
    #[error("bad base64 in data: URI")]
    BadBase64,
    #[error("{}: only relative file paths are loaded, not URLs", quoted(.0))]
    Url(String),
    #[error("{}: bad percent-encoding", quoted(.0))]
    BadPercentEncoding(String),
    #[error(transparent)]
    Outside(#[from] Outside),
    /// `name` is the URI percent-decoded, `path` where it was looked for.
    #[error("{} not found (looked for {})", quoted(.name), quoted(&display_path(.path)))]
    NotFound { name: String, path: PathBuf },
    #[error("{} {problem}", quoted(.name))]
    Unreadable { name: String, problem: InputError },
}

/// A bufferView that does not lie inside its buffer.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    #[error("bufferView {0} does not exist")]
    Missing(usize),
    #[error("bufferView {view}: buffer {buffer} does not exist")]
    NoBuffer { view: usize, buffer: usize },
    #[error("bufferView {view}: bytes {offset}..+{length} run past buffer {buffer} ({len} bytes)")]
    PastBuffer {
        view: usize,
        offset: u64,
        length: u64,
        buffer: usize,
        len: usize,
    },
}

/// Why an accessor cannot be read. Each renders as one line naming the accessor (`what` is its
/// role in the file: "POSITION", "indices", "inverseBindMatrices"…).
#[derive(Debug, thiserror::Error)]
pub enum AccessorError {
    #[error("{what}: accessor {index} does not exist")]
    Missing { what: &'static str, index: usize },
    #[error("{what} (accessor {index}): {problem}")]
    Bad {
        what: &'static str,
        index: usize,
        problem: AccessorProblem,
    },
}

/// What is wrong with an accessor that exists.
#[derive(Debug, thiserror::Error)]
pub enum AccessorProblem {
    /// Its type, component type, sparse values or bufferView stride are not what the reader
    /// takes: the reader's own sentence.
    #[error("{0}")]
    Unsupported(&'static str),
    #[error("type must be {0:?}")]
    TypeNotAmong(&'static [Type]),
    #[error("componentType must be one of {0:?}")]
    ComponentNotAmong(&'static [ComponentType]),
    #[error("integer components must {}be normalized", if *.required { "" } else { "not " })]
    Normalization { required: bool },
    #[error("count {0} is outside 1..={MAX_ACCESSOR_COUNT}")]
    Count(u64),
    #[error("an accessor without a bufferView or sparse values is all zeros")]
    ZerosOnly,
    #[error("count {0} without a bufferView is more than {MAX_ZERO_ACCESSOR_COUNT}")]
    TooManyZeros(u64),
    /// The bufferView's own problem.
    #[error(transparent)]
    View(#[from] ViewError),
    #[error("byteOffset {offset} is not a multiple of {align}")]
    Misaligned { offset: u64, align: u64 },
    #[error("byteStride {stride} does not fit {element}-byte elements")]
    Stride { stride: u64, element: u64 },
    #[error("offsets overflow")]
    Overflow,
    #[error("{count} elements from offset {offset} with stride {stride} need {needed} bytes; bufferView {view} has {len}")]
    ElementsPastView {
        count: u64,
        offset: u64,
        stride: u64,
        needed: u64,
        view: usize,
        len: usize,
    },
    #[error("{count} matrices from offset {offset} run past bufferView {view} ({len} bytes)")]
    MatricesPastView {
        count: u64,
        offset: u64,
        view: usize,
        len: usize,
    },
    #[error(
        "{count} indices from offset {offset} need {needed} bytes; bufferView {view} has {len}"
    )]
    IndicesPastView {
        count: u64,
        offset: u64,
        needed: u64,
        view: usize,
        len: usize,
    },
    /// Tightly packed integers (a sparse substitution's indices or index values).
    #[error(
        "{count} of {size} bytes from offset {offset} run past bufferView {view} ({len} bytes)"
    )]
    IntegersPastView {
        count: u64,
        size: u64,
        offset: u64,
        view: usize,
        len: usize,
    },
    #[error("element {0} is not finite")]
    ElementNotFinite(u64),
    #[error("matrix {0} is not finite")]
    MatrixNotFinite(usize),
    #[error("sparse count {sparse} is outside 1..={count}")]
    SparseCount { sparse: u64, count: u64 },
    #[error("sparse indices must be unsigned integers")]
    SparseIndicesNotUnsigned,
    #[error("sparse indices must increase ({0} then {1})")]
    SparseIndicesNotIncreasing(u32, u32),
    #[error("sparse index {index} is not below count {count}")]
    SparseIndexPastCount { index: u32, count: u64 },
    /// Where the substitution's indices cannot be read.
    #[error("sparse indices: {0}")]
    SparseIndices(Box<AccessorProblem>),
    /// Where the substitution's values cannot be read.
    #[error("sparse values: {0}")]
    SparseValues(Box<AccessorProblem>),
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every variant's sentence, word for word as the loader wrote it when its errors were
    /// strings (tests/gltf.rs and tests/bad_input.rs pin some of them through the CLI).
    #[test]
    fn each_error_renders_its_one_line_sentence() {
        let cases: Vec<(String, &str)> = vec![
            (
                ContainerError::NotGltf.to_string(),
                "not a glTF file (no 'glTF' magic and not JSON)",
            ),
            (
                ContainerError::Truncated {
                    what: Truncation::NoHeader,
                    len: 4,
                }
                .to_string(),
                "truncated .glb: no header (4 bytes in the file)",
            ),
            (
                ContainerError::Truncated {
                    what: Truncation::HeaderSays(99),
                    len: 12,
                }
                .to_string(),
                "truncated .glb: the header says 99 bytes (12 bytes in the file)",
            ),
            (
                ContainerError::Truncated {
                    what: Truncation::ChunkHeader,
                    len: 16,
                }
                .to_string(),
                "truncated .glb: a chunk header is cut off (16 bytes in the file)",
            ),
            (
                ContainerError::Truncated {
                    what: Truncation::ChunkPastEnd(8),
                    len: 16,
                }
                .to_string(),
                "truncated .glb: a chunk of 8 bytes runs past the end (16 bytes in the file)",
            ),
            (
                ContainerError::Version(1).to_string(),
                "unsupported .glb version 1 (only glTF 2.0)",
            ),
            (
                ContainerError::ChunksOutOfOrder.to_string(),
                "malformed .glb: chunks out of order",
            ),
            (
                ContainerError::NoJsonChunk.to_string(),
                "malformed .glb: no JSON chunk",
            ),
            (
                UriError::NotBase64.to_string(),
                "only base64 data: URIs are supported",
            ),
            (UriError::BadBase64.to_string(), "bad base64 in data: URI"),
            (
                UriError::Url("http://x/a.bin".into()).to_string(),
                "'http://x/a.bin': only relative file paths are loaded, not URLs",
            ),
            (
                UriError::BadPercentEncoding("a%zz".into()).to_string(),
                "'a%zz': bad percent-encoding",
            ),
            (
                UriError::Outside(Outside::Above("../a.bin".into())).to_string(),
                "'../a.bin' leads out of the model's directory (--allow-outside-assets permits it)",
            ),
            (
                UriError::NotFound {
                    name: "a\nb.bin".into(),
                    path: "m/./a\nb.bin".into(),
                }
                .to_string(),
                "'a\\nb.bin' not found (looked for 'm/a\\nb.bin')",
            ),
            (
                UriError::Unreadable {
                    name: "d".into(),
                    problem: InputError::NotRegular,
                }
                .to_string(),
                "'d' is not a regular file",
            ),
            (
                ViewError::Missing(3).to_string(),
                "bufferView 3 does not exist",
            ),
            (
                ViewError::NoBuffer { view: 1, buffer: 2 }.to_string(),
                "bufferView 1: buffer 2 does not exist",
            ),
            (
                ViewError::PastBuffer {
                    view: 1,
                    offset: 4,
                    length: 8,
                    buffer: 0,
                    len: 10,
                }
                .to_string(),
                "bufferView 1: bytes 4..+8 run past buffer 0 (10 bytes)",
            ),
            (
                AccessorError::Missing {
                    what: "POSITION",
                    index: 7,
                }
                .to_string(),
                "POSITION: accessor 7 does not exist",
            ),
        ];
        let bad = |problem| {
            AccessorError::Bad {
                what: "NORMAL",
                index: 2,
                problem,
            }
            .to_string()
        };
        let problems: Vec<(AccessorProblem, &str)> = vec![
            (
                AccessorProblem::Unsupported("must be MAT4 of floats"),
                "must be MAT4 of floats",
            ),
            (
                AccessorProblem::TypeNotAmong(&[Type::Vec3]),
                "type must be [Vec3]",
            ),
            (
                AccessorProblem::ComponentNotAmong(&[ComponentType::F32, ComponentType::U8]),
                "componentType must be one of [F32, U8]",
            ),
            (
                AccessorProblem::Normalization { required: true },
                "integer components must be normalized",
            ),
            (
                AccessorProblem::Normalization { required: false },
                "integer components must not be normalized",
            ),
            (AccessorProblem::Count(0), "count 0 is outside 1..=67108864"),
            (
                AccessorProblem::ZerosOnly,
                "an accessor without a bufferView or sparse values is all zeros",
            ),
            (
                AccessorProblem::TooManyZeros(2_000_000),
                "count 2000000 without a bufferView is more than 1048576",
            ),
            (
                AccessorProblem::View(ViewError::Missing(5)),
                "bufferView 5 does not exist",
            ),
            (
                AccessorProblem::Misaligned {
                    offset: 1,
                    align: 2,
                },
                "byteOffset 1 is not a multiple of 2",
            ),
            (
                AccessorProblem::Stride {
                    stride: 4,
                    element: 12,
                },
                "byteStride 4 does not fit 12-byte elements",
            ),
            (AccessorProblem::Overflow, "offsets overflow"),
            (
                AccessorProblem::ElementsPastView {
                    count: 3,
                    offset: 0,
                    stride: 12,
                    needed: 36,
                    view: 0,
                    len: 24,
                },
                "3 elements from offset 0 with stride 12 need 36 bytes; bufferView 0 has 24",
            ),
            (
                AccessorProblem::MatricesPastView {
                    count: 1,
                    offset: 0,
                    view: 0,
                    len: 16,
                },
                "1 matrices from offset 0 run past bufferView 0 (16 bytes)",
            ),
            (
                AccessorProblem::IndicesPastView {
                    count: 3,
                    offset: 2,
                    needed: 8,
                    view: 1,
                    len: 6,
                },
                "3 indices from offset 2 need 8 bytes; bufferView 1 has 6",
            ),
            (
                AccessorProblem::IntegersPastView {
                    count: 2,
                    size: 2,
                    offset: 0,
                    view: 4,
                    len: 2,
                },
                "2 of 2 bytes from offset 0 run past bufferView 4 (2 bytes)",
            ),
            (
                AccessorProblem::ElementNotFinite(1),
                "element 1 is not finite",
            ),
            (
                AccessorProblem::MatrixNotFinite(0),
                "matrix 0 is not finite",
            ),
            (
                AccessorProblem::SparseCount {
                    sparse: 4,
                    count: 3,
                },
                "sparse count 4 is outside 1..=3",
            ),
            (
                AccessorProblem::SparseIndicesNotUnsigned,
                "sparse indices must be unsigned integers",
            ),
            (
                AccessorProblem::SparseIndicesNotIncreasing(2, 1),
                "sparse indices must increase (2 then 1)",
            ),
            (
                AccessorProblem::SparseIndexPastCount { index: 3, count: 3 },
                "sparse index 3 is not below count 3",
            ),
            (
                AccessorProblem::SparseIndices(Box::new(AccessorProblem::View(
                    ViewError::Missing(9),
                ))),
                "sparse indices: bufferView 9 does not exist",
            ),
            (
                AccessorProblem::SparseValues(Box::new(AccessorProblem::ElementNotFinite(0))),
                "sparse values: element 0 is not finite",
            ),
        ];
        for (shown, expected) in cases {
            assert_eq!(shown, expected);
        }
        for (problem, expected) in problems {
            assert_eq!(bad(problem), format!("NORMAL (accessor 2): {expected}"));
        }
    }
}
