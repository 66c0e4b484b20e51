//! A fixed-capacity delay line.
//!
//! ```
//! use controller_core::delay::DelayLine;
//! let mut d = DelayLine::<i32, 3>::new(0);
//! for x in 1..=4 { d.push(x); }
//! assert_eq!(d.at(0), Some(4)); // newest
//! assert_eq!(d.at(2), Some(2)); // oldest still held
//! assert_eq!(d.at(3), None); // beyond the capacity
//! ```

/// A ring of the last `N` pushed samples; `at(0)` is the newest.
///
/// Starts filled with the value given to [`DelayLine::new`]. No allocation, no panics: every
/// index is checked with `get`, a lag of `N` or more reads `None`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DelayLine<T, const N: usize> {
    buf: [T; N],
    /// Index of the newest sample (0 when `N == 0`).
    head: usize,
}

impl<T: Copy, const N: usize> DelayLine<T, N> {
    /// The number of samples held.
    pub const CAPACITY: usize = N;

    /// A line holding `N` copies of `fill`.
    pub const fn new(fill: T) -> Self {
        DelayLine {
            buf: [fill; N],
            head: 0,
        }
    }

    /// Stores `x` as the newest sample, dropping the oldest.
    #[inline]
    pub fn push(&mut self, x: T) {
        let next = self.head + 1;
        self.head = if next >= N { 0 } else { next };
        if let Some(slot) = self.buf.get_mut(self.head) {
            *slot = x;
        }
    }

    /// The sample pushed `lag` pushes before the newest (`lag = 0` is the newest); `None` if
    /// `lag ≥ N`.
    #[inline]
    pub fn at(&self, lag: usize) -> Option<T> {
        if lag >= N {
            return None;
        }
        // head < N and lag < N, so neither branch can overflow.
        let idx = if self.head >= lag {
            self.head - lag
        } else {
            self.head + N - lag
        };
        self.buf.get(idx).copied()
    }

    /// Sets every held sample to `x`.
    pub fn fill(&mut self, x: T) {
        self.buf = [x; N];
    }
}
