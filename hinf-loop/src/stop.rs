//! A stop request by signal: `hinf run` (and `kill`) stop a loop process with
//! SIGTERM so that it ends its run at the next period, flushes its records
//! and reports, instead of being killed mid-row.

use std::sync::atomic::{AtomicBool, Ordering};

static REQUESTED: AtomicBool = AtomicBool::new(false);

extern "C" fn on_sigterm(_: libc::c_int) {
    // Only an atomic store: async-signal-safe.
    REQUESTED.store(true, Ordering::Relaxed);
}

/// Install the SIGTERM handler that sets the stop request.
pub fn install_sigterm_handler() {
    let handler: extern "C" fn(libc::c_int) = on_sigterm;
    // SAFETY: the handler only stores to an atomic (async-signal-safe); the
    // cast is the documented way to pass a handler to signal(2).
    unsafe {
        libc::signal(libc::SIGTERM, handler as libc::sighandler_t);
    }
}

/// Has a stop been requested (SIGTERM received)?
pub fn requested() -> bool {
    REQUESTED.load(Ordering::Relaxed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sigterm_sets_the_request_and_does_not_end_the_process() {
        install_sigterm_handler();
        assert!(!requested());
        // SAFETY: raise(3) on our own process; the handler above is installed.
        unsafe {
            libc::raise(libc::SIGTERM);
        }
        assert!(requested());
    }
}
