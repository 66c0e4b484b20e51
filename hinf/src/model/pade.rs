//! Padé approximants [n/n] of e^(−sT) from the closed form.
//!
//! `e^(−sT) ≈ P(−s)/P(s)` with `P(s) = Σₖ cₖ (sT)ᵏ`,
//! `cₖ = (2n−k)!·n! / ((2n)!·k!·(n−k)!)`; order 1 gives `P = (T/2)s + 1`.

use crate::model::poly::Poly;
use crate::model::rational::Rational;

/// The orders [`pade`] accepts.
pub const ORDERS: std::ops::RangeInclusive<usize> = 1..=crate::design::MAX_PADE_ORDER;

/// A Padé request outside what the closed form is used for.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PadeError {
    /// The order is outside [`ORDERS`].
    #[error("Padé order {order} is outside {}..={}", ORDERS.start(), ORDERS.end())]
    Order {
        /// The order asked for.
        order: usize,
    },
    /// The delay is negative or not finite.
    #[error("Padé delay {delay} s must be finite and ≥ 0")]
    Delay {
        /// The delay asked for, s.
        delay: f64,
    },
}

/// The Padé denominator `P(s)` of order `order` for the delay `delay` (s).
/// No range check: [`pade`] is the checked entry point.
pub fn pade_denominator(order: usize, delay: f64) -> Poly {
    let n = order;
    let mut coef = Vec::with_capacity(n + 1);
    // cₖ by the ratio c_{k+1}/cₖ = (n−k)/((2n−k)(k+1)), times Tᵏ.
    let mut c = 1.0;
    let mut t_pow = 1.0;
    for k in 0..=n {
        coef.push(c * t_pow);
        if k < n {
            c *= (n - k) as f64 / (((2 * n - k) * (k + 1)) as f64);
            t_pow *= delay;
        }
    }
    Poly::new(coef)
}

/// The [n/n] Padé approximant `P(−s)/P(s)` of `e^(−s·delay)`.
pub fn pade(order: usize, delay: f64) -> Result<Rational, PadeError> {
    if !ORDERS.contains(&order) {
        return Err(PadeError::Order { order });
    }
    if !(delay.is_finite() && delay >= 0.0) {
        return Err(PadeError::Delay { delay });
    }
    let p = pade_denominator(order, delay);
    Ok(Rational::new(p.adjoint(), p))
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_complex::Complex64;

    /// Phase error of the approximant against e^(−jωT), rad.
    fn phase_error(order: usize, delay: f64, omega: f64) -> f64 {
        let r = pade(order, delay).unwrap().eval_jw(omega);
        (r * Complex64::from_polar(1.0, omega * delay)).arg().abs()
    }

    /// The leading term of the [n/n] error, (n!)²/((2n)!(2n+1)!)·x^(2n+1).
    fn theory(order: usize, x: f64) -> f64 {
        let fact = |m: usize| (1..=m).fold(1.0, |a, i| a * i as f64);
        fact(order).powi(2) / (fact(2 * order) * fact(2 * order + 1)) * x.powi(2 * order as i32 + 1)
    }

    #[test]
    fn first_order_is_the_textbook_one() {
        let r = pade(1, 3.0).unwrap();
        assert_eq!(r.den.to_desc(), vec![1.5, 1.0]);
        assert_eq!(r.num.to_desc(), vec![-1.5, 1.0]);
    }

    #[test]
    fn phase_error_shrinks_with_order_as_theory_says() {
        let delay = 3.0;
        for x in [0.2, 0.5, 0.9] {
            let omega = x / delay;
            let mut last = f64::INFINITY;
            for order in 1..=4 {
                let e = phase_error(order, delay, omega);
                let t = theory(order, x);
                assert!(e < last, "order {order}, ωT = {x}: {e} not below {last}");
                // Next term of the series is O(x²) relative to the leading one.
                assert!(
                    (e / t - 1.0).abs() < x * x,
                    "order {order}, ωT = {x}: {e} vs theory {t}"
                );
                last = e;
            }
        }
    }

    #[test]
    fn every_order_is_all_pass_and_unity_at_dc() {
        for order in ORDERS {
            let r = pade(order, 2.0).unwrap();
            assert!(r.den.is_hurwitz(), "order {order}");
            assert_eq!(r.eval_jw(0.0), Complex64::new(1.0, 0.0));
            for w in [0.1, 1.0, 10.0] {
                assert!((r.eval_jw(w).norm() - 1.0).abs() < 1e-12, "order {order}");
            }
        }
    }

    #[test]
    fn out_of_range_is_a_typed_error() {
        assert_eq!(pade(0, 1.0), Err(PadeError::Order { order: 0 }));
        assert_eq!(pade(13, 1.0), Err(PadeError::Order { order: 13 }));
        assert!(matches!(pade(1, -1.0), Err(PadeError::Delay { .. })));
        assert!(matches!(pade(1, f64::NAN), Err(PadeError::Delay { .. })));
    }
}
