//! Frame-time statistics for `--bench`: a fixed-capacity record of durations (so the frame
//! loop never allocates) and the median / p99 / fps summary printed at the end.

use std::time::Duration;

/// The most recent `capacity` durations; older ones are overwritten.
pub struct FrameTimes {
    samples: Vec<Duration>,
    capacity: usize,
    recorded: u64,
}

/// Median, 99th percentile (nearest rank), slowest and mean of the recorded durations. The
/// slowest is there because a driver's rare multi-second frame hides below the p99.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Summary {
    pub count: usize,
    pub median: Duration,
    pub p99: Duration,
    pub max: Duration,
    pub mean: Duration,
}

impl Summary {
    /// Frames per second at the mean frame time.
    pub fn fps(&self) -> f64 {
        1.0 / self.mean.as_secs_f64().max(f64::MIN_POSITIVE)
    }
}

impl FrameTimes {
    /// Allocates room for `capacity` samples up front.
    pub fn new(capacity: usize) -> Self {
        let capacity = capacity.max(1);
        Self {
            samples: Vec::with_capacity(capacity),
            capacity,
            recorded: 0,
        }
    }

    /// Records one duration without allocating.
    pub fn push(&mut self, duration: Duration) {
        if self.samples.len() < self.capacity {
            self.samples.push(duration);
        } else {
            self.samples[(self.recorded % self.capacity as u64) as usize] = duration;
        }
        self.recorded += 1;
    }

    /// The summary, or `None` before the first sample.
    pub fn summary(&self) -> Option<Summary> {
        if self.samples.is_empty() {
            return None;
        }
        let mut sorted = self.samples.clone();
        sorted.sort_unstable();
        let n = sorted.len();
        // Nearest rank: the smallest sample with at least p·n samples at or below it.
        let rank = |p: f64| sorted[((p * n as f64).ceil() as usize).clamp(1, n) - 1];
        let total: Duration = sorted.iter().sum();
        Some(Summary {
            count: n,
            median: rank(0.5),
            p99: rank(0.99),
            max: sorted[n - 1],
            mean: total / n as u32,
        })
    }
}

/// The slowest duration seen and where it happened — a frame number, a flight time — so that a
/// driver's stall can be replayed instead of only counted.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Slowest {
    pub duration: Duration,
    pub at: f64,
}

impl Slowest {
    /// Keeps `duration` and `at` if `duration` is the slowest so far (the first of equals).
    pub fn note(&mut self, duration: Duration, at: f64) {
        if duration > self.duration {
            *self = Self { duration, at };
        }
    }
}

/// Milliseconds with two decimals, for the one-line reports.
pub fn ms(duration: Duration) -> String {
    format!("{:.2} ms", duration.as_secs_f64() * 1e3)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_and_p99_by_nearest_rank() {
        let mut times = FrameTimes::new(1000);
        for ms in 1..=100 {
            times.push(Duration::from_millis(ms));
        }
        let s = times.summary().unwrap();
        assert_eq!(s.count, 100);
        assert_eq!(s.median, Duration::from_millis(50));
        assert_eq!(s.p99, Duration::from_millis(99));
        assert_eq!(s.max, Duration::from_millis(100));
        assert_eq!(s.mean, Duration::from_micros(50_500));
        assert!((s.fps() - 1000.0 / 50.5).abs() < 1e-9);
    }

    #[test]
    fn slowest_keeps_the_first_of_the_longest() {
        let mut slowest = Slowest::default();
        for (ms, at) in [(5, 1.0), (9, 2.0), (3, 3.0), (9, 4.0)] {
            slowest.note(Duration::from_millis(ms), at);
        }
        assert_eq!(slowest.duration, Duration::from_millis(9));
        assert_eq!(slowest.at, 2.0);
    }

    #[test]
    fn keeps_only_the_latest_samples() {
        let mut times = FrameTimes::new(3);
        assert!(times.summary().is_none());
        for ms in [100, 100, 1, 2, 3] {
            times.push(Duration::from_millis(ms));
        }
        let s = times.summary().unwrap();
        assert_eq!(s.count, 3);
        assert_eq!(s.p99, Duration::from_millis(3));
        assert_eq!(s.max, Duration::from_millis(3));
    }
}
