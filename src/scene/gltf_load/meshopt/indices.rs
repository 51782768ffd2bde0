//! Modes 1 and 2: triangle lists through the edge and vertex FIFOs, and other index lists as
//! deltas from two baselines.

use super::stream::{open, unzigzag32, INDICES, TRIANGLES};
use super::MeshoptError;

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fresh_triangle_then_one_on_its_edge() {
        // 0xf0 with codeaux[0] = 0x00: three new vertices (0, 1, 2); then 0x00: the most recent
        // edge (2, 0)... as pushed (a, c) = (0, 2), and the next new vertex 3.
        let mut stream = vec![0xe1, 0xf0, 0x00];
        stream.extend([0u8; 16]);
        assert_eq!(decode_triangles(&stream, 6), Ok(vec![0, 1, 2, 0, 2, 3]));
    }
}
