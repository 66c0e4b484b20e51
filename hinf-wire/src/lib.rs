//! The samples that cross processes: defined once, used by both the plant and
//! the controller process (iceoryx2 identifies a payload type by its name).
//!
//! One period of the loop is one [`Measurement`] (plant → controller) and one
//! [`Actuation`] (controller → plant) with the same sequence number. A
//! controller announces itself with a [`Hello`] before the first sample, so
//! nothing is published before the peer's subscriber exists.
//!
//! The protocol for a client in another language (the iceoryx2 config, the
//! services and their settings, the layouts, every bit and code, the
//! handshake, timing, timeouts and exit statuses) is `docs/protocol.md` in
//! the repository, held to this crate by `tests/tests/loop/protocol_doc.rs`.
//!
//! # Admission (defined here, once)
//!
//! - **One sender a direction.** Each service admits one publisher
//!   ([`transport::MAX_PUBLISHERS_PER_SERVICE`]): the plant's on `y`, the
//!   controller's on `u` and `hello`. Creating it claims that side of the run
//!   id; a second plant or controller gets [`transport::TransportError::RunTaken`]
//!   before it sends anything. A relay for a peer on another host stands in
//!   for that peer and takes its slot on its host.
//! - **Binding.** A controller binds to the plant instance
//!   ([`Measurement::plant`]) whose measurement first answers its hello, and
//!   refuses any other with [`Refusal::RunTaken`] ([`controller_status::REFUSED`]).
//!   A plant binds to the first acceptable hello and refuses every other
//!   session while bound ([`plant_status::REJECTED`]). This holds where
//!   services were created with room for more senders.
//! - **Rejoin or second peer.** A newcomer is a rejoin when the plant has no
//!   controller: it never had one, or it declared the last one lost (realtime:
//!   no answer within the controller timeout). A controller that was stalled
//!   announces itself again with a new session, as a restarted one does. Any
//!   other newcomer is a second peer.
//! - **Refusals.** Every refusal carries a [`Refusal`] code; the refused side
//!   reports that reason and ends; the refusing side's run goes on.
//! - **Plant identity.** The hello carries the law's plant identity
//!   ([`controller_core::identity`]); a plant refuses a different one
//!   ([`Refusal::Identity`]) and admits [`NO_IDENTITY`] unchecked, with a warning.
//! - **Stalls.** A silent peer whose process is alive is stalled, not lost:
//!   it is waited out up to the stall limit ([`transport::node_alive`]).
//!
//! Every message carries [`PROTOCOL_VERSION`]; a peer with another version is
//! refused (reason [`Refusal::Version`]) with a message naming both versions. The payload types carry an
//! explicit iceoryx2 type name (not the crate path: [`MEASUREMENT_TYPE_NAME`],
//! [`ACTUATION_TYPE_NAME`], [`HELLO_TYPE_NAME`]), so a layout change shows up
//! as iceoryx2's `IncompatibleTypes` (size/alignment check), which
//! [`transport`] turns into a clear error naming both layouts
//! ([`transport::TransportError::IncompatibleTypes`]).
//!
//! `include/hinf_wire.h` has the same types, constants and the
//! plant-identity recipe for C and C++ clients; `tests/c_header.rs` compiles
//! it and checks every size, offset, constant and identity against this crate.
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
///
/// Version 2: refusals carry a [`Refusal`] code; measurements and actuations
/// name the plant instance ([`Measurement::plant`]); the plant's pid is in
/// every measurement; the hello carries the law's plant identity.
pub const PROTOCOL_VERSION: u32 = 2;

pub use controller_core::identity::{NO_IDENTITY, plant_identity};

/// The iceoryx2 payload type name of [`Measurement`] (iceoryx2 matches
/// payloads by name, size and alignment; a foreign client must use this name).
pub const MEASUREMENT_TYPE_NAME: &str = "hinf::wire::Measurement";
/// The iceoryx2 payload type name of [`Actuation`].
pub const ACTUATION_TYPE_NAME: &str = "hinf::wire::Actuation";
/// The iceoryx2 payload type name of [`Hello`].
pub const HELLO_TYPE_NAME: &str = "hinf::wire::Hello";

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
    /// The plant refused the controller's [`Hello`](crate::Hello); the
    /// measurement's `reason` is the [`Refusal`](crate::Refusal) code.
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
    /// No actuation: the controller refuses the plant instance named in
    /// `plant` (it is bound to another one); `reason` is the
    /// [`Refusal`](crate::Refusal) code.
    pub const REFUSED: u32 = 1 << 4;
}

/// Flags of a [`Hello`].
pub mod hello_flags {
    /// The controller wakes up on events (the plant notifies after each measurement).
    pub const EVENT_WAKE: u32 = 1 << 0;
}

/// Why one side refused the other: the `reason` of a [`Measurement`] with
/// [`plant_status::REJECTED`] or of an [`Actuation`] with
/// [`controller_status::REFUSED`]. The refused side reports this reason, and
/// only the refused side's run ends.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Refusal {
    /// 1: another [`PROTOCOL_VERSION`].
    Version,
    /// 2: another sample period.
    Period,
    /// 3: the law was designed for another plant (the [plant
    /// identities](controller_core::identity) differ).
    Identity,
    /// 4: the run id is taken: the refusing side is bound to another peer.
    RunTaken,
    /// Any other code (255 is "other"; unknown codes are kept as they came).
    Other(u32),
}

impl Refusal {
    /// The code on the wire.
    pub const fn code(self) -> u32 {
        match self {
            Refusal::Version => 1,
            Refusal::Period => 2,
            Refusal::Identity => 3,
            Refusal::RunTaken => 4,
            Refusal::Other(c) => c,
        }
    }

    /// The reason of a code.
    pub const fn from_code(code: u32) -> Refusal {
        match code {
            1 => Refusal::Version,
            2 => Refusal::Period,
            3 => Refusal::Identity,
            4 => Refusal::RunTaken,
            c => Refusal::Other(c),
        }
    }

    /// The reason's name, as reports spell it.
    pub const fn name(self) -> &'static str {
        match self {
            Refusal::Version => "version",
            Refusal::Period => "period",
            Refusal::Identity => "design_identity",
            Refusal::RunTaken => "run_taken",
            Refusal::Other(_) => "other",
        }
    }
}

/// The code for a reason outside the list.
pub const REFUSAL_OTHER: u32 = 255;

/// y\[k\] and r\[k\], plant → controller, once a period.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("hinf::wire::Measurement")]
pub struct Measurement {
    /// [`PROTOCOL_VERSION`] of the sender.
    pub version: u32,
    /// [`plant_status`] bits.
    pub status: u32,
    /// With [`plant_status::REJECTED`]: the [`Refusal`] code; else 0.
    pub reason: u32,
    /// The plant's process id.
    pub pid: u32,
    /// The sample index k.
    pub seq: u64,
    /// The session of the controller this sample is meant for (from its
    /// [`Hello`]); 0 while the plant has no controller.
    pub session: u64,
    /// This plant instance: a number the plant draws at start, never 0. A
    /// controller is bound to the first instance that answers its hello.
    pub plant: u64,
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
    /// With [`controller_status::REFUSED`]: the [`Refusal`] code; else 0.
    pub reason: u32,
    /// Padding, zero.
    pub reserved: u32,
    /// The sample index k this answers.
    pub seq: u64,
    /// The sender's session (from its [`Hello`]).
    pub session: u64,
    /// The plant instance this answers ([`Measurement::plant`]).
    pub plant: u64,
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
    /// The controller's process id (for reports and the liveness check).
    pub pid: u32,
    /// Padding, zero.
    pub reserved: u32,
    /// The controller's sample period, s (the plant refuses a different one).
    pub ts: f64,
    /// The [plant identity](controller_core::identity) the controller's law
    /// was designed for; [`NO_IDENTITY`] when unknown (the plant then cannot
    /// check it).
    pub plant_identity: u64,
}

/// How often a controller repeats its [`Hello`] until the first measurement
/// of its session arrives (a hello sent before the plant's subscriber exists
/// is lost; the plant keeps only the newest).
pub const HELLO_INTERVAL: std::time::Duration = std::time::Duration::from_millis(5);

/// Relative difference of two sample periods that is still the same period
/// (both come from one design's f64, written to text and parsed back at most).
pub const PERIOD_REL_TOL: f64 = 1e-9;

/// Whether two sample periods are the same (false for NaN).
pub fn same_period(a: f64, b: f64) -> bool {
    (a - b).abs() <= PERIOD_REL_TOL * a.abs().max(b.abs())
}

/// A number unique to this process instance and moment, never 0 (a
/// controller's session, a plant's instance).
pub fn fresh_nonce() -> u64 {
    (u64::from(std::process::id()) << 32) ^ clock::Monotonic::now().0 | 1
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
        // SAFETY (all three): reading a type's name has no preconditions.
        assert_eq!(
            unsafe { <Measurement as ZeroCopySend>::type_name() },
            MEASUREMENT_TYPE_NAME
        );
        assert_eq!(
            unsafe { <Actuation as ZeroCopySend>::type_name() },
            ACTUATION_TYPE_NAME
        );
        assert_eq!(
            unsafe { <Hello as ZeroCopySend>::type_name() },
            HELLO_TYPE_NAME
        );
        assert_eq!(MEASUREMENT_TYPE_NAME, "hinf::wire::Measurement");
    }

    #[test]
    fn refusal_codes_map_back_and_are_stable() {
        // The codes are the protocol's: a foreign client hard-codes them.
        let all = [
            (Refusal::Version, 1),
            (Refusal::Period, 2),
            (Refusal::Identity, 3),
            (Refusal::RunTaken, 4),
            (Refusal::Other(REFUSAL_OTHER), REFUSAL_OTHER),
        ];
        for (r, code) in all {
            assert_eq!(r.code(), code);
            assert_eq!(Refusal::from_code(code), r);
        }
        assert_eq!(Refusal::from_code(77), Refusal::Other(77));
    }

    #[test]
    fn the_layouts_have_no_implicit_padding() {
        // A foreign client builds these from the field list: every byte is a field.
        assert_eq!(std::mem::size_of::<Measurement>(), 4 * 4 + 3 * 8 + 5 * 8);
        assert_eq!(std::mem::size_of::<Actuation>(), 4 * 4 + 3 * 8 + 8);
        assert_eq!(std::mem::size_of::<Hello>(), 4 + 4 + 8 + 4 + 4 + 8 + 8);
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
