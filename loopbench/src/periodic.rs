//! A cyclictest-style periodic loop in-process: wake at absolute deadlines
//! (`clock_nanosleep` with `TIMER_ABSTIME`, [`Monotonic::sleep_until`]), run
//! the work, record the wake-up latency, the work's duration and the missed
//! deadlines. `loopbench periodic` steps the control law in it to measure the
//! law's compute time per period.

use std::time::Duration;

use hinf_loop::latency::{LatencyHistogram, LatencySummary};
use hinf_wire::clock::Monotonic;
use hinf_wire::sched;

/// Nanoseconds per second.
const NANOS_PER_SEC: f64 = 1e9;

/// Whether the calling thread could be given SCHED_FIFO.
#[derive(Clone, Debug, PartialEq)]
pub struct SchedFifo {
    /// True when the real-time policy was granted.
    pub granted: bool,
    /// Why it was refused.
    pub error: Option<String>,
}

/// Try to switch the calling thread to SCHED_FIFO at `priority`.
pub fn try_sched_fifo(priority: i32) -> SchedFifo {
    match sched::set_realtime(priority) {
        Ok(()) => SchedFifo {
            granted: true,
            error: None,
        },
        Err(e) => SchedFifo {
            granted: false,
            error: Some(e.to_string()),
        },
    }
}

/// The outcome of a periodic run.
#[derive(Clone, Debug, PartialEq)]
pub struct PeriodicRun {
    /// Requested rate, Hz.
    pub rate_hz: f64,
    /// Periods run.
    pub periods: u64,
    /// Wake-up latency (actual wake-up minus the absolute deadline).
    pub wakeup: LatencySummary,
    /// Time the work took per period.
    pub compute: LatencySummary,
    /// Periods whose work finished after the next deadline.
    pub deadline_misses: u64,
    /// Whether SCHED_FIFO was granted.
    pub sched_fifo: SchedFifo,
}

/// Wake at absolute deadlines `1/rate_hz` apart for `periods` periods (under
/// SCHED_FIFO at `priority` when granted), run `work(k)` each time, and
/// record the wake-up latency, the work's duration and the missed deadlines.
/// A period whose work overran skips the deadlines already lost instead of
/// bursting to catch up.
pub fn periodic(
    rate_hz: f64,
    periods: u64,
    priority: i32,
    mut work: impl FnMut(u64),
) -> PeriodicRun {
    let sched_fifo = try_sched_fifo(priority);
    let period = Duration::from_nanos((NANOS_PER_SEC / rate_hz).round() as u64);
    let mut wake = LatencyHistogram::new();
    let mut compute = LatencyHistogram::new();
    let mut misses = 0;
    let mut deadline = Monotonic::now().after(period);
    for k in 0..periods {
        deadline.sleep_until();
        let woke = Monotonic::now();
        work(k);
        let done = Monotonic::now();
        wake.record_ns(woke.since(deadline).as_nanos() as u64);
        compute.record_ns(done.since(woke).as_nanos() as u64);
        deadline = deadline.after(period);
        if done > deadline {
            misses += 1;
            while deadline < done {
                deadline = deadline.after(period);
            }
        }
    }
    PeriodicRun {
        rate_hz,
        periods,
        wakeup: wake.summary(),
        compute: compute.summary(),
        deadline_misses: misses,
        sched_fifo,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A rate the test machine keeps easily, Hz.
    const TEST_RATE_HZ: f64 = 2_000.0;

    #[test]
    fn periodic_runs_every_period() {
        let mut count = 0;
        let r = periodic(
            TEST_RATE_HZ,
            50,
            hinf_loop::bench::DEFAULT_RT_PRIORITY,
            |_| count += 1,
        );
        assert_eq!(count, 50);
        assert_eq!(r.periods, 50);
        assert_eq!(r.wakeup.samples, 50);
        assert_eq!(r.compute.samples, 50);
        assert_eq!(r.sched_fifo.granted, r.sched_fifo.error.is_none());
    }
}
