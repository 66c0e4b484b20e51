//! The samples that cross processes: defined once, used by both the plant and
//! the controller process (iceoryx2 identifies a payload type by its name).
//!
//! One period of the loop is one [`Measurement`] (plant → controller) and one
//! [`Actuation`] (controller → plant) with the same sequence number. A
//! controller announces itself with a [`Hello`] before the first sample, so
//! nothing is published before the peer's subscriber exists.
//!
//! Every message carries [`PROTOCOL_VERSION`]; a peer with another version is
//! refused with a message naming both versions. The payload types carry an
//! explicit iceoryx2 type name (not the crate path), so a layout change shows up
//! as iceoryx2's `IncompatibleTypes` (size/alignment check), which
//! [`transport`] turns into a clear error too.
#![deny(missing_docs)]

pub mod clock;
pub mod domain;
pub mod pingpong;
pub mod sched;
pub mod transport;

pub use iceoryx2;

use iceoryx2::prelude::ZeroCopySend;

/// The version of the message layout and of the protocol around it. Bump it
/// whenever a field, a flag's meaning or the handshake changes.
pub const PROTOCOL_VERSION: u32 = 1;

/// Status bits of a [`Measurement`] (what the plant reports about itself).
pub mod plant_status {
    /// The plant runs in lockstep (simulated time); absent: realtime.
    pub const LOCKSTEP: u32 = 1 << 0;
    /// The plant wakes up on events: the controller must notify after each actuation.
    pub const EVENT_WAKE: u32 = 1 << 1;
    /// The plant is taking over from a lost controller: `u_applied` is the held
    /// actuation the joining controller should start from (bumpless re-entry).
    pub const RESUME: u32 = 1 << 2;
    /// The plant applied the safe actuation in the previous period (no valid answer).
    pub const SAFE_ACTUATION: u32 = 1 << 3;
    /// The plant declared its controller lost and waits for a new one.
    pub const CONTROLLER_LOST: u32 = 1 << 4;
    /// The plant refused the controller's [`Hello`](crate::Hello) (incompatible protocol).
    pub const REJECTED: u32 = 1 << 5;
    /// The run is over: this measurement needs no answer, the controller may exit.
    pub const FINAL: u32 = 1 << 6;
    /// The actuation for the previous period came after its deadline.
    pub const LATE_ACTUATION: u32 = 1 << 7;
}

/// Status bits of an [`Actuation`] (what the controller reports about itself).
pub mod controller_status {
    /// The actuation was clipped to the actuator limits.
    pub const SATURATED: u32 = 1 << 0;
    /// The controller wakes up on events: the plant must notify after each measurement.
    pub const EVENT_WAKE: u32 = 1 << 1;
    /// The controller saw a sequence gap before this sample.
    pub const GAP: u32 = 1 << 2;
    /// First actuation of a controller that joined a running plant.
    pub const JOINED: u32 = 1 << 3;
}

/// Flags of a [`Hello`].
pub mod hello_flags {
    /// The controller wakes up on events (the plant notifies after each measurement).
    pub const EVENT_WAKE: u32 = 1 << 0;
}

/// y\[k\] and r\[k\], plant → controller, once a period.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("hinf::wire::Measurement")]
pub struct Measurement {
    /// [`PROTOCOL_VERSION`] of the sender.
    pub version: u32,
    /// [`plant_status`] bits.
    pub status: u32,
    /// The sample index k.
    pub seq: u64,
    /// The session of the controller this sample is meant for (from its [`Hello`]).
    pub session: u64,
    /// Sample time k·ts, s.
    pub t: f64,
    /// The plant's sample period ts, s.
    pub ts: f64,
    /// The measured output y\[k\].
    pub y: f64,
    /// The reference r\[k\].
    pub r: f64,
    /// The actuation the plant applied over the previous period.
    pub u_applied: f64,
}

/// u\[k\], controller → plant, the answer to the measurement with the same `seq`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("hinf::wire::Actuation")]
pub struct Actuation {
    /// [`PROTOCOL_VERSION`] of the sender.
    pub version: u32,
    /// [`controller_status`] bits.
    pub status: u32,
    /// The sample index k this answers.
    pub seq: u64,
    /// The sender's session (from its [`Hello`]).
    pub session: u64,
    /// The actuation u\[k\].
    pub u: f64,
}

/// A controller announcing itself to the plant (repeated until the first
/// measurement of its session arrives).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("hinf::wire::Hello")]
pub struct Hello {
    /// [`PROTOCOL_VERSION`] of the sender.
    pub version: u32,
    /// [`hello_flags`] bits.
    pub flags: u32,
    /// A number unique to this controller instance; never 0.
    pub session: u64,
    /// The controller's process id (for reports).
    pub pid: u32,
    /// Padding, zero.
    pub reserved: u32,
    /// The controller's sample period, s (the plant refuses a different one).
    pub ts: f64,
}

/// Relative difference of two sample periods that is still the same period
/// (both come from one design's f64, written to text and parsed back at most).
pub const PERIOD_REL_TOL: f64 = 1e-9;

/// Whether two sample periods are the same (false for NaN).
pub fn same_period(a: f64, b: f64) -> bool {
    (a - b).abs() <= PERIOD_REL_TOL * a.abs().max(b.abs())
}

/// Check a peer's protocol version.
pub fn check_version(peer: &'static str, version: u32) -> Result<(), transport::TransportError> {
    if version == PROTOCOL_VERSION {
        Ok(())
    } else {
        Err(transport::TransportError::IncompatibleVersion {
            peer,
            theirs: version,
            ours: PROTOCOL_VERSION,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_records_status_bits_are_the_wire_bits() {
        use hinf_loop::records::status;
        let pairs = [
            (status::LOCKSTEP, plant_status::LOCKSTEP),
            (status::EVENT_WAKE, plant_status::EVENT_WAKE),
            (status::RESUME, plant_status::RESUME),
            (status::SAFE_ACTUATION, plant_status::SAFE_ACTUATION),
            (status::CONTROLLER_LOST, plant_status::CONTROLLER_LOST),
            (status::REJECTED, plant_status::REJECTED),
            (status::FINAL, plant_status::FINAL),
            (status::LATE_ACTUATION, plant_status::LATE_ACTUATION),
        ];
        for (record, wire) in pairs {
            assert_eq!(record, wire);
        }
    }

    #[test]
    fn type_names_do_not_depend_on_the_crate_path() {
        // iceoryx2 matches payload types by this name: it must be the explicit one.
        assert_eq!(
            unsafe { <Measurement as ZeroCopySend>::type_name() },
            "hinf::wire::Measurement"
        );
        assert_eq!(
            unsafe { <Actuation as ZeroCopySend>::type_name() },
            "hinf::wire::Actuation"
        );
        assert_eq!(
            unsafe { <Hello as ZeroCopySend>::type_name() },
            "hinf::wire::Hello"
        );
    }

    #[test]
    fn a_foreign_version_is_refused_with_both_numbers() {
        assert!(check_version("plant", PROTOCOL_VERSION).is_ok());
        let e = check_version("plant", PROTOCOL_VERSION + 1)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(&format!("{}", PROTOCOL_VERSION + 1))
                && e.contains(&format!("{PROTOCOL_VERSION}")),
            "{e}"
        );
    }
}
