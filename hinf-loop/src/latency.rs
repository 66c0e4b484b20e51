//! Latency measurement: HDR-histogram summaries, CPU placement, socket
//! ping-pong baselines and a cyclictest-style periodic wake-up loop.
//!
//! Everything here measures; nothing here asserts a speed. The loop's own
//! round trips are measured by the plant process (`plant-sim --latency`), and
//! the raw iceoryx2 baseline by `iox2-pingpong`; both report a
//! [`LatencyDistribution`] in the same JSON form as the baselines here.

use std::io;
use std::net::UdpSocket;
use std::os::unix::net::UnixDatagram;
use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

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
named_values!(SocketKind, "the socket kind", SocketKind::Uds => "uds", SocketKind::Udp => "udp");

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
    let hist = ping_loop(&ping, WARMUP_ROUND_TRIPS, round_trips, false)?;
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

/// The socket transports of the baselines.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SocketKind {
    /// A Unix-domain datagram socket.
    Uds,
    /// UDP on the loopback interface.
    Udp,
}

/// Offset of the flag byte after the sequence number in a datagram.
const FLAG_OFFSET: usize = 8;

/// Flag of the last datagram: the echo answers it and exits.
const FLAG_FINAL: u8 = 1;

/// How long either end of a two-process socket ping-pong waits for the other.
pub const SOCKET_PEER_TIMEOUT: Duration = Duration::from_secs(10);

/// The echo end of a two-process socket ping-pong, bound and waiting.
pub enum EchoSocket {
    /// Bound to a path.
    Uds(UnixDatagram),
    /// Bound to a loopback port.
    Udp(UdpSocket),
}

impl EchoSocket {
    /// Bind the echo end: a UDS at `uds_path`, or UDP on an ephemeral
    /// loopback port. Returns the socket and the address the pinger sends to.
    pub fn bind(kind: SocketKind, uds_path: &Path) -> io::Result<(EchoSocket, String)> {
        match kind {
            SocketKind::Uds => {
                let s = UnixDatagram::bind(uds_path)?;
                s.set_read_timeout(Some(SOCKET_PEER_TIMEOUT))?;
                Ok((EchoSocket::Uds(s), uds_path.display().to_string()))
            }
            SocketKind::Udp => {
                let s = UdpSocket::bind("127.0.0.1:0")?;
                s.set_read_timeout(Some(SOCKET_PEER_TIMEOUT))?;
                let addr = s.local_addr()?.to_string();
                Ok((EchoSocket::Udp(s), addr))
            }
        }
    }

    /// Answer every datagram with itself until the final one; returns how many were answered.
    pub fn serve(self) -> io::Result<u64> {
        let mut buf = [0u8; PAYLOAD_BYTES];
        match self {
            EchoSocket::Uds(s) => {
                let (n, from) = s.recv_from(&mut buf)?;
                s.connect_addr(&from)?;
                s.send(&buf[..n])?;
                echo_until_final(&s, &buf[..n])
            }
            EchoSocket::Udp(s) => {
                let (n, from) = s.recv_from(&mut buf)?;
                s.connect(from)?;
                s.send(&buf[..n])?;
                echo_until_final(&s, &buf[..n])
            }
        }
    }
}

/// The echo loop after the first datagram `first` was answered.
fn echo_until_final<D: Datagram>(s: &D, first: &[u8]) -> io::Result<u64> {
    if first.get(FLAG_OFFSET) == Some(&FLAG_FINAL) {
        return Ok(1);
    }
    let mut buf = [0u8; PAYLOAD_BYTES];
    let mut answered = 1;
    loop {
        let n = s.recv_buf(&mut buf)?;
        s.send_buf(&buf[..n])?;
        answered += 1;
        if buf.get(FLAG_OFFSET) == Some(&FLAG_FINAL) {
            return Ok(answered);
        }
    }
}

/// The measuring end of a two-process socket ping-pong: `warmup +
/// round_trips` 64-byte round trips with the echo at `peer` (a path for UDS,
/// `ip:port` for UDP; a UDS pinger binds `own_uds_path`), then a final one that
/// stops the echo. Returns the distribution of the last `round_trips`.
pub fn socket_ping(
    kind: SocketKind,
    peer: &str,
    own_uds_path: &Path,
    warmup: usize,
    round_trips: usize,
) -> io::Result<LatencyHistogram> {
    match kind {
        SocketKind::Uds => {
            let s = UnixDatagram::bind(own_uds_path)?;
            s.connect(peer)?;
            s.set_read_timeout(Some(SOCKET_PEER_TIMEOUT))?;
            ping_loop(&s, warmup, round_trips, true)
        }
        SocketKind::Udp => {
            let s = UdpSocket::bind("127.0.0.1:0")?;
            s.connect(peer)?;
            s.set_read_timeout(Some(SOCKET_PEER_TIMEOUT))?;
            ping_loop(&s, warmup, round_trips, true)
        }
    }
}

/// Time `warmup + round_trips` round trips (plus a final one if `final_ping`).
fn ping_loop<D: Datagram>(
    s: &D,
    warmup: usize,
    round_trips: usize,
    final_ping: bool,
) -> io::Result<LatencyHistogram> {
    let total = warmup + round_trips;
    let mut hist = LatencyHistogram::new();
    let mut buf = [0u8; PAYLOAD_BYTES];
    for i in 0..total + usize::from(final_ping) {
        buf[..FLAG_OFFSET].copy_from_slice(&(i as u64).to_le_bytes());
        buf[FLAG_OFFSET] = if i == total { FLAG_FINAL } else { 0 };
        let t0 = Instant::now();
        s.send_buf(&buf)?;
        s.recv_buf(&mut buf)?;
        let dt = t0.elapsed();
        if u64::from_le_bytes(buf[..FLAG_OFFSET].try_into().expect("8 bytes")) != i as u64 {
            return Err(io::Error::other(format!(
                "echo answered another datagram than #{i}"
            )));
        }
        if (warmup..total).contains(&i) {
            hist.record_ns(dt.as_nanos() as u64);
        }
    }
    Ok(hist)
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
    fn the_two_process_socket_ends_echo_every_round_trip() {
        // The echo end on a thread here; `hinf bench loop` runs it as a process.
        let dir = std::env::temp_dir().join(format!("hinf-latency-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for kind in [SocketKind::Uds, SocketKind::Udp] {
            let echo_path = dir.join(format!("{kind:?}-echo"));
            let ping_path = dir.join(format!("{kind:?}-ping"));
            let (echo, addr) = EchoSocket::bind(kind, &echo_path).unwrap();
            let echoer = std::thread::spawn(move || echo.serve());
            let h = socket_ping(kind, &addr, &ping_path, 20, 300).unwrap();
            // 20 warm-up, 300 recorded and the final round trip, all answered.
            assert_eq!(echoer.join().unwrap().unwrap(), 321, "{kind:?}");
            let d = h.distribution();
            assert_eq!(d.summary.samples, 300, "{kind:?}");
            assert!(d.summary.p50_us <= d.summary.p99_us && d.summary.p99_us <= d.summary.max_us);
            assert!(
                d.cdf
                    .windows(2)
                    .all(|w| w[0].0 <= w[1].0 && w[0].1 <= w[1].1),
                "the CDF increases"
            );
        }
        let _ = std::fs::remove_dir_all(&dir);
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
