//! The process's memory, for the soak figures `--bench` prints: growth between a baseline frame
//! and the last frame is what a leak looks like from outside.
//!
//! Four figures, from the exact to the noisy:
//! - **Rust heap**: bytes tessera's own Rust code holds (`rust_heap::CountingAllocator`, which
//!   the binary installs). Exact; the steady-state frame allocates nothing, so a leak of ours
//!   moves it and nothing else does.
//! - **GPU memory**: bytes of device memory handed out to resources (gpu-allocator's report).
//!   Exact. Vulkan objects themselves are counted by the validation layer, which reports any
//!   left at device destruction.
//! - **process heap**: every byte malloc has handed out — ours, the driver's, the window
//!   system's (glibc's `mallinfo2`: all threads' arenas and the blocks it maps on their own).
//!   It moves with the driver's caches: on lavapipe a ~5.5 MiB piece of driver state (many
//!   small blocks, built and dropped on its queue thread) is there or not at any quiet point.
//! - **resident**: pages the kernel has given the process (`VmRSS`). It also counts memory that
//!   malloc has been given back but not yet returned, so it swings with arena trimming too.
//!
//! The baseline is not the first frame: the driver and the window system fill caches and pools
//! over the first few hundred frames (under Xvfb, lavapipe's windowed path grows about 5 MiB in
//! its first thousand presents), which is not a leak.

use tessera::rust_heap;
use tessera::vk::Device;

/// The frame after which the baseline is read: the 1000th, or half-way through shorter runs.
pub fn baseline_frame(total_frames: Option<u64>) -> u64 {
    const SETTLED: u64 = 1000;
    total_frames
        .map_or(SETTLED, |total| (total / 2).min(SETTLED))
        .max(1)
}

/// One reading of the process's memory, in bytes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Usage {
    /// Live bytes of Rust's heap; `None` where the counting allocator is not installed.
    pub rust_heap: Option<u64>,
    pub gpu_memory: u64,
    /// Bytes malloc has handed out; `None` off glibc.
    pub process_heap: Option<u64>,
    /// Resident set size now and at its peak (Linux `/proc/self/status`).
    pub resident: u64,
    pub resident_peak: u64,
}

/// `None` where `/proc` is not there (not Linux) or does not say. Call it with the GPU idle:
/// a submission in flight holds driver memory that is given back when it completes.
pub fn usage(device: &Device) -> Option<Usage> {
    // Before reading /proc, whose String would count as live Rust heap.
    let rust_heap = rust_heap::live_bytes();
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let field = |name: &str| -> Option<u64> {
        let line = status.lines().find(|l| l.starts_with(name))?;
        let kib: u64 = line[name.len()..]
            .trim()
            .strip_suffix("kB")?
            .trim()
            .parse()
            .ok()?;
        Some(kib * 1024)
    };
    Some(Usage {
        rust_heap,
        gpu_memory: device.gpu_memory_in_use(),
        process_heap: process_heap(),
        resident: field("VmRSS:")?,
        resident_peak: field("VmHWM:")?,
    })
}

/// Hands the pages malloc holds free back to the kernel, after a large release (a scene's texels
/// once uploaded). glibc keeps freed memory in its arenas — and after freeing a large mapped
/// block it raises its mapping threshold, so the next such blocks land in the arenas too — so
/// without this the resident set would not show the release.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
pub fn return_freed_pages() {
    // SAFETY: malloc_trim only walks and trims the allocator's own free lists, under each
    // arena's lock; it is safe to call from any thread at any time.
    unsafe { libc::malloc_trim(0) };
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
pub fn return_freed_pages() {}

#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn process_heap() -> Option<u64> {
    // SAFETY: mallinfo2 takes no arguments and only reads the allocator's own bookkeeping
    // (under each arena's lock); it is safe to call from any thread at any time.
    let info = unsafe { libc::mallinfo2() };
    // uordblks: in-use bytes in the arenas; hblkhd: bytes in blocks mapped on their own.
    Some((info.uordblks + info.hblkhd) as u64)
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn process_heap() -> Option<u64> {
    None
}

fn mib(bytes: u64) -> f64 {
    bytes as f64 / (1024.0 * 1024.0)
}

/// Signed difference in bytes.
fn growth_bytes(start: u64, end: u64) -> i128 {
    i128::from(end) - i128::from(start)
}

/// "rust heap +0 B (1.21 MiB at frame 1000); GPU memory +0 B (9.41 MiB); process heap
/// +0.00 MiB (93.8 MiB); resident +0.00 MiB (119.4 MiB), peak 125.0 MiB" — the exact figures
/// in bytes, the noisy ones in MiB, each with its level at the baseline; the Rust heap only
/// where counted, the process heap only on glibc.
pub fn growth_line(baseline_frame: u64, start: Usage, end: Usage) -> String {
    let mut parts = Vec::new();
    if let Some((s, e)) = start.rust_heap.zip(end.rust_heap) {
        parts.push(format!(
            "rust heap {:+} B ({:.2} MiB at frame {baseline_frame})",
            growth_bytes(s, e),
            mib(s)
        ));
    }
    parts.push(format!(
        "GPU memory {:+} B ({:.2} MiB)",
        growth_bytes(start.gpu_memory, end.gpu_memory),
        mib(start.gpu_memory)
    ));
    if let Some((s, e)) = start.process_heap.zip(end.process_heap) {
        parts.push(format!(
            "process heap {:+.2} MiB ({:.1} MiB)",
            mib(e) - mib(s),
            mib(s)
        ));
    }
    parts.push(format!(
        "resident {:+.2} MiB ({:.1} MiB), peak {:.1} MiB",
        mib(end.resident) - mib(start.resident),
        mib(start.resident),
        mib(end.resident_peak)
    ));
    parts.join("; ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_baseline_is_settled_or_half_way() {
        assert_eq!(baseline_frame(None), 1000);
        assert_eq!(baseline_frame(Some(10_000)), 1000);
        assert_eq!(baseline_frame(Some(300)), 150);
        assert_eq!(baseline_frame(Some(1)), 1);
    }

    fn reading(rust_heap: u64, gpu: u64, process_heap: u64, resident: u64) -> Usage {
        Usage {
            rust_heap: Some(rust_heap),
            gpu_memory: gpu,
            process_heap: Some(process_heap),
            resident,
            resident_peak: resident + (1 << 20),
        }
    }

    #[test]
    fn the_growth_line_gives_exact_figures_in_bytes_and_noisy_ones_in_mib() {
        let start = reading(1 << 20, 8 << 20, 90 << 20, 120 << 20);
        let end = reading((1 << 20) + 64, 8 << 20, 95 << 20, 119 << 20);
        assert_eq!(
            growth_line(1000, start, end),
            "rust heap +64 B (1.00 MiB at frame 1000); GPU memory +0 B (8.00 MiB); \
             process heap +5.00 MiB (90.0 MiB); resident -1.00 MiB (120.0 MiB), peak 120.0 MiB"
        );
        let uncounted = Usage {
            rust_heap: None,
            process_heap: None,
            ..start
        };
        assert_eq!(
            growth_line(7, uncounted, uncounted),
            "GPU memory +0 B (8.00 MiB); resident +0.00 MiB (120.0 MiB), peak 121.0 MiB"
        );
    }

    #[test]
    fn the_process_heap_sees_large_and_small_blocks() {
        if process_heap().is_none() {
            return;
        }
        // 64 MiB in one block (mapped on its own) and 16 MiB in 64-byte blocks (the shape of a
        // per-frame leak), kept alive while read. Other tests allocate and free in this process
        // at the same time, so one of three tries has to see all of it.
        let sees = |make: &dyn Fn() -> Box<dyn std::any::Any>, bytes: u64| {
            (0..3).any(|_| {
                let before = process_heap().unwrap();
                let block = make();
                let during = process_heap().unwrap();
                drop(block);
                during >= before + bytes
            })
        };
        assert!(sees(&|| Box::new(vec![1u8; 64 << 20]), 64 << 20));
        let small = || -> Box<dyn std::any::Any> {
            let blocks: Vec<Box<[u8; 64]>> =
                (0..(16 << 20) / 64).map(|_| Box::new([7u8; 64])).collect();
            Box::new(blocks)
        };
        assert!(sees(&small, 16 << 20));
    }
}
