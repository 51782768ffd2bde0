//! The 6-value search, deferred until eight block channels want it.
//!
//! A batch runs one instruction on eight blocks, so a search that one lane wants costs all eight:
//! where the 6-value mode is tried on 4 % of a map's block channels (the high-frequency test map),
//! a third of the batches ran its passes. Instead [`super::fit`] only marks the lanes that want
//! it; their targets and weights wait here, gathered from any batches, and the search runs on
//! eight of them at a time, rewriting the BC4 half of each block it improves.
//!
//! The bytes are those of searching in place: every lane's refinement depends on its own numbers
//! only (see [`super::refine`]: a lane whose endpoints stopped moving would repeat its pass
//! exactly), so which blocks share a batch changes nothing, and a lane's packing depends on its
//! own fit only.

use super::{pack, refine, Channel, Isa};
use crate::texture::lanes::{F8, LANES, M8};

/// The 6-value mode's interpolants start on the texels this far from the exact 0/255 codes.
const EDGE: f32 = 32.0;

/// One waiting block channel.
#[derive(Clone, Copy, Default)]
struct Waiting {
    t: [f32; 16],
    w: [f32; 16],
    /// The error to beat: its best 8-value fit's.
    err: f32,
    /// Where its eight bytes (one BC4 half) lie in the output.
    at: usize,
}

/// Block channels waiting for the 6-value search. A batch adds at most `2 · LANES`, and the
/// caller searches after each batch while eight are waiting, so fewer than `3 · LANES` wait.
pub(super) struct SixQueue {
    waiting: [Waiting; 3 * LANES],
    len: usize,
}

impl SixQueue {
    pub(super) fn new() -> Self {
        Self {
            waiting: [Waiting::default(); 3 * LANES],
            len: 0,
        }
    }

    /// Adds the lanes of `wanted` from channel `c` (`0` for x, `1` for y), whose best 8-value
    /// errors are `err`, of the batch whose first block lies at byte `first` of the output.
    #[inline(always)]
    pub(super) fn push(&mut self, c: &Channel, err: F8, wanted: M8, first: usize, channel: usize) {
        for l in (0..LANES).filter(|&l| wanted.0[l] != 0) {
            self.waiting[self.len] = Waiting {
                t: std::array::from_fn(|i| c.t[i].0[l]),
                w: std::array::from_fn(|i| c.w[i].0[l]),
                err: err.0[l],
                at: first + l * super::BLOCK_BYTES + channel * super::BLOCK_BYTES / 2,
            };
            self.len += 1;
        }
    }

    /// Searches while eight channels are waiting (`all`: until none is), writing into `out`, where
    /// their blocks' 8-value bytes already are.
    #[inline(always)]
    pub(super) fn drain<I: Isa>(&mut self, out: &mut [u8], all: bool) {
        while self.len >= LANES || (all && self.len > 0) {
            I::six_search(self, out);
        }
    }

    /// The search on the first eight waiting channels (fewer at the end: the empty lanes repeat
    /// the first channel, and write its bytes again), rewriting the halves the 6-value mode
    /// improves. Runs through [`Isa::six_search`].
    #[inline(always)]
    pub(super) fn search<I: Isa>(&mut self, out: &mut [u8]) {
        let n = self.len.min(LANES);
        let lane = |l: usize| &self.waiting[if l < n { l } else { 0 }];
        let t = std::array::from_fn(|i| F8(std::array::from_fn(|l| lane(l).t[i])));
        let w = std::array::from_fn(|i| F8(std::array::from_fn(|l| lane(l).w[i])));
        let err = F8(std::array::from_fn(|l| lane(l).err));
        let at: [usize; LANES] = std::array::from_fn(|l| lane(l).at);
        self.waiting.copy_within(n..self.len, 0);
        self.len -= n;

        let c = Channel::from_targets(t, w);
        // The interpolants start on the texels away from the exact 0 and 255 codes.
        let (mut imin, mut imax) = (F8::splat(f32::MAX), F8::splat(f32::MIN));
        for &t in &c.t {
            let inner = F8::splat(EDGE).le(t).and(t.le(F8::splat(255.0 - EDGE)));
            imin = F8::select(inner, imin.min(t), imin);
            imax = F8::select(inner, imax.max(t), imax);
        }
        let six = refine::<I, true>(&c, imin, imax);
        let better = imin.le(imax).and(six.err.lt(err));
        if !better.any() {
            return;
        }
        let [low, high] = pack::<I>(&c, &six);
        for l in (0..LANES).filter(|&l| better.0[l] != 0) {
            let half = &mut out[at[l]..at[l] + 8];
            half[..4].copy_from_slice(&low[l].to_le_bytes());
            half[4..].copy_from_slice(&high[l].to_le_bytes());
        }
    }
}
