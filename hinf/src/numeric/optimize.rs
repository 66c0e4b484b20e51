//! One-dimensional optimisation and root finding: golden-section search for
//! the certificates' suprema and line fits, Brent's method for λ.

/// Inverse golden ratio, 1/φ: the bracket shrink of a golden-section step.
const INV_PHI: f64 = 0.618_033_988_749_894_8;

/// Golden-section search for the maximum of `f` on \[lo, hi\] (lo > 0), in
/// log ω: `iterations` shrinks of the bracket by 1/φ; returns (ω, f(ω)).
pub fn golden_max_log<F: Fn(f64) -> f64>(f: &F, lo: f64, hi: f64, iterations: usize) -> (f64, f64) {
    let (mut a, mut b) = (lo.ln(), hi.ln());
    let mut c = b - INV_PHI * (b - a);
    let mut d = a + INV_PHI * (b - a);
    let (mut fc, mut fd) = (f(c.exp()), f(d.exp()));
    for _ in 0..iterations {
        if fc > fd {
            b = d;
            d = c;
            fd = fc;
            c = b - INV_PHI * (b - a);
            fc = f(c.exp());
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + INV_PHI * (b - a);
            fd = f(d.exp());
        }
    }
    let w = (0.5 * (a + b)).exp();
    (w, f(w))
}

/// Golden-section search for the minimum of a convex `f` on \[lo, hi\]
/// (linear), the ends included as candidates.
pub fn golden_min<F: Fn(f64) -> f64>(f: &F, lo: f64, hi: f64, iterations: usize) -> f64 {
    let (mut a, mut b) = (lo, hi);
    let mut c = b - INV_PHI * (b - a);
    let mut d = a + INV_PHI * (b - a);
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..iterations {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - INV_PHI * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + INV_PHI * (b - a);
            fd = f(d);
        }
    }
    let x = 0.5 * (a + b);
    // The ends can be optimal (e.g. k2 = T for the phase line).
    [lo, x, hi]
        .into_iter()
        .min_by(|p, q| f(*p).total_cmp(&f(*q)))
        .unwrap_or(x)
}

/// A sign-changing bracket of a root: f(a) > 0 ≥ f(b) or the other way.
#[derive(Clone, Copy, Debug)]
pub struct Bracket {
    /// One end.
    pub a: f64,
    /// f(a).
    pub fa: f64,
    /// The other end.
    pub b: f64,
    /// f(b).
    pub fb: f64,
}

/// A root of `f` in the bracket by Brent's method: bisection safeguarded
/// inverse-quadratic interpolation, so never slower than bisection. Stops
/// when the bracket is within `x_tol` (plus 2ε·|b|), when |f(b)| ≤ `f_tol`,
/// on an accepted interpolation step below the tolerance, or after
/// `max_steps` evaluations.
pub fn brent_root<E>(
    mut f: impl FnMut(f64) -> Result<f64, E>,
    bracket: Bracket,
    x_tol: f64,
    f_tol: f64,
    max_steps: usize,
) -> Result<f64, E> {
    let Bracket {
        mut a,
        mut fa,
        mut b,
        mut fb,
    } = bracket;
    let tol = x_tol;
    let (mut c, mut fc) = (b, fb);
    let (mut d, mut e) = (b - a, b - a);
    for _ in 0..max_steps {
        if (fb > 0.0) == (fc > 0.0) && fb != 0.0 {
            (c, fc) = (a, fa);
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            (a, b, c) = (b, c, b);
            (fa, fb, fc) = (fb, fc, fb);
        }
        let tol1 = 2.0 * f64::EPSILON * b.abs() + 0.5 * tol;
        let xm = 0.5 * (c - b);
        if xm.abs() <= tol1 || fb.abs() <= f_tol {
            return Ok(b);
        }
        if e.abs() >= tol1 && fa.abs() > fb.abs() {
            let s = fb / fa;
            let (mut p, mut q);
            if a == c {
                p = 2.0 * xm * s;
                q = 1.0 - s;
            } else {
                let (qq, r) = (fa / fc, fb / fc);
                p = s * (2.0 * xm * qq * (qq - r) - (b - a) * (r - 1.0));
                q = (qq - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if p > 0.0 {
                q = -q;
            }
            p = p.abs();
            let min1 = 3.0 * xm * q - (tol1 * q).abs();
            let min2 = (e * q).abs();
            if 2.0 * p < min1.min(min2) {
                e = d;
                d = p / q;
                // The accepted interpolation puts the root within tol1
                // of b: stop without the closing step of size tol1 that
                // would only confirm the bracket.
                if d.abs() <= tol1 {
                    return Ok(b);
                }
            } else {
                d = xm;
                e = d;
            }
        } else {
            d = xm;
            e = d;
        }
        (a, fa) = (b, fb);
        b += if d.abs() > tol1 { d } else { tol1.copysign(xm) };
        fb = f(b)?;
    }
    Ok(b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn brent_finds_a_root_to_the_tolerance() {
        let f = |x: f64| Ok::<f64, ()>(x * x - 2.0);
        let r = brent_root(
            f,
            Bracket {
                a: 2.0,
                fa: 2.0,
                b: 0.0,
                fb: -2.0,
            },
            1e-14,
            0.0,
            100,
        )
        .unwrap();
        assert!((r - 2f64.sqrt()).abs() < 1e-13, "{r}");
    }

    #[test]
    fn golden_searches_find_the_extremum() {
        let (w, v) = golden_max_log(&|w: f64| -(w.ln() - 1.0).powi(2), 1e-2, 1e3, 80);
        assert!((w - 1f64.exp()).abs() < 1e-6 && v.abs() < 1e-12, "{w} {v}");
        let x = golden_min(&|x: f64| (x - 0.3).powi(2), 0.0, 1.0, 80);
        assert!((x - 0.3).abs() < 1e-8, "{x}");
        // An end can be the minimum.
        assert_eq!(golden_min(&|x: f64| x, 0.0, 1.0, 80), 0.0);
    }
}
