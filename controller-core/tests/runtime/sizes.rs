//! Memory: the sizes the crate docs report, and the 128-byte budget of the Q31 Smith state.

use core::mem::size_of;

use controller_core::CoefficientSet;
use controller_core::controller::{
    Controller, ControllerState, SmithPredictor, SmithState, Status,
};
use controller_core::delay::DelayLine;
use controller_core::kernel::{F32, F64, Q31};

/// The budget for the Q31 Smith state without its delay line.
const Q31_SMITH_STATE_BUDGET: usize = 128;

#[test]
fn q31_smith_state_without_delay_line_fits_128_bytes() {
    // Three controller sections and one model section, the paper's design; 60 samples of delay.
    type State = SmithState<Q31, 3, 1, 0, 60>;
    let without_line = size_of::<State>() - size_of::<DelayLine<i32, 60>>();
    eprintln!(
        "Q31 Smith state 3+1 sections: {} bytes, {} without the delay line",
        size_of::<State>(),
        without_line
    );
    assert!(
        without_line <= Q31_SMITH_STATE_BUDGET,
        "{without_line} bytes"
    );
}

#[test]
fn report_sizes() {
    eprintln!(
        "size_of on this target (pointer width {} bits):",
        usize::BITS
    );
    eprintln!(
        "  CoefficientSet                      {:5}",
        size_of::<CoefficientSet>()
    );
    eprintln!(
        "  Status                              {:5}",
        size_of::<Status>()
    );
    eprintln!(
        "  SmithPredictor<F32, 3, 1>           {:5}",
        size_of::<SmithPredictor<F32, 3, 1>>()
    );
    eprintln!(
        "  SmithPredictor<F64, 3, 1>           {:5}",
        size_of::<SmithPredictor<F64, 3, 1>>()
    );
    eprintln!(
        "  SmithPredictor<Q31, 3, 1>           {:5}",
        size_of::<SmithPredictor<Q31, 3, 1>>()
    );
    eprintln!(
        "  SmithState<F32, 3, 1, 0, 60>        {:5}",
        size_of::<SmithState<F32, 3, 1, 0, 60>>()
    );
    eprintln!(
        "  SmithState<F64, 3, 1, 0, 60>        {:5}",
        size_of::<SmithState<F64, 3, 1, 0, 60>>()
    );
    eprintln!(
        "  SmithState<Q31, 3, 1, 0, 60>        {:5}",
        size_of::<SmithState<Q31, 3, 1, 0, 60>>()
    );
    eprintln!(
        "  DelayLine<i32, 60>                  {:5}",
        size_of::<DelayLine<i32, 60>>()
    );
    eprintln!(
        "  Controller<F32, 3>                  {:5}",
        size_of::<Controller<F32, 3>>()
    );
    eprintln!(
        "  Controller<Q31, 3>                  {:5}",
        size_of::<Controller<Q31, 3>>()
    );
    eprintln!(
        "  ControllerState<F32, 3>             {:5}",
        size_of::<ControllerState<F32, 3>>()
    );
    eprintln!(
        "  ControllerState<F64, 3>             {:5}",
        size_of::<ControllerState<F64, 3>>()
    );
    eprintln!(
        "  ControllerState<Q31, 3>             {:5}",
        size_of::<ControllerState<Q31, 3>>()
    );
}
