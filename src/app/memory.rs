//! The process's resident memory, for the soak figures `--bench` prints: growth between a
//! baseline frame and the last frame is what a leak looks like from outside.
//!
//! The baseline is not the first frame: the driver and the window system fill caches and pools
//! over the first few hundred frames (under Xvfb, lavapipe's windowed path grows about 5 MiB in
//! its first thousand presents, then stays flat), which is not a leak.

/// The frame after which the baseline is read: the 1000th, or half-way through shorter runs.
pub fn baseline_frame(total_frames: Option<u64>) -> u64 {
    const SETTLED: u64 = 1000;
    total_frames
        .map_or(SETTLED, |total| (total / 2).min(SETTLED))
        .max(1)
}

/// Resident set size now and at its peak, in bytes (Linux `/proc/self/status`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Resident {
    pub now: u64,
    pub peak: u64,
}

/// `None` where `/proc` is not there (not Linux) or does not say.
pub fn resident() -> Option<Resident> {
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
    Some(Resident {
        now: field("VmRSS:")?,
        peak: field("VmHWM:")?,
    })
}

/// "resident 85.2 MiB at frame 1000, 85.3 MiB at the end (+0.10 MiB), peak 90.1 MiB".
pub fn growth_line(baseline_frame: u64, start: Resident, end: Resident) -> String {
    let mib = |b: u64| b as f64 / (1024.0 * 1024.0);
    format!(
        "resident {:.1} MiB at frame {baseline_frame}, {:.1} MiB at the end ({:+.2} MiB), peak {:.1} MiB",
        mib(start.now),
        mib(end.now),
        mib(end.now) - mib(start.now),
        mib(end.peak)
    )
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

    #[test]
    fn reads_this_process() {
        if let Some(r) = resident() {
            assert!(r.now > 0 && r.peak >= r.now, "{r:?}");
            let before = r;
            // 64 MiB touched: resident memory must see it.
            let block = vec![1u8; 64 << 20];
            let after = resident().unwrap();
            assert!(
                after.now >= before.now + (60 << 20),
                "{before:?} → {after:?}"
            );
            // Other tests run in this process meanwhile, so only a lower bound holds.
            let line = growth_line(1, before, after);
            let growth: f64 = line
                .split_once("(+")
                .unwrap()
                .1
                .split_once(' ')
                .unwrap()
                .0
                .parse()
                .unwrap();
            assert!(growth >= 60.0, "{line}");
            drop(block);
        }
    }
}
