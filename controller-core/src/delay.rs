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
/// index is checked with `get` or masked into the ring, a lag of `N` or more reads `None`.
/// A power-of-two `N` wraps with a mask, the cheapest ring (one index, no compare).
///
/// `repr(C)`: the samples come first, at the line's own address.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct DelayLine<T, const N: usize> {
    buf: [T; N],
    /// Index of the newest sample (always `< N`; 0 when `N == 0`).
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

    /// The index after `i` in the ring (`i < N`).
    #[inline(always)]
    fn next_index(i: usize) -> usize {
        if N.is_power_of_two() {
            (i + 1) & (N - 1)
        } else if i + 1 >= N {
            0
        } else {
            i + 1
        }
    }

    /// Stores `x` as the newest sample, dropping the oldest.
    #[inline]
    pub fn push(&mut self, x: T) {
        let head = Self::next_index(self.head);
        if let Some(slot) = self.buf.get_mut(head) {
            *slot = x;
        }
        self.head = head;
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
        // The slot read for delay = N is the one the push overwrites: read first.
        let old = match delay.checked_sub(1) {
            None => Some(x),
            Some(lag) => self.at(lag),
        };
        self.push(x);
        old
    }

    /// [`DelayLine::delay`] with `default` for a delay beyond the capacity.
    #[inline]
    pub fn delay_or(&mut self, x: T, delay: usize, default: T) -> T {
        self.delay(x, delay).unwrap_or(default)
    }

    /// `x` delayed by `lag + 1` samples (the sample pushed `lag + 1` pushes ago, i.e.
    /// `at(lag)` before the push), then pushes `x`: [`DelayLine::delay`] with
    /// `delay = lag + 1` for the usual `lag < N`, in the fewest instructions. A `lag ≥ N` is
    /// taken modulo `N` (an `N = 0` line returns `x`).
    ///
    /// ```
    /// use controller_core::delay::DelayLine;
    /// let mut d = DelayLine::<i32, 4>::new(0);
    /// for x in 1..=4 { d.push(x); }
    /// assert_eq!(d.delay_lag(5, 1), 3); // x[k−2]
    /// assert_eq!(d.delay_lag(6, 3), 2); // x[k−4], the oldest
    /// assert_eq!(d.delay_lag(7, 4), 6); // lag 4 ≡ 0: x[k−1]
    /// ```
    #[inline]
    pub fn delay_lag(&mut self, x: T, lag: usize) -> T {
        if N == 0 {
            return x;
        }
        let head = self.head;
        let old = if N.is_power_of_two() {
            // head − lag mod N, whatever the wrap of the subtraction (N divides 2^bits).
            self.buf[head.wrapping_sub(lag) & (N - 1)]
        } else {
            self.at(lag % N).unwrap_or(x)
        };
        self.push(x);
        old
    }

    /// The held samples from the newest (`at(0)`) to the oldest (`at(N − 1)`), without an
    /// index check per sample: the ring as its two slices.
    ///
    /// ```
    /// use controller_core::delay::DelayLine;
    /// let mut d = DelayLine::<i32, 3>::new(0);
    /// for x in 1..=4 { d.push(x); }
    /// assert!(d.newest_first().copied().eq([4, 3, 2]));
    /// ```
    #[inline]
    pub fn newest_first(&self) -> impl Iterator<Item = &T> {
        // buf[..=head] holds the newest samples (newest last), buf[head + 1..] the oldest.
        let (recent, old) = self.buf.split_at((self.head + 1).min(N));
        recent.iter().rev().chain(old.iter().rev())
    }

    /// Sets every held sample to `x`.
    pub fn fill(&mut self, x: T) {
        self.buf = [x; N];
    }
}
