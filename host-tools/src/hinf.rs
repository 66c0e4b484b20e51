//! The H∞ synthesis: bounds, the λ iteration and the controller (steps 3–5).

use num_complex::Complex64;

use crate::design::Design;
use crate::rational::Rational;

/// The min and max of `sqrt(X(ω))` over the check grid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Equalizing {
    /// Smallest value of sqrt(X(ω)).
    pub min: f64,
    /// Largest value of sqrt(X(ω)).
    pub max: f64,
}

/// A verified synthesis result: everything downstream takes this.
#[derive(Clone, Debug, PartialEq)]
pub struct Synthesis {
    /// The design it was computed from.
    pub design: Design,
    /// The synthesis model G0 = B/A (neglect, smith) or B·P(−s)/(A·P(s)) (pade).
    pub g0: Rational,
    /// The noise colouring numerator C used.
    pub c: crate::poly::Poly,
    /// λ_opt.
    pub lambda: f64,
    /// λ_lo.
    pub lambda_lo: f64,
    /// λ_hi.
    pub lambda_hi: f64,
    /// False in the non-generic case (λ_opt = λ_lo).
    pub generic: bool,
    /// C0(s) after dividing out Dc and cancelling common roots.
    pub controller: Rational,
    /// The roots cancelled beyond Dc.
    pub cancelled_roots: Vec<Complex64>,
    /// Roots of A·Cod + B·Con (all in the open left half plane).
    pub closed_loop_poles: Vec<Complex64>,
    /// sqrt(X(ω)) flatness over 1e-4…1e4 rad/s.
    pub equalizing: Equalizing,
}
