//! The socket baselines: 64-byte datagram ping-pongs over a Unix-domain
//! socket and over UDP on the loopback interface, either between two threads
//! ([`uds_pingpong`], [`udp_pingpong`]) or between two processes (the echo
//! end [`EchoSocket`], run by `loopbench echo`, and the measuring end
//! [`socket_ping`]).

use std::io;
use std::net::UdpSocket;
use std::os::unix::net::UnixDatagram;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::Context;
use clap::builder::{PossibleValuesParser, TypedValueParser};
use hinf_loop::event::{Event, emit};
use hinf_loop::latency::{
    LatencyHistogram, PAYLOAD_BYTES, Placement, WARMUP_ROUND_TRIPS, pin_current_thread,
};
use hinf_loop::summary::{EchoSummary, Summary};

/// The socket transports of the baselines.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SocketKind {
    /// A Unix-domain datagram socket.
    Uds,
    /// UDP on the loopback interface.
    Udp,
}

impl SocketKind {
    /// Every accepted name, in order.
    pub const NAMES: &'static [&'static str] = &["uds", "udp"];

    /// The kind's name on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            SocketKind::Uds => "uds",
            SocketKind::Udp => "udp",
        }
    }
}

impl std::fmt::Display for SocketKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for SocketKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "uds" => Ok(SocketKind::Uds),
            "udp" => Ok(SocketKind::Udp),
            other => Err(format!(
                "the socket kind must be one of {}, not `{other}`",
                Self::NAMES.join(", ")
            )),
        }
    }
}

/// `loopbench echo`'s command line: the echo end of a socket mode, started
/// by `loopbench loop` as the pinger's peer process.
#[derive(Clone, Debug, PartialEq, clap::Args)]
pub struct EchoArgs {
    /// The socket transport.
    #[arg(long, value_parser = PossibleValuesParser::new(SocketKind::NAMES).try_map(|s| s.parse::<SocketKind>()))]
    pub kind: SocketKind,
    /// The UDS path to bind (UDS only).
    #[arg(long)]
    pub path: PathBuf,
}

impl EchoArgs {
    /// The `loopbench` subcommand.
    pub const SUBCOMMAND: &'static str = "echo";

    /// `loopbench`'s arguments, the subcommand first.
    pub fn to_args(&self) -> Vec<String> {
        vec![
            Self::SUBCOMMAND.into(),
            format!("--kind={}", self.kind),
            format!("--path={}", self.path.display()),
        ]
    }
}

/// `loopbench echo`: bind, say where (`echo_ready`), answer until the final
/// datagram, report how many (`summary`).
pub fn echo_main(a: &EchoArgs) -> anyhow::Result<()> {
    let (sock, addr) = EchoSocket::bind(a.kind, &a.path)
        .with_context(|| format!("binding the {} echo", a.kind))?;
    emit(&Event::EchoReady { addr });
    let answered = sock.serve().context("echoing")?;
    emit(&Event::Summary(Summary::Echo(EchoSummary { answered })));
    Ok(())
}

/// Offset of the flag byte after the sequence number in a datagram.
const FLAG_OFFSET: usize = 8;

/// Flag of the last datagram: the echo answers it and exits.
const FLAG_FINAL: u8 = 1;

/// How long either end of a two-process socket ping-pong waits for the other.
pub const SOCKET_PEER_TIMEOUT: Duration = Duration::from_secs(10);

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

fn pin(placement: Placement, side: usize) -> io::Result<()> {
    match placement.cpu(side) {
        Some(cpu) => pin_current_thread(cpu),
        None => Ok(()),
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

/// Round trips of 64-byte datagrams over a Unix-domain socket pair, in-process.
pub fn uds_pingpong(round_trips: usize, placement: Placement) -> io::Result<LatencyHistogram> {
    let (a, b) = UnixDatagram::pair()?;
    pingpong(a, b, round_trips, placement)
}

/// Round trips of 64-byte datagrams over UDP on the loopback interface, in-process.
pub fn udp_pingpong(round_trips: usize, placement: Placement) -> io::Result<LatencyHistogram> {
    let a = UdpSocket::bind("127.0.0.1:0")?;
    let b = UdpSocket::bind("127.0.0.1:0")?;
    a.connect(b.local_addr()?)?;
    b.connect(a.local_addr()?)?;
    pingpong(a, b, round_trips, placement)
}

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn socket_pingpongs_echo_every_round_trip() {
        let uds = uds_pingpong(200, Placement::None).unwrap();
        assert_eq!(uds.len(), 200);
        let udp = udp_pingpong(200, Placement::None).unwrap();
        assert_eq!(udp.len(), 200);
    }

    #[test]
    fn the_two_process_socket_ends_echo_every_round_trip() {
        // The echo end on a thread here; `loopbench loop` runs it as a process.
        let dir =
            std::env::temp_dir().join(format!("loopbench-socket-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for kind in [SocketKind::Uds, SocketKind::Udp] {
            let echo_path = dir.join(format!("{kind}-echo"));
            let ping_path = dir.join(format!("{kind}-ping"));
            let (echo, addr) = EchoSocket::bind(kind, &echo_path).unwrap();
            let echoer = std::thread::spawn(move || echo.serve());
            let h = socket_ping(kind, &addr, &ping_path, 20, 300).unwrap();
            // 20 warm-up, 300 recorded and the final round trip, all answered.
            assert_eq!(echoer.join().unwrap().unwrap(), 321, "{kind}");
            let d = h.distribution();
            assert_eq!(d.summary.samples, 300, "{kind}");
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
    fn kinds_parse_back() {
        for k in [SocketKind::Uds, SocketKind::Udp] {
            assert_eq!(k.as_str().parse::<SocketKind>(), Ok(k));
        }
        assert!("tcp".parse::<SocketKind>().unwrap_err().contains("uds"));
    }
}
