//! The coefficient-set blob: how a [`CoefficientSet`] travels as bytes.
//!
//! Layout (postcard throughout):
//!
//! ```text
//! [ MAGIC (4 bytes) | CoefficientSet (postcard; its first field is the version varint) | CRC32 (4 bytes, LE) ]
//! ```
//!
//! The CRC is CRC-32/ISO-HDLC (the zlib/Ethernet CRC) over everything before it, written by
//! `postcard::to_slice_crc32`. Decoding checks the CRC itself over everything but the last four
//! bytes (as `postcard::from_bytes_crc32` does, but without ignoring trailing bytes). The checks
//! run in this order: length, magic, CRC, version, the postcard structure (lengths of the section lists, no trailing bytes), then every
//! condition of [`CoefficientSet::validate_with_capacity`]. Decoding builds a fresh value and
//! returns it only when all checks pass, so a blob is never half-applied.
//!
//! ```
//! use controller_core::coefficients::*;
//! let set = CoefficientSet {
//!     exact: None,
//!     version: FORMAT_VERSION,
//!     design_hash: 0x1234,
//!     plant_identity: 0x5678,
//!     ts: 0.05,
//!     format: NumberFormat::F64,
//!     controller: Cascade::from_array(2.0, [Section::new(1.0, 0.0, 0.0, -1.0, 0.0)]),
//!     smith: None,
//!     u_min: -1.0,
//!     u_max: 1.0,
//!     q31: None,
//! };
//! let mut buf = [0u8; 256];
//! let blob = set.to_blob(&mut buf).unwrap();
//! assert_eq!(CoefficientSet::from_blob(blob), Ok(set));
//! blob[10] ^= 1;
//! assert!(CoefficientSet::from_blob(blob).is_err());
//! ```

use core::fmt;

use crc::{CRC_32_ISO_HDLC, Crc};
use serde::{Deserialize, Serialize};

use crate::coefficients::{CoefficientSet, FORMAT_VERSION, MAX_DELAY_SAMPLES, SetError};

/// The first four bytes of every blob.
pub const MAGIC: [u8; 4] = *b"HIcs";

/// Length of the trailing CRC32.
const CRC_LEN: usize = 4;

/// The CRC used for blobs: CRC-32/ISO-HDLC.
pub const BLOB_CRC: Crc<u32> = Crc::<u32>::new(&CRC_32_ISO_HDLC);

/// Smallest possible blob: magic, a one-byte version, CRC.
pub const MIN_BLOB_LEN: usize = MAGIC.len() + 1 + CRC_LEN;

/// A buffer this large holds any valid blob.
///
/// Upper bound of the postcard encoding: fixed fields plus four float and four Q31
/// cascades of [`MAX_SECTIONS`](crate::coefficients::MAX_SECTIONS) sections (40 bytes a float
/// section, at most 25 a Q31 section with varints; the fourth pair is the exact law's R),
/// the exact law's [`MAX_FIR_TAPS`](crate::coefficients::MAX_FIR_TAPS) taps (8 bytes a float
/// tap, at most 5 a Q31 varint), length prefixes and option tags.
pub const MAX_BLOB_LEN: usize =
    1024 + 4 * 8 * (40 + 25) + crate::coefficients::MAX_FIR_TAPS * (8 + 5);

/// Why a blob was not written or not accepted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BlobError {
    /// The output buffer is too small for the encoding.
    BufferTooSmall,
    /// The input is shorter than [`MIN_BLOB_LEN`].
    TooShort(usize),
    /// The first four bytes are not [`MAGIC`].
    BadMagic,
    /// The CRC32 over the blob does not match its last four bytes.
    CrcMismatch,
    /// The format version is not [`FORMAT_VERSION`].
    UnsupportedVersion(u16),
    /// The postcard structure is malformed (bad tag, list too long, value out of range, short).
    Malformed,
    /// Bytes follow the encoded set before the CRC.
    TrailingBytes,
    /// The set was decoded but violates a condition.
    Invalid(SetError),
}

impl fmt::Display for BlobError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BlobError::BufferTooSmall => f.write_str("output buffer too small for the blob"),
            BlobError::TooShort(n) => {
                write!(
                    f,
                    "blob of {n} bytes is shorter than the minimum {MIN_BLOB_LEN}"
                )
            }
            BlobError::BadMagic => f.write_str("not a coefficient-set blob (bad magic)"),
            BlobError::CrcMismatch => f.write_str("CRC32 mismatch"),
            BlobError::UnsupportedVersion(v) => {
                write!(
                    f,
                    "blob format version {v} is not the supported {FORMAT_VERSION}"
                )
            }
            BlobError::Malformed => f.write_str("malformed postcard encoding"),
            BlobError::TrailingBytes => f.write_str("trailing bytes after the coefficient set"),
            BlobError::Invalid(e) => write!(f, "invalid coefficient set: {e}"),
        }
    }
}

impl core::error::Error for BlobError {}

impl From<SetError> for BlobError {
    fn from(e: SetError) -> Self {
        BlobError::Invalid(e)
    }
}

#[derive(Serialize)]
struct EnvelopeRef<'a> {
    magic: [u8; 4],
    set: &'a CoefficientSet,
}

#[derive(Deserialize)]
struct Envelope {
    magic: [u8; 4],
    set: CoefficientSet,
}

impl CoefficientSet {
    /// Encodes the set into `buf` and returns the used part. The set is validated first
    /// (with [`MAX_DELAY_SAMPLES`]), so only decodable blobs are written.
    pub fn to_blob<'b>(&self, buf: &'b mut [u8]) -> Result<&'b mut [u8], BlobError> {
        self.validate_with_capacity(MAX_DELAY_SAMPLES)?;
        let env = EnvelopeRef {
            magic: MAGIC,
            set: self,
        };
        postcard::to_slice_crc32(&env, buf, BLOB_CRC.digest())
            .map_err(|_| BlobError::BufferTooSmall)
    }

    /// Decodes and validates a blob, with the documented [`MAX_DELAY_SAMPLES`] as the
    /// delay-line capacity.
    pub fn from_blob(bytes: &[u8]) -> Result<CoefficientSet, BlobError> {
        Self::from_blob_with_capacity(bytes, MAX_DELAY_SAMPLES)
    }

    /// Decodes and validates a blob for a runtime whose delay line holds `capacity` entries.
    pub fn from_blob_with_capacity(
        bytes: &[u8],
        capacity: u32,
    ) -> Result<CoefficientSet, BlobError> {
        if bytes.len() < MIN_BLOB_LEN {
            return Err(BlobError::TooShort(bytes.len()));
        }
        if bytes.get(..MAGIC.len()) != Some(&MAGIC[..]) {
            return Err(BlobError::BadMagic);
        }
        let split = bytes.len() - CRC_LEN;
        let (body, crc_bytes) = bytes.split_at(split);
        let stored = crc_bytes
            .try_into()
            .map(u32::from_le_bytes)
            .map_err(|_| BlobError::Malformed)?;
        if BLOB_CRC.checksum(body) != stored {
            return Err(BlobError::CrcMismatch);
        }
        let version_bytes = body.get(MAGIC.len()..).ok_or(BlobError::Malformed)?;
        let (version, _) =
            postcard::take_from_bytes::<u16>(version_bytes).map_err(|_| BlobError::Malformed)?;
        if version != FORMAT_VERSION {
            return Err(BlobError::UnsupportedVersion(version));
        }
        // The CRC is checked above over exactly `body`; the set must fill `body` completely.
        let (env, rest): (Envelope, &[u8]) =
            postcard::take_from_bytes(body).map_err(|_| BlobError::Malformed)?;
        if !rest.is_empty() {
            return Err(BlobError::TrailingBytes);
        }
        if env.magic != MAGIC {
            return Err(BlobError::BadMagic);
        }
        env.set.validate_with_capacity(capacity)?;
        Ok(env.set)
    }
}
