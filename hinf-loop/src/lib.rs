//! `hinf-loop`: the two-process loop seen from outside — everything that
//! crosses a process boundary besides the iceoryx2 samples themselves, as
//! types written and read in one place.
//!
//! | module | what it holds |
//! |---|---|
//! | [`args`] | the command lines of `plant-sim` and `controller-node` ([`args::PlantArgs`], [`args::ControllerArgs`]), with their defaults |
//! | [`deadline`] | the one syntax of every deadline flag: a time (`250ms`) or periods (`2periods`) ([`deadline::Deadline`]) |
//! | [`mode`] | how a run is paced ([`mode::Mode`]) and how a process waits ([`mode::Wait`]) |
//! | [`run_id`] | the run id that names a run's services ([`run_id::RunId`]) |
//! | [`exit`] | the processes' exit statuses ([`exit::Exit`]) |
//! | [`event`] | the JSON event lines a process prints on stdout ([`event::Event`]) |
//! | [`summary`] | the counters of a plant, controller or echo run |
//! | [`records`] | the plant's per-period records file (`run.csv`) and its status bits |
//! | [`report`] | `run.json`, what `hinf run` writes ([`report::RunReport`]) |
//! | [`launch`] | starting the processes and collecting their events: [`launch::Running`], [`launch::Pair`] |
//! | [`stop`] | the SIGTERM stop request the processes honour at the next period |
//! | [`latency`] | latency histograms and their summaries, CPU placement |
//! | [`bench`](mod@bench) | the command lines of `loopbench loop` and `loopbench periodic` (forwarded by `hinf bench`) and their typed reports ([`bench::LoopReport`], [`bench::PeriodicReport`]) |
//!
//! It links no iceoryx2: `hinf run` and `hinf bench` read the contract
//! without the transport. The benchmarks' measuring code (socket baselines,
//! the periodic scheduler, the alternating rounds) is in `loopbench`.
#![deny(missing_docs)]

/// `NAMES`, `as_str`, `Display` and `FromStr` for a closed set of values, so
/// that command lines and JSON spell them the same way.
macro_rules! named_values {
    ($t:ty, $what:literal, $($v:path => $n:literal),+ $(,)?) => {
        impl $t {
            /// Every accepted name, in order.
            pub const NAMES: &'static [&'static str] = &[$($n),+];

            /// The value's name (as serde writes it).
            pub fn as_str(self) -> &'static str {
                match self { $($v => $n),+ }
            }
        }

        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.as_str())
            }
        }

        impl std::str::FromStr for $t {
            type Err = String;
            fn from_str(s: &str) -> Result<Self, String> {
                match s {
                    $($n => Ok($v),)+
                    other => Err(format!(
                        "{} must be one of {}, not `{other}`",
                        $what,
                        Self::NAMES.join(", ")
                    )),
                }
            }
        }
    };
}

pub mod args;
pub mod bench;
pub mod deadline;
pub mod event;
pub mod exit;
pub mod latency;
pub mod launch;
pub mod link;
pub mod mode;
pub mod records;
pub mod report;
pub mod run_id;
pub mod stop;
pub mod summary;
