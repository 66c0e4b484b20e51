//! The plant's records of a run: one CSV row per period, `k,t,r,y,u,status`.
//! Numbers are written in Rust's shortest round-trip form, so reading them
//! back gives the same f64 bits (the lockstep test compares bit for bit).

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
    /// The plant status bits of the period's measurement ([`hinf_wire::plant_status`]),
    /// except that `SAFE_ACTUATION` marks that this period's `u` is the safe actuation.
    pub status: u32,
}

/// Writes records as they come.
pub struct RecordWriter {
    out: BufWriter<std::fs::File>,
}

impl RecordWriter {
    /// Create (truncate) `path` and write the header.
    pub fn create(path: &Path) -> std::io::Result<RecordWriter> {
        let mut out = BufWriter::new(std::fs::File::create(path)?);
        writeln!(out, "{HEADER}")?;
        Ok(RecordWriter { out })
    }

    /// Append one record.
    pub fn write(&mut self, r: &Record) -> std::io::Result<()> {
        writeln!(
            self.out,
            "{},{},{},{},{},{}",
            r.k, r.t, r.r, r.y, r.u, r.status
        )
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
        let dir = std::env::temp_dir().join(format!("plant-sim-records-{}", std::process::id()));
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
