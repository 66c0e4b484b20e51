//! Latency measurement: HDR-histogram summaries and CPU placement, what the
//! processes and the launcher use.
//!
//! Everything here measures; nothing here asserts a speed. The loop's own
//! round trips are measured by the plant process (`plant-sim --latency`), the
//! raw iceoryx2 baseline by `iox2-pingpong` and the socket baselines by
//! `loopbench`; all report a [`LatencyDistribution`] in the same JSON form.

use std::io;
use std::os::unix::process::CommandExt;
use std::process::Command;

use hdrhistogram::Histogram;
use serde::{Deserialize, Serialize};

/// The payload of every ping-pong, bytes: the size of one loop sample.
pub const PAYLOAD_BYTES: usize = 64;

/// Largest latency the histograms hold, ns (10 s: anything slower is a hang).
const HIST_MAX_NS: u64 = 10_000_000_000;

/// Nanoseconds per microsecond (the histograms record ns, the summaries say µs).
const NS_PER_US: f64 = 1e3;

/// Significant decimal digits kept by the histograms (0.1 % resolution).
const HIST_SIGFIG: u8 = 3;

/// Round trips run before recording, to warm caches and the scheduler.
pub const WARMUP_ROUND_TRIPS: usize = 1_000;

/// Percentiles of one latency distribution, µs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LatencySummary {
    /// Number of recorded samples.
    pub samples: u64,
    /// Median, µs.
    pub p50_us: f64,
    /// 90th percentile, µs.
    pub p90_us: f64,
    /// 99th percentile, µs.
    pub p99_us: f64,
    /// 99.9th percentile, µs.
    pub p999_us: f64,
    /// 99.99th percentile, µs.
    pub p9999_us: f64,
    /// Largest sample, µs.
    pub max_us: f64,
}

/// A distribution as the processes report it: percentiles and CDF points.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LatencyDistribution {
    /// The percentiles.
    pub summary: LatencySummary,
    /// (latency µs, fraction of samples at or below it), increasing.
    pub cdf: Vec<(f64, f64)>,
}

/// A latency histogram recording nanoseconds.
#[derive(Clone, Debug)]
pub struct LatencyHistogram {
    hist: Histogram<u64>,
}

impl Default for LatencyHistogram {
    fn default() -> Self {
        Self::new()
    }
}

impl LatencyHistogram {
    /// An empty histogram, 1 ns … 10 s at 3 significant digits.
    pub fn new() -> Self {
        let hist = Histogram::new_with_bounds(1, HIST_MAX_NS, HIST_SIGFIG)
            .expect("constant bounds are valid");
        LatencyHistogram { hist }
    }

    /// Record one latency, ns (clamped into the histogram's range).
    #[inline]
    pub fn record_ns(&mut self, ns: u64) {
        self.hist.saturating_record(ns.max(1));
    }

    /// Number of samples recorded.
    pub fn len(&self) -> u64 {
        self.hist.len()
    }

    /// True when nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.hist.is_empty()
    }

    /// The value at quantile `q` in [0, 1], µs.
    pub fn quantile_us(&self, q: f64) -> f64 {
        self.hist.value_at_quantile(q) as f64 / NS_PER_US
    }

    /// The percentile summary.
    pub fn summary(&self) -> LatencySummary {
        LatencySummary {
            samples: self.hist.len(),
            p50_us: self.quantile_us(0.5),
            p90_us: self.quantile_us(0.9),
            p99_us: self.quantile_us(0.99),
            p999_us: self.quantile_us(0.999),
            p9999_us: self.quantile_us(0.9999),
            max_us: self.hist.max() as f64 / NS_PER_US,
        }
    }

    /// (latency µs, fraction of samples at or below it) over the recorded
    /// range: the points of a cumulative-distribution plot, denser towards the
    /// tail. Each fraction is exact for its latency (the top of a histogram
    /// bucket), so distributions of equal weight merge by averaging them.
    pub fn cdf_points(&self) -> Vec<(f64, f64)> {
        const POINTS_PER_HALF_DISTANCE: u32 = 5;
        let mut points: Vec<(f64, f64)> = Vec::new();
        for v in self.hist.iter_quantiles(POINTS_PER_HALF_DISTANCE) {
            let point = (v.value_iterated_to() as f64 / NS_PER_US, v.quantile());
            // Several quantile steps can fall in one bucket: one point per bucket.
            if points.last().is_none_or(|last| last.0 < point.0) {
                points.push(point);
            }
        }
        points
    }

    /// The summary and the CDF points together.
    pub fn distribution(&self) -> LatencyDistribution {
        LatencyDistribution {
            summary: self.summary(),
            cdf: self.cdf_points(),
        }
    }
}

/// Where the two ends of a ping-pong run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Placement {
    /// One end on CPU 0, the other on CPU 1 (what busy polling needs).
    Split,
    /// Both ends on CPU 0.
    Same,
    /// No pinning: the scheduler decides.
    None,
}

named_values!(Placement, "the placement", Placement::Split => "split", Placement::Same => "same", Placement::None => "none");

impl Placement {
    /// The CPU for end `side` (0 = the measuring end, 1 = the echoing end),
    /// or `None` for no pinning.
    pub fn cpu(self, side: usize) -> Option<usize> {
        match self {
            Placement::Split => Some(side.min(1)),
            Placement::Same => Some(0),
            Placement::None => None,
        }
    }
}

/// Pin the calling thread to one CPU with `sched_setaffinity`.
pub fn pin_current_thread(cpu: usize) -> io::Result<()> {
    // SAFETY: cpu_set_t is plain data (all-zero is the empty set); the libc
    // calls only read and write the set we own, and `cpu` < CPU_SETSIZE is
    // checked by CPU_SET itself.
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    unsafe {
        libc::CPU_ZERO(&mut set);
        libc::CPU_SET(cpu, &mut set);
    }
    // SAFETY: pid 0 is the calling thread; `set` outlives the call.
    let rc = unsafe { libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) };
    if rc == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}

/// Pin a child process (all its threads) to `cpu` before it starts: the
/// affinity is set between fork and exec and inherited by everything it runs.
pub fn pin_command(cmd: &mut Command, cpu: Option<usize>) {
    if let Some(cpu) = cpu {
        // SAFETY: the closure only makes the sched_setaffinity syscall (async-signal-safe,
        // no allocation), as pre_exec requires.
        unsafe {
            cmd.pre_exec(move || pin_current_thread(cpu));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_are_ordered_and_within_resolution() {
        let mut h = LatencyHistogram::new();
        for ns in 1..=100_000u64 {
            h.record_ns(ns);
        }
        let s = h.summary();
        assert_eq!(s.samples, 100_000);
        // 3 significant digits: the median of 1..=1e5 ns is 50 µs within 0.1 %.
        assert!((s.p50_us - 50.0).abs() <= 0.05 + 1e-9, "{}", s.p50_us);
        assert!(s.p50_us <= s.p90_us && s.p90_us <= s.p99_us && s.p99_us <= s.max_us);
    }

    #[test]
    fn cdf_points_are_the_exact_fraction_at_or_below_each_latency() {
        let mut h = LatencyHistogram::new();
        let samples: Vec<u64> = (0..10_000u64).map(|i| 1_000 + (i * i) % 97_000).collect();
        for &ns in &samples {
            h.record_ns(ns);
        }
        let cdf = h.cdf_points();
        assert!(cdf.windows(2).all(|w| w[0].0 < w[1].0 && w[0].1 <= w[1].1));
        assert_eq!(cdf.last().map(|p| p.1), Some(1.0));
        for &(us, q) in &cdf {
            // The point's latency is the top of its bucket: every sample in the
            // bucket is at or below it, the next bucket's are above.
            let at_or_below = samples
                .iter()
                .filter(|&&ns| h.hist.highest_equivalent(ns) as f64 / NS_PER_US <= us)
                .count();
            assert_eq!(q, at_or_below as f64 / samples.len() as f64, "at {us} µs");
        }
    }
}
