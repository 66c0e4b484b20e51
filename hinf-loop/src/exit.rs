//! The exit statuses of the loop's processes (`plant-sim`, `controller-node`,
//! `iox2-pingpong`). `hinf` and `loopbench` use 0, 1 and 2 with the same meanings.

/// Why a process ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Exit {
    /// 0: the run completed (the plant ran its steps; the controller saw the plant end the run).
    Done = 0,
    /// 1: anything else (transport failure, I/O).
    Failed = 1,
    /// 2: invalid input (design, blob, argument); nothing was run.
    Invalid = 2,
    /// 3: the peer was lost, or never came.
    PeerLost = 3,
    /// 4: the peer is incompatible (protocol version, types, iceoryx2 version, period).
    Incompatible = 4,
    /// 5: stopped on request (SIGTERM) before the run's end; the plant's
    /// records and summary are complete up to that period.
    Stopped = 5,
    /// 6: the run id is taken: another plant or controller serves it (or
    /// the peer is bound to another one); this process was refused.
    RunTaken = 6,
}

impl Exit {
    /// Every status, by code.
    pub const ALL: [Exit; 7] = [
        Exit::Done,
        Exit::Failed,
        Exit::Invalid,
        Exit::PeerLost,
        Exit::Incompatible,
        Exit::Stopped,
        Exit::RunTaken,
    ];

    /// The process exit code.
    pub const fn code(self) -> u8 {
        self as u8
    }

    /// The status of an exit code, if it is one of ours.
    pub fn from_code(code: i32) -> Option<Exit> {
        Exit::ALL.into_iter().find(|e| i32::from(e.code()) == code)
    }

    /// What the status means, in words.
    pub fn meaning(self) -> &'static str {
        match self {
            Exit::Done => "done",
            Exit::Failed => "failed",
            Exit::Invalid => "invalid input",
            Exit::PeerLost => "peer lost or never came",
            Exit::Incompatible => "incompatible peer",
            Exit::Stopped => "stopped on request",
            Exit::RunTaken => "run id taken",
        }
    }
}

impl Exit {
    /// What the status means, in a sentence (`--help` and docs/protocol.md).
    pub fn detail(self) -> &'static str {
        match self {
            Exit::Done => {
                "the run completed: the plant ran its steps, the controller saw the plant's FINAL measurement"
            }
            Exit::Failed => {
                "anything else: a transport failure, I/O, a service that cannot be used at all"
            }
            Exit::Invalid => {
                "invalid input (design, blob, argument, this user's iceoryx2 root); nothing was run"
            }
            Exit::PeerLost => {
                "the peer was lost (silent and its process gone, or stalled past the stall limit), or never came"
            }
            Exit::Incompatible => {
                "the peer is incompatible: protocol version, sample period, plant identity, payload types, iceoryx2 version, or services created with settings the loop cannot work with"
            }
            Exit::Stopped => {
                "stopped by SIGTERM before the run's end (the plant's records and summary are complete up to there)"
            }
            Exit::RunTaken => {
                "the run id is taken: another plant or controller serves it, or the peer is bound to another one"
            }
        }
    }

    /// The exit statuses as the loop processes' `--help` lists them, one
    /// line each, from [`Exit::ALL`].
    pub fn help() -> String {
        let mut text = String::from("Exit status:\n");
        for e in Exit::ALL {
            text += &format!("  {}  {}: {}\n", e.code(), e.meaning(), e.detail());
        }
        text
    }
}

impl From<Exit> for std::process::ExitCode {
    fn from(e: Exit) -> Self {
        std::process::ExitCode::from(e.code())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_are_distinct_and_map_back() {
        for e in Exit::ALL {
            assert_eq!(Exit::from_code(i32::from(e.code())), Some(e));
        }
        assert_eq!(Exit::from_code(101), None);
    }
}
