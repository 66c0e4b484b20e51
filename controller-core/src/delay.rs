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
    /// Index the next push writes to: the oldest sample (0 when `N == 0`).
    next: usize,
}

impl<T: Copy, const N: usize> DelayLine<T, N> {
    /// The number of samples held.
    pub const CAPACITY: usize = N;

    /// A line holding `N` copies of `fill`.
    pub const fn new(fill: T) -> Self {
        DelayLine {
            buf: [fill; N],
            next: 0,
        }
    }

    /// Stores `x` as the newest sample, dropping the oldest.
    #[inline]
    pub fn push(&mut self, x: T) {
        if let Some(slot) = self.buf.get_mut(self.next) {
            *slot = x;
        }
        let next = self.next + 1;
        self.next = if next >= N { 0 } else { next };
    }

    /// The sample pushed `lag` pushes before the newest (`lag = 0` is the newest); `None` if
    /// `lag ≥ N`.
    #[inline]
    pub fn at(&self, lag: usize) -> Option<T> {
        if lag >= N {
            return None;
        }
        // next < N and lag < N, so neither branch can overflow.
        let idx = if self.next > lag {
            self.next - 1 - lag
        } else {
            self.next + N - 1 - lag
        };
        self.buf.get(idx).copied()
    }

    /// `x` delayed by `delay` samples: returns the sample pushed `delay` pushes ago (`x` itself
    /// for `delay = 0`, `None` for `delay > N`), then pushes `x`.
    ///
    /// ```
    /// use controller_core::delay::DelayLine;
    /// let mut d = DelayLine::<i32, 2>::new(0);
    /// assert_eq!(d.delay(1, 2), Some(0));
    /// assert_eq!(d.delay(2, 2), Some(0));
    /// assert_eq!(d.delay(3, 2), Some(1));
    /// assert_eq!(d.delay(4, 0), Some(4));
    /// ```
    #[inline]
    pub fn delay(&mut self, x: T, delay: usize) -> Option<T> {
        let next = self.next;
        if N.is_power_of_two() {
            // A power-of-two ring wraps with a mask (`next < N` always, so the masked
            // indices are the same as the compare-and-wrap ones below, without checks).
            let mask = N - 1;
            let old = if delay.wrapping_sub(1) < N {
                self.buf[next.wrapping_sub(delay) & mask]
            } else if delay == 0 {
                x
            } else {
                return self.delay_slow(x, delay);
            };
            self.buf[next & mask] = x;
            self.next = (next + 1) & mask;
            return Some(old);
        }
        self.delay_slow(x, delay)
    }

    /// [`DelayLine::delay`] with `default` for a delay beyond the capacity.
    #[inline]
    pub fn delay_or(&mut self, x: T, delay: usize, default: T) -> T {
        if N.is_power_of_two() {
            let mask = N - 1;
            let next = self.next;
            let old = if delay.wrapping_sub(1) < N {
                self.buf[next.wrapping_sub(delay) & mask]
            } else if delay == 0 {
                x
            } else {
                default
            };
            self.buf[next & mask] = x;
            self.next = (next + 1) & mask;
            old
        } else {
            self.delay_slow(x, delay).unwrap_or(default)
        }
    }

    /// [`DelayLine::delay`] for any `N`.
    #[inline]
    fn delay_slow(&mut self, x: T, delay: usize) -> Option<T> {
        let next = self.next;
        // One comparison on the common path 1 ≤ delay ≤ N (delay − 1 wraps for 0).
        let old = if delay.wrapping_sub(1) < N {
            // The slot `delay` pushes back; for delay = N the one about to be overwritten.
            let idx = if next >= delay {
                next - delay
            } else {
                next + N - delay
            };
            self.buf.get(idx).copied()
        } else if delay == 0 {
            Some(x)
        } else {
            None
        };
        if let Some(slot) = self.buf.get_mut(next) {
            *slot = x;
        }
        self.next = if next + 1 >= N { 0 } else { next + 1 };
        old
    }

    /// Sets every held sample to `x`.
    pub fn fill(&mut self, x: T) {
        self.buf = [x; N];
    }
}
