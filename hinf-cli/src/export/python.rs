//! The python-control (0.10) script of `--export python`.

use std::fmt::Write as _;

use super::numbers::{PYTHON, numbers};
use super::{ExportModel, PYTHON_VERDICT};

/// The checks and the loops, the same for every design (the numbers come
/// before it).
const BODY: &str = r#"

def pade(delay, order):
    """e^(-s*delay) as python-control's [order/order] Pade model."""
    if delay == 0.0:
        return control.tf([1.0], [1.0])
    return control.tf(*control.pade(delay, order))


def deviations(expected, got):
    """For each expected pole, its distance to the nearest of got over max(1, |p|)."""
    got = np.asarray(got, dtype=complex)
    return [float(np.min(np.abs(got - p))) / max(1.0, abs(p)) for p in expected]


def matched(expected, got, rtol):
    """Each expected pole within rtol * max(1, |p|) of one of got: the misses."""
    return [p for p, d in zip(expected, deviations(expected, got)) if d > rtol]


failures = []
G_RATIONAL = control.tf(B, A)
# The real process, its delay as a Pade model of order PADE_ORDER.
G = G_RATIONAL * pade(DELAY, PADE_ORDER)
# The synthesis model G0: B/A, or for scenario pade B/A times the Pade model
# of order DESIGN_PADE_ORDER (python-control's, built here, not hinf's).
G0 = G_RATIONAL if DESIGN_PADE_ORDER is None else G_RATIONAL * pade(DELAY, DESIGN_PADE_ORDER)
WQ = control.tf(WQ_NUM, WQ_DEN)  # weights S
WR = control.tf(WR_NUM, WR_DEN)  # weights M = C0*S (improper for k*s: evaluated on jw only)
C0 = control.tf(C0_NUM, C0_DEN)
print(f"design {NAME} (scenario {SCENARIO}): lambda = {LAMBDA!r} "
      f"(bounds {LAMBDA_LO!r} .. {LAMBDA_HI!r}); delays as Pade models of order {PADE_ORDER}")

# 1. The design loop's closed-loop poles against hinf's.
design_poles = control.feedback(G0 * C0, 1).poles()
missed = matched(SYNTH_POLES, design_poles, POLE_RTOL)
extra = len(design_poles) - len(SYNTH_POLES)
if missed or extra != 0:
    failures.append(f"design loop poles: {len(missed)} of hinf's not found within {POLE_RTOL:g} "
                    f"({missed}), {extra:+d} poles in number; python-control: {design_poles}")
else:
    print(f"design loop: its {len(design_poles)} closed-loop poles match hinf's within {POLE_RTOL:g} "
          f"(largest deviation {max(deviations(SYNTH_POLES, design_poles)):.1e})")

# 2. The H-inf optimum is equalizing: |C/A0| sqrt(|Wq S|^2 + |Wr M|^2) = lambda at every w.
w = np.logspace(*EQUALIZING_DECADES, EQUALIZING_POINTS)
s = 1j * w
sens = 1.0 / (1.0 + G0(s) * C0(s))
noise = np.polyval(NOISE_NUM, s) / np.polyval(NOISE_DEN, s)
cost = np.abs(noise) * np.sqrt(np.abs(WQ(s) * sens) ** 2 + np.abs(WR(s) * C0(s) * sens) ** 2)
spread = float(np.max(np.abs(cost / LAMBDA - 1.0)))
if spread > EQUALIZING_RTOL:
    worst = int(np.argmax(np.abs(cost / LAMBDA - 1.0)))
    failures.append(f"cost not flat at lambda: |J/lambda - 1| = {spread:.3e} at w = {w[worst]:.4g} "
                    f"rad/s (tolerance {EQUALIZING_RTOL:g})")
else:
    print(f"equalizing: |J(w)/lambda - 1| <= {spread:.2e} on 1e{EQUALIZING_DECADES[0]:g}.."
          f"1e{EQUALIZING_DECADES[1]:g} rad/s")

# 3. The real loop: the true delay as a Pade model, and for smith the predictor
#    C = C0/(1 + C0*G0*(1 - e^(-s*T2))) around it (state space: the Pade models make
#    the transfer-function algebra lose digits).
if MODEL_DELAY is not None:
    G0_SS, C0_SS = control.ss(G0), control.ss(C0)
    model = control.ss(pade(MODEL_DELAY, PADE_ORDER))
    predictor = control.feedback(C0_SS, G0_SS - G0_SS * model)
    # With the plant's delay equal to the model's, the loop's poles are the design
    # loop's, the plant's and the Pade models'.
    nominal = control.feedback(predictor * G0_SS * model, 1).poles()
    missed = matched(SYNTH_POLES, nominal, SMITH_POLE_RTOL)
    if missed:
        failures.append(f"Smith loop with T1 = T2: hinf's poles {missed} not among {nominal} "
                        f"(tolerance {SMITH_POLE_RTOL:g})")
    else:
        print(f"Smith structure, T1 = T2 = {MODEL_DELAY!r} s: hinf's poles are among its "
              f"{len(nominal)} within {SMITH_POLE_RTOL:g} "
              f"(largest deviation {max(deviations(SYNTH_POLES, nominal)):.1e})")
    real = control.feedback(predictor * G0_SS * control.ss(pade(DELAY, PADE_ORDER)), 1).poles()
else:
    real = control.feedback(C0 * G, 1).poles()
worst = float(np.max(np.real(real)))
axis = [AXIS_RTOL * max(1.0, abs(p)) for p in real]
if any(p.real > a for p, a in zip(real, axis)):
    verdict = "UNSTABLE"
elif any(abs(p.real) <= a for p, a in zip(real, axis)):
    verdict = ("MARGINAL: poles on the imaginary axis (a Smith predictor on an integrating plant "
               "keeps the plant's pole at s = 0 in the loop)")
else:
    verdict = "stable"
print(f"real loop, T1 = {DELAY!r} s as a Pade model of order {PADE_ORDER}: {verdict} "
      f"(largest Re of {len(real)} poles {worst:.4g}; not checked: hinf analyze decides with the exact delay)")
"#;

/// The script: a header naming the design, the numbers, [`BODY`], the verdict.
pub fn python_script(m: &ExportModel) -> String {
    let d = m.design;
    let p = &d.problem;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "#!/usr/bin/env python3\n\"\"\"Design `{name}` (scenario {scenario}), as `hinf synth --export python` wrote it.\n\n\
         Rebuilds the loop in python-control 0.10 (numpy, scipy; no slycot needed) and\n\
         checks it against hinf: the design loop's closed-loop poles, the equalizing cost\n\
         at lambda, and for a Smith design the poles of the Smith structure. Exit status 1\n\
         when a check fails. Run it as it is: python3 THIS_FILE.\n\"\"\"\n\
         import sys\n\nimport numpy as np\nimport control\n",
        name = d.name,
        scenario = p.scenario_name()
    );
    let _ = writeln!(s, "NAME = {:?}\nSCENARIO = {:?}", d.name, p.scenario_name());
    s += &numbers(m, &PYTHON);
    s += BODY;
    s += PYTHON_VERDICT;
    s
}
