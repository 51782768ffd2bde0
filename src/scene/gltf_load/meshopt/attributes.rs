//! Mode 0, attributes: byte lanes delta-coded in blocks of up to 256 elements, groups of 16.

use super::stream::{open, unzigzag16, unzigzag8, Reader, ATTRIBUTES};
use super::{Extension, MeshoptError};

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
}
