//! The plant identity: a 64-bit fingerprint of the plant a coefficient set
//! was designed for, the rational model `B(s)/A(s)` and the sample period
//! `ts`. The loop's handshake carries it, so a plant refuses a law made for
//! another plant.
//!
//! It leaves out, on purpose, what a robustness run or a retuning varies while
//! the plant stays the same: the delay, the weights, the design's name and its
//! simulation settings.
//!
//! # The recipe (any language can compute it)
//!
//! 1. Take `B` and `A` as a design file writes them: coefficients highest power
//!    first, leading exact zeros removed. `A` must have a non-zero leading
//!    coefficient `a0` and `B` at least one coefficient.
//! 2. Divide every coefficient of `B` and of `A` by `a0` (IEEE 754 binary64
//!    division, round to nearest), so that `A` is monic; write `-0.0` as `+0.0`.
//! 3. Hash with 64-bit FNV-1a (offset `0xcbf29ce484222325`, prime
//!    `0x100000001b3`) these bytes, every number little-endian: the number of
//!    coefficients of `B` as a `u32`, the bits of each coefficient of `B` as an
//!    IEEE binary64, the same for `A`, then the bits of `ts` as a binary64.
//! 4. A result of 0 becomes 1: 0 means "no identity" on the wire.
//!
//! ```
//! use controller_core::identity::plant_identity;
//! // 2/(s² + 3s + 2) at 20 Hz, and the same plant written with A scaled by 2.
//! let a = plant_identity(&[2.0], &[1.0, 3.0, 2.0], 0.05).unwrap();
//! let b = plant_identity(&[4.0], &[2.0, 6.0, 4.0], 0.05).unwrap();
//! assert_eq!(a, b);
//! assert_ne!(a, plant_identity(&[2.0], &[1.0, 3.0, 2.0], 0.1).unwrap());
//! ```

/// 64-bit FNV-1a offset basis.
const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
/// 64-bit FNV-1a prime.
const FNV_PRIME: u64 = 0x0000_0100_0000_01b3;

/// The value that means "no identity" (a set or a peer that carries none).
pub const NO_IDENTITY: u64 = 0;

/// Why a plant has no identity (never for a plant a design file accepts).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IdentityError {
    /// `A` is empty or all zeros.
    NoDenominator,
    /// `B` is empty.
    NoNumerator,
    /// A coefficient or `ts` is NaN or infinite.
    NonFinite,
}

impl core::fmt::Display for IdentityError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            IdentityError::NoDenominator => "the plant's denominator A has no non-zero coefficient",
            IdentityError::NoNumerator => "the plant's numerator B has no coefficient",
            IdentityError::NonFinite => "a plant coefficient or ts is not finite",
        })
    }
}

impl core::error::Error for IdentityError {}

struct Fnv(u64);

impl Fnv {
    #[inline]
    fn bytes(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ u64::from(b)).wrapping_mul(FNV_PRIME);
        }
    }

    fn poly(&mut self, coeffs: &[f64], a0: f64) {
        // Lengths are at most a design's degree bound, far below u32::MAX.
        self.bytes(&(coeffs.len() as u32).to_le_bytes());
        for &c in coeffs {
            // `+ 0.0` turns -0.0 into +0.0 and leaves every other value alone.
            self.bytes(&(c / a0 + 0.0).to_bits().to_le_bytes());
        }
    }
}

fn strip_leading_zeros(p: &[f64]) -> &[f64] {
    let first = p.iter().position(|&c| c != 0.0).unwrap_or(p.len());
    &p[first..]
}

/// The identity of the plant `num(s)/den(s)` (highest power first) sampled at
/// `ts` seconds, by the recipe above; never [`NO_IDENTITY`].
pub fn plant_identity(num: &[f64], den: &[f64], ts: f64) -> Result<u64, IdentityError> {
    if num.iter().chain(den).any(|c| !c.is_finite()) || !ts.is_finite() {
        return Err(IdentityError::NonFinite);
    }
    let den = strip_leading_zeros(den);
    let a0 = *den.first().ok_or(IdentityError::NoDenominator)?;
    let num = match strip_leading_zeros(num) {
        [] if num.is_empty() => return Err(IdentityError::NoNumerator),
        // B = 0 (all zeros) stays one zero coefficient.
        [] => &num[num.len() - 1..],
        b => b,
    };
    let mut h = Fnv(FNV_OFFSET);
    h.poly(num, a0);
    h.poly(den, a0);
    h.bytes(&(ts + 0.0).to_bits().to_le_bytes());
    Ok(if h.0 == NO_IDENTITY { 1 } else { h.0 })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The recipe written out byte by byte, independently of `Fnv::poly`.
    fn by_hand(b: &[f64], a: &[f64], ts: f64) -> u64 {
        let mut bytes = [0u8; 256];
        let mut n = 0;
        let mut put = |x: &[u8]| {
            bytes[n..n + x.len()].copy_from_slice(x);
            n += x.len();
        };
        put(&(b.len() as u32).to_le_bytes());
        for c in b {
            put(&(c / a[0]).to_le_bytes());
        }
        put(&(a.len() as u32).to_le_bytes());
        for c in a {
            put(&(c / a[0]).to_le_bytes());
        }
        put(&ts.to_le_bytes());
        let mut h = 0xcbf2_9ce4_8422_2325u64;
        for &x in &bytes[..n] {
            h ^= u64::from(x);
            h = h.wrapping_mul(0x100_0000_01b3);
        }
        h
    }

    #[test]
    fn the_recipe_is_what_the_docs_say() {
        assert_eq!(
            plant_identity(&[2.0], &[1.0, 3.0, 2.0], 0.05),
            Ok(by_hand(&[2.0], &[1.0, 3.0, 2.0], 0.05))
        );
        assert_eq!(
            plant_identity(&[0.0, 1.5], &[10.0, 1.0], 0.1),
            Ok(by_hand(&[1.5], &[10.0, 1.0], 0.1))
        );
    }

    #[test]
    fn fnv1a_matches_its_published_test_vector() {
        // FNV-1a 64 of "a" (the reference implementation's test suite).
        let mut h = Fnv(FNV_OFFSET);
        h.bytes(b"a");
        assert_eq!(h.0, 0xaf63_dc4c_8601_ec8c);
    }

    #[test]
    fn what_changes_the_plant_changes_the_identity() {
        let base = plant_identity(&[2.0], &[1.0, 3.0, 2.0], 0.05).unwrap();
        for other in [
            plant_identity(&[-2.0], &[1.0, 3.0, 2.0], 0.05),
            plant_identity(&[2.0], &[1.0, 3.0, 2.5], 0.05),
            plant_identity(&[2.0], &[1.0, 3.0, 2.0], 0.1),
            plant_identity(&[2.0, 0.0], &[1.0, 3.0, 2.0], 0.05),
        ] {
            assert_ne!(other.unwrap(), base);
        }
        // Leading zeros and a sign of zero do not.
        assert_eq!(
            plant_identity(&[0.0, 2.0], &[0.0, 1.0, 3.0, 2.0], 0.05).unwrap(),
            base
        );
        assert_eq!(
            plant_identity(&[1.0, -0.0], &[1.0, 0.0], 0.05),
            plant_identity(&[1.0, 0.0], &[1.0, 0.0], 0.05)
        );
    }

    #[test]
    fn malformed_plants_have_no_identity() {
        assert_eq!(
            plant_identity(&[1.0], &[0.0, 0.0], 0.1),
            Err(IdentityError::NoDenominator)
        );
        assert_eq!(
            plant_identity(&[], &[1.0], 0.1),
            Err(IdentityError::NoNumerator)
        );
        assert_eq!(
            plant_identity(&[f64::NAN], &[1.0], 0.1),
            Err(IdentityError::NonFinite)
        );
        assert_eq!(
            plant_identity(&[1.0], &[1.0], f64::INFINITY),
            Err(IdentityError::NonFinite)
        );
    }
}
