//! The filters applied to decoded attributes: octahedral unit vectors, quaternions, floats as
//! exponent and mantissa, and (KHR only) YCoCg colours.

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

impl Filter {
    pub const ALL: [Self; 5] = [
        Self::None,
        Self::Octahedral,
        Self::Quaternion,
        Self::Exponential,
        Self::Color,
    ];

    /// The extension JSON's name for it.
    pub fn name(self) -> &'static str {
        match self {
            Self::None => "NONE",
            Self::Octahedral => "OCTAHEDRAL",
            Self::Quaternion => "QUATERNION",
            Self::Exponential => "EXPONENTIAL",
            Self::Color => "COLOR",
        }
    }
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

#[cfg(test)]
mod tests {
    use super::*;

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
