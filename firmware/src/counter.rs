//! Instruction counting on QEMU's Cortex-M7.
//!
//! QEMU does not model the DWT cycle counter (it reads 0), but under
//! `-icount shift=0` virtual time advances by a fixed amount per executed
//! instruction, so SysTick, clocked from the core, counts instructions in
//! fixed units (about 40 a tick on mps2-an500). The unit is never assumed:
//! [`calibrate`] measures it with a loop of known length.

use cortex_m::peripheral::SYST;
use cortex_m::peripheral::syst::SystClkSource;

/// SysTick is a 24-bit down counter.
const SYSTICK_MASK: u32 = 0x00FF_FFFF;

/// Instructions in one turn of [`known_loop`]: eight `nop`, one `subs`, one `bne`.
pub const KNOWN_LOOP_INSTRUCTIONS_PER_TURN: u32 = 10;

/// Starts SysTick free-running from the core clock over its full 24-bit range.
pub fn start(syst: &mut SYST) {
    syst.disable_interrupt();
    syst.set_clock_source(SystClkSource::Core);
    syst.set_reload(SYSTICK_MASK);
    syst.clear_current();
    syst.enable_counter();
}

/// The current SysTick value.
#[inline(always)]
pub fn now() -> u32 {
    SYST::get_current()
}

/// Ticks from `start` to `end` of the down counter (one wrap at most).
#[inline(always)]
pub fn elapsed(start: u32, end: u32) -> u32 {
    start.wrapping_sub(end) & SYSTICK_MASK
}

/// A loop of exactly `turns` × [`KNOWN_LOOP_INSTRUCTIONS_PER_TURN`] instructions
/// (plus a constant entry cost that [`calibrate`] cancels). `turns` must be ≥ 1.
#[inline(never)]
pub fn known_loop(turns: u32) {
    // SAFETY: register-only arithmetic and a local branch; no memory, no stack.
    unsafe {
        core::arch::asm!(
            "2:",
            "nop", "nop", "nop", "nop", "nop", "nop", "nop", "nop",
            "subs {n}, {n}, #1",
            "bne 2b",
            n = inout(reg) turns.max(1) => _,
            options(nomem, nostack),
        );
    }
}

/// Ticks taken by `f`, measured with SysTick.
#[inline(always)]
pub fn ticks<R>(f: impl FnOnce() -> R) -> (u32, R) {
    let start = now();
    let r = f();
    let end = now();
    (elapsed(start, end), r)
}

/// The calibration: `instructions` known instructions took `ticks` SysTick ticks.
#[derive(Clone, Copy, Debug)]
pub struct Calibration {
    /// Instructions in the difference of the two known loops.
    pub instructions: u32,
    /// Ticks that difference took.
    pub ticks: u32,
}

/// Turns of the short and long known loops; their difference cancels the
/// fixed cost of the call and the counter reads.
const CALIBRATION_TURNS: (u32, u32) = (10_000, 110_000);

/// Measures the instructions per tick with two known loops.
pub fn calibrate() -> Calibration {
    let (short, ()) = ticks(|| known_loop(CALIBRATION_TURNS.0));
    let (long, ()) = ticks(|| known_loop(CALIBRATION_TURNS.1));
    Calibration {
        instructions: (CALIBRATION_TURNS.1 - CALIBRATION_TURNS.0)
            * KNOWN_LOOP_INSTRUCTIONS_PER_TURN,
        ticks: long - short,
    }
}
