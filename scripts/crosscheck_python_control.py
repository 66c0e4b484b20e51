#!/usr/bin/env python3
"""Independent cross-check of `hinf synth` against python-control's mixsyn.

What it checks
--------------
The project solves, by Grimble's polynomial method, the stacked
mixed-sensitivity problem (paper section 4, C/A = 1)

    lambda_opt = min over stabilising C0 of  || [Wq*S ; Wr*M] ||_inf,
    S = 1/(1 + G*C0),  M = C0*S  (the paper's *control* sensitivity),

exactly, with Wq = 1/s (a pole on the jw axis) and Wr = k*s or k*(1 + (pi/3)s)
(improper). A state-space solver (python-control `mixsyn` -> slycot SB10AD,
Glover-Doyle with gamma iteration) needs proper weights without jw-axis poles,
so this script regularises them by eps:

    Wq_eps = Bq / Aq(s) with every jw-axis root r of Aq moved to r - eps
             (here 1/s -> 1/(s + eps)),
    Wr_eps = Br / (Ar * (eps*s + 1)^d), d = deg Br - deg Ar (here k*s/(eps*s + 1)),

and calls mixsyn(G, w1=Wq_eps, w2=Wr_eps) (w2 weights K*S = M). G is the
synthesis model: B/A for the `neglect` and `smith` scenarios, and
B*P(-s)/(A*P(s)) for `pade`, with P the Pade denominator of the design's
`pade_order` (or --pade-order) from python-control's own `control.pade`
(normalised to P(0) = 1 as hinf forms it). A design with a `[noise]` C(s)
weights both terms by C/A (A the plant's denominator, in every scenario: the
Pade synthesis carries the same C*P over A*P): it is folded into Wq and Wr,
its jw-axis poles regularised as Aq's. An M weight given by its form,
`m = { form = "ks" | "pade", k }`, is expanded here (k*s, k*(1 + (pi/T)s)).

For every design and every eps it reports gamma(eps) and its relative
difference from the project's lambda, a Richardson extrapolation of the two
smallest eps (gamma(eps) - lambda is O(eps)), and two consistency checks that
do not depend on which controller the solvers picked:

  * J_eps(C0): the eps-weighted cost of the *project's* controller, evaluated
    on a dense log grid. C0 stabilises the same G, so gamma(eps) <= J_eps(C0)
    must hold (up to SB10AD's gamma tolerance), and J_eps(C0) -> lambda.
  * J_eps(K): the same grid cost of mixsyn's own controller, which should sit
    just above gamma(eps) (printed, not checked: at eps <= 1e-5 SB10AD's
    near-singular controller, taken to a transfer function, can drift up to
    ~1e-2 above). ||CL||_inf of mixsyn's closed-loop
    realisation (slycot AB13DD) is printed too, but it is not reliable here:
    near the optimum SB10AD's central controller has a pole near -1e9 and
    AB13DD can then misjudge the peak (fig6-k5, eps = 1e-2: AB13DD says
    +8.8 % above gamma at w = 0, while the grid cost of the same K is at
    gamma to 1.5e-5).

The controllers' frequency responses are compared at a few frequencies for
information only: SB10AD returns a (near-optimal) central controller at
gamma(eps)*(1 + tol), of full order (states of G + weights), and H-inf
optimal controllers are not unique in general, so differences there are not
a defect of either side. Below about eps rad/s they must differ: the
regularised controller has a pole at -eps instead of the integrator.

Finally it times mixsyn on design (i) k = 50 at eps = 1e-3 with timeit
(median of 20 runs; also hinfsyn alone, and for context SB10AD bisecting from
gamma0 = 100 and a single suboptimal SB10AD solve), and in the same session
runs `hinf bench synth designs/fig5-k50.toml --json` for the project's median.

How to run
----------
    cargo build --release -p hinf-cli
    pip install control slycot && python3 scripts/crosscheck_python_control.py

Options: design files by path (default designs/*.toml; a bare name such as
fig5-k50 means designs/fig5-k50.toml), --pade-order N (the Pade order of every
`pade` design, on both sides: hinf synthesises a copy of the file with that
order), --hinf PATH (default target/release/hinf), --eps 1e-2,1e-3,1e-4,
--no-timing, --runs N (timeit runs, default 20).
A design mixsyn's solver refuses (an integrating plant: its jw-axis pole
stays in G) is reported NOT CHECKED, not as a disagreement.
Exit status 1 if any design disagrees (gamma(eps) not monotonically closing
on lambda, extrapolation off by more than EXTRAP_RTOL, gamma(eps) above the
cost of the project's controller, or mixsyn's K not stabilising). Run from the repository
root or anywhere (paths are resolved from this file's location).
OpenBLAS is pinned to one thread (hinf is single-threaded; 2-core machine).
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import re  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import timeit  # noqa: E402
import tomllib  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import control as ct  # noqa: E402

REPO = Path(__file__).resolve().parent.parent


# A root of Aq with |Re| below this is on the jw axis (the paper's Aq = s is
# exactly 0; this only guards rounding in designs written with decimals).
AXIS_ROOT_TOL = 1e-12
# Dense grid for J_eps(C0): 1e-7 .. 1e7 rad/s covers the corner at eps down
# to 1e-6 and the roll-off corner 1/eps; 20000 points, log spaced, then the
# max is refined on a fine linear grid between its two neighbours.
GRID_DECADES = (-7.0, 7.0)
GRID_POINTS = 20000
# Frequencies (rad/s) at which the controllers are compared.
COMPARE_OMEGA = [0.01, 0.1, 1.0, 10.0]
# Relative slack for "gamma(eps) <= J_eps(C0)": SB10AD's gamma tolerance
# (default sqrt(machine eps) ~ 1.5e-8) plus the grid error of the sup.
CONSISTENCY_RTOL = 1e-5
# Bound on |extrapolated gamma / lambda - 1|. The linear extrapolation leaves
# the O(eps^2) remainder: about 2e-6 for eps = 1e-3, 1e-4 on these designs
# (1e-8 for 1e-4, 1e-5), so 1e-4 flags a real disagreement, not rounding.
EXTRAP_RTOL = 1e-4


def design_path(arg):
    """A design file by path, or a bare name in designs/."""
    p = Path(arg)
    if p.suffix != ".toml" and not p.exists():
        p = REPO / "designs" / f"{arg}.toml"
    return p


def load_design(path):
    with open(path, "rb") as f:
        return tomllib.load(f)


def with_pade_order(path, d, order, tmp):
    """The design file itself, or for a `pade` design and an order a copy with
    `pade_order = order` (written into tmp), and the parsed design."""
    if order is None or d["design"]["scenario"] != "pade":
        return path, d
    text = path.read_text()
    if re.search(r"\bpade_order\s*=", text):
        text = re.sub(r"\bpade_order\s*=\s*\d+", f"pade_order = {order}", text)
    else:
        # After the scenario: inside an inline table, or on a line of its own.
        def add(m):
            line = m.group(0)
            sep = ", " if "{" in text[text.rfind("\n", 0, m.start()) + 1:m.start()] else "\n"
            return f"{line}{sep}pade_order = {order}"
        text = re.sub(r"scenario\s*=\s*\"pade\"", add, text, count=1)
    out = Path(tmp) / path.name
    out.write_text(text)
    d = load_design(out)
    if d["design"].get("pade_order") != order:
        raise ValueError(f"{path}: could not set pade_order = {order}")
    return out, d


def pade_polys(delay, order):
    """control.pade's [n/n] model as (P(-s), P(s)), P(0) = 1 as hinf scales it."""
    if delay == 0.0:
        return np.array([1.0]), np.array([1.0])
    num, den = ct.pade(delay, order)
    num, den = np.array(num, float), np.array(den, float)
    return num / den[-1], den / den[-1]


def synthesis_model(d):
    """The delay-free model the synthesis sees, num/den highest power first."""
    num = np.array(d["plant"]["num"], float)
    den = np.array(d["plant"]["den"], float)
    scenario = d["design"]["scenario"]
    if scenario in ("neglect", "smith"):
        return num, den
    if scenario == "pade":
        p_neg, p_pos = pade_polys(d["plant"]["delay"], d["design"].get("pade_order", 1))
        return np.polymul(num, p_neg), np.polymul(den, p_pos)
    raise ValueError(f"unknown scenario {scenario!r}")


def m_weight(d):
    """(m_num, m_den): the lists, or the form m = { form, k } expanded."""
    w = d["weights"]
    if "m" in w:
        k, form = float(w["m"]["k"]), w["m"]["form"]
        if form == "ks":
            return np.array([k, 0.0]), np.array([1.0])
        if form == "pade":
            return np.array([k * math.pi / d["plant"]["delay"], k]), np.array([1.0])
        raise ValueError(f"unknown M weight form {form!r}")
    return np.array(w["m_num"], float), np.array(w["m_den"], float)


def noise_model(d, g):
    """C/A as (num, den): the process's disturbance model, C over the plant's A in
    every scenario (hinf's Pade synthesis carries the same C*P over A*P); 1 without
    [noise]."""
    if "noise" not in d:
        return np.array([1.0]), np.array([1.0])
    return np.array(d["noise"]["num"], float), np.array(d["plant"]["den"], float)


def shift_axis_roots(den, eps):
    """den with every jw-axis root r moved to r - eps."""
    den = np.trim_zeros(np.array(den, float), "f")
    if len(den) == 1:
        return den
    roots = np.roots(den)
    shifted = np.array([r - eps if abs(r.real) < AXIS_ROOT_TOL else r for r in roots])
    return np.real(den[0] * np.poly(shifted))


def regularised_weights(d, g, eps):
    """Wq_eps and Wr_eps as (num, den) pairs, highest power first, with C/A folded in."""
    w = d["weights"]
    c_num, c_den = noise_model(d, g)
    sq_num = np.polymul(np.array(w["s_num"], float), c_num)
    sq_den_eps = shift_axis_roots(np.polymul(np.array(w["s_den"], float), c_den), eps)
    m_num, m_den = m_weight(d)
    m_num = np.polymul(np.trim_zeros(m_num, "f"), c_num)
    m_den = shift_axis_roots(np.polymul(np.trim_zeros(m_den, "f"), c_den), eps)
    excess = len(np.trim_zeros(m_num, "f")) - len(m_den)
    m_den_eps = m_den
    for _ in range(max(excess, 0)):
        m_den_eps = np.polymul(m_den_eps, [eps, 1.0])
    return (sq_num, sq_den_eps), (m_num, m_den_eps)


def exact_weights(d, g):
    w = d["weights"]
    c_num, c_den = noise_model(d, g)
    m_num, m_den = m_weight(d)
    return (np.polymul(np.array(w["s_num"], float), c_num),
            np.polymul(np.array(w["s_den"], float), c_den)), (
        np.polymul(m_num, c_num), np.polymul(m_den, c_den))


def hinf_synth(hinf, path):
    out = subprocess.run(
        [hinf, "synth", str(path), "--json"],
        check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def freq(num, den, s):
    return np.polyval(num, s) / np.polyval(den, s)


def cost_on_grid(g, c, wq, wr, omega):
    """sqrt(|Wq S|^2 + |Wr M|^2) on omega, with S = 1/(1+GC), M = C S."""
    s = 1j * omega
    gv, cv = freq(*g, s), freq(*c, s)
    sens = 1.0 / (1.0 + gv * cv)
    return np.sqrt(np.abs(freq(*wq, s) * sens) ** 2 + np.abs(freq(*wr, s) * cv * sens) ** 2)


def sup_cost(g, c, wq, wr):
    omega = np.logspace(*GRID_DECADES, GRID_POINTS)
    x = cost_on_grid(g, c, wq, wr, omega)
    i = int(np.argmax(x))
    # Polish the max on a fine local grid between the neighbours.
    lo, hi = omega[max(i - 1, 0)], omega[min(i + 1, len(omega) - 1)]
    fine = np.linspace(lo, hi, 2001)
    return float(max(x[i], cost_on_grid(g, c, wq, wr, fine).max()))


def closed_loop_stable(g, c):
    char = np.polyadd(np.polymul(g[1], c[1]), np.polymul(g[0], c[0]))
    return bool(np.all(np.roots(char).real < 0))


def mixsyn_eps(g, wq, wr):
    G = ct.tf(*g)
    K, cl, (gam, rcond) = ct.mixsyn(G, ct.tf(*wq), ct.tf(*wr), None)
    return K, cl, gam, rcond


def controller_tf(K):
    """mixsyn's K as (num, den); mixsyn's loop is u = K*e, e = r - G*u."""
    kt = ct.ss2tf(K)
    return np.array(kt.num[0][0], float), np.array(kt.den[0][0], float)


def check_design(hinf, path, eps_list, pade_order, tmp):
    path, d = with_pade_order(path, load_design(path), pade_order, tmp)
    name = d["name"]
    proj = hinf_synth(hinf, path)
    lam = proj["lambda"]
    c0 = (np.array(proj["controller"]["num"]), np.array(proj["controller"]["den"]))
    g = synthesis_model(d)
    wq_x, wr_x = exact_weights(d, g)
    rows = []
    for eps in eps_list:
        wq, wr = regularised_weights(d, g, eps)
        K, cl, gam, rcond = mixsyn_eps(g, wq, wr)
        k = controller_tf(K)
        cl_norm = float(ct.linfnorm(cl)[0])
        j_c0 = sup_cost(g, c0, wq, wr)
        j_k = sup_cost(g, k, wq, wr)
        rows.append(dict(
            eps=eps, gamma=float(gam), rel=float(gam / lam - 1.0), rcond=[float(r) for r in rcond],
            cl_norm=cl_norm, j_c0=j_c0, j_k=j_k, j_c0_rel=j_c0 / lam - 1.0,
            k_stable=closed_loop_stable(g, k), k=k,
            k_states=K.nstates,
        ))
    # gamma(eps) = lambda + c*eps + O(eps^2): extrapolate the two smallest eps.
    e1, e2 = rows[-2], rows[-1]
    r = e1["eps"] / e2["eps"]
    extrap = (r * e2["gamma"] - e1["gamma"]) / (r - 1.0)
    j_exact = sup_cost(g, c0, wq_x, wr_x)
    rels = [abs(row["rel"]) for row in rows]
    ok = (all(a > b for a, b in zip(rels, rels[1:]))
          and abs(extrap / lam - 1.0) < EXTRAP_RTOL
          and all(row["gamma"] <= row["j_c0"] * (1 + CONSISTENCY_RTOL) for row in rows)
          and all(row["k_stable"] for row in rows))
    scenario = d["design"]["scenario"]
    if scenario == "pade":
        scenario += f", order {d['design'].get('pade_order', 1)}"
    return dict(ok=ok, name=name, scenario=scenario, lam=lam,
                lam_lo=proj["lambda_lo"], generic=proj.get("generic"), c0=c0,
                rows=rows, extrap=extrap, extrap_rel=extrap / lam - 1.0,
                j_exact=j_exact, c0_stable=closed_loop_stable(g, c0))


def print_design(res):
    print(f"\n## {res['name']} ({res['scenario']})  lambda = {res['lam']:.10g}"
          f"  lambda_lo = {res['lam_lo']:.10g}  generic = {res['generic']}")
    print(f"   project C0 closes a stable loop on G: {res['c0_stable']};"
          f" exact-weight cost of C0 on grid: {res['j_exact']:.10g}"
          f" (rel {res['j_exact'] / res['lam'] - 1:+.2e})")
    print("   eps      gamma(eps)      rel.diff     J_eps(C0) rel   gamma<=J_eps(C0)  "
          "J_eps(K)/gamma-1  AB13DD/gamma-1  K stab  rcond(X,Y)")
    for row in res["rows"]:
        ok = row["gamma"] <= row["j_c0"] * (1 + CONSISTENCY_RTOL)
        cl_rel = row["cl_norm"] / row["gamma"] - 1
        k_rel = row["j_k"] / row["gamma"] - 1
        print(f"   {row['eps']:<8.0e} {row['gamma']:<15.10g} {row['rel']:+.3e}   "
              f"{row['j_c0_rel']:+.3e}      {str(ok):<17} {k_rel:+.2e}         "
              f"{cl_rel:+.2e}       {str(row['k_stable']):<7} "
              f"{row['rcond'][2]:.1e},{row['rcond'][3]:.1e}")
    print(f"   Richardson (last two eps): {res['extrap']:.10g}  rel {res['extrap_rel']:+.2e}")
    print(f"   verdict: {'PASS' if res['ok'] else 'FAIL'} (gamma(eps) -> lambda monotonically, "
          f"|extrapolated rel| < {EXTRAP_RTOL:g}, gamma(eps) <= J_eps(C0), mixsyn K stabilises)")
    row = res["rows"][-1]
    print(f"   controllers at eps = {row['eps']:.0e} (mixsyn K has {row['k_states']} states;"
          " informative only):")
    for w in COMPARE_OMEGA:
        kc, pc = freq(*row["k"], 1j * w), freq(*res["c0"], 1j * w)
        print(f"     w = {w:<6g} |C0| = {abs(pc):<11.6g} |K| = {abs(kc):<11.6g} "
              f"|K/C0 - 1| = {abs(kc / pc - 1):.2e}  "
              f"phase C0 = {np.degrees(np.angle(pc)):8.3f} deg, K = {np.degrees(np.angle(kc)):8.3f} deg")


def timing(hinf, runs):
    import slycot
    d = load_design(REPO / "designs" / "fig5-k50.toml")
    g = synthesis_model(d)
    wq, wr = regularised_weights(d, g, 1e-3)
    G, Wq, Wr = ct.tf(*g), ct.tf(*wq), ct.tf(*wr)
    P = ct.augw(G, Wq, Wr, None)
    n, m, p = P.A.shape[0], P.B.shape[1], P.C.shape[0]
    gam = ct.hinfsyn(P, 1, 1)[2]

    def sb10ad(gamma0, job):
        return lambda: slycot.sb10ad(n, m, p, 1, 1, gamma0, P.A, P.B, P.C, P.D, job=job)

    cases = [
        ("mixsyn (augw + hinfsyn), the user-facing call", lambda: ct.mixsyn(G, Wq, Wr, None)),
        ("hinfsyn alone (SB10AD job 3 from gamma0 = 1e100)", lambda: ct.hinfsyn(P, 1, 1)),
        # Context only: hinfsyn hard-codes gamma0 = 1e100, so most of its
        # bisection steps are spent coming down from there.
        ("SB10AD job 1 (bisection) from gamma0 = 100", sb10ad(100.0, 1)),
        ("SB10AD job 4 (one suboptimal solve at 1.001*gamma)", sb10ad(1.001 * gam, 4)),
    ]
    print("\n## Timing, design (i) k = 50 (python-control at eps = 1e-3)")
    if hasattr(os, "getloadavg"):
        print(f"   load average before: {os.getloadavg()[0]:.2f} (shared machine)")
    medians = {}
    for label, fn in cases:
        fn()  # warm-up (first slycot call, caches)
        t = timeit.repeat(fn, number=1, repeat=runs)
        medians[label] = statistics.median(t) * 1e6
        print(f"   {label:<52} median {medians[label]:10.1f} us over {runs} runs "
              f"(min {min(t) * 1e6:.1f})")
    cmd = [hinf, "bench", "synth", str(REPO / "designs" / "fig5-k50.toml"), "--json"]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True)
    bench = json.loads(out.stdout)["designs"][0]
    print(f"   {'hinf bench synth designs/fig5-k50.toml --json':<52} median "
          f"{bench['median_us']:10.1f} us over {bench['runs']} runs (min {bench['min_us']:.1f})")
    for label, med in medians.items():
        print(f"   ratio {label.split(' (')[0]:<14} / hinf = {med / bench['median_us']:8.1f}x   "
              f"[{label}]")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--hinf", default=str(REPO / "target" / "release" / "hinf"))
    ap.add_argument("--eps", default="1e-2,1e-3,1e-4")
    ap.add_argument("designs", nargs="*", metavar="DESIGN",
                    help="design files (default: designs/*.toml); a bare name means designs/NAME.toml")
    ap.add_argument("--pade-order", type=int, default=None,
                    help="the Pade order of every pade design, on both sides (default: the file's)")
    ap.add_argument("--no-timing", action="store_true")
    ap.add_argument("--runs", type=int, default=20)
    args = ap.parse_args()
    if not Path(args.hinf).exists():
        sys.exit(f"{args.hinf} not found: cargo build --release -p hinf-cli")
    eps_list = [float(e) for e in args.eps.split(",")]
    if len(eps_list) < 2:
        sys.exit("--eps needs at least two values (for the extrapolation)")
    # augw uses the deprecated connect(); the warning is python-control's own.
    warnings.filterwarnings("ignore", category=FutureWarning)
    warnings.filterwarnings("ignore", category=DeprecationWarning)
    import slycot
    print(f"python-control {ct.__version__}, slycot {slycot.__version__}, numpy {np.__version__}")
    print("gamma(eps): mixsyn(G, w1 = Wq_eps on S, w2 = Wr_eps on M = K S); "
          "rel.diff = gamma/lambda - 1")
    if args.pade_order is not None and args.pade_order < 1:
        sys.exit("--pade-order must be at least 1")
    paths = [design_path(a) for a in args.designs] or sorted((REPO / "designs").glob("*.toml"))
    failed, unchecked = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for path in paths:
            try:
                res = check_design(args.hinf, path, eps_list, args.pade_order, tmp)
            except slycot.exceptions.SlycotError as e:
                # Not a disagreement: the state-space solver refuses the regularised
                # problem (an integrating plant keeps its jw-axis pole in G).
                reason = " ".join(str(e).split()) or type(e).__name__
                print(f"\n## {path}: NOT CHECKED, mixsyn (SB10AD) refused the regularised problem: {reason}")
                unchecked.append(path.stem)
                continue
            print_design(res)
            if not res["ok"]:
                failed.append(res["name"])
    if not args.no_timing:
        timing(args.hinf, args.runs)
    print(f"\n{'all checked designs agree' if not failed else 'DISAGREE: ' + ', '.join(failed)}"
          + (f"; not checked: {', '.join(unchecked)}" if unchecked else ""))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
