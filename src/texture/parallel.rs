//! Row-major outputs filled on several threads: each thread gets a contiguous band of whole rows
//! and its own slice of the one output buffer, so no thread allocates, locks or shares a cache
//! line with another except at a band's edge, and the result cannot depend on the thread count.
//!
//! Small outputs stay on the calling thread: starting and joining a thread costs tens of
//! microseconds, which only pays when each thread gets a few hundred microseconds of work.

use std::sync::OnceLock;

/// Work (in texel-sized units, see [`fill_rows`]) below which a band is not worth a thread:
/// about 0.2–0.5 ms of encoding or filtering, ten times the cost of a thread start.
const MIN_WORK_PER_THREAD: usize = 1 << 16;

/// The threads this process may use, asked once: `available_parallelism` reads cgroup files on
/// Linux, too slow to repeat for every mip level.
pub(crate) fn max_threads() -> usize {
    static THREADS: OnceLock<usize> = OnceLock::new();
    *THREADS.get_or_init(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}

/// Threads worth using for `rows` rows of `work_per_row` units each, at most `limit`.
pub(crate) fn threads_for(rows: usize, work_per_row: usize, limit: usize) -> usize {
    let by_work = rows.saturating_mul(work_per_row) / MIN_WORK_PER_THREAD;
    by_work.min(rows).min(limit).max(1)
}

/// One or more row-major outputs of the same number of rows, split together.
pub(crate) trait Rows: Send + Sized {
    /// Splits after the first `rows` rows.
    fn split_at_row(self, rows: usize) -> (Self, Self);
}

/// A row-major slice of `row_len` items per row.
pub(crate) struct RowSlice<'a, T> {
    pub data: &'a mut [T],
    pub row_len: usize,
}

impl<'a, T> RowSlice<'a, T> {
    pub fn new(data: &'a mut [T], row_len: usize) -> Self {
        Self { data, row_len }
    }
}

impl<T: Send> Rows for RowSlice<'_, T> {
    fn split_at_row(self, rows: usize) -> (Self, Self) {
        let at = (rows * self.row_len).min(self.data.len());
        let (a, b) = self.data.split_at_mut(at);
        let row_len = self.row_len;
        (RowSlice { data: a, row_len }, RowSlice { data: b, row_len })
    }
}

impl<A: Rows, B: Rows> Rows for (A, B) {
    fn split_at_row(self, rows: usize) -> (Self, Self) {
        let (a0, a1) = self.0.split_at_row(rows);
        let (b0, b1) = self.1.split_at_row(rows);
        ((a0, b0), (a1, b1))
    }
}

/// Calls `fill(first_row, band)` on bands of consecutive rows covering `0..rows`, on up to
/// `threads` threads (the calling thread takes the first band). `fill` must write each row from
/// its row index alone, so that every split gives the same bytes as `fill(0, whole)`.
pub(crate) fn fill_rows<R: Rows>(
    out: R,
    rows: usize,
    threads: usize,
    fill: impl Fn(usize, R) + Sync,
) {
    let threads = threads.clamp(1, rows.max(1));
    if threads == 1 {
        fill(0, out);
        return;
    }
    let band = rows.div_ceil(threads);
    let fill = &fill;
    std::thread::scope(|scope| {
        let (first, mut rest) = out.split_at_row(band);
        let mut start = band;
        while start < rows {
            let (this, tail) = rest.split_at_row(band);
            let first_row = start;
            scope.spawn(move || fill(first_row, this));
            rest = tail;
            start += band;
        }
        fill(0, first);
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_split_writes_what_one_thread_writes() {
        let (rows, row_len) = (37, 5);
        let run = |threads| {
            let mut a = vec![0usize; rows * row_len];
            let mut b = vec![0u8; rows];
            let out = (RowSlice::new(&mut a, row_len), RowSlice::new(&mut b, 1));
            fill_rows(out, rows, threads, |first, (a, b)| {
                for (r, row) in a.data.chunks_mut(row_len).enumerate() {
                    for (c, v) in row.iter_mut().enumerate() {
                        *v = (first + r) * 100 + c;
                    }
                    b.data[r] = (first + r) as u8;
                }
            });
            (a, b)
        };
        let serial = run(1);
        assert_eq!(serial.1, (0..rows as u8).collect::<Vec<_>>());
        assert_eq!(serial.0[7 * row_len + 3], 703);
        for threads in [2, 3, 4, 8, 36, 37, 100] {
            assert_eq!(run(threads), serial, "{threads} threads");
        }
    }

    #[test]
    fn small_work_stays_on_one_thread() {
        assert_eq!(threads_for(100, 10, 16), 1);
        assert_eq!(threads_for(1024, 1024, 16), 16);
        assert_eq!(threads_for(3, 1 << 20, 16), 3);
        assert_eq!(threads_for(1024, 1024, 2), 2);
    }
}
