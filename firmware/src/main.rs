//! Runs the paper's Smith design from `controller-core` on a Cortex-M7 under
//! QEMU (mps2-an500, `-icount shift=0`), prints every output as an exact bit
//! pattern and the instructions per step through semihosting, then exits.
//! `tests/tests/qemu.rs` at the workspace root builds and runs it and checks the
//! lines against a host run of the same code. By hand, from this directory:
//!
//! ```text
//! HINF_FIRMWARE_BLOB=/path/to/smith-k0.5.bin cargo run --release
//! ```
//!
//! (the blob from `hinf codegen`, see `build.rs`). What it prints, one item a line:
//!
//! - `calibration instructions=I ticks=T`: I known instructions took T SysTick ticks;
//! - `blob HEX`: the coefficient blob it runs;
//! - `out NAME K BITS`: output K of run NAME as 8 hex digits (i32 or f32 bits);
//! - `status NAME steps=.. saturated=.. rejected=..`: the law's counters after a run;
//! - `cost NAME ticks=.. empty_ticks=.. steps=.. instructions_per_step=..`: the ticks
//!   of a run of NAME and of the same run with an empty step; their difference over
//!   the steps, in calibrated instructions, is the step's cost beyond a bare call;
//! - `done`, then a semihosting exit (status 0), or `error ...` and exit status 1.
//!
//! Runs: `known` (a 20-`nop` step, checking the method), `section_q31` and
//! `section_f32` (one section), `delay_line_q31` (read + push), `clamp_q31`, and
//! the Smith predictor: `smith_q31` (Q31 in, Q31 out), `smith_q31_phys` (f32
//! physical units in and out of the Q31 law) and `smith_f32`; with
//! `HINF_FIRMWARE_EXACT_BLOB` set, `exact_q31` (the exact dead-time law, Q31).
#![no_std]
#![no_main]

mod counter;
mod scenario;

use cortex_m_rt::{ExceptionFrame, entry, exception};
use cortex_m_semihosting::{debug, hprintln};

use controller_core::CoefficientSet;
use scenario::STEPS;

/// A step as the harness calls it: C ABI, so the state pointer and the
/// inputs arrive in r0..r2 (i32) or r0, s0, s1 (f32, hard float).
type StepI32<S> = extern "C" fn(&mut S, i32, i32) -> i32;
/// The f32 form of [`StepI32`].
type StepF32<S> = extern "C" fn(&mut S, f32, f32) -> f32;

/// Runs `step` over the inputs, writing `out`, and returns the ticks taken.
///
/// The loop is hand-written so that its cost is the same for every kernel:
/// two loads, the call, a store, the count and the branch (the callee-saved
/// registers r4, r5, r8–r11 survive the call).
fn timed_run_i32<S>(
    state: &mut S,
    step: StepI32<S>,
    r: &[i32; STEPS],
    y: &[i32; STEPS],
    out: &mut [i32; STEPS],
) -> u32 {
    let (ticks, ()) = counter::ticks(|| {
        // SAFETY: reads STEPS words from r and y and writes STEPS words to out,
        // all three arrays of STEPS words; `step` is a C-ABI function that may
        // clobber only the AAPCS caller-saved registers listed
        // (r0-r3, r12, lr, d0-d7; this FPU has no d16-d31).
        unsafe {
            core::arch::asm!(
                "2:",
                "ldr r1, [r4], #4",
                "ldr r2, [r5], #4",
                "mov r0, r8",
                "blx r9",
                "str r0, [r11], #4",
                "subs r10, r10, #1",
                "bne 2b",
                inout("r4") r.as_ptr() => _,
                inout("r5") y.as_ptr() => _,
                in("r8") state as *mut S,
                in("r9") step,
                inout("r10") STEPS => _,
                inout("r11") out.as_mut_ptr() => _,
                out("r0") _, out("r1") _, out("r2") _, out("r3") _, out("r12") _, out("lr") _,
                out("d0") _, out("d1") _, out("d2") _, out("d3") _,
                out("d4") _, out("d5") _, out("d6") _, out("d7") _,
            );
        }
    });
    ticks
}

/// The f32 form of [`timed_run_i32`], the same seven instructions a turn.
fn timed_run_f32<S>(
    state: &mut S,
    step: StepF32<S>,
    r: &[f32; STEPS],
    y: &[f32; STEPS],
    out: &mut [f32; STEPS],
) -> u32 {
    let (ticks, ()) = counter::ticks(|| {
        // SAFETY: as in timed_run_i32, with the inputs in s0, s1 and the output in s0.
        unsafe {
            core::arch::asm!(
                "2:",
                "vldmia r4!, {{s0}}",
                "vldmia r5!, {{s1}}",
                "mov r0, r8",
                "blx r9",
                "vstmia r11!, {{s0}}",
                "subs r10, r10, #1",
                "bne 2b",
                inout("r4") r.as_ptr() => _,
                inout("r5") y.as_ptr() => _,
                in("r8") state as *mut S,
                in("r9") step,
                inout("r10") STEPS => _,
                inout("r11") out.as_mut_ptr() => _,
                out("r0") _, out("r1") _, out("r2") _, out("r3") _, out("r12") _, out("lr") _,
                out("d0") _, out("d1") _, out("d2") _, out("d3") _,
                out("d4") _, out("d5") _, out("d6") _, out("d7") _,
            );
        }
    });
    ticks
}

/// An empty step: what the call and return cost, to subtract.
extern "C" fn empty_step_i32<S>(_state: &mut S, r: i32, _y: i32) -> i32 {
    r
}

/// The f32 form of [`empty_step_i32`].
extern "C" fn empty_step_f32<S>(_state: &mut S, r: f32, _y: f32) -> f32 {
    r
}

/// Exactly twenty instructions more than [`empty_step_i32`]: checks the method.
extern "C" fn known_step(_state: &mut (), r: i32, _y: i32) -> i32 {
    // SAFETY: no operands, no memory, no stack.
    unsafe {
        core::arch::asm!(
            "nop",
            "nop",
            "nop",
            "nop",
            "nop",
            "nop",
            "nop",
            "nop",
            "nop",
            "nop",
            "nop",
            "nop",
            "nop",
            "nop",
            "nop",
            "nop",
            "nop",
            "nop",
            "nop",
            "nop",
            options(nomem, nostack, preserves_flags),
        );
    }
    r
}

extern "C" fn section_q31(run: &mut scenario::SectionRun, r: i32, y: i32) -> i32 {
    run.step(r, y)
}

extern "C" fn section_f32(run: &mut scenario::SectionRunF32, r: f32, y: f32) -> f32 {
    run.step(r, y)
}

extern "C" fn delay_q31(run: &mut scenario::DelayRun, r: i32, y: i32) -> i32 {
    run.step(r, y)
}

extern "C" fn clamp_q31(run: &mut scenario::ClampRun, r: i32, y: i32) -> i32 {
    run.step(r, y)
}

extern "C" fn smith_q31(run: &mut scenario::SmithRunQ31, r: i32, y: i32) -> i32 {
    run.step_signal(r, y)
}

extern "C" fn smith_q31_phys(run: &mut scenario::SmithRunQ31, r: f32, y: f32) -> f32 {
    run.step(r, y)
}

extern "C" fn exact_q31(run: &mut scenario::ExactRunQ31, r: i32, y: i32) -> i32 {
    run.step_signal(r, y)
}

extern "C" fn smith_f32(run: &mut scenario::SmithRunF32, r: f32, y: f32) -> f32 {
    run.step(r, y)
}

/// Builds a run or ends the firmware with the reason.
fn or_exit<T, E: core::fmt::Display>(what: &str, r: Result<T, E>) -> T {
    match r {
        Ok(v) => v,
        Err(e) => {
            hprintln!("error {}: {}", what, e);
            finish(debug::EXIT_FAILURE)
        }
    }
}

/// Prints a run's counters.
fn report_status(name: &str, s: controller_core::controller::Status) {
    hprintln!(
        "status {} steps={} saturated={} rejected={}",
        name,
        s.steps,
        s.saturated,
        s.rejected
    );
}

/// Prints a cost line: ticks of a kernel and of the empty step over `STEPS`, and
/// the instructions per step they mean (the host test recomputes it from the ticks).
fn report_cost(name: &str, ticks: u32, empty_ticks: u32, cal: counter::Calibration) {
    let net = u64::from(ticks.saturating_sub(empty_ticks));
    let milli =
        net * u64::from(cal.instructions) * 1000 / (u64::from(cal.ticks.max(1)) * STEPS as u64);
    hprintln!(
        "cost {} ticks={} empty_ticks={} steps={} instructions_per_step={}.{:03}",
        name,
        ticks,
        empty_ticks,
        STEPS,
        milli / 1000,
        milli % 1000
    );
}

/// Prints a sequence as exact bit patterns.
fn report_outputs(name: &str, bits: impl Iterator<Item = u32>) {
    for (k, b) in bits.enumerate() {
        hprintln!("out {} {} {:08x}", name, k, b);
    }
}

/// Prints the blob the firmware runs, byte for byte (hex), so the host can check it.
fn report_blob() {
    let mut hex = [0u8; 2 * controller_core::blob::MAX_BLOB_LEN];
    let n = BLOB.len().min(controller_core::blob::MAX_BLOB_LEN);
    for (pair, b) in hex.chunks_exact_mut(2).zip(&BLOB[..n]) {
        pair[0] = HEX_DIGITS[usize::from(b >> 4)];
        pair[1] = HEX_DIGITS[usize::from(b & 0xf)];
    }
    hprintln!(
        "blob {}",
        core::str::from_utf8(&hex[..2 * n]).unwrap_or("?")
    );
}

/// Lower-case hex digits.
const HEX_DIGITS: &[u8; 16] = b"0123456789abcdef";

/// The coefficient blob `build.rs` placed in `OUT_DIR`.
static BLOB: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/coefficients.blob"));

/// The exact law's blob (`HINF_FIRMWARE_EXACT_BLOB`), empty when none was given.
static EXACT_BLOB: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/exact.blob"));

#[entry]
fn main() -> ! {
    let mut cp = cortex_m::Peripherals::take().expect("first and only take");
    counter::start(&mut cp.SYST);
    let cal = counter::calibrate();
    hprintln!(
        "calibration instructions={} ticks={}",
        cal.instructions,
        cal.ticks
    );

    report_blob();
    let set = or_exit("blob rejected", CoefficientSet::from_blob(BLOB));

    let (mut rq, mut yq) = ([0i32; STEPS], [0i32; STEPS]);
    scenario::inputs_q31(&set, &mut rq, &mut yq);
    let (mut rf, mut yf) = ([0f32; STEPS], [0f32; STEPS]);
    scenario::inputs_f32(&mut rf, &mut yf);
    let mut out = [0i32; STEPS];
    let mut out_f = [0f32; STEPS];

    let empty = timed_run_i32(&mut (), empty_step_i32, &rq, &yq, &mut out);
    let empty_f = timed_run_f32(&mut (), empty_step_f32, &rf, &yf, &mut out_f);
    let known = timed_run_i32(&mut (), known_step, &rq, &yq, &mut out);
    report_cost("known", known, empty, cal);

    let mut run = scenario::SectionRun::new(&set);
    let t = timed_run_i32(&mut run, section_q31, &rq, &yq, &mut out);
    report_outputs("section_q31", out.iter().map(|&u| u as u32));
    report_cost("section_q31", t, empty, cal);

    let (mut rs, mut ys) = ([0f32; STEPS], [0f32; STEPS]);
    scenario::finite_inputs_f32(&mut rs, &mut ys);
    let mut run = scenario::SectionRunF32::new(&set);
    let t = timed_run_f32(&mut run, section_f32, &rs, &ys, &mut out_f);
    report_outputs("section_f32", out_f.iter().map(|u| u.to_bits()));
    report_cost("section_f32", t, empty_f, cal);

    let mut run = scenario::DelayRun::new(&set);
    let t = timed_run_i32(&mut run, delay_q31, &rq, &yq, &mut out);
    report_cost("delay_line_q31", t, empty, cal);

    let mut run = scenario::ClampRun::new(&set);
    let t = timed_run_i32(&mut run, clamp_q31, &rq, &yq, &mut out);
    report_cost("clamp_q31", t, empty, cal);

    let mut run = or_exit("q31 smith", scenario::SmithRunQ31::new(&set));
    let t = timed_run_i32(&mut run, smith_q31, &rq, &yq, &mut out);
    report_outputs("smith_q31", out.iter().map(|&u| u as u32));
    report_status("smith_q31", run.status());
    report_cost("smith_q31", t, empty, cal);

    let mut run = or_exit("q31 smith", scenario::SmithRunQ31::new(&set));
    let t = timed_run_f32(&mut run, smith_q31_phys, &rf, &yf, &mut out_f);
    report_outputs("smith_q31_phys", out_f.iter().map(|u| u.to_bits()));
    report_status("smith_q31_phys", run.status());
    report_cost("smith_q31_phys", t, empty_f, cal);

    let mut run = or_exit("f32 smith", scenario::SmithRunF32::new(&set));
    let t = timed_run_f32(&mut run, smith_f32, &rf, &yf, &mut out_f);
    report_outputs("smith_f32", out_f.iter().map(|u| u.to_bits()));
    report_status("smith_f32", run.status());
    report_cost("smith_f32", t, empty_f, cal);

    if !EXACT_BLOB.is_empty() {
        let exact = or_exit("exact blob rejected", CoefficientSet::from_blob(EXACT_BLOB));
        scenario::inputs_q31(&exact, &mut rq, &mut yq);
        let mut run = or_exit("q31 exact", scenario::ExactRunQ31::new(&exact));
        let t = timed_run_i32(&mut run, exact_q31, &rq, &yq, &mut out);
        report_outputs("exact_q31", out.iter().map(|&u| u as u32));
        report_status("exact_q31", run.status());
        report_cost("exact_q31", t, empty, cal);
    }

    hprintln!("done");
    finish(debug::EXIT_SUCCESS)
}

/// Ends the QEMU run with `status` (semihosting exit); on hardware, sleeps.
fn finish(status: debug::ExitStatus) -> ! {
    debug::exit(status);
    loop {
        cortex_m::asm::wfi();
    }
}

#[exception]
unsafe fn HardFault(frame: &ExceptionFrame) -> ! {
    hprintln!("hard fault at pc={:#010x}", frame.pc());
    finish(debug::EXIT_FAILURE)
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    hprintln!("panic: {}", info);
    finish(debug::EXIT_FAILURE)
}
