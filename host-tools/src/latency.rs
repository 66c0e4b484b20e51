//! Latency measurement: HDR-histogram summaries, CPU placement, socket
//! ping-pong baselines and a cyclictest-style periodic wake-up loop.
//!
//! Everything here measures; nothing here asserts a speed. The loop's own
//! round trips are measured by the plant process (`plant-sim bench`), which
//! reports a [`LatencySummary`] in the same JSON form as the baselines here.

use std::io;
use std::net::UdpSocket;
use std::os::unix::net::UnixDatagram;
use std::time::Instant;

use hdrhistogram::Histogram;
use serde::{Deserialize, Serialize};

/// The payload of every ping-pong, bytes: the size of one loop sample.
pub const PAYLOAD_BYTES: usize = 64;

/// Largest latency the histograms hold, ns (10 s: anything slower is a hang).
const HIST_MAX_NS: u64 = 10_000_000_000;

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
        self.hist.value_at_quantile(q) as f64 / 1e3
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
            max_us: self.hist.max() as f64 / 1e3,
        }
    }

    /// (latency µs, fraction of samples at or below it) over the recorded
    /// range: the points of a cumulative-distribution plot.
    pub fn cdf_points(&self) -> Vec<(f64, f64)> {
        const POINTS_PER_HALF_DISTANCE: u32 = 5;
        self.hist
            .iter_quantiles(POINTS_PER_HALF_DISTANCE)
            .map(|v| (v.value_iterated_to() as f64 / 1e3, v.quantile_iterated_to()))
            .collect()
    }
}

/// Where the two ends of a ping-pong run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Placement {
    /// One end on CPU 0, the other on CPU 1 (what busy polling needs).
    Split,
    /// Both ends on CPU 0.
    Same,
    /// No pinning: the scheduler decides.
    None,
}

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

fn pin(placement: Placement, side: usize) -> io::Result<()> {
    match placement.cpu(side) {
        Some(cpu) => pin_current_thread(cpu),
        None => Ok(()),
    }
}

/// A blocking datagram channel end used by the socket baselines.
trait Datagram: Send + 'static {
    fn send_buf(&self, buf: &[u8]) -> io::Result<usize>;
    fn recv_buf(&self, buf: &mut [u8]) -> io::Result<usize>;
}

impl Datagram for UnixDatagram {
    fn send_buf(&self, buf: &[u8]) -> io::Result<usize> {
        self.send(buf)
    }
    fn recv_buf(&self, buf: &mut [u8]) -> io::Result<usize> {
        self.recv(buf)
    }
}

impl Datagram for UdpSocket {
    fn send_buf(&self, buf: &[u8]) -> io::Result<usize> {
        self.send(buf)
    }
    fn recv_buf(&self, buf: &mut [u8]) -> io::Result<usize> {
        self.recv(buf)
    }
}

/// Ping-pong `round_trips` 64-byte datagrams between two threads, the echo
/// thread pinned per `placement`; returns the round-trip distribution.
fn pingpong<D: Datagram>(
    ping: D,
    pong: D,
    round_trips: usize,
    placement: Placement,
) -> io::Result<LatencyHistogram> {
    let total = round_trips + WARMUP_ROUND_TRIPS;
    let echo = std::thread::spawn(move || -> io::Result<()> {
        pin(placement, 1)?;
        let mut buf = [0u8; PAYLOAD_BYTES];
        for _ in 0..total {
            let n = pong.recv_buf(&mut buf)?;
            pong.send_buf(&buf[..n])?;
        }
        Ok(())
    });
    pin(placement, 0)?;
    let mut hist = LatencyHistogram::new();
    let mut buf = [0u8; PAYLOAD_BYTES];
    for i in 0..total {
        buf[..8].copy_from_slice(&(i as u64).to_le_bytes());
        let t0 = Instant::now();
        ping.send_buf(&buf)?;
        ping.recv_buf(&mut buf)?;
        let dt = t0.elapsed();
        if i >= WARMUP_ROUND_TRIPS {
            hist.record_ns(dt.as_nanos() as u64);
        }
    }
    echo.join()
        .map_err(|_| io::Error::other("echo thread panicked"))??;
    Ok(hist)
}

/// Round trips of 64-byte datagrams over a Unix-domain socket pair.
pub fn uds_pingpong(round_trips: usize, placement: Placement) -> io::Result<LatencyHistogram> {
    let (a, b) = UnixDatagram::pair()?;
    pingpong(a, b, round_trips, placement)
}

/// Round trips of 64-byte datagrams over UDP on the loopback interface.
pub fn udp_pingpong(round_trips: usize, placement: Placement) -> io::Result<LatencyHistogram> {
    let a = UdpSocket::bind("127.0.0.1:0")?;
    let b = UdpSocket::bind("127.0.0.1:0")?;
    a.connect(b.local_addr()?)?;
    b.connect(a.local_addr()?)?;
    pingpong(a, b, round_trips, placement)
}

/// Whether the calling thread could be given SCHED_FIFO.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SchedFifo {
    /// True when the real-time policy was granted.
    pub granted: bool,
    /// The OS error when it was refused.
    pub error: Option<String>,
}

/// Real-time priority asked for by the periodic loop (low: enough to beat
/// SCHED_OTHER, far from the kernel's own threads).
const FIFO_PRIORITY: i32 = 10;

/// Try to switch the calling thread to SCHED_FIFO.
pub fn try_sched_fifo() -> SchedFifo {
    let param = libc::sched_param {
        sched_priority: FIFO_PRIORITY,
    };
    // SAFETY: pid 0 is the calling thread; `param` outlives the call.
    let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
    if rc == 0 {
        SchedFifo {
            granted: true,
            error: None,
        }
    } else {
        SchedFifo {
            granted: false,
            error: Some(io::Error::last_os_error().to_string()),
        }
    }
}

/// A monotonic-clock time point, ns.
fn now_ns() -> i128 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, owned timespec.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as i128 * 1_000_000_000 + ts.tv_nsec as i128
}

/// Sleep until an absolute monotonic deadline, ns (`clock_nanosleep` with
/// `TIMER_ABSTIME`, so the period never drifts with the work done in it).
fn sleep_until_ns(deadline: i128) {
    let ts = libc::timespec {
        tv_sec: (deadline / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline % 1_000_000_000) as libc::c_long,
    };
    loop {
        // SAFETY: `ts` is valid; a null remainder is allowed with TIMER_ABSTIME.
        let rc = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &ts,
                std::ptr::null_mut(),
            )
        };
        if rc != libc::EINTR {
            break;
        }
    }
}

/// The outcome of a periodic run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PeriodicReport {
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

/// A cyclictest-style loop: wake at absolute deadlines `1/rate_hz` apart for
/// `periods` periods, run `work` each time, and record the wake-up latency,
/// the work's duration and the missed deadlines.
pub fn periodic(rate_hz: f64, periods: u64, mut work: impl FnMut(u64)) -> PeriodicReport {
    let sched_fifo = try_sched_fifo();
    let period_ns = (1e9 / rate_hz).round() as i128;
    let mut wake = LatencyHistogram::new();
    let mut compute = LatencyHistogram::new();
    let mut misses = 0;
    let mut deadline = now_ns() + period_ns;
    for k in 0..periods {
        sleep_until_ns(deadline);
        let woke = now_ns();
        work(k);
        let done = now_ns();
        wake.record_ns((woke - deadline).max(0) as u64);
        compute.record_ns((done - woke).max(0) as u64);
        deadline += period_ns;
        if done > deadline {
            misses += 1;
            // Skip the periods already lost instead of bursting to catch up.
            while deadline < done {
                deadline += period_ns;
            }
        }
    }
    PeriodicReport {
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
    fn socket_pingpongs_echo_every_round_trip() {
        let uds = uds_pingpong(200, Placement::None).unwrap();
        assert_eq!(uds.len(), 200);
        let udp = udp_pingpong(200, Placement::None).unwrap();
        assert_eq!(udp.len(), 200);
    }

    #[test]
    fn periodic_runs_every_period() {
        let mut count = 0;
        let r = periodic(2_000.0, 50, |_| count += 1);
        assert_eq!(count, 50);
        assert_eq!(r.periods, 50);
        assert_eq!(r.wakeup.samples, 50);
    }
}
