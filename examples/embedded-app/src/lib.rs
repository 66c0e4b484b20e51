//! A `#![no_std]` application that takes its controller the way a user's crate
//! would: `build.rs` runs `hinf::codegen::generate_dir` on `designs/`, and
//! this crate includes the generated tables. It depends on `controller-core`
//! alone (the generated code names `::controller_core::heapless`), builds for
//! `thumbv7em-none-eabihf`, and is tested on the host (`tests/loop.rs`).
//!
//! Editing `designs/kiln.toml` and rebuilding is the whole workflow: the
//! section counts, the delay line and the Q31 tables follow from the file.
#![no_std]
#![deny(missing_docs)]
#![forbid(unsafe_code)]

use controller_core::controller::{ConfigError, Options, SmithPredictor, SmithState};
use controller_core::kernel::Q31;

/// The generated coefficient tables: one module per design file (`SET`,
/// `BLOB`, the section tables, `NC`, `NM`, `ND`, `DELAY_LINE`), and `NAMES`,
/// `SETS`, `BLOBS`.
#[allow(missing_docs)]
pub mod designs {
    include!(concat!(env!("OUT_DIR"), "/all.rs"));
}

use designs::kiln;

/// Delay-line capacity of the kiln's predictor: the generated `DELAY_LINE`
/// rounded up to a power of two (the ring then wraps with a mask).
pub const KILN_DELAY_CAPACITY: usize = kiln::DELAY_LINE.next_power_of_two();

/// The kiln's Smith predictor in Q31, sized by the generated constants.
pub type Kiln = SmithPredictor<Q31, { kiln::NC }, { kiln::NM }, { kiln::ND }>;

/// Its state, with the delay line inside (no allocation).
pub type KilnState = SmithState<Q31, { kiln::NC }, { kiln::NM }, { kiln::ND }, KILN_DELAY_CAPACITY>;

/// The kiln's controller and a fresh state, from the generated set.
pub fn kiln() -> Result<(Kiln, KilnState), ConfigError> {
    let controller = Kiln::new(&kiln::SET, Options::default())?;
    let state = KilnState::new(&controller)?;
    Ok((controller, state))
}

/// One control step: reference and measurement in, actuation out (physical
/// units, clamped to the design's `[runtime]` limits).
#[inline]
pub fn step(controller: &Kiln, state: &mut KilnState, reference: f32, measurement: f32) -> f32 {
    controller.step(state, reference, measurement)
}
