//! The MATLAB / GNU Octave script of `--export matlab`.
//!
//! MATLAB (Control System Toolbox) models the delay with `tf(…,
//! 'InputDelay', T)` and approximates it with `pade`. GNU Octave's control
//! package (3.4) has neither — no delay property, no `pade` — so under
//! Octave the script forms the same [n/n] Padé approximant from its closed
//! form. Everything else (`tf`, `ss`, `feedback`, `pole`, `polyval`) is
//! common to both; the script runs unchanged in either.

use std::fmt::Write as _;

use super::numbers::{MATLAB, numbers};
use super::{ExportModel, MATLAB_VERDICT};

/// The checks and the loops, the same for every design. Anonymous functions
/// only: a script's local functions go at its end in MATLAB and before their
/// use in Octave.
const BODY: &str = r#"
is_octave = exist('OCTAVE_VERSION', 'builtin') ~= 0;
if is_octave
  pkg load control
end
% The [n/n] Pade approximant of e^(-sT) in closed form, highest power first:
% P(s) = sum_k c_k (sT)^k, c_k = (2n-k)! n! / ((2n)! k! (n-k)!); e^(-sT) ~ P(-s)/P(s).
pade_c = @(n) factorial(2*n - (0:n)) .* factorial(n) ./ (factorial(2*n) .* factorial(0:n) .* factorial(n - (0:n)));
pade_tf = @(T, n) tf(fliplr(pade_c(n) .* (-T).^(0:n)), fliplr(pade_c(n) .* T.^(0:n)));
if is_octave
  % Octave's control package has no 'InputDelay' and no pade: the closed form.
  delay_model = @(T, n) pade_tf(T, n);
else
  delay_model = @(T, n) pade(tf(1, 1, 'InputDelay', T), n);
end
no_delay = @(T, n) tf(1, 1);
if DELAY == 0
  real_delay = no_delay;
else
  real_delay = delay_model;
end
deviations = @(expected, got) arrayfun(@(p) min(abs(got - p)) / max(1, abs(p)), expected);
matched = @(expected, got, rtol) expected(deviations(expected, got) > rtol);

failures = {};
G_RATIONAL = tf(B, A);
if is_octave
  G = G_RATIONAL * real_delay(DELAY, PADE_ORDER);
else
  % The real process with its delay, then as a Pade model of order PADE_ORDER.
  G = pade(tf(B, A, 'InputDelay', DELAY), PADE_ORDER);
end
% The synthesis model G0: B/A, or for scenario pade B/A times the Pade model of
% order DESIGN_PADE_ORDER (the tool's, built here, not hinf's).
if isempty(DESIGN_PADE_ORDER)
  G0 = G_RATIONAL;
else
  G0 = G_RATIONAL * real_delay(DELAY, DESIGN_PADE_ORDER);
end
C0 = tf(C0_NUM, C0_DEN);
fprintf('design %s (scenario %s): lambda = %.17g (bounds %.17g .. %.17g); delays as Pade models of order %d\n', ...
        NAME, SCENARIO, LAMBDA, LAMBDA_LO, LAMBDA_HI, PADE_ORDER);

% 1. The design loop's closed-loop poles against hinf's.
design_poles = pole(feedback(G0 * C0, 1));
missed = matched(SYNTH_POLES, design_poles, POLE_RTOL);
extra = numel(design_poles) - numel(SYNTH_POLES);
if ~isempty(missed) || extra ~= 0
  failures{end + 1} = sprintf('design loop poles: %d of hinf''s not found within %g, %+d poles in number', ...
                              numel(missed), POLE_RTOL, extra);
else
  fprintf('design loop: its %d closed-loop poles match hinf''s within %g (largest deviation %.1e)\n', ...
          numel(design_poles), POLE_RTOL, max(deviations(SYNTH_POLES, design_poles)));
end

% 2. The H-inf optimum is equalizing: |C/A0| sqrt(|Wq S|^2 + |Wr M|^2) = lambda at every w.
w = logspace(EQUALIZING_DECADES(1), EQUALIZING_DECADES(2), EQUALIZING_POINTS);
s = 1i * w;
[g0n, g0d] = tfdata(G0, 'v');
ev = @(num, den) polyval(num, s) ./ polyval(den, s);
sens = 1 ./ (1 + ev(g0n, g0d) .* ev(C0_NUM, C0_DEN));
cost = abs(ev(NOISE_NUM, NOISE_DEN)) .* sqrt(abs(ev(WQ_NUM, WQ_DEN) .* sens).^2 ...
       + abs(ev(WR_NUM, WR_DEN) .* ev(C0_NUM, C0_DEN) .* sens).^2);
spread = max(abs(cost / LAMBDA - 1));
if spread > EQUALIZING_RTOL
  failures{end + 1} = sprintf('cost not flat at lambda: |J/lambda - 1| = %.3e (tolerance %g)', spread, EQUALIZING_RTOL);
else
  fprintf('equalizing: |J(w)/lambda - 1| <= %.2e on 1e%g..1e%g rad/s\n', spread, EQUALIZING_DECADES(1), EQUALIZING_DECADES(2));
end

% 3. The real loop: the true delay as a Pade model, and for smith the predictor
%    C = C0/(1 + C0*G0*(1 - e^(-s*T2))) around it (state space).
if ~isempty(MODEL_DELAY)
  if MODEL_DELAY == 0
    model = ss(no_delay(0, PADE_ORDER));
  else
    model = ss(delay_model(MODEL_DELAY, PADE_ORDER));
  end
  G0_SS = ss(G0);
  predictor = feedback(ss(C0), G0_SS - G0_SS * model);
  nominal = pole(feedback(predictor * G0_SS * model, 1));
  missed = matched(SYNTH_POLES, nominal, SMITH_POLE_RTOL);
  if ~isempty(missed)
    failures{end + 1} = sprintf('Smith loop with T1 = T2: %d of hinf''s poles not among its own (tolerance %g)', ...
                                numel(missed), SMITH_POLE_RTOL);
  else
    fprintf('Smith structure, T1 = T2 = %.17g s: hinf''s poles are among its %d within %g (largest deviation %.1e)\n', ...
            MODEL_DELAY, numel(nominal), SMITH_POLE_RTOL, max(deviations(SYNTH_POLES, nominal)));
  end
  real_poles = pole(feedback(predictor * G0_SS * ss(real_delay(DELAY, PADE_ORDER)), 1));
else
  real_poles = pole(feedback(C0 * G, 1));
end
worst = max(real(real_poles));
axis = AXIS_RTOL * max(1, abs(real_poles));
if any(real(real_poles) > axis)
  verdict = 'UNSTABLE';
elseif any(abs(real(real_poles)) <= axis)
  verdict = 'MARGINAL: poles on the imaginary axis (a Smith predictor on an integrating plant keeps the plant''s pole at s = 0 in the loop)';
else
  verdict = 'stable';
end
fprintf('real loop, T1 = %.17g s as a Pade model of order %d: %s (largest Re of %d poles %.4g; not checked: hinf analyze decides with the exact delay)\n', ...
        DELAY, PADE_ORDER, verdict, numel(real_poles), worst);
"#;

/// The script: a header naming the design, the numbers, [`BODY`], the verdict.
pub fn matlab_script(m: &ExportModel) -> String {
    let d = m.design;
    let p = &d.problem;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "% Design `{name}` (scenario {scenario}), as `hinf synth --export matlab` wrote it.\n\
         % Rebuilds the loop in MATLAB (Control System Toolbox) or GNU Octave (control package)\n\
         % and checks it against hinf: the design loop's closed-loop poles, the equalizing cost at\n\
         % lambda, and for a Smith design the poles of the Smith structure; an error when a check\n\
         % fails (octave-cli THIS_FILE exits 1). Octave has no delays: the Pade models are formed here.",
        name = d.name,
        scenario = p.scenario_name()
    );
    let _ = writeln!(
        s,
        "NAME = '{}';\nSCENARIO = '{}';",
        d.name,
        p.scenario_name()
    );
    s += &numbers(m, &MATLAB);
    s += BODY;
    s += MATLAB_VERDICT;
    s
}
