//! The plant's records of a run (`run.csv`): one CSV row per period,
//! `k,t,r,y,u,status`. Numbers are written in Rust's shortest round-trip
//! form, so reading them back gives the same f64 bits (the lockstep test
//! compares bit for bit).
//!
//! `status` is the plant status word of the period's measurement
//! (`hinf_wire::plant_status`), with one bit reused for the record:
//!
//! | bit | value | name | meaning in a record |
//! |---|---|---|---|
//! | 0 | 1 | `LOCKSTEP` | the run is in lockstep (every row of a lockstep run) |
//! | 1 | 2 | `EVENT_WAKE` | the plant wakes on events (`--wait event`) |
//! | 2 | 4 | `RESUME` | a controller is (re)joining: the held u is offered for a bumpless start |
//! | 3 | 8 | `SAFE_ACTUATION` | this period's `u` is the safe actuation (no valid answer in time) |
//! | 4 | 16 | `CONTROLLER_LOST` | the plant serves no controller in this period |
//! | 5 | 32 | `REJECTED` | the plant refused a controller's hello |
//! | 6 | 64 | `FINAL` | the last sample of the run |
//! | 7 | 128 | `LATE_ACTUATION` | the previous period's answer came after its deadline |
//!
//! [`status`] names the bits; a test in `hinf-wire` holds them equal to the
//! wire's.

use std::io::{BufRead, BufWriter, Write};
use std::path::Path;

/// The CSV header.
pub const HEADER: &str = "k,t,r,y,u,status";

/// One period of the run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Record {
    /// Sample index.
    pub k: u64,
    /// Sample time, s.
    pub t: f64,
    /// Reference r\[k\].
    pub r: f64,
    /// Measured output y\[k\].
    pub y: f64,
    /// The actuation applied over \[k, k+1).
    pub u: f64,
    /// The plant status bits of the period's measurement (see [`status`]),
    /// except that `SAFE_ACTUATION` marks that this period's `u` is the safe actuation.
    pub status: u32,
}

/// The status bits of a record (the wire's plant status bits, see the module docs).
pub mod status {
    /// The run is in lockstep.
    pub const LOCKSTEP: u32 = 1 << 0;
    /// The plant wakes on events.
    pub const EVENT_WAKE: u32 = 1 << 1;
    /// A controller is (re)joining; the held u is offered.
    pub const RESUME: u32 = 1 << 2;
    /// This period's `u` is the safe actuation.
    pub const SAFE_ACTUATION: u32 = 1 << 3;
    /// The plant serves no controller in this period.
    pub const CONTROLLER_LOST: u32 = 1 << 4;
    /// The plant refused a controller's hello.
    pub const REJECTED: u32 = 1 << 5;
    /// The last sample of the run.
    pub const FINAL: u32 = 1 << 6;
    /// The previous period's answer came after its deadline.
    pub const LATE_ACTUATION: u32 = 1 << 7;
}

/// Rows between two flushes to the file: a process killed with SIGKILL loses
/// at most this many rows minus one (one second of a 20 Hz run), and a
/// lockstep run of 1200 samples pays 60 small writes for it.
pub const FLUSH_EVERY_ROWS: u64 = 20;

/// Writes records as they come, whole rows only: a row is formatted first
/// and handed to the buffer in one write, and the buffer is flushed every
/// [`FLUSH_EVERY_ROWS`] rows, so the file always ends with a whole row.
pub struct RecordWriter {
    out: BufWriter<std::fs::File>,
    rows: u64,
    line: String,
}

impl RecordWriter {
    /// Create (truncate) `path` and write the header.
    pub fn create(path: &Path) -> std::io::Result<RecordWriter> {
        let mut out = BufWriter::new(std::fs::File::create(path)?);
        writeln!(out, "{HEADER}")?;
        out.flush()?;
        Ok(RecordWriter {
            out,
            rows: 0,
            line: String::new(),
        })
    }

    /// Append one record.
    pub fn write(&mut self, r: &Record) -> std::io::Result<()> {
        use std::fmt::Write as _;
        self.line.clear();
        let _ = writeln!(
            self.line,
            "{},{},{},{},{},{}",
            r.k, r.t, r.r, r.y, r.u, r.status
        );
        self.out.write_all(self.line.as_bytes())?;
        self.rows += 1;
        if self.rows.is_multiple_of(FLUSH_EVERY_ROWS) {
            self.out.flush()?;
        }
        Ok(())
    }

    /// Flush to disk.
    pub fn finish(mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}

/// A malformed records file.
#[derive(Debug, thiserror::Error)]
pub enum RecordsError {
    /// Reading failed.
    #[error("reading the records: {0}")]
    Io(#[from] std::io::Error),
    /// The first line is not [`HEADER`].
    #[error("records: the header must be {HEADER:?}")]
    Header,
    /// A row does not have six valid fields.
    #[error("records line {line}: expected k,t,r,y,u,status")]
    Row {
        /// 1-based line number.
        line: usize,
    },
}

/// Read a records file.
pub fn read(path: &Path) -> Result<Vec<Record>, RecordsError> {
    let file = std::io::BufReader::new(std::fs::File::open(path)?);
    let mut lines = file.lines();
    match lines.next() {
        Some(Ok(h)) if h.trim() == HEADER => {}
        Some(Err(e)) => return Err(e.into()),
        _ => return Err(RecordsError::Header),
    }
    let mut out = Vec::new();
    for (i, line) in lines.enumerate() {
        let line = line?;
        let bad = || RecordsError::Row { line: i + 2 };
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 6 {
            return Err(bad());
        }
        let num = |s: &str| s.parse::<f64>().map_err(|_| bad());
        out.push(Record {
            k: f[0].parse().map_err(|_| bad())?,
            t: num(f[1])?,
            r: num(f[2])?,
            y: num(f[3])?,
            u: num(f[4])?,
            status: f[5].parse().map_err(|_| bad())?,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_round_trip_bit_for_bit() {
        let dir = std::env::temp_dir().join(format!("hinf-loop-records-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("r.csv");
        let rows = [
            Record {
                k: 0,
                t: 0.0,
                r: 1.0,
                y: 0.1 + 0.2,
                u: -1.0 / 3.0,
                status: 0,
            },
            Record {
                k: 1,
                t: 0.05,
                r: 1.0,
                y: f64::MIN_POSITIVE,
                u: 1e300,
                status: 9,
            },
        ];
        let mut w = RecordWriter::create(&path).unwrap();
        for r in &rows {
            w.write(r).unwrap();
        }
        w.finish().unwrap();
        let back = read(&path).unwrap();
        assert_eq!(back.len(), rows.len());
        for (a, b) in back.iter().zip(&rows) {
            assert_eq!(a.y.to_bits(), b.y.to_bits());
            assert_eq!(a.u.to_bits(), b.u.to_bits());
            assert_eq!((a.k, a.status), (b.k, b.status));
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
