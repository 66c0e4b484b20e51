//! The export scripts of an exact design (`scenario = "exact"`).
//!
//! The controller is `K = M̃/(1 + Π + e^(−sT)·R_d)`: two stable rational
//! parts and the finite-memory block `Π(s) = c·(sI − A)⁻¹·(b_start −
//! e^(−sT)·b)`. Neither tool gets Π as a system: its realisation
//! `C·e^(−AT)(sI − A)⁻¹B − e^(−sT)·C(sI − A)⁻¹B` is internally unstable
//! (A has eigenvalues in Re s > 0; only the difference is entire), so the
//! scripts evaluate it from its formula on jω. Each script exits non-zero
//! unless
//!
//! 1. M̃ and R_d, built as the tool's transfer functions, are stable;
//! 2. K(jω) from the structure equals hinf's at the check frequencies
//!    within [`K_RTOL`];
//! 3. the cost `|C/A|·sqrt(|Wq·S|² + |Wr·M|²)` on the real plant, delay
//!    exact, equals γ_exact within [`COST_RTOL`] on a grid.
//!
//! MATLAB also builds the whole structure with internal delays, Π as the
//! FIR of its sampled impulse response (`FIR_TAPS` trapezoid taps over the
//! window), and checks its frequency response against the same FIR sum
//! evaluated by hand. python-control has no delays: its script uses it for
//! the rational parts only, and runs its checks in plain Python (cmath), so
//! it runs without numpy; without python-control it says so and skips check 1.

use std::fmt::Write as _;

use num_complex::Complex64;

use super::{MATLAB_VERDICT, PYTHON_VERDICT, list};
use hinf::design::Design;
use hinf::synthesis::designed::ExactSynthesis;

/// K(jω) of the script against hinf's, relative. Both evaluate the same
/// formula, the script from the printed 17-digit numbers; the check
/// frequencies are at least [`EIGEN_CLEARANCE`] (relative to ‖A‖) from A's
/// eigenvalues, where the resolvent loses at most ~1e3·ε to cancellation,
/// so 1e-8 is rounding's margin.
pub const K_RTOL: f64 = 1e-8;

/// The cost against γ_exact: the issue's 1e-6 (hinf measures ~1e-8).
pub const COST_RTOL: f64 = 1e-6;

/// A frequency closer than this to an eigenvalue of A, relative to
/// max(1, ‖A‖₁), is left out of the scripts' grids: there the resolvent
/// form of the entire block Π is 0/0 (hinf switches to a mean over a circle).
pub const EIGEN_CLEARANCE: f64 = 1e-3;

/// The candidate check frequencies of K, rad/s: the paper's loops cross
/// over near 0.1…1 rad/s; the ends show the integrator and the roll-off.
pub const CHECK_OMEGAS: [f64; 9] = [1e-3, 1e-2, 0.05, 0.1, 0.3, 1.0, 3.0, 10.0, 100.0];

/// The cost grid: log10 rad/s ends and points a decade.
pub const COST_DECADES: (f64, f64) = (-3.0, 3.0);
/// Points a decade of the cost grid.
pub const COST_POINTS_PER_DECADE: usize = 20;

/// The FIR of the finite-memory block in the MATLAB structure: taps over
/// the window (trapezoid rule on its impulse response).
pub const FIR_TAPS: usize = 200;

/// The MATLAB structure against the FIR sum evaluated by hand: both are
/// the same finite sum of delayed gains, so rounding only.
pub const FIR_RTOL: f64 = 1e-8;

/// Frequencies of `candidates` clear of A's eigenvalues.
fn clear_of_eigenvalues(e: &ExactSynthesis, candidates: &[f64]) -> Vec<f64> {
    let fm = &e.controller.finite_memory;
    let norm =
        fm.a.column_iter()
            .map(|c| c.lp_norm(1))
            .fold(0.0, f64::max)
            .max(1.0);
    let eig = fm.a.clone().complex_eigenvalues();
    candidates
        .iter()
        .copied()
        .filter(|&w| {
            eig.iter()
                .all(|l| (Complex64::new(0.0, w) - l).norm() > EIGEN_CLEARANCE * norm)
        })
        .collect()
}

fn cost_grid(e: &ExactSynthesis) -> Vec<f64> {
    let (lo, hi) = COST_DECADES;
    let n = ((hi - lo) as usize) * COST_POINTS_PER_DECADE;
    let all: Vec<f64> = (0..=n)
        .map(|i| 10f64.powf(lo + (hi - lo) * i as f64 / n as f64))
        .collect();
    clear_of_eigenvalues(e, &all)
}

/// The shared numbers of both scripts, in `tool`'s syntax.
struct Numbers {
    text: String,
}

fn numbers(d: &Design, e: &ExactSynthesis, matlab: bool) -> Numbers {
    let p = &d.problem;
    let w = &p.weights;
    let k = &e.controller;
    let fm = &k.finite_memory;
    let (end, comment) = if matlab { (";", "%") } else { ("", "#") };
    let mat = |rows: Vec<Vec<f64>>| {
        let r: Vec<String> = rows.iter().map(|r| list(r)).collect();
        if matlab {
            format!(
                "[{}]",
                r.iter()
                    .map(|x| x.trim_matches(['[', ']']).to_string())
                    .collect::<Vec<_>>()
                    .join("; ")
            )
        } else {
            format!("[{}]", r.join(", "))
        }
    };
    let col = |v: Vec<f64>| {
        if matlab {
            format!("{}'", list(&v))
        } else {
            list(&v)
        }
    };
    let checks = clear_of_eigenvalues(e, &CHECK_OMEGAS);
    let k_hinf: Vec<Complex64> = checks.iter().map(|&w| k.response(w)).collect();
    let noise = p.noise.clone().unwrap_or_else(|| p.plant.den.clone());
    let taps: Vec<f64> = (0..=FIR_TAPS)
        .map(|i| fm.impulse(fm.delay * i as f64 / FIR_TAPS as f64))
        .collect();
    let mut s = String::new();
    let mut put = |name: &str, value: String, note: &str| {
        if note.is_empty() {
            let _ = writeln!(s, "{name} = {value}{end}");
        } else {
            let _ = writeln!(s, "{name} = {value}{end}  {comment} {note}");
        }
    };
    put("NAME", format!("'{}'", d.name), "the design");
    put(
        "B",
        list(&p.plant.num.to_desc()),
        "the real process G = B/A * e^(-s*DELAY), highest power first",
    );
    put("A", list(&p.plant.den.to_desc()), "");
    put("DELAY", format!("{:?}", p.plant.delay), "s, the true delay");
    put(
        "WQ_NUM",
        list(&w.s_num.to_desc()),
        "Wq = WQ_NUM/WQ_DEN on S",
    );
    put("WQ_DEN", list(&w.s_den.to_desc()), "");
    put(
        "WR_NUM",
        list(&w.m_num.to_desc()),
        "Wr = WR_NUM/WR_DEN on M = K*S",
    );
    put("WR_DEN", list(&w.m_den.to_desc()), "");
    put(
        "NOISE_NUM",
        list(&noise.to_desc()),
        "C of the noise model C/A (C = A without [noise])",
    );
    put(
        "GAMMA",
        format!("{:?}", e.gamma.value),
        "gamma_exact: the cost K attains",
    );
    put(
        "FWD_NUM",
        list(&k.forward.num.to_desc()),
        "M~, the forward rational part",
    );
    put("FWD_DEN", list(&k.forward.den.to_desc()), "");
    put(
        "RD_NUM",
        list(&k.delayed_feedback.num.to_desc()),
        "R_d, the rational part behind e^(-s*T) in the feedback",
    );
    put("RD_DEN", list(&k.delayed_feedback.den.to_desc()), "");
    put(
        "T",
        format!("{:?}", k.delay),
        "s, the controller's model delay",
    );
    put(
        "FM_A",
        mat(fm
            .a
            .row_iter()
            .map(|r| r.iter().copied().collect())
            .collect()),
        "Pi(s) = FM_C (sI - FM_A)^-1 (FM_B_START - e^(-s*FM_T) FM_B)",
    );
    put("FM_B", col(fm.b.iter().copied().collect()), "");
    put(
        "FM_B_START",
        col(fm.b_start.iter().copied().collect()),
        "e^(-A*T) b, bounded",
    );
    put(
        "FM_C",
        list(&fm.c.iter().copied().collect::<Vec<f64>>()),
        "",
    );
    put("FM_T", format!("{:?}", fm.delay), "s, the block's window");
    put(
        "FIR_H",
        list(&taps),
        &format!("its impulse response c e^(A(t-T)) b at t = FM_T*i/{FIR_TAPS}, i = 0..{FIR_TAPS}"),
    );
    put(
        "CHECK_OMEGAS",
        list(&checks),
        "rad/s, clear of FM_A's eigenvalues",
    );
    put(
        "K_HINF_RE",
        list(&k_hinf.iter().map(|z| z.re).collect::<Vec<_>>()),
        "hinf's K(j*omega) there",
    );
    put(
        "K_HINF_IM",
        list(&k_hinf.iter().map(|z| z.im).collect::<Vec<_>>()),
        "",
    );
    put("COST_OMEGAS", list(&cost_grid(e)), "rad/s, the cost grid");
    put(
        "K_RTOL",
        format!("{K_RTOL:?}"),
        "the same formula from the printed numbers: rounding's margin",
    );
    put(
        "COST_RTOL",
        format!("{COST_RTOL:?}"),
        "the issue's 1e-6 (hinf measures ~1e-8)",
    );
    put(
        "FIR_RTOL",
        format!("{FIR_RTOL:?}"),
        "MATLAB's structure against the same FIR sum",
    );
    Numbers { text: s }
}

/// The python script's checks, after the numbers.
const PYTHON_BODY: &str = r#"

def polyval(c, s):
    v = 0j
    for x in c:
        v = v * s + x
    return v


def solve(a, b):
    """(a)^-1 b by Gaussian elimination with partial pivoting (complex)."""
    n = len(b)
    m = [list(a[i]) + [b[i]] for i in range(n)]
    for k in range(n):
        p = max(range(k, n), key=lambda i: abs(m[i][k]))
        m[k], m[p] = m[p], m[k]
        for i in range(k + 1, n):
            f = m[i][k] / m[k][k]
            for j in range(k, n + 1):
                m[i][j] -= f * m[k][j]
    x = [0j] * n
    for i in reversed(range(n)):
        x[i] = (m[i][n] - sum(m[i][j] * x[j] for j in range(i + 1, n))) / m[i][i]
    return x


def finite_memory(s):
    n = len(FM_B)
    a = [[(s if i == j else 0.0) - FM_A[i][j] for j in range(n)] for i in range(n)]
    d = cmath.exp(-s * FM_T)
    x = solve(a, [FM_B_START[i] - d * FM_B[i] for i in range(n)])
    return sum(FM_C[i] * x[i] for i in range(n))


def controller(w):
    s = 1j * w
    loop = 1.0 + finite_memory(s) + cmath.exp(-s * T) * polyval(RD_NUM, s) / polyval(RD_DEN, s)
    return polyval(FWD_NUM, s) / polyval(FWD_DEN, s) / loop


def cost(w):
    s = 1j * w
    k = controller(w)
    g = polyval(B, s) / polyval(A, s) * cmath.exp(-s * DELAY)
    sens = 1.0 / (1.0 + g * k)
    wq = polyval(WQ_NUM, s) / polyval(WQ_DEN, s)
    wr = polyval(WR_NUM, s) / polyval(WR_DEN, s)
    noise = abs(polyval(NOISE_NUM, s) / polyval(A, s))
    return noise * (abs(wq * sens) ** 2 + abs(wr * k * sens) ** 2) ** 0.5


failures = []
print(f"design {NAME} (scenario exact): gamma_exact = {GAMMA!r}; K = M~/(1 + Pi + e^(-sT) R_d), T = {T!r} s")

# 1. The rational parts in python-control (it has no delays: Pi and e^(-sT) are
#    evaluated from their formulas below).
try:
    import control
except ImportError:
    print("python-control is not installed: the check of the rational parts' poles is skipped")
else:
    for label, num, den in (("M~", FWD_NUM, FWD_DEN), ("R_d", RD_NUM, RD_DEN)):
        poles = control.tf(num, den).poles()
        if any(p.real >= 0 for p in poles):
            failures.append(f"{label} has a pole in Re s >= 0: {poles}")
        else:
            print(f"{label}: stable, {len(poles)} poles (python-control)")

# 2. K(jw) from the structure against hinf's.
worst = 0.0
for w, re, im in zip(CHECK_OMEGAS, K_HINF_RE, K_HINF_IM):
    want = complex(re, im)
    worst = max(worst, abs(controller(w) - want) / abs(want))
if worst > K_RTOL:
    failures.append(f"K(jw) differs from hinf's by {worst:.3e} relative (tolerance {K_RTOL:g})")
else:
    print(f"K(jw) at {len(CHECK_OMEGAS)} frequencies: equal to hinf's within {worst:.1e}")

# 3. The cost on the real plant, delay exact, is gamma_exact at every w.
spread = max(abs(cost(w) / GAMMA - 1.0) for w in COST_OMEGAS)
if spread > COST_RTOL:
    failures.append(f"cost not flat at gamma_exact: max |J/gamma - 1| = {spread:.3e} (tolerance {COST_RTOL:g})")
else:
    print(f"cost on the real plant: |J(w)/gamma_exact - 1| <= {spread:.2e} at {len(COST_OMEGAS)} frequencies")
"#;

/// The `--export python` script of an exact design.
pub fn exact_python_script(d: &Design, e: &ExactSynthesis) -> String {
    let mut s = format!(
        "#!/usr/bin/env python3\n\"\"\"Design `{name}` (scenario exact), as `hinf synth --export python` wrote it.\n\n\
         The exact dead-time optimum K = M~/(1 + Pi + e^(-sT) R_d). python-control has no\n\
         delays, so it holds the rational parts M~ and R_d only; the finite-memory block Pi and\n\
         the delays are evaluated from their formulas in plain Python. Checks: the rational parts\n\
         are stable (with python-control), K(jw) equals hinf's, and the cost on the real plant\n\
         equals gamma_exact. Exit status 1 when a check fails. Run it as it is: python3 THIS_FILE.\n\"\"\"\n\
         import cmath\nimport sys\n\n",
        name = d.name
    );
    s += &numbers(d, e, false).text;
    s += PYTHON_BODY;
    s += PYTHON_VERDICT;
    s
}

/// The MATLAB script's checks, after the numbers.
const MATLAB_BODY: &str = r#"
is_octave = exist('OCTAVE_VERSION', 'builtin') ~= 0;
if is_octave
  pkg load control
end
failures = {};
fprintf('design %s (scenario exact): gamma_exact = %.17g; K = M~/(1 + Pi + e^(-sT) R_d), T = %g s\n', NAME, GAMMA, T);
n = numel(FM_B);
% Pi is not built as a system: C e^(-AT)(sI-A)^-1 B - e^(-sT) C (sI-A)^-1 B is internally
% unstable (FM_A has eigenvalues in Re s > 0); it is evaluated from its formula on jw.
Pi_jw = @(w) FM_C * ((1i*w*eye(n) - FM_A) \ (FM_B_START - exp(-1i*w*FM_T) * FM_B));
ratio = @(num, den, w) polyval(num, 1i*w) / polyval(den, 1i*w);
K_jw = @(w) ratio(FWD_NUM, FWD_DEN, w) / (1 + Pi_jw(w) + exp(-1i*w*T) * ratio(RD_NUM, RD_DEN, w));

% 1. The rational parts are stable.
Mt = tf(FWD_NUM, FWD_DEN);
Rd = tf(RD_NUM, RD_DEN);
if any(real(pole(Mt)) >= 0) || any(real(pole(Rd)) >= 0)
  failures{end+1} = 'a rational part has a pole in Re s >= 0';
else
  fprintf('M~ and R_d: stable\n');
end

% 2. K(jw) from the structure against hinf's.
K_HINF = K_HINF_RE + 1i * K_HINF_IM;
worst = 0;
for i = 1:numel(CHECK_OMEGAS)
  worst = max(worst, abs(K_jw(CHECK_OMEGAS(i)) - K_HINF(i)) / abs(K_HINF(i)));
end
if worst > K_RTOL
  failures{end+1} = sprintf('K(jw) differs from hinf''s by %.3e (tolerance %g)', worst, K_RTOL);
else
  fprintf('K(jw) at %d frequencies: equal to hinf''s within %.1e\n', numel(CHECK_OMEGAS), worst);
end

% 3. The cost on the real plant, delay exact, is gamma_exact at every w.
spread = 0;
for i = 1:numel(COST_OMEGAS)
  w = COST_OMEGAS(i);
  k = K_jw(w);
  sens = 1 / (1 + ratio(B, A, w) * exp(-1i*w*DELAY) * k);
  J = abs(ratio(NOISE_NUM, A, w)) * sqrt(abs(ratio(WQ_NUM, WQ_DEN, w) * sens)^2 + abs(ratio(WR_NUM, WR_DEN, w) * k * sens)^2);
  spread = max(spread, abs(J / GAMMA - 1));
end
if spread > COST_RTOL
  failures{end+1} = sprintf('cost not flat at gamma_exact: %.3e (tolerance %g)', spread, COST_RTOL);
else
  fprintf('cost on the real plant: |J/gamma_exact - 1| <= %.2e at %d frequencies\n', spread, numel(COST_OMEGAS));
end

% 4. MATLAB only: the whole structure with internal delays, Pi as the FIR of its
%    sampled impulse response (trapezoid weights), checked against the same FIR sum.
if is_octave
  fprintf('Octave has no internal delays: the structure with exp(-s*T) is not built\n');
else
  taps = numel(FIR_H) - 1;
  dt = FM_T / taps;
  wts = dt * ones(1, taps + 1); wts([1 end]) = dt / 2;
  s = tf('s');
  Pi_fir = ss(0);
  Pi_fir = Pi_fir + wts(1) * FIR_H(1);
  for i = 1:taps
    Pi_fir = Pi_fir + wts(i+1) * FIR_H(i+1) * exp(-s * i * dt);
  end
  K_ss = ss(Mt) * feedback(ss(1), Pi_fir + ss(Rd) * exp(-s * T));
  fir_jw = @(w) sum(wts .* FIR_H .* exp(-1i * w * (0:taps) * dt));
  K_fir = @(w) ratio(FWD_NUM, FWD_DEN, w) / (1 + fir_jw(w) + exp(-1i*w*T) * ratio(RD_NUM, RD_DEN, w));
  worst = 0; dev = 0;
  for i = 1:numel(CHECK_OMEGAS)
    w = CHECK_OMEGAS(i);
    got = freqresp(K_ss, w);
    worst = max(worst, abs(got - K_fir(w)) / abs(K_fir(w)));
    dev = max(dev, abs(got - K_HINF(i)) / abs(K_HINF(i)));
  end
  if worst > FIR_RTOL
    failures{end+1} = sprintf('the internal-delay structure differs from its FIR sum by %.3e', worst);
  else
    fprintf('structure with internal delays (Pi as a %d-tap FIR): matches its FIR sum within %.1e; the FIR''s K is %.2e from the exact K\n', taps + 1, worst, dev);
  end
end
"#;

/// The `--export matlab` script of an exact design.
pub fn exact_matlab_script(d: &Design, e: &ExactSynthesis) -> String {
    let mut s = format!(
        "% Design `{name}` (scenario exact), as `hinf synth --export matlab` wrote it.\n\
         % The exact dead-time optimum K = M~/(1 + Pi + e^(-sT) R_d) in MATLAB (Control System\n\
         % Toolbox) or GNU Octave (control package). Checks: the rational parts are stable, K(jw)\n\
         % from the structure equals hinf's, the cost on the real plant equals gamma_exact; MATLAB\n\
         % also builds the structure with internal delays (Pi as a sampled FIR). An error when a\n\
         % check fails (octave-cli THIS_FILE exits 1).\n",
        name = d.name
    );
    s += &numbers(d, e, true).text;
    s += MATLAB_BODY;
    s += MATLAB_VERDICT;
    s
}
