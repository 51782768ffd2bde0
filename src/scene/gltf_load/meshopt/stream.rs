//! The byte reader every codec shares: checked reads up to a tail, LEB128, and zigzag.

use super::MeshoptError;

pub(super) const ATTRIBUTES: &str = "ATTRIBUTES";
pub(super) const TRIANGLES: &str = "TRIANGLES";
pub(super) const INDICES: &str = "INDICES";

/// A reader over the compressed bytes that never reads past `end`.
pub(super) struct Reader<'a> {
    pub(super) data: &'a [u8],
    pub(super) pos: usize,
    pub(super) end: usize,
    pub(super) mode: &'static str,
}

impl<'a> Reader<'a> {
    pub(super) fn take(&mut self, n: usize) -> Result<&'a [u8], MeshoptError> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.end);
        let end = end.ok_or(MeshoptError::Truncated(self.mode))?;
        let bytes = &self.data[self.pos..end];
        self.pos = end;
        Ok(bytes)
    }

    pub(super) fn byte(&mut self) -> Result<u8, MeshoptError> {
        Ok(self.take(1)?[0])
    }

    /// Unsigned LEB128 of 1 to 5 bytes; bits past the 32nd are ignored (as the KHR
    /// specification says).
    pub(super) fn varint(&mut self) -> Result<u32, MeshoptError> {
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

    pub(super) fn finish(&self) -> Result<(), MeshoptError> {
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
pub(super) fn open<'a>(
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
pub(super) fn unzigzag8(v: u8) -> u8 {
    if v & 1 != 0 {
        !(v >> 1)
    } else {
        v >> 1
    }
}

/// The signed value a zigzag-coded 16-bit integer stands for.
pub(super) fn unzigzag16(v: u16) -> u16 {
    if v & 1 != 0 {
        !(v >> 1)
    } else {
        v >> 1
    }
}

/// The signed value a zigzag-coded 32-bit integer stands for.
pub(super) fn unzigzag32(v: u32) -> u32 {
    if v & 1 != 0 {
        !(v >> 1)
    } else {
        v >> 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
