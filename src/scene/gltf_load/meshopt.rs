//! `EXT_meshopt_compression` and its Khronos successor `KHR_meshopt_compression`: bufferViews
//! stored compressed by meshoptimizer's codecs (what gltfpack and gltf-transform write),
//! decoded at load from the extensions' bitstream specifications (their Appendix A and B), not
//! from meshoptimizer's code. The KHR extension adds version 1 of the attribute codec and the
//! colour filter; everything else is the same bitstream.
//!
//! A compressed view names its compressed bytes (a buffer range) and how to decode them: `count`
//! elements of `byteStride` bytes, in one of three modes, and for attributes an optional filter.
//!
//! - **Attributes** (mode 0, header `0xa0`, or `0xa1` for the KHR extension's version 1): each
//!   byte lane of the elements is delta-coded against the same byte of the element before, in
//!   blocks of up to 256 elements, groups of 16 deltas stored as zeros, 2- or 4-bit codes with an
//!   escape to a whole byte, or whole bytes; the first element's deltas are from a baseline
//!   element kept in the stream's tail. Version 1 adds 1-bit codes, literal lanes, and 16-bit
//!   and XOR deltas per 4-byte channel.
//! - **Triangles** (mode 1, header `0xe1`): a byte per triangle that mostly names a recent edge
//!   (a 16-edge FIFO) and a recent or new vertex (a 16-vertex FIFO, and the running "next"
//!   index); what does not fit is stored after the codes as LEB128 deltas.
//! - **Indices** (mode 2, header `0xd1`): LEB128 deltas, each from one of two running baselines.
//! - **Filters** on decoded attributes: octahedral unit vectors, quaternions with their largest
//!   component dropped, floats as a shared exponent and 24-bit mantissa, and (KHR) YCoCg colours.
//!
//! Everything here reads untrusted bytes: each read is checked, and a stream that ends early,
//! holds bytes past its last element or names a FIFO entry never written decodes to an error,
//! never a panic. Output sizes are the caller's to bound (the memory budget, see `decode_views`).
//!
//! Layout: `stream` (the checked reader, LEB128, zigzag), `attributes`, `indices` (triangles and
//! index lists), `filters`; this file reads the extension's JSON and decodes a file's views.

mod attributes;
mod filters;
mod indices;
mod stream;

pub use attributes::decode_attributes;
pub use filters::{unfilter, Filter};
pub use indices::{decode_indices, decode_triangles};

use super::GltfError;
use crate::scene::budget::{self, Reservation};
use gltf::json::{Root, Value};
use stream::{ATTRIBUTES, INDICES, TRIANGLES};

/// Why a compressed view cannot be decoded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum MeshoptError {
    #[error("its {mode} stream starts with {found:#04x}, not {expected:#04x}")]
    Header {
        mode: &'static str,
        found: u8,
        expected: u8,
    },
    #[error("its {0} stream ends before the data it promises")]
    Truncated(&'static str),
    #[error("its {mode} stream holds {extra} byte(s) past its last element")]
    Trailing { mode: &'static str, extra: usize },
    #[error("{0}")]
    Parameters(String),
}

/// The attribute bitstream versions a stream may use: `EXT_meshopt_compression` has version 0
/// only; `KHR_meshopt_compression` adds version 1 (and the colour filter).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Extension {
    Ext,
    Khr,
}

impl Extension {
    pub const ALL: [Self; 2] = [Self::Ext, Self::Khr];

    pub fn name(self) -> &'static str {
        match self {
            Self::Ext => "EXT_meshopt_compression",
            Self::Khr => "KHR_meshopt_compression",
        }
    }
}

/// What a bufferView's `EXT_meshopt_compression` object says, checked against its rules.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Compressed {
    /// Which of the two extensions names the view: it decides the bitstream versions and filters.
    pub extension: Extension,
    pub buffer: usize,
    pub byte_offset: usize,
    pub byte_length: usize,
    pub byte_stride: usize,
    pub count: usize,
    pub mode: Mode,
    pub filter: Filter,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    Attributes,
    Triangles,
    Indices,
}

impl Mode {
    pub const ALL: [Self; 3] = [Self::Attributes, Self::Triangles, Self::Indices];

    /// The extension JSON's name for it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Attributes => ATTRIBUTES,
            Self::Triangles => TRIANGLES,
            Self::Indices => INDICES,
        }
    }
}

impl Compressed {
    /// Reads the extension object of a bufferView; `Err` names the property that is wrong.
    pub fn from_json(extension: Extension, value: &Value) -> Result<Self, MeshoptError> {
        let bad = |what: &str| MeshoptError::Parameters(format!("its {what}"));
        let number = |key: &str, default: Option<usize>| match value.get(key) {
            None => default.ok_or_else(|| bad(&format!("'{key}' is missing"))),
            Some(v) => v
                .as_u64()
                .and_then(|n| usize::try_from(n).ok())
                .ok_or_else(|| bad(&format!("'{key}' is not a whole number"))),
        };
        let text = |key: &str, default: &'static str| match value.get(key) {
            None => Ok(default),
            Some(v) => v
                .as_str()
                .ok_or_else(|| bad(&format!("'{key}' is not a string"))),
        };
        let mode = text("mode", "")?;
        let Some(mode) = Mode::ALL.into_iter().find(|m| m.name() == mode) else {
            return Err(bad(&format!("mode {mode:?} is not one of the three")));
        };
        let filter = text("filter", "NONE")?;
        let defined =
            |f: &Filter| f.name() == filter && (*f != Filter::Color || extension == Extension::Khr);
        let Some(filter) = Filter::ALL.into_iter().find(defined) else {
            return Err(bad(&format!(
                "filter {filter:?} is not one {} defines",
                extension.name()
            )));
        };
        let compressed = Self {
            extension,
            buffer: number("buffer", None)?,
            byte_offset: number("byteOffset", Some(0))?,
            byte_length: number("byteLength", None)?,
            byte_stride: number("byteStride", None)?,
            count: number("count", None)?,
            mode,
            filter,
        };
        compressed.check()?;
        Ok(compressed)
    }

    /// The extension's validity rules on mode, filter and stride.
    fn check(&self) -> Result<(), MeshoptError> {
        let stride = self.byte_stride;
        let ok = match (self.mode, self.filter) {
            (Mode::Attributes, filter) => {
                stride.is_multiple_of(4)
                    && (1..=256).contains(&stride)
                    && match filter {
                        Filter::None | Filter::Exponential => true,
                        Filter::Octahedral | Filter::Color => stride == 4 || stride == 8,
                        Filter::Quaternion => stride == 8,
                    }
            }
            (Mode::Triangles | Mode::Indices, Filter::None) => stride == 2 || stride == 4,
            _ => false,
        };
        if !ok {
            return Err(MeshoptError::Parameters(format!(
                "byteStride {stride} does not suit mode {:?} with filter {:?}",
                self.mode, self.filter
            )));
        }
        Ok(())
    }

    /// Bytes once decoded.
    pub fn decoded_len(&self) -> Option<usize> {
        self.count.checked_mul(self.byte_stride)
    }

    /// Decodes `data` (the compressed range) into `count × byteStride` bytes.
    pub fn decode(&self, data: &[u8]) -> Result<Vec<u8>, MeshoptError> {
        let stride = self.byte_stride;
        let indices = match self.mode {
            Mode::Attributes => {
                let mut out = decode_attributes(data, self.count, stride, self.extension)?;
                unfilter(self.filter, &mut out, stride);
                return Ok(out);
            }
            Mode::Triangles => decode_triangles(data, self.count)?,
            Mode::Indices => decode_indices(data, self.count)?,
        };
        // 16-bit indices keep the low 16 bits (the specification's wraparound); an index past
        // the mesh's vertices is then the accessor reader's error.
        let mut out = Vec::with_capacity(indices.len() * stride);
        for i in indices {
            if stride == 2 {
                out.extend_from_slice(&(i as u16).to_le_bytes());
            } else {
                out.extend_from_slice(&i.to_le_bytes());
            }
        }
        Ok(out)
    }
}

/// The compressed views of `root` (index, extension and its object), in view order; a view
/// with both extensions is read by the KHR one.
pub fn compressed_views(root: &Root) -> Vec<(usize, Extension, &Value)> {
    root.buffer_views
        .iter()
        .enumerate()
        .filter_map(|(i, view)| {
            let others = &view.extensions.as_ref()?.others;
            [Extension::Khr, Extension::Ext]
                .into_iter()
                .find_map(|e| Some((i, e, others.get(e.name())?)))
        })
        .collect()
}

/// Decodes every compressed bufferView of `root` from its buffer range in `buffers`, and makes
/// it an ordinary view of a new buffer (appended to both) that holds the decoded bytes, so that
/// the accessor reader needs to know nothing of the extension. The decoded bytes are held
/// against the process's memory budget by the returned reservation (released when dropped):
/// a few bytes of a hostile stream may claim gigabytes (attributes decode up to 64 bytes per
/// byte read, and `count` is the file's word).
pub fn decode_views(
    root: &mut Root,
    buffers: &mut Vec<Vec<u8>>,
) -> Result<Option<Reservation>, GltfError> {
    // Each view with its decoded length, count × byteStride.
    let views: Vec<(usize, Compressed, usize)> = compressed_views(root)
        .into_iter()
        .map(|(view, extension, json)| {
            let fail = |problem| GltfError::Meshopt {
                view,
                extension: extension.name(),
                problem,
            };
            let compressed = Compressed::from_json(extension, json).map_err(fail)?;
            let len = compressed.decoded_len().ok_or_else(|| {
                fail(MeshoptError::Parameters(
                    "its count × byteStride overflows".into(),
                ))
            })?;
            Ok((view, compressed, len))
        })
        .collect::<Result<_, GltfError>>()?;
    if views.is_empty() {
        return Ok(None);
    }
    let total = views
        .iter()
        .fold(0u64, |sum, (_, _, len)| sum.saturating_add(*len as u64));
    let reservation = budget::process().reserve_for(
        total,
        &format!("decoding {} compressed bufferViews", views.len()),
        "decoded vertex and index data",
        "the file's EXT_meshopt_compression streams claim more than fits",
    )?;
    for (view, compressed, len) in views {
        let extension = compressed.extension.name();
        let fail = |problem| GltfError::Meshopt {
            view,
            extension,
            problem,
        };
        let parent = &root.buffer_views[view];
        // The decoded data must fill the view as declared (the extension's rule).
        if parent.byte_length.0 != len as u64 {
            return Err(fail(MeshoptError::Parameters(format!(
                "count × byteStride is {len} bytes but the bufferView's byteLength is {}",
                parent.byte_length.0
            ))));
        }
        let source = buffers.get(compressed.buffer).ok_or_else(|| {
            fail(MeshoptError::Parameters(format!(
                "buffer {} does not exist",
                compressed.buffer
            )))
        })?;
        let range = compressed
            .byte_offset
            .checked_add(compressed.byte_length)
            .filter(|&end| end <= source.len())
            .map(|end| &source[compressed.byte_offset..end])
            .ok_or_else(|| {
                fail(MeshoptError::Parameters(format!(
                    "bytes {}..+{} are past buffer {}'s {} bytes",
                    compressed.byte_offset,
                    compressed.byte_length,
                    compressed.buffer,
                    source.len()
                )))
            })?;
        let decoded = compressed.decode(range).map_err(fail)?;
        let template = root.buffers[parent.buffer.value()].clone();
        root.buffers.push(gltf::json::Buffer {
            byte_length: (decoded.len() as u64).into(),
            uri: None,
            ..template
        });
        let view = &mut root.buffer_views[view];
        view.buffer = gltf::json::Index::new(buffers.len() as u32);
        view.byte_offset = Some(0u64.into());
        buffers.push(decoded);
    }
    Ok(Some(reservation))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_headerless_or_padded_streams_are_errors() {
        // Attributes: one 4-byte element whose deltas are all zero: header, one header byte per
        // lane, and the 32-byte tail whose last 4 bytes are the baseline.
        let mut stream = vec![0xa0, 0, 0, 0, 0];
        stream.extend([0u8; 28]);
        stream.extend([1, 2, 3, 4]);
        assert_eq!(
            decode_attributes(&stream, 1, 4, Extension::Ext),
            Ok(vec![1, 2, 3, 4])
        );
        let mut padded = stream.clone();
        padded.insert(5, 0);
        assert!(matches!(
            decode_attributes(&padded, 1, 4, Extension::Ext),
            Err(MeshoptError::Trailing { extra: 1, .. })
        ));
        assert!(decode_attributes(&stream[..20], 1, 4, Extension::Ext).is_err());
        assert!(decode_attributes(&[0xa1; 40], 1, 4, Extension::Ext).is_err());
        // A triangle naming an edge before any was pushed.
        let mut triangles = vec![0xe1, 0x00];
        triangles.extend([0u8; 16]);
        assert!(decode_triangles(&triangles, 3).is_err());
        // Indices: 0, then +2 on the same baseline, and the 4-byte tail.
        assert_eq!(
            decode_indices(&[0xd1, 0x00, 0x08, 0, 0, 0, 0], 2),
            Ok(vec![0, 2])
        );
        assert!(decode_indices(&[0xd1, 0x80], 1).is_err());
    }
}
