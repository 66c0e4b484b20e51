//! The monotonic clock both processes pace and time out on, with absolute
//! deadlines (`clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)`): a period's
//! deadline does not drift with the time spent in the period.

use std::time::Duration;

/// Nanoseconds in a second.
const NANOS_PER_SEC: u64 = 1_000_000_000;

/// A point on `CLOCK_MONOTONIC`, in nanoseconds since an unspecified origin
/// (the same origin in every process of the machine).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Monotonic(pub u64);

impl Monotonic {
    /// The current time.
    pub fn now() -> Monotonic {
        let mut ts = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC always exists on Linux.
        let rc = unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
        debug_assert_eq!(rc, 0, "clock_gettime(CLOCK_MONOTONIC) cannot fail");
        Monotonic(ts.tv_sec as u64 * NANOS_PER_SEC + ts.tv_nsec as u64)
    }

    /// This point plus `d` (saturating).
    pub fn after(self, d: Duration) -> Monotonic {
        Monotonic(
            self.0
                .saturating_add(d.as_nanos().min(u64::MAX as u128) as u64),
        )
    }

    /// This point plus `s` seconds (≥ 0).
    pub fn after_secs(self, s: f64) -> Monotonic {
        Monotonic(
            self.0
                .saturating_add((s.max(0.0) * NANOS_PER_SEC as f64) as u64),
        )
    }

    /// Time from `earlier` to this point, zero if `earlier` is later.
    pub fn since(self, earlier: Monotonic) -> Duration {
        Duration::from_nanos(self.0.saturating_sub(earlier.0))
    }

    /// Time from now until this point, zero if it has passed.
    pub fn remaining(self) -> Duration {
        self.since(Monotonic::now())
    }

    /// Has this point passed?
    pub fn has_passed(self) -> bool {
        Monotonic::now() >= self
    }

    /// Sleep until this point (absolute deadline; returns at once if it has passed).
    pub fn sleep_until(self) {
        let ts = libc::timespec {
            tv_sec: (self.0 / NANOS_PER_SEC) as libc::time_t,
            tv_nsec: (self.0 % NANOS_PER_SEC) as libc::c_long,
        };
        loop {
            // SAFETY: `ts` is a valid timespec; the remainder pointer may be null with TIMER_ABSTIME.
            let rc = unsafe {
                libc::clock_nanosleep(
                    libc::CLOCK_MONOTONIC,
                    libc::TIMER_ABSTIME,
                    &ts,
                    std::ptr::null_mut(),
                )
            };
            // EINTR: a signal woke us early; the deadline is absolute, so just sleep again.
            if rc != libc::EINTR {
                return;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_absolute_sleep_never_returns_before_its_deadline() {
        let deadline = Monotonic::now().after(Duration::from_millis(2));
        deadline.sleep_until();
        assert!(Monotonic::now() >= deadline);
    }

    #[test]
    fn arithmetic_saturates() {
        let t = Monotonic(10);
        assert_eq!(t.since(Monotonic(20)), Duration::ZERO);
        assert_eq!(t.after(Duration::MAX), Monotonic(u64::MAX));
        assert_eq!(t.after_secs(-1.0), t);
    }
}
