//! `controller-core`: the embedded half of the project.
//!
//! `#![no_std]`, no allocation, no panics on any input (`unsafe` is forbidden). It runs the
//! discretised H∞ law from a [`CoefficientSet`] as a plain feedback controller or inside a
//! Smith predictor with a static delay buffer, bit-identically on the host and on a Cortex-M
//! (no fused multiply-add, fixed summation order, integer Q31).
//!
//! * [`coefficients`]: the [`CoefficientSet`] data type, the section sign convention and the
//!   Q31 number format, rounding and overflow behaviour (documented once, there).
//! * [`blob`]: the postcard blob with magic, version and CRC32, validated on decoding.
//! * [`q31`], [`float`]: the Q31 and float section kernels.
//! * [`kernel`]: the number formats [`F32`](kernel::F32), [`F64`](kernel::F64),
//!   [`Q31`](kernel::Q31) the runtime is generic over, and where Q31 converts to physical units.
//! * [`delay`]: the [`DelayLine`](delay::DelayLine).
//! * [`identity`]: the plant identity a set carries and the loop's handshake checks.
//! * [`controller`]: [`Controller`](controller::Controller) (u = C0(r − y)) and
//!   [`SmithPredictor`](controller::SmithPredictor) (paper, Figure 3) with their states, the
//!   anti-windup, the bumpless swap and the [`Status`](controller::Status) counters.
//! * [`finite_memory`]: [`ExactLaw`](finite_memory::ExactLaw), the exact dead-time law (an FIR
//!   over the delay line of x in feedback with a delayed rational part) and its state.
//! * [`state_space`]: the alternative float form on nalgebra's `SMatrix`.
//!
//! # Use
//!
//! ```
//! use controller_core::coefficients::*;
//! use controller_core::controller::{Options, SmithPredictor, SmithState};
//! use controller_core::kernel::F64;
//! // C0 = 0.1/(1 − z⁻¹); G0 = 0.5 z⁻¹/(1 − 0.5 z⁻¹); 3 samples of delay.
//! let set = CoefficientSet {
//!     exact: None,
//!     version: FORMAT_VERSION, design_hash: 1, plant_identity: 0, ts: 0.01, format: NumberFormat::F64,
//!     controller: Cascade::from_array(0.1, [Section::new(1.0, 0.0, 0.0, -1.0, 0.0)]),
//!     smith: Some(SmithModel {
//!         model: Cascade::from_array(1.0, [Section::new(0.0, 0.5, 0.0, -0.5, 0.0)]),
//!         delay_samples: 3,
//!         delayed_model: None,
//!     }),
//!     u_min: -1.0, u_max: 1.0, q31: None,
//! };
//! // Configuration: 1 controller section, 1 model section; state: a delay line of 8.
//! let c = SmithPredictor::<F64, 1, 1>::new(&set, Options::default()).unwrap();
//! let mut s = SmithState::<F64, 1, 1, 0, 8>::new(&c).unwrap();
//! let u = c.step(&mut s, 1.0, 0.0);
//! assert!((u - 0.1).abs() < 1e-15);
//! assert_eq!(s.status().steps, 1);
//! ```
//!
//! # Which float form, and why
//!
//! The float runtime uses DF1 sections, evaluated in increment form (see [`float`]): at the
//! paper's 20 Hz the sections' poles and zeros lie within 0.1 of z = 1, where the textbook DF1
//! sum loses up to 200× of f32's precision to cancellation; the increment form keeps the f32
//! law within 1.1e-6…7.9e-6 of max |u| of the exact law on every design in designs/ (textbook
//! DF1: 1.2e-5…3.9e-5), with DF1's critical path of one multiply-add a section. In the bare
//! cascade benchmark (`cascade_4_sections`) it runs at 0.7–0.85× idsp's f32 DF1 cascade, DF2T
//! within noise of it. DF1 is the default because its state is only past inputs and outputs,
//! which the bumpless swap and the anti-windup form rely on. The state-space form
//! ([`state_space`]) costs about the same as the cascade at 4 sections (8 states) on the host
//! but grows as N², and its state does not survive a coefficient swap; it is kept for analysis
//! and as an independent accuracy check.
//!
//! # Speed
//!
//! `cargo bench -p controller-core --bench step -- ratio` times ours and idsp alternately in
//! one process (41 rounds, the order flipping each round, so the shared machine's load hits
//! both alike) and prints medians per sample and the median ratio. On the 4 sections of the
//! Smith step (3 controller + 1 model), x86_64, two runs:
//!
//! | ours | idsp baseline | ratio |
//! |---|---|---|
//! | Q31 cascade (error feedback, saturating) | Q32 DF1 with error feedback (wraps) | 1.00–1.02 |
//! | Q31 Smith step | the same idsp sections, open loop | 1.38–1.42 |
//! | Q31 Smith step | the same idsp sections closed into a loop | 1.03–1.27 |
//! | f32 Smith step | f32 DF1 cascade, open loop | 1.19–1.20 |
//!
//! The open-loop baseline overlaps consecutive samples; a Smith step cannot (u\[k\] feeds
//! ŷ\[k+1\], which feeds e\[k+1\]), so its time is the latency of that loop: four sections,
//! two saturating subtractions, one saturating add and a store-to-load round trip. Against idsp
//! run in the same kind of loop the Smith step, with its delay line, clamp and counters,
//! costs about the same. On the Cortex-M7 (QEMU, `tests/tests/qemu.rs`) the Q31 Smith step of
//! the paper's design takes 92.6 instructions (budget 100).
//!
//! # Sizes
//!
//! `size_of` on x86_64 (from `cargo test -p controller-core --test runtime sizes -- --nocapture`; on
//! the 32-bit Cortex-M a `usize` is 4 bytes, so the delay line and the Smith configuration are
//! 4 bytes smaller, the states otherwise the same):
//!
//! | type | bytes |
//! |---|---|
//! | `CoefficientSet` (all capacities; 3.6 kB of it the exact law's 256 FIR taps) | 5240 |
//! | `Status` | 12 |
//! | `SmithPredictor<F32, 3, 1>` / `<F64, 3, 1>` / `<Q31, 3, 1>` | 264 / 480 / 192 |
//! | `SmithState<F32, 3, 1, 0, 60>` / `<F64, …>` / `<Q31, …>` | 352 / 680 / 368 |
//! | `DelayLine<i32, 60>` | 248 |
//! | `Controller<F32, 3>` / `<Q31, 3>` | 192 / 144 |
//! | `ControllerState<F32, 3>` / `<F64, 3>` / `<Q31, 3>` | 80 / 152 / 96 |
//!
//! The Q31 Smith state without its delay line is 120 bytes (3 + 1 sections of 20 bytes, the
//! tracking lag 20, ŷ and u 8, the counters 12); a compile-time assertion below holds it to
//! the 128-byte budget on every target.
#![no_std]
#![deny(missing_docs)]

#[cfg(feature = "alloc")]
extern crate alloc;

pub mod blob;
pub mod coefficients;
pub mod controller;
pub mod delay;
pub mod finite_memory;
pub mod float;
pub mod identity;
pub mod kernel;
pub mod q31;
#[cfg(feature = "alloc")]
pub mod runtime;
pub mod state_space;

pub use blob::BlobError;
pub use coefficients::{CoefficientSet, NumberFormat, SetError};
/// Re-exported so generated const tables can name `controller_core::heapless::Vec`.
pub use heapless;

/// The Q31 Smith state of the paper's design (3 controller + 1 model sections) without its
/// delay line fits in 128 bytes, on the target being compiled for.
const _: () = {
    use core::mem::size_of;
    let with_empty_line = size_of::<controller::SmithState<kernel::Q31, 3, 1, 0, 0>>();
    let empty_line = size_of::<delay::DelayLine<i32, 0>>();
    assert!(with_empty_line - empty_line <= 128);
};
