//! A global allocator that counts Rust's own heap: live bytes and allocation calls.
//!
//! The `tessera` binary installs it so that `--bench` can report what *tessera* holds, exactly,
//! apart from the driver and the window system (whose C code uses malloc directly and is not
//! seen here); `tests/frame_loop.rs` installs it to prove the steady-state frame allocates
//! nothing. The cost is two relaxed atomic additions per allocation.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, Ordering};

/// `System`, counting. Install with `#[global_allocator]`.
pub struct CountingAllocator;

static LIVE_BYTES: AtomicU64 = AtomicU64::new(0);
static CALLS: AtomicU64 = AtomicU64::new(0);

impl CountingAllocator {
    fn allocated(&self, ptr: *mut u8, size: usize) -> *mut u8 {
        if !ptr.is_null() {
            CALLS.fetch_add(1, Ordering::Relaxed);
            LIVE_BYTES.fetch_add(size as u64, Ordering::Relaxed);
        }
        ptr
    }
}

// SAFETY: every method forwards to `System` with the caller's arguments unchanged, so
// `System`'s guarantees are ours; the counters do not touch the memory.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: the caller's `GlobalAlloc::alloc` contract (a non-zero-size layout), passed on.
        self.allocated(unsafe { System.alloc(layout) }, layout.size())
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // SAFETY: as for `alloc`.
        self.allocated(unsafe { System.alloc_zeroed(layout) }, layout.size())
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from this allocator, which is `System`'s, with this `layout`.
        unsafe { System.dealloc(ptr, layout) };
        LIVE_BYTES.fetch_sub(layout.size() as u64, Ordering::Relaxed);
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: `ptr` came from `System` (through us) with `layout`; `new_size` is the
        // caller's, non-zero and not overflowing when rounded up, as `realloc` requires.
        let moved = unsafe { System.realloc(ptr, layout, new_size) };
        if !moved.is_null() {
            // On failure the old block is still live and nothing changed.
            LIVE_BYTES.fetch_sub(layout.size() as u64, Ordering::Relaxed);
            self.allocated(moved, new_size);
        }
        moved
    }
}

/// Bytes Rust code holds now; `None` where `CountingAllocator` is not the global allocator
/// (nothing has gone through it, and every program allocates before `main`).
pub fn live_bytes() -> Option<u64> {
    installed().then(|| LIVE_BYTES.load(Ordering::Relaxed))
}

/// Allocations and reallocations so far; `None` where not installed.
pub fn allocation_calls() -> Option<u64> {
    installed().then(|| CALLS.load(Ordering::Relaxed))
}

fn installed() -> bool {
    CALLS.load(Ordering::Relaxed) > 0
}

#[cfg(test)]
mod tests {
    use super::*;

    // The unit-test harness does not install the allocator, so the counters move only by
    // these calls (tests run in parallel, hence one test touches them).
    #[test]
    fn counts_live_bytes_and_calls_through_alloc_realloc_and_dealloc() {
        let counting = CountingAllocator;
        let layout = Layout::from_size_align(1000, 8).unwrap();
        let (bytes0, calls0) = (
            LIVE_BYTES.load(Ordering::Relaxed),
            CALLS.load(Ordering::Relaxed),
        );
        // SAFETY: each block is freed once, with the layout it was allocated or grown to.
        unsafe {
            let block = counting.alloc(layout);
            assert!(!block.is_null());
            assert_eq!(LIVE_BYTES.load(Ordering::Relaxed), bytes0 + 1000);
            let grown = counting.realloc(block, layout, 5000);
            assert!(!grown.is_null());
            assert_eq!(LIVE_BYTES.load(Ordering::Relaxed), bytes0 + 5000);
            counting.dealloc(grown, Layout::from_size_align(5000, 8).unwrap());
            let zeroed = counting.alloc_zeroed(layout);
            assert_eq!(*zeroed.add(999), 0);
            counting.dealloc(zeroed, layout);
        }
        assert_eq!(LIVE_BYTES.load(Ordering::Relaxed), bytes0);
        assert_eq!(CALLS.load(Ordering::Relaxed), calls0 + 3);
        assert_eq!(live_bytes(), Some(bytes0));
    }
}
