//! Memory: the sizes the crate docs report (the table under "Sizes" in `lib.rs`), and the
//! 128-byte budget of the Q31 Smith state.
//!
//! The table is for x86_64; the exact sizes are asserted on 64-bit targets (a `usize` is part
//! of the delay line and of the Smith configuration), the budget on every target.
//! `cargo test -p controller-core --test runtime sizes -- --nocapture` prints them.

use core::mem::size_of;

use controller_core::CoefficientSet;
use controller_core::controller::{
    Controller, ControllerState, SmithPredictor, SmithState, Status,
};
use controller_core::delay::DelayLine;
use controller_core::kernel::{F32, F64, Q31};

/// The budget for the Q31 Smith state without its delay line.
const Q31_SMITH_STATE_BUDGET: usize = 128;

/// Three controller sections and one model section, the paper's design; 60 samples of delay.
type Q31State = SmithState<Q31, 3, 1, 0, 60>;

fn q31_state_without_line() -> usize {
    size_of::<Q31State>() - size_of::<DelayLine<i32, 60>>()
}

#[test]
fn q31_smith_state_without_delay_line_fits_128_bytes() {
    let without_line = q31_state_without_line();
    eprintln!(
        "Q31 Smith state 3+1 sections: {} bytes, {} without the delay line",
        size_of::<Q31State>(),
        without_line
    );
    assert!(
        without_line <= Q31_SMITH_STATE_BUDGET,
        "{without_line} bytes"
    );
}

/// Every row of the documented table: (type, its size now, the documented size).
#[cfg(target_pointer_width = "64")]
fn table() -> Vec<(&'static str, usize, usize)> {
    vec![
        ("CoefficientSet", size_of::<CoefficientSet>(), 5240),
        ("Status", size_of::<Status>(), 12),
        (
            "SmithPredictor<F32, 3, 1>",
            size_of::<SmithPredictor<F32, 3, 1>>(),
            264,
        ),
        (
            "SmithPredictor<F64, 3, 1>",
            size_of::<SmithPredictor<F64, 3, 1>>(),
            480,
        ),
        (
            "SmithPredictor<Q31, 3, 1>",
            size_of::<SmithPredictor<Q31, 3, 1>>(),
            192,
        ),
        (
            "SmithState<F32, 3, 1, 0, 60>",
            size_of::<SmithState<F32, 3, 1, 0, 60>>(),
            352,
        ),
        (
            "SmithState<F64, 3, 1, 0, 60>",
            size_of::<SmithState<F64, 3, 1, 0, 60>>(),
            680,
        ),
        ("SmithState<Q31, 3, 1, 0, 60>", size_of::<Q31State>(), 368),
        ("DelayLine<i32, 60>", size_of::<DelayLine<i32, 60>>(), 248),
        ("Controller<F32, 3>", size_of::<Controller<F32, 3>>(), 192),
        ("Controller<Q31, 3>", size_of::<Controller<Q31, 3>>(), 144),
        (
            "ControllerState<F32, 3>",
            size_of::<ControllerState<F32, 3>>(),
            80,
        ),
        (
            "ControllerState<F64, 3>",
            size_of::<ControllerState<F64, 3>>(),
            152,
        ),
        (
            "ControllerState<Q31, 3>",
            size_of::<ControllerState<Q31, 3>>(),
            96,
        ),
        (
            "Q31 Smith state without its delay line",
            q31_state_without_line(),
            120,
        ),
    ]
}

/// The sizes in the crate docs are the sizes: a change of layout must update the table.
#[test]
#[cfg(target_pointer_width = "64")]
fn documented_sizes_hold() {
    let mut wrong = Vec::new();
    for (name, now, documented) in table() {
        eprintln!("  {name:40} {now:5}");
        if now != documented {
            wrong.push(format!("{name}: {now} bytes, documented {documented}"));
        }
    }
    assert!(
        wrong.is_empty(),
        "update the table in controller-core/src/lib.rs: {wrong:?}"
    );
}
