//! The untrusted part of a glTF file, read by hand: the GLB container, buffers (GLB BIN chunk,
//! external files, `data:` URIs) and accessors. Nothing here trusts a number from the file: every
//! offset, stride and count is checked, in u64 with overflow checks, against the buffer view and the
//! buffer's real length before a single byte is read, so no file can cause a panic or an
//! out-of-bounds read. (The `gltf` crate's reader assumes a validated document; this does not.)

use crate::scene::input_file::{self, InputError};
use gltf::json::accessor::{ComponentType, Type};
use gltf::json::validation::Checked;
use gltf::json::{self, Root};
use std::path::{Path, PathBuf};

/// Most elements one accessor may have: 2^26 (64 M) is far beyond any real model and keeps a
/// hostile count from turning into a multi-gigabyte allocation.
pub const MAX_ACCESSOR_COUNT: u64 = 1 << 26;
/// Most elements of an accessor without a bufferView (all zeros until its sparse values): a
/// few bytes of JSON must not allocate gigabytes of zeros.
pub const MAX_ZERO_ACCESSOR_COUNT: u64 = 1 << 20;

const GLB_MAGIC: &[u8; 4] = b"glTF";
const CHUNK_JSON: u32 = 0x4E4F_534A;
const CHUNK_BIN: u32 = 0x004E_4942;

/// The JSON text and, for a GLB, its BIN chunk.
#[derive(Debug)]
pub struct Container<'a> {
    pub json: &'a [u8],
    pub bin: Option<&'a [u8]>,
}

/// Splits a `.glb` (detected by its magic) or returns the whole file as JSON. Every length in the
/// header and chunk headers is checked against the file's size.
pub fn container(bytes: &[u8]) -> Result<Container<'_>, String> {
    if bytes.len() < 4 || &bytes[..4] != GLB_MAGIC {
        // A JSON glTF starts with '{' (after optional whitespace / BOM); anything else is not glTF.
        let first = bytes
            .iter()
            .copied()
            .find(|b| !b.is_ascii_whitespace() && !matches!(b, 0xEF | 0xBB | 0xBF));
        return match first {
            Some(b'{') => Ok(Container {
                json: bytes,
                bin: None,
            }),
            _ => Err("not a glTF file (no 'glTF' magic and not JSON)".into()),
        };
    }
    let u32_at = |at: usize| -> Option<u32> {
        let b = bytes.get(at..at.checked_add(4)?)?;
        Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    };
    let truncated =
        |what: &str| format!("truncated .glb: {what} ({} bytes in the file)", bytes.len());
    let version = u32_at(4).ok_or_else(|| truncated("no header"))?;
    if version != 2 {
        return Err(format!(
            "unsupported .glb version {version} (only glTF 2.0)"
        ));
    }
    let total = u32_at(8).ok_or_else(|| truncated("no header"))? as usize;
    if total > bytes.len() {
        return Err(truncated(&format!("the header says {total} bytes")));
    }
    let bytes = &bytes[..total];
    let mut at = 12usize;
    let mut json = None;
    let mut bin = None;
    while at < bytes.len() {
        let len = u32_at(at).ok_or_else(|| truncated("a chunk header is cut off"))? as usize;
        let kind = u32_at(at + 4).ok_or_else(|| truncated("a chunk header is cut off"))?;
        let start = at + 8;
        let end = start
            .checked_add(len)
            .filter(|&e| e <= bytes.len())
            .ok_or_else(|| truncated(&format!("a chunk of {len} bytes runs past the end")))?;
        match kind {
            CHUNK_JSON if json.is_none() => json = Some(&bytes[start..end]),
            CHUNK_BIN if json.is_some() && bin.is_none() => bin = Some(&bytes[start..end]),
            CHUNK_JSON | CHUNK_BIN => return Err("malformed .glb: chunks out of order".into()),
            _ => {} // Unknown chunk types must be ignored (spec).
        }
        // Chunks are 4-byte aligned; a sloppy writer's last chunk may not be padded.
        at = end.checked_add(3).map_or(usize::MAX, |e| e & !3);
    }
    let json = json.ok_or_else(|| "malformed .glb: no JSON chunk".to_string())?;
    Ok(Container { json, bin })
}

/// Loads every buffer's bytes: the BIN chunk, an external file relative to `base_dir`, or a
/// base64 `data:` URI. Each must hold at least its declared `byteLength`. The external files
/// read are added to `files`.
pub fn load_buffers(
    root: &Root,
    bin: Option<&[u8]>,
    base_dir: &Path,
    files: &mut Vec<PathBuf>,
) -> Result<Vec<Vec<u8>>, String> {
    let mut out = Vec::with_capacity(root.buffers.len());
    for (i, buffer) in root.buffers.iter().enumerate() {
        let declared = buffer.byte_length.0;
        let data = match &buffer.uri {
            None => match (i, bin) {
                (0, Some(bin)) => bin.to_vec(),
                _ => {
                    return Err(format!(
                        "buffer {i} has no uri and there is no GLB BIN chunk"
                    ))
                }
            },
            Some(uri) => {
                resolve_uri(uri, base_dir, files).map_err(|e| format!("buffer {i}: {e}"))?
            }
        };
        if (data.len() as u64) < declared {
            return Err(format!(
                "buffer {i}: byteLength is {declared} but only {} bytes are there",
                data.len()
            ));
        }
        out.push(data);
    }
    Ok(out)
}

/// The bytes a URI names: `data:...;base64,...`, or a relative file path (percent-decoded),
/// which is then added to `files` (found or not: a watcher wants to see it appear).
pub fn resolve_uri(
    uri: &str,
    base_dir: &Path,
    files: &mut Vec<PathBuf>,
) -> Result<Vec<u8>, String> {
    if let Some(rest) = uri.strip_prefix("data:") {
        let (_, payload) = rest
            .split_once(";base64,")
            .ok_or_else(|| "only base64 data: URIs are supported".to_string())?;
        return base64_decode(payload).ok_or_else(|| "bad base64 in data: URI".to_string());
    }
    let shown = input_file::quoted(uri);
    if uri.contains("://") {
        return Err(format!(
            "{shown}: only relative file paths are loaded, not URLs"
        ));
    }
    let rel = percent_decode(uri).ok_or_else(|| format!("{shown}: bad percent-encoding"))?;
    let path = crate::scene::asset_path::confine(base_dir, &rel)?;
    files.push(path.clone());
    let shown = input_file::quoted(&rel);
    input_file::read(&path).map_err(|problem| match problem {
        InputError::NotFound => format!(
            "{shown} not found (looked for {})",
            input_file::quoted(&input_file::display_path(&path))
        ),
        _ => format!("{shown} {problem}"),
    })
}

fn percent_decode(s: &str) -> Option<String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = std::str::from_utf8(b.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// Standard base64 (RFC 4648) with optional padding; None on any other character.
fn base64_decode(s: &str) -> Option<Vec<u8>> {
    let value = |c: u8| -> Option<u32> {
        Some(match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            _ => return None,
        } as u32)
    };
    let s = s.trim_end_matches('=').as_bytes();
    let mut out = Vec::with_capacity(s.len() / 4 * 3 + 3);
    for chunk in s.chunks(4) {
        let mut acc = 0u32;
        for &c in chunk {
            acc = acc << 6 | value(c)?;
        }
        match chunk.len() {
            4 => out.extend_from_slice(&[(acc >> 16) as u8, (acc >> 8) as u8, acc as u8]),
            3 => out.extend_from_slice(&[(acc >> 10) as u8, (acc >> 2) as u8]),
            2 => out.push((acc >> 4) as u8),
            _ => return None,
        }
    }
    Some(out)
}

/// The bytes of buffer view `index`, checked against its buffer.
pub fn view_bytes<'a>(
    root: &Root,
    buffers: &'a [Vec<u8>],
    index: usize,
) -> Result<&'a [u8], String> {
    let view = root
        .buffer_views
        .get(index)
        .ok_or_else(|| format!("bufferView {index} does not exist"))?;
    let missing = || {
        format!(
            "bufferView {index}: buffer {} does not exist",
            view.buffer.value()
        )
    };
    let buffer = buffers.get(view.buffer.value()).ok_or_else(missing)?;
    let declared = root.buffers.get(view.buffer.value()).ok_or_else(missing)?;
    let offset = view.byte_offset.map_or(0, |o| o.0);
    let end = offset
        .checked_add(view.byte_length.0)
        .filter(|&e| e <= declared.byte_length.0)
        .filter(|&e| e <= buffer.len() as u64)
        .ok_or_else(|| {
            format!(
                "bufferView {index}: bytes {offset}..+{} run past buffer {} ({} bytes)",
                view.byte_length.0,
                view.buffer.value(),
                buffer.len()
            )
        })?;
    Ok(&buffer[offset as usize..end as usize])
}

/// What a caller accepts for one attribute.
pub struct Expect {
    pub what: &'static str,
    pub types: &'static [Type],
    pub components: &'static [ComponentType],
    /// Integer components must be `normalized` (texture coordinates); false for indices.
    pub normalized_ints: bool,
}

/// Reads accessor `index` as up to 4 f32 components per element (`[f32; 4]`, unused ones 0).
/// Checks, in order: it exists; its type and component type are among `expect`'s; its count is
/// 1..=`MAX_ACCESSOR_COUNT`; its offset is a multiple of the component size; its view's stride is at
/// least the element size (and a multiple of the component size); the last element ends inside the
/// view; the view lies inside its buffer. Sparse values replace elements (indices strictly
/// increasing, below the count, values checked like the base); an accessor without a view is zeros
/// under its sparse values (at most `MAX_ZERO_ACCESSOR_COUNT` elements), and refused without them.
pub fn read_accessor(
    root: &Root,
    buffers: &[Vec<u8>],
    index: usize,
    expect: &Expect,
) -> Result<Vec<[f32; 4]>, String> {
    let a = root
        .accessors
        .get(index)
        .ok_or_else(|| format!("{}: accessor {index} does not exist", expect.what))?;
    let at = |m: String| format!("{} (accessor {index}): {m}", expect.what);
    let type_ = match a.type_ {
        Checked::Valid(t) if expect.types.contains(&t) => t,
        _ => return Err(at(format!("type must be {:?}", expect.types))),
    };
    let component = match a.component_type {
        Checked::Valid(json::accessor::GenericComponentType(c))
            if expect.components.contains(&c) =>
        {
            c
        }
        _ => {
            return Err(at(format!(
                "componentType must be one of {:?}",
                expect.components
            )))
        }
    };
    let is_int = component != ComponentType::F32;
    if is_int && expect.normalized_ints != a.normalized {
        return Err(at(format!(
            "integer components must {}be normalized",
            if expect.normalized_ints { "" } else { "not " }
        )));
    }
    let count = a.count.0;
    if count == 0 || count > MAX_ACCESSOR_COUNT {
        return Err(at(format!(
            "count {count} is outside 1..={MAX_ACCESSOR_COUNT}"
        )));
    }
    let comps = type_.multiplicity() as u64;
    let norm = a.normalized;
    // Without a bufferView an accessor is all zeros, which only sparse values make useful.
    let mut out = match a.buffer_view.map(|v| v.value()) {
        Some(view_index) => {
            let offset = a.byte_offset.map_or(0, |o| o.0);
            read_view(
                root, buffers, view_index, offset, count, comps, component, norm,
            )
            .map_err(at)?
        }
        None if a.sparse.is_none() => {
            return Err(at(
                "an accessor without a bufferView or sparse values is all zeros".into(),
            ))
        }
        None if count > MAX_ZERO_ACCESSOR_COUNT => {
            return Err(at(format!(
                "count {count} without a bufferView is more than {MAX_ZERO_ACCESSOR_COUNT}"
            )))
        }
        None => vec![[0.0; 4]; count as usize],
    };
    if let Some(sparse) = &a.sparse {
        let n = sparse.count.0;
        if n == 0 || n > count {
            return Err(at(format!("sparse count {n} is outside 1..={count}")));
        }
        let indices = sparse_indices(root, buffers, &sparse.indices, n).map_err(at)?;
        if let Some(w) = indices.windows(2).find(|w| w[0] >= w[1]) {
            return Err(at(format!(
                "sparse indices must increase ({} then {})",
                w[0], w[1]
            )));
        }
        if let Some(&last) = indices.last().filter(|&&i| u64::from(i) >= count) {
            return Err(at(format!(
                "sparse index {last} is not below count {count}"
            )));
        }
        let values = read_view(
            root,
            buffers,
            sparse.values.buffer_view.value(),
            sparse.values.byte_offset.0,
            n,
            comps,
            component,
            norm,
        )
        .map_err(|e| at(format!("sparse values: {e}")))?;
        for (&i, v) in indices.iter().zip(values) {
            out[i as usize] = v;
        }
    }
    Ok(out)
}

/// The sparse substitution's indices: `n` unsigned integers, tightly packed in their view.
fn sparse_indices(
    root: &Root,
    buffers: &[Vec<u8>],
    indices: &json::accessor::sparse::Indices,
    n: u64,
) -> Result<Vec<u32>, String> {
    let size: u64 = match indices.component_type {
        Checked::Valid(json::accessor::IndexComponentType(c)) => match c {
            ComponentType::U8 => 1,
            ComponentType::U16 => 2,
            ComponentType::U32 => 4,
            _ => return Err("sparse indices must be unsigned integers".into()),
        },
        Checked::Invalid => return Err("sparse indices must be unsigned integers".into()),
    };
    let view = indices.buffer_view.value();
    let bytes = view_bytes(root, buffers, view).map_err(|e| format!("sparse indices: {e}"))?;
    let offset = indices.byte_offset.0;
    let end = n
        .checked_mul(size)
        .and_then(|v| v.checked_add(offset))
        .filter(|&e| e <= bytes.len() as u64)
        .ok_or_else(|| {
            format!(
                "sparse indices: {n} of {size} bytes from offset {offset} run past bufferView {view} ({} bytes)",
                bytes.len()
            )
        })?;
    Ok(bytes[offset as usize..end as usize]
        .chunks_exact(size as usize)
        .map(|b| match b.len() {
            1 => u32::from(b[0]),
            2 => u32::from(u16::from_le_bytes([b[0], b[1]])),
            _ => u32::from_le_bytes([b[0], b[1], b[2], b[3]]),
        })
        .collect())
}

/// `count` elements of `comps` components from bufferView `view_index` at `offset`, with the
/// view's stride (tightly packed without one): every offset checked before a byte is read.
#[allow(clippy::too_many_arguments)]
fn read_view(
    root: &Root,
    buffers: &[Vec<u8>],
    view_index: usize,
    offset: u64,
    count: u64,
    comps: u64,
    component: ComponentType,
    norm: bool,
) -> Result<Vec<[f32; 4]>, String> {
    let at = |m: String| m; // the caller names the accessor
    let csize = component.size() as u64;
    let elem = comps * csize;
    let view = root
        .buffer_views
        .get(view_index)
        .ok_or_else(|| at(format!("bufferView {view_index} does not exist")))?;
    let bytes = view_bytes(root, buffers, view_index).map_err(at)?;
    if !offset.is_multiple_of(csize) {
        return Err(at(format!(
            "byteOffset {offset} is not a multiple of {csize}"
        )));
    }
    let stride = match view.byte_stride {
        Some(s) => {
            let s = s.0 as u64;
            if s < elem || !s.is_multiple_of(csize) || !(4..=252).contains(&s) {
                return Err(at(format!(
                    "byteStride {s} does not fit {elem}-byte elements"
                )));
            }
            s
        }
        None => elem,
    };
    let needed = (count - 1)
        .checked_mul(stride)
        .and_then(|v| v.checked_add(offset))
        .and_then(|v| v.checked_add(elem))
        .ok_or_else(|| at("offsets overflow".into()))?;
    if needed > bytes.len() as u64 {
        return Err(at(format!(
            "{count} elements from offset {offset} with stride {stride} need {needed} bytes; bufferView {view_index} has {}",
            bytes.len()
        )));
    }
    let mut out = Vec::with_capacity(count as usize);
    for e in 0..count {
        let base = (offset + e * stride) as usize;
        let mut v = [0.0f32; 4];
        for (c, slot) in v.iter_mut().enumerate().take(comps as usize) {
            let p = base + c * csize as usize;
            // In bounds: p + csize <= base + elem <= needed <= bytes.len().
            *slot = match component {
                ComponentType::F32 => {
                    f32::from_le_bytes([bytes[p], bytes[p + 1], bytes[p + 2], bytes[p + 3]])
                }
                ComponentType::U32 => {
                    u32::from_le_bytes([bytes[p], bytes[p + 1], bytes[p + 2], bytes[p + 3]]) as f32
                }
                ComponentType::U16 => {
                    let x = u16::from_le_bytes([bytes[p], bytes[p + 1]]) as f32;
                    if norm {
                        x / 65535.0
                    } else {
                        x
                    }
                }
                ComponentType::U8 => {
                    let x = f32::from(bytes[p]);
                    if norm {
                        x / 255.0
                    } else {
                        x
                    }
                }
                ComponentType::I16 => {
                    let x = f32::from(i16::from_le_bytes([bytes[p], bytes[p + 1]]));
                    if norm {
                        (x / 32767.0).max(-1.0)
                    } else {
                        x
                    }
                }
                ComponentType::I8 => {
                    let x = f32::from(bytes[p] as i8);
                    if norm {
                        (x / 127.0).max(-1.0)
                    } else {
                        x
                    }
                }
            };
        }
        if !v.iter().all(|x| x.is_finite()) {
            return Err(at(format!("element {e} is not finite")));
        }
        out.push(v);
    }
    Ok(out)
}

/// Why a matrix or index accessor cannot be read. Each renders as one line naming the accessor
/// (`what` is its role in the file, "indices" or "inverseBindMatrices").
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
    #[error("count {0} is outside 1..={MAX_ACCESSOR_COUNT}")]
    Count(u64),
    #[error("bufferView {0} does not exist")]
    NoSuchView(usize),
    /// The bufferView's own problem, as [`view_bytes`] words it.
    #[error("{0}")]
    View(String),
    #[error("byteOffset {offset} is not a multiple of {align}")]
    Misaligned { offset: u64, align: u64 },
    #[error("offsets overflow")]
    Overflow,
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
    #[error("matrix {0} is not finite")]
    NotFinite(usize),
}

/// The loader's errors are still one-line strings; an accessor's is its rendered sentence.
impl From<AccessorError> for String {
    fn from(e: AccessorError) -> String {
        e.to_string()
    }
}

/// What a dense (not sparse) reader asks of its accessor's bufferView, in its own words where
/// it is refused.
struct DenseRules {
    sparse: &'static str,
    no_view: &'static str,
    /// The only byteStride the view may declare (`None`: it may declare none).
    stride: Option<u64>,
    bad_stride: &'static str,
    /// What byteOffset must be a multiple of (the component size).
    align: u64,
}

/// A dense accessor's checked header: its element count and its bytes, from `offset` on, in
/// bufferView `view` (whose length is not yet checked against the count).
struct DenseView<'a> {
    count: u64,
    offset: u64,
    view: usize,
    bytes: &'a [u8],
}

/// The checks [`read_matrices`] and [`read_indices`] share, in the order both make them: no
/// sparse values, a count within limits, a bufferView that exists with an allowed stride and
/// lies inside its buffer, and an aligned byteOffset.
fn dense_view<'a>(
    root: &Root,
    buffers: &'a [Vec<u8>],
    a: &json::Accessor,
    rules: &DenseRules,
) -> Result<DenseView<'a>, AccessorProblem> {
    if a.sparse.is_some() {
        return Err(AccessorProblem::Unsupported(rules.sparse));
    }
    let count = a.count.0;
    if count == 0 || count > MAX_ACCESSOR_COUNT {
        return Err(AccessorProblem::Count(count));
    }
    let view_index = a
        .buffer_view
        .map(|v| v.value())
        .ok_or(AccessorProblem::Unsupported(rules.no_view))?;
    let view = root
        .buffer_views
        .get(view_index)
        .ok_or(AccessorProblem::NoSuchView(view_index))?;
    if view
        .byte_stride
        .is_some_and(|s| Some(s.0 as u64) != rules.stride)
    {
        return Err(AccessorProblem::Unsupported(rules.bad_stride));
    }
    let bytes = view_bytes(root, buffers, view_index).map_err(AccessorProblem::View)?;
    let offset = a.byte_offset.map_or(0, |o| o.0);
    if !offset.is_multiple_of(rules.align) {
        return Err(AccessorProblem::Misaligned {
            offset,
            align: rules.align,
        });
    }
    Ok(DenseView {
        count,
        offset,
        view: view_index,
        bytes,
    })
}

/// Reads accessor `index` as column-major float MAT4s (a skin's `inverseBindMatrices`), checked
/// as [`read_accessor`] checks (sparse values are refused: no exporter writes them for matrices).
pub fn read_matrices(
    root: &Root,
    buffers: &[Vec<u8>],
    index: usize,
    what: &'static str,
) -> Result<Vec<glam::Mat4>, AccessorError> {
    let a = root
        .accessors
        .get(index)
        .ok_or(AccessorError::Missing { what, index })?;
    let at = |problem| AccessorError::Bad {
        what,
        index,
        problem,
    };
    let floats = matches!(
        a.component_type,
        Checked::Valid(json::accessor::GenericComponentType(ComponentType::F32))
    );
    if a.type_ != Checked::Valid(Type::Mat4) || !floats {
        return Err(at(AccessorProblem::Unsupported("must be MAT4 of floats")));
    }
    const ELEMENT: u64 = 64;
    let rules = DenseRules {
        sparse: "sparse matrices are not supported",
        no_view: "has no bufferView",
        stride: Some(ELEMENT),
        bad_stride: "a matrix bufferView must be tightly packed",
        align: 4,
    };
    let DenseView {
        count,
        offset,
        view,
        bytes,
    } = dense_view(root, buffers, a, &rules).map_err(at)?;
    let end = count
        .checked_mul(ELEMENT)
        .and_then(|v| v.checked_add(offset))
        .filter(|&e| e <= bytes.len() as u64)
        .ok_or_else(|| {
            at(AccessorProblem::MatricesPastView {
                count,
                offset,
                view,
                len: bytes.len(),
            })
        })?;
    let mut out = Vec::with_capacity(count as usize);
    for (e, element) in bytes[offset as usize..end as usize]
        .chunks_exact(ELEMENT as usize)
        .enumerate()
    {
        let mut m = [0.0f32; 16];
        for (slot, b) in m.iter_mut().zip(element.chunks_exact(4)) {
            *slot = f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
        }
        let m = glam::Mat4::from_cols_array(&m);
        if !m.is_finite() {
            return Err(at(AccessorProblem::NotFinite(e)));
        }
        out.push(m);
    }
    Ok(out)
}

/// Reads an index accessor as u32 (f32 cannot hold every u32 exactly, so this has its own path).
pub fn read_indices(
    root: &Root,
    buffers: &[Vec<u8>],
    index: usize,
) -> Result<Vec<u32>, AccessorError> {
    let what = "indices";
    let a = root
        .accessors
        .get(index)
        .ok_or(AccessorError::Missing { what, index })?;
    let at = |problem| AccessorError::Bad {
        what,
        index,
        problem,
    };
    if a.type_ != Checked::Valid(Type::Scalar) {
        return Err(at(AccessorProblem::Unsupported("type must be SCALAR")));
    }
    let component = match a.component_type {
        Checked::Valid(json::accessor::GenericComponentType(
            c @ (ComponentType::U8 | ComponentType::U16 | ComponentType::U32),
        )) => c,
        _ => {
            return Err(at(AccessorProblem::Unsupported(
                "componentType must be an unsigned integer",
            )))
        }
    };
    let size = component.size() as u64;
    let rules = DenseRules {
        sparse: "sparse accessors are not supported",
        no_view: "indices need a bufferView",
        stride: None,
        bad_stride: "an index bufferView must not have a byteStride",
        align: size,
    };
    let DenseView {
        count,
        offset,
        view,
        bytes,
    } = dense_view(root, buffers, a, &rules).map_err(at)?;
    let needed = count
        .checked_mul(size)
        .and_then(|v| v.checked_add(offset))
        .ok_or_else(|| at(AccessorProblem::Overflow))?;
    if needed > bytes.len() as u64 {
        return Err(at(AccessorProblem::IndicesPastView {
            count,
            offset,
            needed,
            view,
            len: bytes.len(),
        }));
    }
    let data = &bytes[offset as usize..needed as usize];
    Ok(match component {
        ComponentType::U8 => data.iter().map(|&b| u32::from(b)).collect(),
        ComponentType::U16 => data
            .chunks_exact(2)
            .map(|c| u32::from(u16::from_le_bytes([c[0], c[1]])))
            .collect(),
        _ => data
            .chunks_exact(4)
            .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_round_trip_and_rejection() {
        assert_eq!(base64_decode("aGVsbG8=").as_deref(), Some(&b"hello"[..]));
        assert_eq!(base64_decode("aGk").as_deref(), Some(&b"hi"[..]));
        assert_eq!(base64_decode("a"), None);
        assert_eq!(base64_decode("a*=="), None);
    }

    /// The typed accessor errors render the loader's one-line sentences, word for word.
    #[test]
    fn accessor_errors_name_the_accessor_and_the_problem() {
        let root = Root::from_slice(
            br#"{"asset": {"version": "2.0"}, "buffers": [{"byteLength": 16}],
                "bufferViews": [{"buffer": 0, "byteLength": 16},
                                {"buffer": 0, "byteLength": 16, "byteStride": 4}],
                "accessors": [
                  {"bufferView": 0, "byteOffset": 1, "componentType": 5123, "count": 2, "type": "SCALAR"},
                  {"bufferView": 1, "componentType": 5125, "count": 1, "type": "SCALAR"},
                  {"bufferView": 0, "componentType": 5126, "count": 1, "type": "MAT4"}]}"#,
        )
        .expect("valid JSON");
        let buffers = vec![vec![0u8; 16]];
        let indices = |i| read_indices(&root, &buffers, i).unwrap_err().to_string();
        assert_eq!(indices(9), "indices: accessor 9 does not exist");
        assert_eq!(
            indices(0),
            "indices (accessor 0): byteOffset 1 is not a multiple of 2"
        );
        assert_eq!(
            indices(1),
            "indices (accessor 1): an index bufferView must not have a byteStride"
        );
        assert_eq!(
            read_matrices(&root, &buffers, 2, "inverseBindMatrices")
                .unwrap_err()
                .to_string(),
            "inverseBindMatrices (accessor 2): 1 matrices from offset 0 run past bufferView 0 (16 bytes)"
        );
    }

    #[test]
    fn glb_headers_that_lie_are_errors() {
        assert!(container(b"glTF").is_err());
        let mut glb = b"glTF".to_vec();
        glb.extend_from_slice(&2u32.to_le_bytes());
        glb.extend_from_slice(&1000u32.to_le_bytes());
        assert!(container(&glb).unwrap_err().contains("truncated"));
        let n = glb.len() as u32 + 8;
        glb[8..12].copy_from_slice(&n.to_le_bytes());
        glb.extend_from_slice(&u32::MAX.to_le_bytes());
        glb.extend_from_slice(&CHUNK_JSON.to_le_bytes());
        assert!(container(&glb).unwrap_err().contains("runs past"));
        assert!(container(b"\x89PNG").is_err());
    }
}
