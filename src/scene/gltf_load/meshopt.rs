//! `EXT_meshopt_compression` and its Khronos successor `KHR_meshopt_compression`: bufferViews
//! stored compressed by meshoptimizer's codecs (what gltfpack and gltf-transform write),
//! decoded at load from the extensions' bitstream specifications (their Appendix A and B), not
//! from meshoptimizer's code. The KHR extension adds version 1 of the attribute codec and the
//! colour filter; everything else is the same bitstream.
//!
//! A compressed view names its compressed bytes (a buffer range) and how to decode them: `count`
//! elements of `byteStride` bytes, in one of three modes, and for attributes an optional filter.
//!
//! - **Attributes** (mode 0, header `0xa0`): each byte lane of the elements is delta-coded against
//!   the same byte of the element before, in blocks of up to 256 elements, groups of 16 deltas
//!   stored as zeros, 2- or 4-bit codes with an escape to a whole byte, or whole bytes; the first
//!   element's deltas are from a baseline element kept in the stream's 32-byte (or larger) tail.
//! - **Triangles** (mode 1, header `0xe1`): a byte per triangle that mostly names a recent edge
//!   (a 16-edge FIFO) and a recent or new vertex (a 16-vertex FIFO, and the running "next"
//!   index); what does not fit is stored after the codes as LEB128 deltas.
//! - **Indices** (mode 2, header `0xd1`): LEB128 deltas, each from one of two running baselines.
//! - **Filters** on decoded attributes: octahedral unit vectors, quaternions with their largest
//!   component dropped, and floats as a shared exponent and 24-bit mantissa.
//!
//! Everything here reads untrusted bytes: each read is checked, and a stream that ends early,
//! holds bytes past its last element or names a FIFO entry never written decodes to an error,
//! never a panic. Output sizes are the caller's to bound (the memory budget, see `decode_views`).

use super::GltfError;
use crate::scene::budget::{self, Reservation};
use gltf::json::{Root, Value};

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

const ATTRIBUTES: &str = "ATTRIBUTES";
const TRIANGLES: &str = "TRIANGLES";
const INDICES: &str = "INDICES";

/// A reader over the compressed bytes that never reads past `end`.
struct Reader<'a> {
    data: &'a [u8],
    pos: usize,
    end: usize,
    mode: &'static str,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], MeshoptError> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.end);
        let end = end.ok_or(MeshoptError::Truncated(self.mode))?;
        let bytes = &self.data[self.pos..end];
        self.pos = end;
        Ok(bytes)
    }

    fn byte(&mut self) -> Result<u8, MeshoptError> {
        Ok(self.take(1)?[0])
    }

    /// Unsigned LEB128 of 1 to 5 bytes; bits past the 32nd are ignored (as the KHR
    /// specification says).
    fn varint(&mut self) -> Result<u32, MeshoptError> {
        let mut value: u64 = 0;
        for shift in (0..35).step_by(7) {
            let byte = self.byte()?;
            value |= u64::from(byte & 0x7f) << shift;
            if byte & 0x80 == 0 {
                return Ok(value as u32);
            }
        }
        Err(MeshoptError::Truncated(self.mode))
    }

    fn finish(&self) -> Result<(), MeshoptError> {
        match self.end - self.pos {
            0 => Ok(()),
            extra => Err(MeshoptError::Trailing {
                mode: self.mode,
                extra,
            }),
        }
    }
}

/// The stream's header byte checked, and a reader over what lies between it and a tail of
/// `tail` bytes.
fn open<'a>(
    data: &'a [u8],
    mode: &'static str,
    expected: u8,
    tail: usize,
) -> Result<Reader<'a>, MeshoptError> {
    let found = *data.first().ok_or(MeshoptError::Truncated(mode))?;
    if found != expected {
        return Err(MeshoptError::Header {
            mode,
            found,
            expected,
        });
    }
    if data.len() < 1 + tail {
        return Err(MeshoptError::Truncated(mode));
    }
    Ok(Reader {
        data,
        pos: 1,
        end: data.len() - tail,
        mode,
    })
}

/// The signed value a zigzag-coded byte stands for.
fn unzigzag8(v: u8) -> u8 {
    if v & 1 != 0 {
        !(v >> 1)
    } else {
        v >> 1
    }
}

/// The signed value a zigzag-coded 16-bit integer stands for.
fn unzigzag16(v: u16) -> u16 {
    if v & 1 != 0 {
        !(v >> 1)
    } else {
        v >> 1
    }
}

/// The signed value a zigzag-coded 32-bit integer stands for.
fn unzigzag32(v: u32) -> u32 {
    if v & 1 != 0 {
        !(v >> 1)
    } else {
        v >> 1
    }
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

/// Mode 0: `count` elements of `stride` bytes, in version 0 (`0xa0`) or, where `extension`
/// allows, version 1 (`0xa1`).
///
/// Version 1 adds, per attribute block, a 2-bit *control* per byte lane (0: codes of 0, 1, 2 or
/// 4 bits; 1: of 1, 2, 4 or 8 bits; 2: all deltas zero; 3: the deltas stored as they are, one
/// byte per element), and in
/// the tail a *channel mode* per 4 bytes of the element saying how deltas add up: byte-wise
/// (version 0's only way), as 16-bit zigzag deltas, or as a 32-bit XOR, rotated.
pub fn decode_attributes(
    data: &[u8],
    count: usize,
    stride: usize,
    extension: Extension,
) -> Result<Vec<u8>, MeshoptError> {
    if stride == 0 || stride > 256 || !stride.is_multiple_of(4) {
        return Err(MeshoptError::Parameters(format!(
            "byteStride {stride} is not a multiple of 4 up to 256"
        )));
    }
    let v1 = extension == Extension::Khr && data.first() == Some(&0xa1);
    let channels = stride / 4;
    // The tail: the baseline element (and in version 1 the channel modes) at its very end,
    // zero-padded in front to at least 32 bytes (24 in version 1).
    let tail_block = stride + if v1 { channels } else { 0 };
    let tail = tail_block.max(if v1 { 24 } else { 32 });
    let mut reader = open(data, ATTRIBUTES, if v1 { 0xa1 } else { 0xa0 }, tail)?;
    let baseline_at = data.len() - tail_block;
    let mut last: Vec<u8> = data[baseline_at..baseline_at + stride].to_vec();
    let channel_modes: Vec<u8> = if v1 {
        data[data.len() - channels..].to_vec()
    } else {
        vec![0; channels]
    };
    for &m in &channel_modes {
        // Byte and 16-bit deltas take no rotation; only the XOR mode (2) has one.
        if !(m & 15 == 2 || m < 2) {
            return Err(MeshoptError::Parameters(format!(
                "its channel mode {m:#04x} is not one of byte, 16-bit or XOR deltas"
            )));
        }
    }
    let mut out = vec![0u8; count * stride];
    let block_max = ((8192 / stride) & !15).min(256);
    // One block's deltas, lane by lane (`lane * padded + element`).
    let mut deltas = Vec::new();
    for block_start in (0..count).step_by(block_max) {
        let elements = block_max.min(count - block_start);
        let groups = elements.div_ceil(16);
        let padded = groups * 16;
        deltas.clear();
        deltas.resize(stride * padded, 0);
        let controls = if v1 { reader.take(channels)? } else { &[][..] };
        for lane in 0..stride {
            let lane_deltas = &mut deltas[lane * padded..(lane + 1) * padded];
            // Bits per delta for each 2-bit group header.
            let widths: [u32; 4] = match v1.then(|| (controls[lane / 4] >> ((lane % 4) * 2)) & 3) {
                None => [0, 2, 4, 8],
                Some(0) => [0, 1, 2, 4],
                Some(1) => [1, 2, 4, 8],
                Some(2) => continue,
                Some(_) => {
                    // Literal: one byte per element of the block, not rounded up to the group.
                    lane_deltas[..elements].copy_from_slice(reader.take(elements)?);
                    continue;
                }
            };
            let header = reader.take(groups.div_ceil(4))?;
            for (group, group_deltas) in lane_deltas.chunks_exact_mut(16).enumerate() {
                let bits = (header[group / 4] >> ((group % 4) * 2)) & 3;
                decode_group(&mut reader, widths[bits as usize], group_deltas)?;
            }
        }
        for e in 0..elements {
            let element = &mut out[(block_start + e) * stride..][..stride];
            let delta = |lane: usize| deltas[lane * padded + e];
            for (c, &mode) in channel_modes.iter().enumerate() {
                let at = 4 * c;
                let previous = &mut last[at..at + 4];
                match mode & 15 {
                    0 => {
                        for (k, byte) in previous.iter_mut().enumerate() {
                            *byte = byte.wrapping_add(unzigzag8(delta(at + k)));
                        }
                    }
                    1 => {
                        for half in [0, 2] {
                            let d = u16::from_le_bytes([delta(at + half), delta(at + half + 1)]);
                            let p = u16::from_le_bytes([previous[half], previous[half + 1]]);
                            let v = p.wrapping_add(unzigzag16(d));
                            previous[half..half + 2].copy_from_slice(&v.to_le_bytes());
                        }
                    }
                    _ => {
                        let d = u32::from_le_bytes([0, 1, 2, 3].map(|k| delta(at + k)));
                        let p = u32::from_le_bytes([0, 1, 2, 3].map(|k| previous[k]));
                        // The encoder stored the XOR rotated left by the mode's high nibble.
                        let v = p ^ d.rotate_right(u32::from(mode >> 4));
                        previous.copy_from_slice(&v.to_le_bytes());
                    }
                }
                element[at..at + 4].copy_from_slice(previous);
            }
        }
    }
    reader.finish()?;
    Ok(out)
}

/// One group's 16 deltas (`deltas` is 16 long) at `width` bits each: 0 all zero, 8 whole
/// bytes, else packed codes of which an all-ones code escapes to a byte after them. Codes of 2
/// and 4 bits fill a byte from its most significant bits; 1-bit codes from its least.
fn decode_group(reader: &mut Reader, width: u32, deltas: &mut [u8]) -> Result<(), MeshoptError> {
    match width {
        0 => deltas.fill(0),
        8 => deltas.copy_from_slice(reader.take(16)?),
        _ => {
            let per_byte = (8 / width) as usize;
            let codes = reader.take(16 / per_byte)?;
            let sentinel = ((1u32 << width) - 1) as u8;
            for (i, delta) in deltas.iter_mut().enumerate() {
                let slot = (i % per_byte) as u32;
                let shift = if width == 1 {
                    slot
                } else {
                    8 - width * (slot + 1)
                };
                let code = (codes[i / per_byte] >> shift) & sentinel;
                *delta = if code == sentinel {
                    reader.byte()?
                } else {
                    code
                };
            }
        }
    }
    Ok(())
}

/// The edge and vertex FIFOs of the triangle codec, 16 entries each, most recent last.
struct Fifos {
    edges: [(u32, u32); 16],
    vertices: [u32; 16],
    edge_count: usize,
    vertex_count: usize,
}

impl Fifos {
    fn push_edge(&mut self, a: u32, b: u32) {
        self.edges[self.edge_count % 16] = (a, b);
        self.edge_count += 1;
    }

    fn push_vertex(&mut self, v: u32) {
        self.vertices[self.vertex_count % 16] = v;
        self.vertex_count += 1;
    }

    /// Edge `age` (0 the most recent); one never pushed is the stream's error.
    fn edge(&self, age: usize) -> Result<(u32, u32), MeshoptError> {
        if age >= self.edge_count {
            return Err(MeshoptError::Parameters(format!(
                "its triangle stream names edge {age} of a FIFO holding {}",
                self.edge_count.min(16)
            )));
        }
        Ok(self.edges[(self.edge_count - 1 - age) % 16])
    }

    fn vertex(&self, age: usize) -> Result<u32, MeshoptError> {
        if age >= self.vertex_count {
            return Err(MeshoptError::Parameters(format!(
                "its triangle stream names vertex {age} of a FIFO holding {}",
                self.vertex_count.min(16)
            )));
        }
        Ok(self.vertices[(self.vertex_count - 1 - age) % 16])
    }
}

/// Mode 1: `count` indices (a multiple of 3) of a triangle list.
pub fn decode_triangles(data: &[u8], count: usize) -> Result<Vec<u32>, MeshoptError> {
    if !count.is_multiple_of(3) {
        return Err(MeshoptError::Parameters(format!(
            "count {count} is not a whole number of triangles"
        )));
    }
    let mut reader = open(data, TRIANGLES, 0xe1, 16)?;
    let codeaux = &data[data.len() - 16..];
    let codes = reader.take(count / 3)?;
    let mut fifo = Fifos {
        edges: [(0, 0); 16],
        vertices: [0; 16],
        edge_count: 0,
        vertex_count: 0,
    };
    let (mut next, mut last) = (0u32, 0u32);
    let mut out = Vec::with_capacity(count);
    for &code in codes {
        let (high, low) = (usize::from(code >> 4), code & 15);
        let triangle = if high < 15 {
            // A recent edge and a third vertex: new, recent, next to `last`, or explicit.
            let (a, b) = fifo.edge(high)?;
            let c = match low {
                0 => {
                    let c = next;
                    next = next.wrapping_add(1);
                    fifo.push_vertex(c);
                    c
                }
                1..=12 => fifo.vertex(usize::from(low))?,
                13 | 14 => {
                    last = if low == 13 {
                        last.wrapping_sub(1)
                    } else {
                        last.wrapping_add(1)
                    };
                    fifo.push_vertex(last);
                    last
                }
                _ => {
                    last = last.wrapping_add(unzigzag32(reader.varint()?));
                    fifo.push_vertex(last);
                    last
                }
            };
            fifo.push_edge(c, b);
            fifo.push_edge(a, c);
            [a, b, c]
        } else {
            // Three vertices, from the code table or the data: each new, recent or explicit.
            let (explicit_first, zw) = if low < 14 {
                (false, codeaux[usize::from(low)])
            } else {
                let zw = reader.byte()?;
                if zw == 0 {
                    next = 0;
                }
                (low == 15, zw)
            };
            let (z, w) = (zw >> 4, zw & 15);
            let mut explicit = |last: &mut u32| -> Result<u32, MeshoptError> {
                *last = last.wrapping_add(unzigzag32(reader.varint()?));
                Ok(*last)
            };
            let a = if explicit_first {
                explicit(&mut last)?
            } else {
                next = next.wrapping_add(1);
                next - 1
            };
            // Z or W: 0 the next new vertex, 15 (only after an explicit byte) an explicit one,
            // else the FIFO's entry Z − 1 — read before this triangle pushes anything.
            let mut third =
                |k: u8, last: &mut u32, next: &mut u32| -> Result<(u32, bool), MeshoptError> {
                    match k {
                        0 => {
                            *next = next.wrapping_add(1);
                            Ok((*next - 1, true))
                        }
                        15 if low >= 14 => Ok((explicit(last)?, true)),
                        _ => Ok((fifo.vertex(usize::from(k) - 1)?, false)),
                    }
                };
            let (b, push_b) = third(z, &mut last, &mut next)?;
            let (c, push_c) = third(w, &mut last, &mut next)?;
            fifo.push_edge(b, a);
            fifo.push_edge(c, b);
            fifo.push_edge(a, c);
            fifo.push_vertex(a);
            if push_b {
                fifo.push_vertex(b);
            }
            if push_c {
                fifo.push_vertex(c);
            }
            [a, b, c]
        };
        out.extend_from_slice(&triangle);
    }
    reader.finish()?;
    Ok(out)
}

/// Mode 2: `count` indices of any topology.
pub fn decode_indices(data: &[u8], count: usize) -> Result<Vec<u32>, MeshoptError> {
    let mut reader = open(data, INDICES, 0xd1, 4)?;
    let mut baselines = [0u32; 2];
    let mut out = Vec::with_capacity(count);
    for _ in 0..count {
        let v = reader.varint()?;
        let baseline = &mut baselines[(v & 1) as usize];
        *baseline = baseline.wrapping_add(unzigzag32(v >> 1));
        out.push(*baseline);
    }
    reader.finish()?;
    Ok(out)
}

/// The post-decoding filter of an attribute stream.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Filter {
    None,
    Octahedral,
    Quaternion,
    Exponential,
    /// `KHR_meshopt_compression` only: RGBA as YCoCg and alpha, at a precision per element.
    Color,
}

/// Applies `filter` to decoded elements of `stride` bytes, in place.
pub fn unfilter(filter: Filter, data: &mut [u8], stride: usize) {
    match filter {
        Filter::None => {}
        Filter::Octahedral if stride == 4 => {
            for e in data.chunks_exact_mut(4) {
                let v: [f32; 4] = std::array::from_fn(|k| f32::from(e[k] as i8));
                let [x, y, z] = octahedral(v[0], v[1], v[2]);
                let q = |c: f32| (c * 127.0).round() as i8 as u8;
                e[..3].copy_from_slice(&[q(x), q(y), q(z)]);
            }
        }
        Filter::Octahedral => {
            for e in data.chunks_exact_mut(8) {
                let v = i16s(e);
                let [x, y, z] = octahedral(f32::from(v[0]), f32::from(v[1]), f32::from(v[2]));
                put_i16s(&mut e[..6], [x, y, z].map(|c| (c * 32767.0).round() as i16));
            }
        }
        Filter::Quaternion => {
            for e in data.chunks_exact_mut(8) {
                let v = i16s(e);
                let range = std::f32::consts::FRAC_1_SQRT_2;
                // The fourth input is 1.0 at the stream's precision, but for its low two bits,
                // which name the largest (dropped) component.
                let one = f32::from(v[3] | 3);
                let [x, y, z] = [v[0], v[1], v[2]].map(|c| f32::from(c) / one * range);
                let w = (1.0 - x * x - y * y - z * z).max(0.0).sqrt();
                let largest = (v[3] & 3) as usize;
                let mut q = [0i16; 4];
                for (k, c) in [w, x, y, z].into_iter().enumerate() {
                    q[(largest + k) % 4] = (c * 32767.0).round() as i16;
                }
                put_i16s(e, q);
            }
        }
        Filter::Color if stride == 4 => {
            for e in data.chunks_exact_mut(4) {
                let [y, a] = [e[0], e[3]].map(i32::from);
                let [co, cg] = [e[1], e[2]].map(|c| i32::from(c as i8));
                let rgba = ycocg(y, co, cg, a, 255.0);
                for (out, c) in e.iter_mut().zip(rgba) {
                    *out = c.round() as u8;
                }
            }
        }
        Filter::Color => {
            for e in data.chunks_exact_mut(8) {
                let v = i16s(e);
                let [y, a] = [v[0], v[3]].map(|c| i32::from(c as u16));
                let rgba = ycocg(y, i32::from(v[1]), i32::from(v[2]), a, 65535.0);
                for (k, c) in rgba.into_iter().enumerate() {
                    e[2 * k..2 * k + 2].copy_from_slice(&(c.round() as u16).to_le_bytes());
                }
            }
        }
        Filter::Exponential => {
            for e in data.chunks_exact_mut(4) {
                let v = i32::from_le_bytes([e[0], e[1], e[2], e[3]]);
                let (exponent, mantissa) = (v >> 24, (v << 8) >> 8);
                // The valid exponents are −100..=100; outside, the result is unspecified (and
                // here merely infinite or zero).
                let value = mantissa as f32 * 2f32.powi(exponent);
                e.copy_from_slice(&value.to_le_bytes());
            }
        }
    }
}

/// RGBA from luma `y`, chroma `co` and `cg` and alpha `a` stored at K bits, K read from the
/// alpha's top bit (set at bit K − 1), scaled to `max` (255 or 65535). Out-of-range input, which
/// the encoder never writes, decodes to something saturated, never a panic.
fn ycocg(y: i32, co: i32, cg: i32, a: i32, max: f32) -> [f32; 4] {
    let top = 31 - a.max(1).leading_zeros() as i32;
    let full = (1i32 << (top + 1)) - 1;
    let (r, g, b) = (y + co - cg, y + cg, y - co - cg);
    // Alpha has one bit fewer: widen it, repeating its last bit.
    let a = a & (full >> 1);
    let a = (a << 1) | (a & 1);
    let scale = max / full as f32;
    [r, g, b, a].map(|c| c as f32 * scale)
}

/// A unit vector from octahedral coordinates `(x, y)` in units of `one`.
fn octahedral(x: f32, y: f32, one: f32) -> [f32; 3] {
    let (mut x, mut y) = (x / one, y / one);
    let z = 1.0 - x.abs() - y.abs();
    // The lower hemisphere is folded over the diagonals.
    let t = z.min(0.0);
    x -= t.copysign(x);
    y -= t.copysign(y);
    let length = (x * x + y * y + z * z).sqrt();
    [x / length, y / length, z / length]
}

fn i16s(e: &[u8]) -> [i16; 4] {
    std::array::from_fn(|k| i16::from_le_bytes([e[2 * k], e[2 * k + 1]]))
}

fn put_i16s<const N: usize>(e: &mut [u8], v: [i16; N]) {
    for (k, c) in v.into_iter().enumerate() {
        e[2 * k..2 * k + 2].copy_from_slice(&c.to_le_bytes());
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
        let mode = match text("mode", "")? {
            "ATTRIBUTES" => Mode::Attributes,
            "TRIANGLES" => Mode::Triangles,
            "INDICES" => Mode::Indices,
            other => return Err(bad(&format!("mode {:?} is not one of the three", other))),
        };
        let filter = match text("filter", "NONE")? {
            "NONE" => Filter::None,
            "OCTAHEDRAL" => Filter::Octahedral,
            "QUATERNION" => Filter::Quaternion,
            "EXPONENTIAL" => Filter::Exponential,
            "COLOR" if extension == Extension::Khr => Filter::Color,
            other => {
                return Err(bad(&format!(
                    "filter {other:?} is not one {} defines",
                    extension.name()
                )))
            }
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
    let views: Vec<(usize, Compressed)> = compressed_views(root)
        .into_iter()
        .map(|(view, extension, json)| {
            Compressed::from_json(extension, json)
                .map(|c| (view, c))
                .map_err(|problem| GltfError::Meshopt {
                    view,
                    extension: extension.name(),
                    problem,
                })
        })
        .collect::<Result<_, _>>()?;
    if views.is_empty() {
        return Ok(None);
    }
    let total = views.iter().try_fold(0u64, |sum, (view, c)| {
        let len = c.decoded_len().ok_or_else(|| GltfError::Meshopt {
            view: *view,
            extension: c.extension.name(),
            problem: MeshoptError::Parameters("its count × byteStride overflows".into()),
        })?;
        Ok::<u64, GltfError>(sum.saturating_add(len as u64))
    })?;
    let reservation = budget::process().reserve_for(
        total,
        &format!("decoding {} compressed bufferViews", views.len()),
        "decoded vertex and index data",
        "the file's EXT_meshopt_compression streams claim more than fits",
    )?;
    for (view, compressed) in views {
        let extension = compressed.extension.name();
        let fail = |problem| GltfError::Meshopt {
            view,
            extension,
            problem,
        };
        let parent = &root.buffer_views[view];
        // The decoded data must fill the view as declared (the extension's rule).
        if parent.byte_length.0 != compressed.decoded_len().unwrap_or(0) as u64 {
            return Err(fail(MeshoptError::Parameters(format!(
                "count × byteStride is {} bytes but the bufferView's byteLength is {}",
                compressed.decoded_len().unwrap_or(0),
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
    fn the_specifications_four_bit_example_decodes_to_its_deltas() {
        // Appendix A's example: 16 four-bit codes, two escaped to the bytes after them.
        let bytes = [0x17, 0x5f, 0xf0, 0xbc, 0x77, 0xa9, 0x21, 0x00, 0x34, 0xb5];
        let mut reader = Reader {
            data: &bytes,
            pos: 0,
            end: bytes.len(),
            mode: ATTRIBUTES,
        };
        let mut deltas = [0u8; 16];
        decode_group(&mut reader, 4, &mut deltas).unwrap();
        let signed: Vec<i8> = deltas.iter().map(|&d| unzigzag8(d) as i8).collect();
        assert_eq!(
            signed,
            [-1, -4, -3, 26, -91, 0, -6, 6, -4, -4, 5, -5, 1, -1, 0, 0]
        );
        reader.finish().unwrap();
    }

    #[test]
    fn leb128_reads_the_specifications_examples_and_refuses_overlong_ones() {
        // The specification's third example reads `0xff 0xa0 0x05 => 0x1fd005`, which takes
        // the groups most significant first; its second (`0x81 0x04 => 0x201`) and the
        // unsigned LEB128 it cites take them least significant first, and so do the streams
        // meshoptimizer's encoder writes (tests/meshopt_independent.rs): 0x7f + 0x20·2⁷ + 5·2¹⁴.
        for (bytes, value) in [
            (&[0x7f][..], 0x7f),
            (&[0x81, 0x04][..], 0x201),
            (&[0xff, 0xa0, 0x05][..], 0x1507f),
        ] {
            let mut reader = Reader {
                data: bytes,
                pos: 0,
                end: bytes.len(),
                mode: INDICES,
            };
            assert_eq!(reader.varint(), Ok(value));
        }
        let overlong = [0xff; 6];
        let mut reader = Reader {
            data: &overlong,
            pos: 0,
            end: 6,
            mode: INDICES,
        };
        assert!(reader.varint().is_err());
    }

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

    #[test]
    fn a_fresh_triangle_then_one_on_its_edge() {
        // 0xf0 with codeaux[0] = 0x00: three new vertices (0, 1, 2); then 0x00: the most recent
        // edge (2, 0)... as pushed (a, c) = (0, 2), and the next new vertex 3.
        let mut stream = vec![0xe1, 0xf0, 0x00];
        stream.extend([0u8; 16]);
        assert_eq!(decode_triangles(&stream, 6), Ok(vec![0, 1, 2, 0, 2, 3]));
    }

    #[test]
    fn filters_decode_unit_vectors_quaternions_and_floats() {
        // Octahedral, 8-bit: (0, 0) at one = 127 is +Z; the fourth byte passes through.
        let mut v = [0, 0, 127, 9];
        unfilter(Filter::Octahedral, &mut v, 4);
        assert_eq!(v, [0, 0, 127, 9]);
        // Quaternion: the identity, w largest (index 3), the others 0, one = 0x7fff | 3.
        let mut q = [0u8; 8];
        put_i16s(&mut q, [0, 0, 0, 0x7ffc | 3]);
        unfilter(Filter::Quaternion, &mut q, 8);
        assert_eq!(i16s(&q), [0, 0, 0, 32767]);
        // Exponential: 3 × 2^-1.
        let mut f = ((-1i32 << 24) | 3).to_le_bytes();
        unfilter(Filter::Exponential, &mut f, 4);
        assert_eq!(f32::from_le_bytes(f), 1.5);
    }
}
