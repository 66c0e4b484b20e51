//! `hinf synth FILE --export python|matlab`: the design as a script that
//! runs as it is and checks itself.
//!
//! Each script rebuilds the loop in the other tool from the numbers hinf
//! used — the plant with its delay as a Padé model of a stated order, the
//! weights, the noise model, the controller C0(s) — and exits non-zero
//! unless
//!
//! 1. the closed-loop poles of the design loop (C0 on the synthesis model
//!    G0, built by the tool from the plant, and for `pade` with the tool's
//!    own Padé model) match the ones hinf computed, within [`POLE_RTOL`];
//! 2. the mixed-sensitivity cost `|C/A0|·sqrt(|Wq·S|² + |Wr·M|²)` is flat at
//!    λ over 1e-4…1e4 rad/s within [`EQUALIZING_RTOL`] (the H∞ optimum is
//!    equalizing, so this checks λ, the weights and the controller together);
//! 3. for `smith`: the Smith structure `C = C0/(1 + C0·G0·(1 − e^(−sT2)))`
//!    with the plant's delay equal to the model delay (both Padé models of
//!    the stated order) has each of hinf's poles among its own, within
//!    [`SMITH_POLE_RTOL`].
//!
//! It then prints whether the real loop — the true delay T1 as a Padé model,
//! and the predictor with its model delay T2 — is stable. That last line is
//! about an approximation of the delay, so it is not checked (`hinf analyze`
//! decides with the exact delay).

mod exact;
mod matlab;
mod numbers;
mod python;

use hinf::design::{Design, Scenario};
use hinf::synthesis::Synthesis;

pub use exact::{exact_matlab_script, exact_python_script};
pub use matlab::matlab_script;
pub use python::python_script;

/// The Padé order of the delays in an exported script when `--pade-order`
/// is not given: [5/5] keeps the phase of e^(−jωT) to 1° up to ωT ≈ 9
/// rad, past the crossovers of the paper's loops (ωT ≈ 0.4…4 at T = 3 s),
/// and its coefficients, spread by (2n)!/n! ≈ 3e4, stay well inside f64.
pub const DEFAULT_EXPORT_PADE_ORDER: usize = 5;

/// Closed-loop poles of the design loop: the tool's, relative to
/// max(1, |p|), against hinf's. The two compute the roots of the same
/// polynomial A0·den + B0·num (of degree ≤ 14 for these designs) from
/// coefficients formed differently (for `pade`, with the tool's own Padé
/// model); they agree to 5e-11 or better on the shipped designs and the test
/// plants (python-control 0.10.2 and Octave 7.3's control 3.4.0), so 1e-6
/// is rounding's margin and far below any change of the design.
pub const POLE_RTOL: f64 = 1e-6;

/// The Smith structure's poles: each of hinf's must be within this of one
/// of them (relative to max(1, |p|)). Looser than [`POLE_RTOL`]: in the
/// interconnection the plant's poles appear three times (plant, model,
/// controller zeros) and the Padé poles twice, and a k-fold eigenvalue moves
/// by up to ε^(1/k) ≈ 6e-6 at k = 3 when its copies couple (measured: up to
/// 5.3e-7 for smith-robust, 1e-13 or better for the others).
pub const SMITH_POLE_RTOL: f64 = 1e-4;

/// The cost's flatness: max |J(ω)/λ − 1| over the grid. hinf certifies
/// 1e-8 (`EQUALIZING_TOL`) in its own arithmetic; the tool evaluates the
/// same rational functions from the printed coefficients (17 digits) and
/// loses a few digits more at the grid's ends (Wq = 1/s at 1e-4 rad/s,
/// Wr = k·s at 1e4 rad/s), so 1e-6.
pub const EQUALIZING_RTOL: f64 = 1e-6;

/// A pole of the real loop with |Re p| below this times max(1, |p|) is on
/// the imaginary axis (the loop is then marginal, not stable): hinf's
/// `AXIS_POLE_TOL`, the precision to which an integrator's pole is computed,
/// with room for the eigenvalues of the interconnection (the integrator of a
/// Smith predictor on an integrating plant comes out at about 1e-14).
pub const AXIS_RTOL: f64 = 1e-9;

/// The frequency grid of the equalizing check, log10(rad/s), and its points
/// (hinf's own check grid spans the same decades).
pub const EQUALIZING_DECADES: (f64, f64) = (-4.0, 4.0);
/// Points of the equalizing grid (100 a decade).
pub const EQUALIZING_POINTS: usize = 801;

/// What a script is made of: the design's numbers and hinf's results.
pub struct ExportModel<'a> {
    /// The design.
    pub design: &'a Design,
    /// Its synthesis.
    pub syn: &'a Synthesis,
    /// The order of the Padé models of the delays in the script.
    pub pade_order: usize,
}

impl ExportModel<'_> {
    /// The Padé order of the synthesis model (pade designs only).
    pub fn design_pade_order(&self) -> Option<usize> {
        match self.design.problem.scenario {
            Scenario::Pade { order, .. } => Some(order),
            _ => None,
        }
    }
}

/// How every MATLAB script ends: the failed checks on stderr and an error, or
/// `all checks passed`.
pub const MATLAB_VERDICT: &str = r#"
if ~isempty(failures)
  for i = 1:numel(failures)
    fprintf(2, 'FAILED: %s\n', failures{i});
  end
  error('hinf:export', '%d check(s) failed', numel(failures));
end
fprintf('all checks passed\n');
"#;

/// How every python script ends: the failed checks on stderr and exit status
/// 1, or `all checks passed`.
pub const PYTHON_VERDICT: &str = r#"
if failures:
    for f in failures:
        print(f"FAILED: {f}", file=sys.stderr)
    sys.exit(1)
print("all checks passed")
"#;

/// A coefficient list as both tools read it, `[a, b, c]`, with the digits
/// that round-trip (Rust's `{:?}` of f64: `1e-5`, `-0.0`, `3.0`).
pub fn list(c: &[f64]) -> String {
    let items: Vec<String> = c.iter().map(|x| format!("{x:?}")).collect();
    format!("[{}]", items.join(", "))
}
