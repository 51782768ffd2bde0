//! The bytes of a glTF file, read by hand: the GLB container, its buffers (the GLB BIN chunk,
//! external files, `data:` URIs) and their bufferViews. Nothing here trusts a number from the
//! file: every length is checked against the bytes really there before one is read, and a URI
//! may only name a file inside the model's directory ([`crate::scene::asset_path`]).

use super::access_error::{ContainerError, Truncation, UriError, ViewError};
use super::GltfError;
use crate::scene::input_file::{self, InputError};
use gltf::json::Root;
use std::path::{Path, PathBuf};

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
pub fn container(bytes: &[u8]) -> Result<Container<'_>, ContainerError> {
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
            _ => Err(ContainerError::NotGltf),
        };
    }
    let u32_at = |at: usize| -> Option<u32> {
        let b = bytes.get(at..at.checked_add(4)?)?;
        Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    };
    let truncated = |what| ContainerError::Truncated {
        what,
        len: bytes.len(),
    };
    let version = u32_at(4).ok_or_else(|| truncated(Truncation::NoHeader))?;
    if version != 2 {
        return Err(ContainerError::Version(version));
    }
    let total = u32_at(8).ok_or_else(|| truncated(Truncation::NoHeader))? as usize;
    if total > bytes.len() {
        return Err(truncated(Truncation::HeaderSays(total)));
    }
    let bytes = &bytes[..total];
    let mut at = 12usize;
    let mut json = None;
    let mut bin = None;
    while at < bytes.len() {
        let len = u32_at(at).ok_or_else(|| truncated(Truncation::ChunkHeader))? as usize;
        let kind = u32_at(at + 4).ok_or_else(|| truncated(Truncation::ChunkHeader))?;
        let start = at + 8;
        let end = start
            .checked_add(len)
            .filter(|&e| e <= bytes.len())
            .ok_or_else(|| truncated(Truncation::ChunkPastEnd(len)))?;
        match kind {
            CHUNK_JSON if json.is_none() => json = Some(&bytes[start..end]),
            CHUNK_BIN if json.is_some() && bin.is_none() => bin = Some(&bytes[start..end]),
            CHUNK_JSON | CHUNK_BIN => return Err(ContainerError::ChunksOutOfOrder),
            _ => {} // Unknown chunk types must be ignored (spec).
        }
        // Chunks are 4-byte aligned; a sloppy writer's last chunk may not be padded.
        at = end.checked_add(3).map_or(usize::MAX, |e| e & !3);
    }
    let json = json.ok_or(ContainerError::NoJsonChunk)?;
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
) -> Result<Vec<Vec<u8>>, GltfError> {
    let mut out = Vec::with_capacity(root.buffers.len());
    // EXT_ and KHR_meshopt_compression: a buffer with no data of its own may stand in for the decoded
    // bytes of the compressed views that name it (their "fallback"). It is read as empty: a
    // view into it that is not compressed is then past its end, an error.
    let meshopt = root
        .extensions_used
        .iter()
        .any(|e| e == "EXT_meshopt_compression" || e == "KHR_meshopt_compression");
    for (i, buffer) in root.buffers.iter().enumerate() {
        let declared = buffer.byte_length.0;
        let data = match &buffer.uri {
            None => match (i, bin) {
                (0, Some(bin)) => bin.to_vec(),
                _ if meshopt => {
                    out.push(Vec::new());
                    continue;
                }
                _ => return Err(GltfError::NoBinChunk(i)),
            },
            Some(uri) => resolve_uri(uri, base_dir, files)
                .map_err(|problem| GltfError::BufferUri { buffer: i, problem })?,
        };
        if (data.len() as u64) < declared {
            return Err(GltfError::BufferShort {
                buffer: i,
                declared,
                len: data.len(),
            });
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
) -> Result<Vec<u8>, UriError> {
    if let Some(rest) = uri.strip_prefix("data:") {
        let (_, payload) = rest.split_once(";base64,").ok_or(UriError::NotBase64)?;
        return base64_decode(payload).ok_or(UriError::BadBase64);
    }
    if uri.contains("://") {
        return Err(UriError::Url(uri.to_string()));
    }
    let rel = percent_decode(uri).ok_or_else(|| UriError::BadPercentEncoding(uri.to_string()))?;
    let path = crate::scene::asset_path::confine(base_dir, &rel)?;
    files.push(path.clone());
    input_file::read(&path).map_err(|problem| match problem {
        InputError::NotFound => UriError::NotFound { name: rel, path },
        _ => UriError::Unreadable { name: rel, problem },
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
) -> Result<&'a [u8], ViewError> {
    let view = root
        .buffer_views
        .get(index)
        .ok_or(ViewError::Missing(index))?;
    let missing = || ViewError::NoBuffer {
        view: index,
        buffer: view.buffer.value(),
    };
    let buffer = buffers.get(view.buffer.value()).ok_or_else(missing)?;
    let declared = root.buffers.get(view.buffer.value()).ok_or_else(missing)?;
    let offset = view.byte_offset.map_or(0, |o| o.0);
    let end = offset
        .checked_add(view.byte_length.0)
        .filter(|&e| e <= declared.byte_length.0)
        .filter(|&e| e <= buffer.len() as u64)
        .ok_or_else(|| ViewError::PastBuffer {
            view: index,
            offset,
            length: view.byte_length.0,
            buffer: view.buffer.value(),
            len: buffer.len(),
        })?;
    Ok(&buffer[offset as usize..end as usize])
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

    #[test]
    fn glb_headers_that_lie_are_errors() {
        assert!(container(b"glTF").is_err());
        let mut glb = b"glTF".to_vec();
        glb.extend_from_slice(&2u32.to_le_bytes());
        glb.extend_from_slice(&1000u32.to_le_bytes());
        assert!(container(&glb)
            .unwrap_err()
            .to_string()
            .contains("truncated"));
        let n = glb.len() as u32 + 8;
        glb[8..12].copy_from_slice(&n.to_le_bytes());
        glb.extend_from_slice(&u32::MAX.to_le_bytes());
        glb.extend_from_slice(&CHUNK_JSON.to_le_bytes());
        assert!(container(&glb)
            .unwrap_err()
            .to_string()
            .contains("runs past"));
        assert!(container(b"\x89PNG").is_err());
    }
}
