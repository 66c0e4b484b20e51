//! The Padé model of the delay: the coefficients of P(s) against the closed form
//! `cₖ = (2n−k)!·n! / ((2n)!·k!·(n−k)!)` (computed here in exact integers), the textbook
//! orders 2 and 3, and the synthesis model B·P(−s)/(A·P(s)) the synthesis is given.

use hinf::design::{Scenario, builtin};
use hinf::model::pade::{ORDERS, pade};
use hinf::synthesis::synthesize;

/// The recurrence the library uses rounds once a coefficient and once a power of T: a few
/// ulp for the orders accepted.
const COEFF_REL: f64 = 1e-13;

fn gcd(a: u128, b: u128) -> u128 {
    if b == 0 { a } else { gcd(b, a % b) }
}

fn factorial(m: u128) -> u128 {
    (1..=m).product()
}

/// cₖ of order n as an exact fraction, then one division in f64.
fn closed_form(n: u128, k: u128) -> f64 {
    let num = factorial(2 * n - k) * factorial(n);
    let den = factorial(2 * n) * factorial(k) * factorial(n - k);
    let g = gcd(num, den);
    (num / g) as f64 / (den / g) as f64
}

fn close(got: f64, want: f64) -> bool {
    (got - want).abs() <= COEFF_REL * want.abs()
}

/// Ascending coefficients of a product, by plain convolution.
fn conv(a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}

/// P(s) = Σ cₖ (sT)ᵏ for every accepted order and a few delays; the numerator is P(−s).
#[test]
fn pade_coefficients_match_the_closed_form() {
    for order in ORDERS {
        for delay in [0.5, 3.0, 7.0] {
            let r = pade(order, delay).unwrap();
            let p = r.den.coeffs();
            let q = r.num.coeffs();
            assert_eq!(p.len(), order + 1, "order {order}");
            assert_eq!(q.len(), order + 1, "order {order}");
            for k in 0..=order {
                let want = closed_form(order as u128, k as u128) * delay.powi(k as i32);
                assert!(
                    close(p[k], want),
                    "order {order}, T = {delay}: c{k} = {} vs {want}",
                    p[k]
                );
                let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
                assert!(
                    close(q[k], sign * want),
                    "order {order}, T = {delay}: numerator c{k} = {} vs {}",
                    q[k],
                    sign * want
                );
            }
        }
    }
}

/// The textbook approximants: [2/2] has P = 1 + sT/2 + (sT)²/12, [3/3] has
/// P = 1 + sT/2 + (sT)²/10 + (sT)³/120.
#[test]
fn second_and_third_order_are_the_textbook_ones() {
    let t: f64 = 3.0;
    let p2 = pade(2, t).unwrap().den;
    let want2 = [1.0, t / 2.0, t * t / 12.0];
    let p3 = pade(3, t).unwrap().den;
    let want3 = [1.0, t / 2.0, t * t / 10.0, t.powi(3) / 120.0];
    for (got, want) in [(p2.coeffs(), &want2[..]), (p3.coeffs(), &want3[..])] {
        assert_eq!(got.len(), want.len());
        for (g, w) in got.iter().zip(want) {
            assert!(close(*g, *w), "{got:?} vs {want:?}");
        }
    }
}

/// A Padé design of order n synthesises for B·P(−s)/(A·P(s)) with P from the closed form.
#[test]
fn the_synthesis_model_holds_the_closed_form_pade() {
    for order in [2usize, 3, 5] {
        let mut d = builtin::design_ii();
        let Scenario::Pade { delay_bound, .. } = d.problem.scenario else {
            panic!("design (ii) is a Padé design");
        };
        d.problem.scenario = Scenario::Pade { order, delay_bound };
        let t = d.problem.plant.delay;
        let p: Vec<f64> = (0..=order)
            .map(|k| closed_form(order as u128, k as u128) * t.powi(k as i32))
            .collect();
        let p_minus: Vec<f64> = p
            .iter()
            .enumerate()
            .map(|(k, c)| if k % 2 == 0 { *c } else { -*c })
            .collect();
        let den = conv(d.problem.plant.den.coeffs(), &p);
        let num = conv(d.problem.plant.num.coeffs(), &p_minus);
        let syn = synthesize(&d.problem).unwrap();
        // G0 may be scaled as a whole: compare num/den normalised by den's leading coefficient.
        let (gn, gd) = (syn.g0.num.coeffs(), syn.g0.den.coeffs());
        assert_eq!(gd.len(), den.len(), "order {order}: {gd:?}");
        assert_eq!(gn.len(), num.len(), "order {order}: {gn:?}");
        let scale = gd[gd.len() - 1] / den[den.len() - 1];
        for (g, w) in gd.iter().zip(&den).chain(gn.iter().zip(&num)) {
            assert!(
                (g / scale - w).abs() <= COEFF_REL * w.abs().max(1.0),
                "order {order}: {gd:?}/{gn:?} vs {den:?}/{num:?}"
            );
        }
    }
}
