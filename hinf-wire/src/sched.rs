//! Real-time scheduling for a paced loop: `SCHED_FIFO` at a given priority,
//! so a busy machine's other work cannot delay a period. Optional (it needs
//! `CAP_SYS_NICE`); a process that cannot get it says so and runs on as a
//! normal process. Memory is not locked: `mlockall(MCL_FUTURE)` would make
//! iceoryx2's later shared-memory mappings fail under a small `RLIMIT_MEMLOCK`.

/// The `SCHED_FIFO` priorities Linux accepts.
pub const PRIORITY_RANGE: std::ops::RangeInclusive<i32> = 1..=99;

/// Why real-time scheduling was not set.
#[derive(Debug, thiserror::Error)]
pub enum SchedError {
    /// The priority is outside [`PRIORITY_RANGE`].
    #[error("real-time priority must be in 1..=99, not {0}")]
    Priority(i32),
    /// The kernel refused (usually: no CAP_SYS_NICE).
    #[error("SCHED_FIFO at priority {priority} refused: {source}")]
    Refused {
        /// The priority asked for.
        priority: i32,
        /// The OS error.
        source: std::io::Error,
    },
}

/// Run the calling process under `SCHED_FIFO` at `priority`.
pub fn set_realtime(priority: i32) -> Result<(), SchedError> {
    if !PRIORITY_RANGE.contains(&priority) {
        return Err(SchedError::Priority(priority));
    }
    let param = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: pid 0 is the calling process; `param` is a valid sched_param.
    let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
    if rc != 0 {
        return Err(SchedError::Refused {
            priority,
            source: std::io::Error::last_os_error(),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn priorities_outside_the_range_are_refused() {
        assert!(matches!(set_realtime(0), Err(SchedError::Priority(0))));
        assert!(matches!(set_realtime(100), Err(SchedError::Priority(100))));
    }
}
