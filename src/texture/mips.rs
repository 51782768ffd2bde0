//! Mip chains of unit normals, built from vectors, never from bytes.
//!
//! Each level texel is the mean of its children's *unnormalised* averages, so its length `|Na|` is the
//! length of the mean of every level-0 unit normal beneath it (at level 1 that is the plain average of
//! the 2×2 unit vectors). `|Na| < 1` measures how much the normals under a texel disagree; Toksvig
//! turns it into a lower effective shininess so that distant bumpy surfaces do not sparkle.

use glam::Vec3;

use super::normal_map::NormalMap;
use super::parallel::{self, RowSlice};

/// One level: renormalised unit normals plus the length of the average they came from.
#[derive(Debug, Clone, PartialEq)]
pub struct MipLevel {
    pub width: u32,
    pub height: u32,
    /// Unit vectors, row by row, top row first.
    pub normals: Vec<Vec3>,
    /// `|Na|` per texel in [0, 1]; 1 on level 0.
    pub lengths: Vec<f32>,
}

/// Levels from the full-size map (index 0) down to 1×1.
#[derive(Debug, Clone, PartialEq)]
pub struct MipChain {
    pub levels: Vec<MipLevel>,
}

/// Number of levels of a full chain down to 1×1: `floor(log2(max(w, h))) + 1`.
pub fn level_count(width: u32, height: u32) -> u32 {
    32 - width.max(height).max(1).leading_zeros()
}

/// Size of level `level`, each dimension halved (rounding down) but at least 1.
pub fn level_size(width: u32, height: u32, level: u32) -> (u32, u32) {
    let shift = level.min(31);
    ((width >> shift).max(1), (height >> shift).max(1))
}

impl MipChain {
    /// Builds the full chain. The base level's vectors are renormalised once more on the way in so
    /// that a caller-built [`NormalMap`] with slightly off vectors still yields a sane chain.
    /// Large levels are filtered in bands of rows across threads; the texels are the same for any
    /// thread count (each depends on its own footprint alone).
    pub fn build(map: &NormalMap) -> Self {
        Self::build_on(map, parallel::max_threads())
    }

    /// [`build`](MipChain::build) on at most `threads` threads.
    fn build_on(map: &NormalMap, threads: usize) -> Self {
        let (w, h) = (map.width as usize, map.height as usize);
        let mut normals = vec![Vec3::Z; map.texels.len()];
        if w > 0 && normals.len() == w * h {
            let split = parallel::threads_for(h, w, threads);
            parallel::fill_rows(RowSlice::new(&mut normals, w), h, split, |first, band| {
                let src = &map.texels[first * w..first * w + band.data.len()];
                for (n, s) in band.data.iter_mut().zip(src) {
                    *n = s.try_normalize().unwrap_or(Vec3::Z);
                }
            });
        } else {
            // Not a `width × height` map (a hand-built one): renormalise as given.
            for (n, s) in normals.iter_mut().zip(&map.texels) {
                *n = s.try_normalize().unwrap_or(Vec3::Z);
            }
        }
        let base = MipLevel {
            width: map.width,
            height: map.height,
            normals,
            lengths: vec![1.0; map.texels.len()],
        };
        let mut levels = vec![base];
        while let Some(last) = levels.last() {
            if last.width == 1 && last.height == 1 {
                break;
            }
            let next = downsample(last, threads);
            levels.push(next);
        }
        Self { levels }
    }
}

/// Source index range (inclusive) for output index `o` of `n_out` from a row of `n_in`: two texels,
/// or one when the dimension is already 1, or three for the last output of an odd dimension so
/// that no source texel is dropped.
fn footprint(o: u32, n_in: u32, n_out: u32) -> (u32, u32) {
    if n_in == 1 {
        return (0, 0);
    }
    let start = 2 * o;
    let end = if o + 1 == n_out { n_in - 1 } else { start + 1 };
    (start, end)
}

/// The next level down, in bands of output rows across up to `threads` threads.
fn downsample(src: &MipLevel, threads: usize) -> MipLevel {
    let (w, h) = ((src.width / 2).max(1), (src.height / 2).max(1));
    let (wu, hu) = (w as usize, h as usize);
    let mut normals = vec![Vec3::ZERO; wu * hu];
    let mut lengths = vec![0.0; wu * hu];
    // Each output texel reads about four source texels.
    let split = parallel::threads_for(hu, 4 * wu, threads);
    let out = (
        RowSlice::new(&mut normals, wu),
        RowSlice::new(&mut lengths, wu),
    );
    parallel::fill_rows(out, hu, split, |first, (normals, lengths)| {
        let rows = normals
            .data
            .chunks_exact_mut(wu)
            .zip(lengths.data.chunks_exact_mut(wu));
        for (r, (normals, lengths)) in rows.enumerate() {
            downsample_row(src, (first + r) as u32, h, normals, lengths);
        }
    });
    MipLevel {
        width: w,
        height: h,
        normals,
        lengths,
    }
}

/// Output row `oy` of a level `h` rows high, `normals.len()` wide, from `src`.
fn downsample_row(src: &MipLevel, oy: u32, h: u32, normals: &mut [Vec3], lengths: &mut [f32]) {
    let w = normals.len() as u32;
    let (y0, y1) = footprint(oy, src.height, h);
    for (ox, (normal, length)) in normals.iter_mut().zip(lengths.iter_mut()).enumerate() {
        let (x0, x1) = footprint(ox as u32, src.width, w);
        let mut sum = Vec3::ZERO;
        let mut count = 0u32;
        for y in y0..=y1 {
            for x in x0..=x1 {
                let i = y as usize * src.width as usize + x as usize;
                // len·n is the child's unnormalised mean: averaging those keeps |Na| exact.
                sum += src.normals[i] * src.lengths[i];
                count += 1;
            }
        }
        let mean = sum / count as f32;
        // Opposing normals can cancel exactly; keep a direction (straight out) and report len 0.
        *length = mean.length().min(1.0);
        *normal = mean.try_normalize().unwrap_or(Vec3::Z);
    }
}

/// The chain of [`MipChain::build`] made from level-0 rows as they arrive, each level's rows
/// handed to a sink as soon as they are complete, holding at most three rows per level: a 16384²
/// map's float chain is 5.3 GiB, its rows here 2 MiB. Same texels, bit for bit, as `build`
/// (same footprints, same order of summation).
pub struct RowPyramid {
    /// Input side of each level that still has a level below it: level k's rows come in here.
    levels: Vec<PendingLevel>,
    width: u32,
    height: u32,
    rows_in: u32,
}

/// One level's rows that the next level's current row still needs.
struct PendingLevel {
    width: u32,
    height: u32,
    /// Rows received so far.
    received: u32,
    /// The next row of the level below to produce.
    next_out: u32,
    rows: Vec<(Vec<Vec3>, Vec<f32>)>,
}

impl RowPyramid {
    /// A pyramid for a `width × height` level 0 with all its levels (`full`), or level 0 only.
    pub fn new(width: u32, height: u32, full: bool) -> Self {
        let count = if full { level_count(width, height) } else { 1 };
        let levels = (0..count.saturating_sub(1))
            .map(|level| {
                let (w, h) = level_size(width, height, level);
                PendingLevel {
                    width: w,
                    height: h,
                    received: 0,
                    next_out: 0,
                    rows: Vec::new(),
                }
            })
            .collect();
        Self {
            levels,
            width,
            height,
            rows_in: 0,
        }
    }

    /// Level 0's next row (`width` vectors, renormalised here as `build` does). `sink` gets
    /// `(level, normals, lengths)` for every row this completes, level 0's first.
    pub fn push_row(&mut self, row: &[Vec3], sink: &mut impl FnMut(u32, &[Vec3], &[f32])) {
        assert!(
            row.len() == self.width as usize && self.rows_in < self.height,
            "row {} of {} texels for a {}x{} pyramid",
            self.rows_in,
            row.len(),
            self.width,
            self.height
        );
        self.rows_in += 1;
        let normals: Vec<Vec3> = row
            .iter()
            .map(|n| n.try_normalize().unwrap_or(Vec3::Z))
            .collect();
        let lengths = vec![1.0; normals.len()];
        self.feed(0, normals, lengths, sink);
    }

    fn feed(
        &mut self,
        level: usize,
        normals: Vec<Vec3>,
        lengths: Vec<f32>,
        sink: &mut impl FnMut(u32, &[Vec3], &[f32]),
    ) {
        sink(level as u32, &normals, &lengths);
        let Some(pending) = self.levels.get_mut(level) else {
            return; // the 1×1 level (or level 0 without mips): nothing below
        };
        let row = pending.received;
        pending.received += 1;
        pending.rows.push((normals, lengths));
        let out_height = (pending.height / 2).max(1);
        let (y0, y1) = footprint(pending.next_out, pending.height, out_height);
        if row != y1 {
            return;
        }
        let out_width = (pending.width / 2).max(1);
        let first = pending.received - pending.rows.len() as u32;
        let mut out_normals = Vec::with_capacity(out_width as usize);
        let mut out_lengths = Vec::with_capacity(out_width as usize);
        for ox in 0..out_width {
            let (x0, x1) = footprint(ox, pending.width, out_width);
            let mut sum = Vec3::ZERO;
            let mut count = 0u32;
            for y in y0..=y1 {
                let (normals, lengths) = &pending.rows[(y - first) as usize];
                for x in x0..=x1 {
                    sum += normals[x as usize] * lengths[x as usize];
                    count += 1;
                }
            }
            let mean = sum / count as f32;
            out_lengths.push(mean.length().min(1.0));
            out_normals.push(mean.try_normalize().unwrap_or(Vec3::Z));
        }
        pending.next_out += 1;
        pending.rows.clear();
        self.feed(level + 1, out_normals, out_lengths, sink);
    }
}

/// Toksvig's factor `ft = |Na| / (|Na| + s·(1 − |Na|))`; the shader uses `ft·s` as the shininess
/// and scales the specular term by `(1 + ft·s) / (1 + s)`. Returns 1 where the ratio is undefined
/// (`|Na| = 0` with `s = 0`), which leaves the material unchanged.
pub fn toksvig_factor(len: f32, shininess: f32) -> f32 {
    let len = len.clamp(0.0, 1.0);
    let denom = len + shininess * (1.0 - len);
    if denom <= f32::EPSILON {
        return 1.0;
    }
    len / denom
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn level_counts_and_sizes() {
        assert_eq!(level_count(1, 1), 1);
        assert_eq!(level_count(2, 2), 2);
        assert_eq!(level_count(5, 3), 3);
        assert_eq!(level_count(1024, 1), 11);
        assert_eq!(level_size(5, 3, 1), (2, 1));
        assert_eq!(level_size(5, 3, 2), (1, 1));
    }

    #[test]
    fn toksvig_limits() {
        assert_eq!(toksvig_factor(1.0, 32.0), 1.0);
        assert_eq!(toksvig_factor(0.0, 0.0), 1.0);
        assert!((toksvig_factor(0.5, 1.0) - 0.5).abs() < 1e-6);
        // len 0.9, s 16: 0.9 / (0.9 + 1.6)
        assert!((toksvig_factor(0.9, 16.0) - 0.36).abs() < 1e-6);
    }

    #[test]
    fn the_row_pyramid_makes_the_chain_build_makes_bit_for_bit() {
        for (w, h) in [(1, 1), (4, 4), (5, 3), (7, 1), (1, 6), (13, 9), (32, 17)] {
            let texels: Vec<Vec3> = (0..w * h)
                .map(|i| {
                    let t = i as f32 * 0.731;
                    Vec3::new(t.sin(), (t * 1.3).cos(), 1.5 + (t * 0.2).sin())
                })
                .collect();
            let map = NormalMap::from_texels(w, h, texels.clone()).unwrap();
            let chain = MipChain::build(&map);
            let mut streamed: Vec<MipLevel> = chain
                .levels
                .iter()
                .map(|l| MipLevel {
                    width: l.width,
                    height: l.height,
                    normals: Vec::new(),
                    lengths: Vec::new(),
                })
                .collect();
            let mut pyramid = RowPyramid::new(w, h, true);
            for row in texels.chunks(w as usize) {
                pyramid.push_row(row, &mut |level, normals, lengths| {
                    let level = &mut streamed[level as usize];
                    level.normals.extend_from_slice(normals);
                    level.lengths.extend_from_slice(lengths);
                });
            }
            assert_eq!(streamed, chain.levels, "{w}x{h}");
        }
    }

    #[test]
    fn chains_are_the_same_on_any_thread_count() {
        // 700 × 300: level 0 and 1 are large enough to split, the rest stay serial.
        let (w, h) = (700, 300);
        let texels: Vec<Vec3> = (0..w * h)
            .map(|i| {
                let t = i as f32 * 0.0173;
                Vec3::new(t.sin(), (t * 1.7).cos(), 1.2 + (t * 0.3).sin())
            })
            .collect();
        let map = NormalMap::from_texels(w, h, texels).unwrap();
        assert!(parallel::threads_for(h as usize, w as usize, 4) > 1);
        let serial = MipChain::build_on(&map, 1);
        for threads in [2, 3, 8] {
            assert!(
                MipChain::build_on(&map, threads) == serial,
                "{threads} threads"
            );
        }
    }

    #[test]
    fn odd_edges_use_three_texels() {
        assert_eq!(footprint(1, 5, 2), (2, 4));
        assert_eq!(footprint(0, 5, 2), (0, 1));
        assert_eq!(footprint(0, 1, 1), (0, 0));
    }
}
