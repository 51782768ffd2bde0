//! Fresh memory for large meshes, in 2 MiB pages where the kernel has them.
//!
//! A tessellated mesh of millions of vertices is written into memory nobody has touched yet, and
//! the kernel maps that memory one 4 KiB page at a time, on the first write to each: a page fault
//! and a page of zeroes per 4 KiB. For the 62 MB of a 2048-patch mesh at N = 32 that is 15 000
//! faults, and on one thread they took as long as the tessellation itself (docs/benchmarks-cpu.md).
//! Linux's transparent huge pages serve a range that asks for them (`madvise(MADV_HUGEPAGE)`,
//! honoured in the kernel's default "madvise" mode) with 2 MiB pages instead: one fault per
//! 2 MiB. The request is only a hint: where the kernel has no huge page to give, or another
//! system has no such call, the memory is what it would have been.

/// Below this much capacity a mesh's page faults cost too little to be worth a system call, and a
/// huge page could hold more memory than the mesh needs.
const MIN_BYTES: usize = 8 << 20;

/// The huge page size of x86-64 and AArch64 Linux (with 4 KiB base pages).
#[cfg(all(target_os = "linux", target_env = "gnu"))]
const HUGE_PAGE: usize = 2 << 20;

/// Asks for huge pages for `v`'s capacity, before its first touch, when it spans at least
/// `MIN_BYTES` (8 MiB). Only the huge pages wholly inside the allocation are asked for.
pub fn advise<T>(v: &mut Vec<T>) {
    let bytes = v.capacity().saturating_mul(std::mem::size_of::<T>());
    if bytes < MIN_BYTES {
        return;
    }
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        let start = v.as_mut_ptr() as usize;
        let first = start.next_multiple_of(HUGE_PAGE);
        let end = (start + bytes) / HUGE_PAGE * HUGE_PAGE;
        if end > first {
            // SAFETY: `first..end` lies inside `v`'s allocation, which `v` owns and which stays
            // mapped for the call. MADV_HUGEPAGE changes how the kernel backs the range, never
            // its contents or whether it may be accessed; a refusal (EINVAL where the kernel has
            // no transparent huge pages) leaves the range as it was, so the result is ignored.
            unsafe {
                libc::madvise(first as *mut libc::c_void, end - first, libc::MADV_HUGEPAGE);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `AnonHugePages` of the mapping holding `addr`, in KiB, from /proc/self/smaps: each
    /// mapping's header line starts with its address range, its fields follow.
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    fn huge_kib_at(addr: usize) -> Option<u64> {
        let range = |line: &str| -> Option<(usize, usize)> {
            let (lo, hi) = line.split_once(' ')?.0.split_once('-')?;
            let hex = |h: &str| usize::from_str_radix(h, 16).ok();
            Some((hex(lo)?, hex(hi)?))
        };
        let smaps = std::fs::read_to_string("/proc/self/smaps").ok()?;
        let mut inside = false;
        for line in smaps.lines() {
            if let Some((lo, hi)) = range(line) {
                inside = (lo..hi).contains(&addr);
            } else if let Some(kib) = line.strip_prefix("AnonHugePages:").filter(|_| inside) {
                return kib.trim().trim_end_matches("kB").trim().parse().ok();
            }
        }
        None
    }

    #[test]
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    fn a_large_advised_vector_gets_huge_pages_where_the_kernel_gives_them() {
        // Only where the kernel serves madvised ranges ("[madvise]" or "[always]") and, when no
        // huge page is free, compacts memory for them on the fault rather than falling back to
        // small pages (defrag "[always]", "[madvise]" or "[defer+madvise]").
        let thp = |file: &str, modes: &[&str]| {
            std::fs::read_to_string(format!("/sys/kernel/mm/transparent_hugepage/{file}"))
                .is_ok_and(|m| modes.iter().any(|mode| m.contains(mode)))
        };
        if !thp("enabled", &["[madvise]", "[always]"])
            || !thp("defrag", &["[always]", "[madvise]", "[defer+madvise]"])
        {
            return;
        }
        let mut v: Vec<u8> = Vec::with_capacity(64 << 20);
        advise(&mut v);
        v.resize(64 << 20, 1);
        let huge = huge_kib_at(v.as_ptr() as usize + (32 << 20)).expect("the vector's mapping");
        assert!(huge >= 2048, "{huge} KiB of huge pages");
    }

    #[test]
    fn advised_memory_reads_and_writes_as_before() {
        // The hint must not change what the memory holds: a large vector advised before its
        // first write keeps every element written, and a small one is left alone.
        for len in [16usize, (MIN_BYTES / 4) * 3 + 12_345] {
            let mut v: Vec<u32> = Vec::with_capacity(len);
            advise(&mut v);
            v.extend((0..len as u32).map(|i| i.wrapping_mul(2_654_435_761)));
            assert!(v
                .iter()
                .enumerate()
                .all(|(i, &x)| x == (i as u32).wrapping_mul(2_654_435_761)));
        }
    }
}
