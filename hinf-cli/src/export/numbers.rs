//! The numbers block of a polynomial design's `--export` script (the plant, the weights, the
//! noise model, the controller and λ, the tolerances), the same in MATLAB and python but for
//! their [`Syntax`].

use std::fmt::Write as _;

use num_complex::Complex64;

use super::{
    AXIS_RTOL, EQUALIZING_DECADES, EQUALIZING_POINTS, EQUALIZING_RTOL, ExportModel, POLE_RTOL,
    SMITH_POLE_RTOL, list,
};

/// What the two languages write differently in the numbers block.
pub struct Syntax {
    /// Starts a comment.
    pub comment: &'static str,
    /// Ends a statement.
    pub end: &'static str,
    /// An absent value.
    pub none: &'static str,
    /// Opens and closes a pair of numbers.
    pub pair: (&'static str, &'static str),
}

/// MATLAB / GNU Octave.
pub const MATLAB: Syntax = Syntax {
    comment: "%",
    end: ";",
    none: "[]",
    pair: ("[", "]"),
};

/// Python.
pub const PYTHON: Syntax = Syntax {
    comment: "#",
    end: "",
    none: "None",
    pair: ("(", ")"),
};

/// Complex numbers as both languages read them, `[complex(re, im), …]`.
pub fn complex_list(z: &[Complex64]) -> String {
    let items: Vec<String> = z
        .iter()
        .map(|p| format!("complex({:?}, {:?})", p.re, p.im))
        .collect();
    format!("[{}]", items.join(", "))
}

/// The numbers block of `m` in syntax `x`, each line ended by a newline.
pub fn numbers(m: &ExportModel, x: &Syntax) -> String {
    let (c, e, n) = (x.comment, x.end, x.none);
    let p = &m.design.problem;
    let syn = m.syn;
    let w = &p.weights;
    let opt = |v: Option<f64>| v.map_or(n.to_string(), |x| format!("{x:?}"));
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{c} The real process G = B/A * e^(-s*DELAY), highest power first.\nB = {}{e}\nA = {}{e}\nDELAY = {:?}{e}  {c} s, the true delay T1",
        list(&p.plant.num.to_desc()),
        list(&p.plant.den.to_desc()),
        p.plant.delay
    );
    let _ = writeln!(
        s,
        "MODEL_DELAY = {}{e}  {c} s, the Smith predictor's model delay T2 ({n}: no predictor)",
        opt(p.smith_model_delay())
    );
    let _ = writeln!(
        s,
        "DESIGN_PADE_ORDER = {}{e}  {c} the synthesis model's Pade order (scenario pade; {n}: G0 = B/A)",
        m.design_pade_order()
            .map_or(n.to_string(), |o| o.to_string())
    );
    let _ = writeln!(
        s,
        "PADE_ORDER = {}{e}  {c} the order of the Pade models of the delays in this script",
        m.pade_order
    );
    let _ = writeln!(
        s,
        "{c} Weights: Wq = WQ_NUM/WQ_DEN on S, Wr = WR_NUM/WR_DEN on M = C0*S.\nWQ_NUM = {}{e}\nWQ_DEN = {}{e}\nWR_NUM = {}{e}\nWR_DEN = {}{e}",
        list(&w.s_num.to_desc()),
        list(&w.s_den.to_desc()),
        list(&w.m_num.to_desc()),
        list(&w.m_den.to_desc())
    );
    let _ = writeln!(
        s,
        "{c} The noise model C/A0 of the cost: C, and A0 = the synthesis model's denominator as hinf\n\
         {c} forms it (C = A0 when the design has no [noise]).\nNOISE_NUM = {}{e}\nNOISE_DEN = {}{e}",
        list(&syn.c.to_desc()),
        list(&syn.g0.den.to_desc())
    );
    let _ = writeln!(
        s,
        "{c} The controller hinf synthesised, lambda and its bounds, and the closed-loop poles.\n\
         C0_NUM = {}{e}\nC0_DEN = {}{e}\nLAMBDA = {:?}{e}\nLAMBDA_LO = {:?}{e}\nLAMBDA_HI = {:?}{e}\nSYNTH_POLES = {}{e}",
        list(&syn.controller.num.to_desc()),
        list(&syn.controller.den.to_desc()),
        syn.lambda,
        syn.lambda_lo,
        syn.lambda_hi,
        complex_list(&syn.closed_loop_poles)
    );
    let (open, close) = x.pair;
    let _ = writeln!(
        s,
        "{c} Tolerances (hinf-cli export: POLE_RTOL, SMITH_POLE_RTOL, EQUALIZING_RTOL; the reasons are there).\n\
         POLE_RTOL = {POLE_RTOL:?}{e}  {c} design-loop poles, relative to max(1, |p|): rounding of simple roots\n\
         SMITH_POLE_RTOL = {SMITH_POLE_RTOL:?}{e}  {c} Smith structure: the plant's and Pade poles repeat there\n\
         EQUALIZING_RTOL = {EQUALIZING_RTOL:?}{e}  {c} max |J/lambda - 1|: hinf certifies 1e-8 in its own arithmetic\n\
         AXIS_RTOL = {AXIS_RTOL:?}{e}  {c} |Re p| below this times max(1, |p|) is on the imaginary axis\n\
         EQUALIZING_DECADES = {open}{:?}, {:?}{close}{e}  {c} log10 rad/s\nEQUALIZING_POINTS = {EQUALIZING_POINTS}{e}",
        EQUALIZING_DECADES.0, EQUALIZING_DECADES.1
    );
    s
}
