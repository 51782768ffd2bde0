//! The default BC5 encoder, eight blocks at a time: block `l` of a batch lives in SIMD lane `l`.
//!
//! It runs the search of the per-block code in [`crate::texture::bc4`] at `Effort::FAST` — least squares
//! from the min/max endpoints, the one-code-step palette for narrow blocks, the 6-value mode where
//! texels reach near 0 or 255 — plus a widened-range candidate for hard edges, tried where the
//! fit is within rounding of exact (see `fit`). Data-dependent control flow becomes per-lane
//! selects: every lane runs the refinement rounds and keeps
//! the best result it has seen until no lane's endpoints move, so it tries (up to float rounding in
//! the sums) every candidate the early-exit loop would, and more. One thing it does not copy: the
//! last round's endpoints are judged by an upper bound on their error that the previous pass's
//! normal equations give, not by a pass of their own (see `refine`). Across blocks the work is the
//! same instruction on eight different numbers, with no horizontal sums and no branches, which is
//! what makes it several times faster than SIMD across the 16 texels of one block. The one search
//! that few blocks want, the 6-value mode's, waits until eight block channels want it
//! (`six_queue`), so that it too runs on eight lanes that all need it.
//!
//! No fused multiply-adds are used, so the AVX2 build (chosen at run time) and the portable build
//! produce the same bytes.

use glam::Vec3;

mod six_queue;

use self::six_queue::SixQueue;
use super::transpose::{self, BlockRow, BlockWords, Texels};
use super::{BLOCK_BYTES, MIN_Z2};
use crate::texture::lanes::{each_texel, F8, LANES, M8};

/// In a least-squares pass, the running sums go through [`Isa::keep`] after every this many
/// texels (see there).
const KEEP_SUMS_EVERY: usize = 4;
/// Least-squares rounds after the first assignment (as `Effort::FAST`).
const ITERATIONS: usize = 2;
/// Try the widened palette (see `fit`) on block channels whose fit errs by at most this much a
/// texel, as a weighted mean of squared errors in code units (code²): four times the
/// (½ code)² that rounding endpoints to whole codes can cost. On the built-in maps every block
/// where the widened palette wins is at ¼ code² or below; on the high-frequency map's noise,
/// where it rarely wins and then by little, nearly every block is above 2 code².
const WIDEN_GATE: f32 = 1.0;
/// Try the 6-value mode on blocks reaching within this many codes of 0 or 255 (as `Effort::FAST`).
const SIX_GATE: f32 = 16.0;

/// One channel of a batch: per texel (`4·y + x`), each lane's target in code units and its weight.
struct Channel {
    t: [F8; 16],
    w: [F8; 16],
    /// `Σ w` and `Σ w t` over the block: the 8-value mode's constant normal-equation terms.
    sw: F8,
    swt: F8,
}

impl Channel {
    /// Targets `(c + 1)/2 · 255` and angular weights `1 + c²/z²` (see [`super`]).
    #[inline(always)]
    fn new(c: &[F8; 16], inv_z2: &[F8; 16]) -> Self {
        let mut t = [F8::splat(0.0); 16];
        let mut w = [F8::splat(0.0); 16];
        each_texel!(|i| {
            // In [0, 255] without a second clamp: 1 + 1 and 2 · 127.5 are exact, rounding monotonic.
            t[i] = (c[i].clamp(-1.0, 1.0) + F8::splat(1.0)) * F8::splat(127.5);
            w[i] = F8::splat(1.0) + c[i] * c[i] * inv_z2[i];
        });
        Self::from_targets(t, w)
    }

    /// From targets and weights made as in [`Channel::new`]: their normal-equation sums.
    #[inline(always)]
    fn from_targets(t: [F8; 16], w: [F8; 16]) -> Self {
        let (mut sw, mut swt) = (F8::splat(0.0), F8::splat(0.0));
        each_texel!(|i| {
            sw = sw + w[i];
            swt = swt + w[i] * t[i];
        });
        Self { t, w, sw, swt }
    }
}

/// Each lane's endpoints (palette order, `lo ≤ hi`), mode, and weighted squared error.
#[derive(Clone, Copy)]
struct Choice {
    lo: F8,
    hi: F8,
    six: M8,
    err: F8,
}

impl Choice {
    /// Takes `other` in the lanes of `mask`.
    #[inline(always)]
    fn take(&mut self, mask: M8, other: Choice) {
        self.lo = F8::select(mask, other.lo, self.lo);
        self.hi = F8::select(mask, other.hi, self.hi);
        self.six = M8(std::array::from_fn(|l| {
            if mask.0[l] != 0 {
                other.six.0[l]
            } else {
                self.six.0[l]
            }
        }));
        self.err = F8::select(mask, other.err, self.err);
    }
}

/// What one assignment pass finds in every lane.
#[derive(Clone, Copy)]
struct Pass {
    /// The weighted squared error of the nearest codes to the pass's endpoints.
    err: F8,
    /// With `FIT`: the least-squares endpoints for that assignment (the pass's own where no texel
    /// uses an interpolant); the pass's own endpoints without.
    next: (F8, F8),
    /// With `FIT`: the assignment's normal equations (zeros without).
    normal: Normal,
}

/// The normal equations `A x = b` of one assignment's least-squares fit, `x` the endpoints
/// `(lo, hi)`, `A = [[a00, a01], [a01, a11]]`. For a fixed assignment the weighted squared error
/// is the quadratic `Q(x) = xᵀA x − 2 bᵀx + Σ w t²`. (All zeros by default: what a pass without
/// `FIT` returns, unused.)
#[derive(Clone, Copy, Default)]
struct Normal {
    a00: F8,
    a01: F8,
    a11: F8,
    b0: F8,
    b1: F8,
}

impl Normal {
    /// `Q(to) − Q(from)`, as `dᵀ(2(A·from − b) + A d)` with `d = to − from`: a few operations a
    /// lane, no pass over the texels, and no large terms cancelling (the change is computed,
    /// not the error from its parts).
    #[inline(always)]
    fn rise(&self, from: (F8, F8), to: (F8, F8)) -> F8 {
        let Self {
            a00,
            a01,
            a11,
            b0,
            b1,
        } = *self;
        let (d0, d1) = (to.0 - from.0, to.1 - from.1);
        let g0 = a00 * from.0 + a01 * from.1 - b0;
        let g1 = a01 * from.0 + a11 * from.1 - b1;
        d0 * (g0 + g0 + a00 * d0 + a01 * d1) + d1 * (g1 + g1 + a01 * d0 + a11 * d1)
    }
}

/// One assignment pass for endpoints `(lo, hi)` in every lane (see [`Pass`]). See
/// `bc4::pass_mode`, which this mirrors lane for lane, except that the sums run on palette
/// positions `j` rather than fractions `j / steps` (one multiplication less per texel; the normal
/// equations are scaled once at the end). Runs through [`Isa::pass`].
#[inline(always)]
fn pass_body<I: Isa, const SIX: bool, const FIT: bool>(c: &Channel, lo: F8, hi: F8) -> Pass {
    let steps = if SIX { 5.0 } else { 7.0 };
    let zero = F8::splat(0.0);
    let range = hi - lo;
    let scale = zero.lt_select(range, F8::splat(steps) / range, zero);
    let step = range * F8::splat(1.0 / steps);
    let (mut err, mut swj, mut swjj, mut swjt) = (zero, zero, zero, zero);
    let (mut sw, mut swt) = if SIX { (zero, zero) } else { (c.sw, c.swt) };
    each_texel!(|i| {
        let (t, w) = (c.t[i], c.w[i]);
        let u = t - lo;
        let p = u * scale;
        let j = p.clamp(0.0, steps).round();
        // The 8-value mode's error is summed in palette steps (`j − p`, one subtraction) and
        // scaled to code units once at the end; the 6-value mode compares it with the distances
        // to the exact 0 and 255 codes, so it stays in code units.
        let d = if SIX { step * j - u } else { j - p };
        let mut d2 = d * d;
        let mut wl = w;
        if SIX {
            // The exact 0 and 255 codes take a texel when closer; it then drops out of the fit.
            let top = F8::splat(255.0) - t;
            let ext = (t * t).min(top * top);
            let take = ext.lt(d2);
            d2 = F8::select(take, ext, d2);
            wl = F8::select(take, zero, w);
            if FIT {
                sw = sw + wl;
                swt = swt + wl * t;
            }
        }
        err = err + w * d2;
        if FIT {
            let wj = wl * j;
            swj = swj + wj;
            swjj = swjj + wj * j;
            swjt = swjt + wj * t;
            if i % KEEP_SUMS_EVERY == KEEP_SUMS_EVERY - 1 {
                I::keep([&mut err, &mut swj, &mut swjj, &mut swjt]);
            }
        }
    });
    if !SIX {
        err = err * (step * step);
    }
    if !FIT {
        return Pass {
            err,
            next: (lo, hi),
            normal: Normal::default(),
        };
    }
    // Normal equations for v = lo·(1−f) + hi·f, f = j / steps, over the texels on an interpolant.
    let inv_steps = F8::splat(1.0 / steps);
    let (swf, swff, swft) = (
        swj * inv_steps,
        swjj * F8::splat(1.0 / (steps * steps)),
        swjt * inv_steps,
    );
    let (a11, a01) = (swff, swf - swff);
    let a00 = sw - swf - a01;
    let (b1, b0) = (swft, swt - swft);
    let det = a00 * a11 - a01 * a01;
    let abs_det = det.max(zero - det);
    let solvable = (F8::splat(1e-6) * (a00 * a11).max(F8::splat(1e-12))).lt(abs_det);
    // Every interior texel on one palette entry: the best pair collapses onto their mean.
    let mean = zero.lt_select(sw, swt / sw, lo);
    let mean_hi = zero.lt_select(sw, mean, hi);
    let next_lo = F8::select(solvable, (b0 * a11 - b1 * a01) / det, mean);
    let next_hi = F8::select(solvable, (a00 * b1 - a01 * b0) / det, mean_hi);
    Pass {
        err,
        next: (next_lo, next_hi),
        normal: Normal {
            a00,
            a01,
            a11,
            b0,
            b1,
        },
    }
}

/// Float endpoints to legal integer ones, as `bc4::round_pair`: floor/ceil for tiny ranges, nearest
/// for wide ones, and an empty 8-value range widened by one code.
#[inline(always)]
fn round_pair<I: Isa, const SIX: bool>(lo: F8, hi: F8) -> (F8, F8) {
    let lo = lo.clamp(0.0, 255.0);
    let hi = hi.clamp(0.0, 255.0).max(lo);
    let (mut l, mut h) = (I::floor(lo), I::ceil(hi));
    if !SIX {
        let one = F8::splat(1.0);
        let wide = (l + F8::splat(2.0)).le(h);
        l = F8::select(wide, I::floor(lo + F8::splat(0.5)), l);
        h = F8::select(wide, I::floor(hi + F8::splat(0.5)), h);
        let empty = h.le(l);
        let top = F8::splat(255.0).le(l);
        l = F8::select(empty.and(top), F8::splat(254.0), l);
        h = F8::select(empty, l + one, h);
    }
    (l, h)
}

/// Least squares from `[lo, hi]`: every lane runs every round and keeps its best, until no lane's
/// endpoints move. A lane whose endpoints did not move would repeat its previous pass exactly (same
/// error, so nothing taken, and the same next endpoints), so stopping then gives the bytes that
/// running all rounds gives. The last round's endpoints are judged without a pass of their own:
/// by their error with the previous pass's codes ([`Normal::rise`]), an upper bound on their
/// error with the nearest codes, which the index field then uses. On the high-frequency map,
/// where nearly every block takes all the rounds, that is one pass in three.
#[inline(always)]
fn refine<I: Isa, const SIX: bool>(c: &Channel, lo: F8, hi: F8) -> Choice {
    let (mut l, mut h) = round_pair::<I, SIX>(lo, hi);
    let mut pass = I::pass::<SIX, true>(c, l, h);
    let six = M8([if SIX { u32::MAX } else { 0 }; LANES]);
    let mut best = Choice {
        lo: l,
        hi: h,
        six,
        err: pass.err,
    };
    for round in 1..=ITERATIONS {
        let (nl, nh) = round_pair::<I, SIX>(pass.next.0, pass.next.1);
        if !nl.ne(l).or(nh.ne(h)).any() {
            break;
        }
        let err = if round < ITERATIONS {
            pass = I::pass::<SIX, true>(c, nl, nh);
            pass.err
        } else {
            pass.err + pass.normal.rise((l, h), (nl, nh))
        };
        (l, h) = (nl, nh);
        best.take(
            err.lt(best.err),
            Choice {
                lo: l,
                hi: h,
                six,
                err,
            },
        );
    }
    best
}

/// The 8-value endpoints for one channel of every lane, and the lanes that want the 6-value
/// search as well (which [`SixQueue`] runs later, on eight lanes that all want it).
#[inline(always)]
fn fit<I: Isa>(c: &Channel) -> (Choice, M8) {
    let (mut min, mut max) = (c.t[0], c.t[0]);
    for &t in &c.t[1..] {
        min = min.min(t);
        max = max.max(t);
    }
    let mut best = refine::<I, false>(c, min, max);

    // Blocks whose extremes sit on the endpoints can do no better than rounding those extremes to
    // whole codes (what plain 8-bit storage does). A palette widened by a fifth of the range on
    // each side puts them on interpolants 1 and 6 instead, where integer endpoints land within a
    // fraction of a code: it wins on hard edges, whose channels hold two values far apart. What
    // it removes is rounding error, at most about (½ code)² a texel; where the fit's error is
    // larger than that it comes from the palette's spacing, which the widened palette makes
    // coarser, so it is tried only where the fit is within `WIDEN_GATE` of exact. (Most lanes
    // of a noisy map are far outside, and a batch none of whose lanes is inside skips the pass.)
    let spread = (max - min) * F8::splat(0.2);
    let near_exact = best.err.le(c.sw * F8::splat(WIDEN_GATE));
    if near_exact.any() {
        let (lo, hi) = round_pair::<I, false>(min - spread, max + spread);
        let err = I::pass::<false, false>(c, lo, hi).err;
        let six = M8([0; LANES]);
        best.take(
            near_exact.and(err.lt(best.err)),
            Choice { lo, hi, six, err },
        );
    }

    // A narrow block of byte-valued targets is hit exactly by a palette stepping one code at a
    // time, which least squares on the narrow range never proposes. That palette holds whole codes
    // only, so it is tried where the extremes are whole codes (to float rounding: a decoded 8-bit
    // map's are), not on float targets such as a flat 127.5, where it cannot win.
    let whole = |v: F8| {
        let off = v - v.round();
        off.max(F8::splat(0.0) - off).le(F8::splat(1.0 / 64.0))
    };
    let narrow = (max - min)
        .le(F8::splat(7.0))
        .and(F8::splat(0.0).lt(best.err))
        .and(whole(min))
        .and(whole(max));
    if narrow.any() {
        let lo = I::floor(min.clamp(0.0, 255.0)).min(F8::splat(248.0));
        let hi = lo + F8::splat(7.0);
        let err = I::pass::<false, false>(c, lo, hi).err;
        let six = M8([0; LANES]);
        best.take(narrow.and(err.lt(best.err)), Choice { lo, hi, six, err });
    }

    // The 6-value mode pays off when some texels sit near 0 or 255 and the rest cluster.
    let six = min
        .lt(F8::splat(SIX_GATE))
        .or(F8::splat(255.0 - SIX_GATE).lt(max));
    (best, six)
}

/// The chosen fit's 16 codes and endpoints packed into one BC4 block per lane, as `bc4::pack_fit`:
/// the index field from [`Isa::codes`], the endpoints in the order the mode needs. The block's
/// eight bytes are two little-endian words, assembled in lanes: `e0 | e1 << 8` and the index
/// field's first 16 bits, then its other 32.
#[inline(always)]
fn pack<I: Isa>(c: &Channel, fit: &Choice) -> [[u32; LANES]; 2] {
    let (low, high) = I::codes(c, fit);
    // The 6-value mode is the order e0 ≤ e1, the 8-value mode e0 > e1.
    let (e0, e1) = (
        F8::select(fit.six, fit.lo, fit.hi),
        F8::select(fit.six, fit.hi, fit.lo),
    );
    // Exact: the endpoints are integers in 0..=255, the index halves integers below 2²⁴.
    let (e0, e1, low, high) = (
        I::to_u32(e0),
        I::to_u32(e1),
        I::to_u32(low),
        I::to_u32(high),
    );
    [
        std::array::from_fn(|l| e0[l] | e1[l] << 8 | low[l] << 16),
        std::array::from_fn(|l| low[l] >> 16 | high[l] << 8),
    ]
}

/// The index field of every lane (see [`index_field`]). Most batches have no lane in the 6-value
/// mode: its code arithmetic is skipped then, decided once, outside the texel loop, so that the
/// loop body is straight-line lane arithmetic. Returns vectors, not bytes: extracting lanes here
/// would invite LLVM to regroup the texel loop across texels instead of across lanes.
#[inline(always)]
fn codes_body<I: Isa>(c: &Channel, fit: &Choice) -> (F8, F8) {
    if fit.six.any() {
        index_field::<I, true>(c, fit)
    } else {
        index_field::<I, false>(c, fit)
    }
}

/// The 48-bit index field of every lane, as its texels 0..8 and 8..16: eight 3-bit codes make a
/// 24-bit integer, which an `f32` holds exactly, so each half is accumulated as `Σ code · 8^k` in
/// float lanes (one multiply and one add a texel) and converted to an integer once, at the end.
/// `ANY_SIX`: some lane uses the 6-value mode.
#[inline(always)]
fn index_field<I: Isa, const ANY_SIX: bool>(c: &Channel, fit: &Choice) -> (F8, F8) {
    let zero = F8::splat(0.0);
    let one = F8::splat(1.0);
    let steps = if ANY_SIX {
        F8::select(fit.six, F8::splat(5.0), F8::splat(7.0))
    } else {
        F8::splat(7.0)
    };
    let range = fit.hi - fit.lo;
    let scale = zero.lt_select(range, steps / range, zero);
    let step = range / steps;
    let (mut low, mut high) = (zero, zero);
    each_texel!(|i| {
        let t = c.t[i];
        let j = ((t - fit.lo) * scale).max(zero).min(steps).round();
        let code8 = I::code8(j);
        let code = if ANY_SIX {
            // 6-value mode: code 0 at j = 0, 1 at j = 5, else j + 1; the exact 0 (code 6) and 255
            // (code 7) win only when strictly closer, as in `pass`.
            let d = (fit.lo + step * j - t).max(t - fit.lo - step * j);
            let top = F8::splat(255.0) - t;
            let interp = F8::select(
                j.le(zero),
                zero,
                F8::select(F8::splat(5.0).le(j), one, j + one),
            );
            let code6 = F8::select(
                t.lt(d).and(t.le(top)),
                F8::splat(6.0),
                F8::select(top.lt(d), F8::splat(7.0), interp),
            );
            F8::select(fit.six, code6, code8)
        } else {
            code8
        };
        let place = F8::splat((1u32 << (3 * (i % 8))) as f32);
        if i < 8 {
            low = low + code * place;
        } else {
            high = high + code * place;
        }
    });
    (low, high)
}

/// The hot kernels, compiled once per instruction set. `pass`, `codes` and `six_search` are the
/// only out-of-line calls in a batch: everything else inlines into the entry point, which carries the target
/// feature, while these bodies (16 texels unrolled) are too big to copy into each of their call
/// sites. `load` and `store` are the data movement of [`transpose`], inlined. The others are lane
/// operations that the portable code spells out in several instructions (SSE2 has no rounding
/// instruction and no table lookup; Rust's saturating float-to-integer conversion adds fix-ups)
/// and the AVX2 build in one; both give the same numbers.
trait Isa {
    fn pass<const SIX: bool, const FIT: bool>(c: &Channel, lo: F8, hi: F8) -> Pass;
    fn codes(c: &Channel, fit: &Choice) -> (F8, F8);
    /// Makes LLVM hold `sums` in registers at this point of a pass, unchanged: the AVX2 build
    /// passes them through an empty `asm!`, which it may not look into or move code across.
    /// Without it LLVM computes all sixteen texels' palette positions first and keeps them on the
    /// stack for a second sweep that sums the error (29–48 spills a pass); held every four
    /// texels, each texel's terms are summed while they are in registers. The same numbers, in
    /// fewer instructions; the portable build does nothing here.
    fn keep(_sums: [&mut F8; 4]) {}
    /// [`SixQueue::search`].
    fn six_search(queue: &mut SixQueue, out: &mut [u8]);
    fn load(rows: [&BlockRow; 4]) -> Texels;
    /// [`transpose::store_portable`] of a whole batch.
    fn store(words: &BlockWords, out: &mut [u8; BLOCK_BYTES * LANES]);
    /// [`F8::to_u32`]: lanes that hold integers in `0..2²⁴`, as integers.
    fn to_u32(v: F8) -> [u32; LANES];
    /// [`F8::floor`] and [`F8::ceil`].
    fn floor(v: F8) -> F8;
    fn ceil(v: F8) -> F8;
    /// The 8-value mode's code of palette position `j` (an integer in `0..=7`, 0 = `lo`):
    /// [`CODE8`]`[j]`.
    fn code8(j: F8) -> F8;
}

/// The 8-value mode's code of each palette position: `8 − j`, except the endpoints, `lo` (j = 0)
/// being code 1 and `hi` (j = 7) code 0.
const CODE8: [f32; 8] = [1.0, 7.0, 6.0, 5.0, 4.0, 3.0, 2.0, 0.0];

/// Baseline x86-64 (SSE2) or any other target.
struct Portable;

impl Isa for Portable {
    #[inline(never)]
    fn pass<const SIX: bool, const FIT: bool>(c: &Channel, lo: F8, hi: F8) -> Pass {
        pass_body::<Self, SIX, FIT>(c, lo, hi)
    }
    #[inline(never)]
    fn codes(c: &Channel, fit: &Choice) -> (F8, F8) {
        codes_body::<Self>(c, fit)
    }
    #[inline(never)]
    fn six_search(queue: &mut SixQueue, out: &mut [u8]) {
        queue.search::<Self>(out)
    }
    #[inline(always)]
    fn load(rows: [&BlockRow; 4]) -> Texels {
        transpose::portable(rows)
    }
    #[inline(always)]
    fn store(words: &BlockWords, out: &mut [u8; BLOCK_BYTES * LANES]) {
        transpose::store_portable(words, out)
    }
    #[inline(always)]
    fn to_u32(v: F8) -> [u32; LANES] {
        v.to_u32()
    }
    #[inline(always)]
    fn floor(v: F8) -> F8 {
        v.floor()
    }
    #[inline(always)]
    fn ceil(v: F8) -> F8 {
        v.ceil()
    }
    #[inline(always)]
    fn code8(j: F8) -> F8 {
        let (zero, seven) = (F8::splat(0.0), F8::splat(7.0));
        F8::select(
            j.le(zero),
            F8::splat(CODE8[0]),
            F8::select(seven.le(j), F8::splat(CODE8[7]), F8::splat(8.0) - j),
        )
    }
}

/// AVX2: only ever used from [`encode_rows_avx2`], after the CPU was found to support it.
#[cfg(target_arch = "x86_64")]
struct Avx2;

#[cfg(target_arch = "x86_64")]
impl Isa for Avx2 {
    #[inline(always)]
    fn pass<const SIX: bool, const FIT: bool>(c: &Channel, lo: F8, hi: F8) -> Pass {
        #[target_feature(enable = "avx2")]
        #[inline(never)]
        unsafe fn pass_avx2<const SIX: bool, const FIT: bool>(c: &Channel, lo: F8, hi: F8) -> Pass {
            pass_body::<Avx2, SIX, FIT>(c, lo, hi)
        }
        // SAFETY: `Avx2` is only instantiated by `encode_rows_avx2`, which runs after AVX2 was
        // detected on this CPU.
        unsafe { pass_avx2::<SIX, FIT>(c, lo, hi) }
    }
    #[inline(always)]
    fn keep(sums: [&mut F8; 4]) {
        #[target_feature(enable = "avx2")]
        #[inline]
        fn keep_avx2([a, b, c, d]: [&mut F8; 4]) {
            let mut v = [a.to_m256(), b.to_m256(), c.to_m256(), d.to_m256()];
            // SAFETY: an empty instruction string: nothing runs, no memory, stack or flags are
            // touched (the options say so), and each register comes out as it went in.
            unsafe {
                std::arch::asm!(
                    "/* {0} {1} {2} {3} */",
                    inout(ymm_reg) v[0],
                    inout(ymm_reg) v[1],
                    inout(ymm_reg) v[2],
                    inout(ymm_reg) v[3],
                    options(pure, nomem, nostack, preserves_flags),
                );
            }
            let [va, vb, vc, vd] = v;
            (*a, *b, *c, *d) = (
                F8::from_m256(va),
                F8::from_m256(vb),
                F8::from_m256(vc),
                F8::from_m256(vd),
            );
        }
        // SAFETY: as for `pass`.
        unsafe { keep_avx2(sums) }
    }
    #[inline(always)]
    fn codes(c: &Channel, fit: &Choice) -> (F8, F8) {
        #[target_feature(enable = "avx2")]
        #[inline(never)]
        unsafe fn codes_avx2(c: &Channel, fit: &Choice) -> (F8, F8) {
            codes_body::<Avx2>(c, fit)
        }
        // SAFETY: as for `pass`.
        unsafe { codes_avx2(c, fit) }
    }
    #[inline(always)]
    fn six_search(queue: &mut SixQueue, out: &mut [u8]) {
        #[target_feature(enable = "avx2")]
        #[inline(never)]
        unsafe fn six_search_avx2(queue: &mut SixQueue, out: &mut [u8]) {
            queue.search::<Avx2>(out)
        }
        // SAFETY: as for `pass`.
        unsafe { six_search_avx2(queue, out) }
    }
    #[inline(always)]
    fn load(rows: [&BlockRow; 4]) -> Texels {
        // SAFETY: as for `pass`.
        unsafe { transpose::avx2(rows) }
    }
    #[inline(always)]
    fn store(words: &BlockWords, out: &mut [u8; BLOCK_BYTES * LANES]) {
        // SAFETY: as for `pass`.
        unsafe { transpose::store_avx2(words, out) }
    }
    #[inline(always)]
    fn to_u32(v: F8) -> [u32; LANES] {
        // Where the words are assembled lane by lane right after (`pack`), LLVM converts
        // `F8::to_u32` one lane at a time, each with its saturation fix-ups: about fifty
        // instructions a call, eight calls a batch. One truncating conversion gives the same
        // integers for these exact, in-range values.
        #[target_feature(enable = "avx2")]
        #[inline]
        fn convert(v: F8) -> [u32; LANES] {
            use std::arch::x86_64::*;
            let mut out = [0u32; LANES];
            // SAFETY: `out` is 8 writable integers; an unaligned store.
            unsafe {
                _mm256_storeu_si256(out.as_mut_ptr().cast(), _mm256_cvttps_epi32(v.to_m256()))
            };
            out
        }
        // SAFETY: as for `pass`.
        unsafe { convert(v) }
    }
    #[inline(always)]
    fn floor(v: F8) -> F8 {
        // One `vroundps` where `F8::floor`, portable to SSE2 (which has no rounding
        // instruction), takes five: the nearest integer by the 1.5·2²³ trick, a compare and a
        // correction. The same integers (tested).
        #[target_feature(enable = "avx2")]
        #[inline]
        fn floor_avx2(v: F8) -> F8 {
            F8::from_m256(std::arch::x86_64::_mm256_floor_ps(v.to_m256()))
        }
        // SAFETY: as for `pass`.
        unsafe { floor_avx2(v) }
    }
    #[inline(always)]
    fn ceil(v: F8) -> F8 {
        // As `floor`.
        #[target_feature(enable = "avx2")]
        #[inline]
        fn ceil_avx2(v: F8) -> F8 {
            F8::from_m256(std::arch::x86_64::_mm256_ceil_ps(v.to_m256()))
        }
        // SAFETY: as for `pass`.
        unsafe { ceil_avx2(v) }
    }
    #[inline(always)]
    fn code8(j: F8) -> F8 {
        // A table lookup per lane (`vpermps`), where the portable version's two compares and
        // selects and a subtraction all compete for the same two arithmetic ports.
        #[target_feature(enable = "avx2")]
        #[inline]
        fn lookup(j: F8) -> F8 {
            use std::arch::x86_64::*;
            let index = _mm256_cvttps_epi32(j.to_m256());
            F8::from_m256(_mm256_permutevar8x32_ps(F8(CODE8).to_m256(), index))
        }
        // SAFETY: as for `pass`.
        unsafe { lookup(j) }
    }
}

/// Eight blocks of unit normals (per texel, per lane) to eight BC5 blocks, as words in lanes,
/// with each channel's best 8-value fit; the channels of the first `live` lanes that want the
/// 6-value search go to `six`, for the batch whose first block lies at byte `first`.
#[inline(always)]
fn encode_batch<I: Isa>(
    [x, y, z]: &Texels,
    six: &mut SixQueue,
    first: usize,
    live: usize,
) -> BlockWords {
    let mut inv_z2 = [F8::splat(0.0); 16];
    for i in 0..16 {
        inv_z2[i] = F8::splat(1.0) / (z[i] * z[i]).max(F8::splat(MIN_Z2));
    }
    let (cx, cy) = (Channel::new(x, &inv_z2), Channel::new(y, &inv_z2));
    let ((fx, six_x), (fy, six_y)) = (fit::<I>(&cx), fit::<I>(&cy));
    if six_x.or(six_y).any() {
        let live = M8(std::array::from_fn(|l| if l < live { u32::MAX } else { 0 }));
        six.push(&cx, fx.err, six_x.and(live), first, 0);
        six.push(&cy, fy.err, six_y.and(live), first, 1);
    }
    let ([r0, r1], [g0, g1]) = (pack::<I>(&cx, &fx), pack::<I>(&cy, &fy));
    [r0, r1, g0, g1]
}

/// Encodes block rows `first_row..` of a level into `out` (whole block rows, `BLOCK_BYTES` per
/// block, as many rows as `out` holds). Batches run along block rows; a row's last batch repeats its
/// last block in the unused lanes. Edge blocks clamp their reads. The 6-value search runs on the
/// block channels that want it, eight at a time, after their blocks are written. Each block's
/// bytes depend on its own texels alone, so any split of the rows writes the bytes of the whole
/// level.
#[inline(always)]
fn encode_rows_with<I: Isa>(
    width: u32,
    height: u32,
    normals: &[Vec3],
    first_row: usize,
    out: &mut [u8],
) {
    let (w, h) = (width as usize, height as usize);
    let bw = w.div_ceil(4);
    let row_bytes = bw * BLOCK_BYTES;
    let mut six = SixQueue::new();
    for r in 0..out.len() / row_bytes {
        let by = first_row + r;
        let rows: [&[Vec3]; 4] = std::array::from_fn(|r| {
            let y = (4 * by + r).min(h - 1);
            &normals[y * w..(y + 1) * w]
        });
        for bx0 in (0..bw).step_by(LANES) {
            // Returned by value, not filled in place: a zeroed array handed to the loader would
            // be copied in first (three 512-byte `memcpy`s a batch) and then overwritten.
            let texels = if 4 * (bx0 + LANES) <= w {
                // All eight blocks inside the level: fixed-size row slices, no clamps or checks.
                let block_rows: [&BlockRow; 4] = std::array::from_fn(|r| {
                    rows[r][4 * bx0..4 * (bx0 + LANES)]
                        .try_into()
                        .expect("slice of 4 × LANES texels")
                });
                I::load(block_rows)
            } else {
                std::array::from_fn(|axis| {
                    std::array::from_fn(|i| {
                        F8(std::array::from_fn(|l| {
                            let bx = (bx0 + l).min(bw - 1);
                            let n = rows[i / 4][(4 * bx + i % 4).min(w - 1)];
                            n[axis]
                        }))
                    })
                })
            };
            // The unused lanes of a row's last batch repeat its last block: not searched again.
            let live = LANES.min(bw - bx0);
            let first = r * row_bytes + bx0 * BLOCK_BYTES;
            let words = encode_batch::<I>(&texels, &mut six, first, live);
            let dst = &mut out[first..first + live * BLOCK_BYTES];
            match <&mut [u8; BLOCK_BYTES * LANES]>::try_from(&mut *dst) {
                Ok(blocks) => I::store(&words, blocks),
                Err(_) => transpose::store_portable(&words, dst),
            }
            // After the store: the search rewrites halves of blocks already written.
            six.drain::<I>(out, false);
        }
    }
    six.drain::<I>(out, true);
}

/// The same code compiled for AVX2 (8-wide registers).
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn encode_rows_avx2(
    width: u32,
    height: u32,
    normals: &[Vec3],
    first_row: usize,
    out: &mut [u8],
) {
    encode_rows_with::<Avx2>(width, height, normals, first_row, out)
}

/// Encodes block rows `first_row..` of a level whose size and texel count the caller has checked
/// (`normals` is `width × height`, both ≥ 1) into `out`, which holds whole block rows.
pub(crate) fn encode_rows(
    width: u32,
    height: u32,
    normals: &[Vec3],
    first_row: usize,
    out: &mut [u8],
) {
    encode_rows_variant(width, height, normals, first_row, out, true)
}

/// [`encode_rows`], optionally forced onto the portable build (to test it on AVX2 machines).
fn encode_rows_variant(
    width: u32,
    height: u32,
    normals: &[Vec3],
    first_row: usize,
    out: &mut [u8],
    best: bool,
) {
    debug_assert_eq!(normals.len(), width as usize * height as usize);
    debug_assert_eq!(out.len() % (width.div_ceil(4) as usize * BLOCK_BYTES), 0);
    #[cfg(target_arch = "x86_64")]
    if best && is_x86_feature_detected!("avx2") {
        // SAFETY: AVX2 was just detected on this CPU.
        return unsafe { encode_rows_avx2(width, height, normals, first_row, out) };
    }
    let _ = best; // only x86-64 has a choice
    encode_rows_with::<Portable>(width, height, normals, first_row, out)
}

/// One block (texel `4·y + x`), through the same lanes as a level, so both agree bit for bit.
pub(crate) fn encode_block(block: &[Vec3; 16]) -> [u8; BLOCK_BYTES] {
    let mut b = [0u8; BLOCK_BYTES];
    encode_rows(4, 4, block, 0, &mut b);
    b
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::texture::builtin;

    /// Both builds' bytes for a `size × size` level.
    fn both_builds(size: u32, texels: &[Vec3]) -> (Vec<u8>, Vec<u8>) {
        let bytes = super::super::level_bytes(size, size) as usize;
        let (mut best, mut portable) = (vec![0; bytes], vec![0; bytes]);
        encode_rows_variant(size, size, texels, 0, &mut best, true);
        encode_rows_variant(size, size, texels, 0, &mut portable, false);
        (best, portable)
    }

    #[test]
    fn portable_and_avx2_builds_agree_bit_for_bit() {
        let map = builtin("high-frequency", 72).unwrap();
        let (best, portable) = both_builds(72, &map.texels);
        assert_eq!(best, portable);
    }

    #[test]
    fn the_avx2_lane_operations_give_the_portable_numbers() {
        #[cfg(target_arch = "x86_64")]
        if is_x86_feature_detected!("avx2") {
            let values = [
                -1.5,
                -0.5,
                -0.0,
                0.0,
                0.25,
                0.5,
                0.75,
                1.0,
                6.5,
                7.0,
                127.5,
                254.49,
                254.5,
                255.0,
                1e6 + 0.5,
                3.0,
            ];
            for chunk in values.chunks_exact(LANES) {
                let v = F8(chunk.try_into().unwrap());
                assert_eq!(Avx2::floor(v), Portable::floor(v));
                assert_eq!(Avx2::ceil(v), Portable::ceil(v));
            }
            let positions = F8([0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]);
            assert_eq!(Avx2::code8(positions), Portable::code8(positions));
            assert_eq!(Portable::code8(positions), F8(CODE8));
        }
    }

    /// Normals tipped to the horizon, in x on two texels of every five and in y on two others,
    /// clustered elsewhere: the extremes 0 and 255 of both channels invite the 6-value mode.
    fn six_value_texels(count: u32) -> Vec<Vec3> {
        (0..count)
            .map(|k| {
                let cluster = 0.1 + 0.01 * (k % 7) as f32;
                let (x, y) = match k % 5 {
                    0 => (0.999, 0.0),
                    1 => (-0.999, 0.0),
                    2 => (cluster, 0.99),
                    3 => (cluster, -0.99),
                    _ => (cluster, 0.0),
                };
                Vec3::new(x, y, (1.0 - x * x - y * y).sqrt())
            })
            .collect()
    }

    /// Per block, whether its red and its green half are in the 6-value mode (BC4 says it by
    /// e0 ≤ e1: bytes 0 and 1 of each half).
    fn six_value_halves(level: &[u8]) -> Vec<[bool; 2]> {
        level
            .chunks_exact(BLOCK_BYTES)
            .map(|b| [b[0] <= b[1], b[8] <= b[9]])
            .collect()
    }

    #[test]
    fn portable_and_avx2_builds_agree_in_the_six_value_mode() {
        let size = 64u32;
        let (best, portable) = both_builds(size, &six_value_texels(size * size));
        assert_eq!(best, portable);
        let halves = six_value_halves(&best);
        for (c, name) in ["red", "green"].iter().enumerate() {
            assert!(
                halves.iter().any(|h| h[c]),
                "no {name} half took the 6-value mode"
            );
        }
    }

    #[test]
    fn the_deferred_six_value_search_gives_each_block_its_bytes_alone() {
        // Rows of 11 blocks (a full batch and three lanes) and 55 blocks in all, so that the
        // search runs on channels of different batches and rows, and last on a part-full queue;
        // alone, a block's channels are searched with the other lanes empty.
        let (w, h) = (44u32, 20u32);
        let texels = six_value_texels(w * h);
        let mut level = vec![0; super::super::level_bytes(w, h) as usize];
        encode_rows(w, h, &texels, 0, &mut level);
        let halves = six_value_halves(&level);
        for (c, name) in ["red", "green"].iter().enumerate() {
            let n = halves.iter().filter(|h| h[c]).count();
            assert!(n > 8, "{n} 6-value {name} halves: too few to test");
        }
        let (bw, bh) = (w as usize / 4, h as usize / 4);
        for by in 0..bh {
            for bx in 0..bw {
                let block =
                    std::array::from_fn(|i| texels[(4 * by + i / 4) * w as usize + 4 * bx + i % 4]);
                let at = (by * bw + bx) * BLOCK_BYTES;
                assert_eq!(
                    encode_block(&block),
                    level[at..at + BLOCK_BYTES],
                    "block ({bx}, {by})"
                );
            }
        }
    }
}
