//! Even polynomials: spectral factorisation and exact suprema on the jω axis.
//!
//! An even polynomial `E(s) = E(−s)` is a polynomial `Q` in `x = s²`. Its
//! stable spectral factor `D` (`D·D* = E`, roots in the open left half
//! plane) comes from the roots `xᵢ` of `Q`: `sᵢ = −√xᵢ` (principal root).
//! This halves the degree and needs no pairing of ± roots.

use num_complex::Complex64;

use crate::model::poly::Poly;

/// Relative residual `‖D·D* − E‖∞/‖E‖∞` above which a spectral factor is
/// rejected. Polished roots give about 1e-14 on the paper's designs; the
/// margin covers the conditioning of clustered roots of degree-12 factors.
pub const SPECTRAL_RESIDUAL_TOL: f64 = 1e-9;

/// A root `x` of `Q` with `|Im x| ≤ AXIS_TOL·|x|` and `Re x ≤ 0` gives a
/// factor root on the jω axis. `E(jω) ≥ 0`, so a root of E on the axis is
/// (at least) double, and rounding splits a double root by ~sqrt(ε) ≈
/// 1.5e-8 relative in any direction, off the axis too. A root at angle φ
/// from the negative x axis gives `Re s ≈ −|s|·φ/2`, so 2e-7 here matches
/// the 1e-7 relative distance from the axis below which a factor root
/// is taken as on it (`hinf::DC_AXIS_TOL`).
pub const AXIS_TOL: f64 = 2e-7;

/// Why a spectral factor does not exist or was not found accurately.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SpectralError {
    /// `E` is the zero polynomial.
    #[error("spectral factorisation of the zero polynomial")]
    Zero,
    /// `E(jω)` is not positive for large ω or at ω = 0 (wrong sign).
    #[error("E(jω) is not positive on the jω axis: no spectral factor")]
    NotPositive,
    /// The factor would have a root on the jω axis.
    #[error("the spectral factor has a root on the jω axis at s = {root}")]
    OnAxis {
        /// The root, on the axis.
        root: Complex64,
    },
    /// The factor found does not reproduce `E`.
    #[error("spectral-factor residual {residual:.3e} exceeds {tolerance:.1e}")]
    Residual {
        /// ‖D·D* − E‖∞/‖E‖∞.
        residual: f64,
        /// [`SPECTRAL_RESIDUAL_TOL`].
        tolerance: f64,
    },
}

/// The stable spectral factor `D` of the even polynomial `E`, with a positive
/// leading coefficient and the residual check of [`SPECTRAL_RESIDUAL_TOL`].
/// Odd coefficients of `E` are taken as rounding noise and ignored.
pub fn spectral_factor(e: &Poly) -> Result<Poly, SpectralError> {
    spectral_factor_roots(e).map(|(d, _)| d)
}

/// [`spectral_factor`] together with the factor's roots (in s).
pub fn spectral_factor_roots(e: &Poly) -> Result<(Poly, Vec<Complex64>), SpectralError> {
    let (d, xs) = spectral_factor_x_warm(&e.even_in_x(), None)?;
    let back = (&d * &d.adjoint()).even_in_x();
    let q = e.even_in_x();
    let residual = (&back - &q).norm_inf() / q.norm_inf();
    if residual.is_finite() && residual <= SPECTRAL_RESIDUAL_TOL {
        Ok((d, xs.iter().map(|x| -x.sqrt()).collect()))
    } else {
        Err(SpectralError::Residual {
            residual,
            tolerance: SPECTRAL_RESIDUAL_TOL,
        })
    }
}

/// The stable spectral factor of `E(s) = Q(s²)`, given `Q`, without the
/// residual check (the λ iteration calls this many times).
pub fn spectral_factor_x(q: &Poly) -> Result<Poly, SpectralError> {
    spectral_factor_x_warm(q, None).map(|(d, _)| d)
}

/// Newton steps allowed per root when warm-starting from nearby roots.
const WARM_NEWTON_STEPS: usize = 12;

/// Relative step size at which a warm-started Newton iteration has
/// converged (a few ulps: quadratic convergence makes the last step tiny).
const WARM_STEP_TOL: f64 = 1e-14;

/// Warm-started roots closer than this (relative) are taken as two starts
/// that fell into one root: the warm start is abandoned.
const WARM_DISTINCT_TOL: f64 = 1e-6;

/// The roots of `q` by Newton's method from `guess` (the roots of a nearby
/// polynomial of the same degree), or `None` when any start fails to
/// converge, two starts meet, or the result is not closed under conjugation.
pub fn warm_roots(q: &Poly, guess: &[Complex64]) -> Option<Vec<Complex64>> {
    if guess.len() != q.degree() || guess.is_empty() {
        return None;
    }
    let dq = q.derivative();
    let mut out = Vec::with_capacity(guess.len());
    for &z0 in guess {
        let real = z0.im == 0.0;
        let mut z = z0;
        let mut converged = false;
        for _ in 0..WARM_NEWTON_STEPS {
            let d = dq.eval_c(z);
            if d.norm() == 0.0 {
                return None;
            }
            let mut step = q.eval_c(z) / d;
            if real {
                step.im = 0.0;
            }
            z -= step;
            if !(z.re.is_finite() && z.im.is_finite()) {
                return None;
            }
            if step.norm() <= WARM_STEP_TOL * z.norm() {
                converged = true;
                break;
            }
        }
        if !converged {
            return None;
        }
        out.push(z);
    }
    for i in 0..out.len() {
        for j in 0..i {
            if (out[i] - out[j]).norm() <= WARM_DISTINCT_TOL * out[i].norm() {
                return None;
            }
        }
        // Complex roots come in exact conjugate pairs, as `roots()` returns them.
        if out[i].im != 0.0 && !out.iter().any(|w| *w == out[i].conj()) {
            let partner = out
                .iter()
                .position(|w| (*w - out[i].conj()).norm() <= WARM_DISTINCT_TOL * w.norm())?;
            out[partner] = out[i].conj();
        }
    }
    Some(out)
}

/// The stable spectral factor of `E(s) = Q(s²)` and the roots of `Q` it
/// came from; `guess` (roots of a nearby `Q`) is tried first by Newton's
/// method, the companion-matrix eigenvalues are the fallback.
pub fn spectral_factor_x_warm(
    q: &Poly,
    guess: Option<&[Complex64]>,
) -> Result<(Poly, Vec<Complex64>), SpectralError> {
    if q.is_zero() || !q.is_finite() {
        return Err(SpectralError::Zero);
    }
    let n = q.degree();
    let lead = q.leading() * if n.is_multiple_of(2) { 1.0 } else { -1.0 };
    if lead <= 0.0 || q.coeff(0) < 0.0 {
        return Err(SpectralError::NotPositive);
    }
    let xs = guess
        .and_then(|g| warm_roots(q, g))
        .unwrap_or_else(|| q.roots());
    let mut roots = Vec::with_capacity(n);
    for &x in &xs {
        if x.re <= 0.0 && x.im.abs() <= AXIS_TOL * x.norm() || x == Complex64::new(0.0, 0.0) {
            return Err(SpectralError::OnAxis { root: x.sqrt() });
        }
        roots.push(-x.sqrt());
    }
    Ok((Poly::from_roots(&roots).scale(lead.sqrt()), xs))
}

/// `|p(jω)|²` as a polynomial in `x = ω²`.
pub fn abs2_in_x(p: &Poly) -> Poly {
    s2_to_omega2(&(p * &p.adjoint()).even_in_x())
}

/// `Q(s²)` on the axis is `Q(−ω²)`: flip the sign of odd powers of x.
pub fn s2_to_omega2(q: &Poly) -> Poly {
    Poly::new(
        q.coeffs()
            .iter()
            .enumerate()
            .map(|(k, &c)| if k % 2 == 1 { -c } else { c })
            .collect(),
    )
}

/// Where a supremum on the axis is attained.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisSup {
    /// The supremum of `N(x)/D(x)` over x ≥ 0.
    pub value: f64,
    /// The frequency where it is attained, rad/s (infinite: the limit ω → ∞).
    pub omega: f64,
}

/// The exact supremum over `x = ω² ≥ 0` of `N(x)/D(x)` for polynomials in x
/// with `D > 0` on x ≥ 0: the largest value among x = 0, the limit x → ∞ and
/// every stationary point (real root of `N′D − ND′`). Evaluating at the real
/// part of a non-real root is a valid point too, so no root is misjudged.
pub fn sup_ratio_in_x(num: &Poly, den: &Poly) -> AxisSup {
    let ratio = |x: f64| num.eval(x) / den.eval(x);
    let mut best = AxisSup {
        value: ratio(0.0),
        omega: 0.0,
    };
    let at_infinity = if num.degree() > den.degree() && !num.is_zero() {
        f64::INFINITY
    } else if num.degree() == den.degree() && !num.is_zero() {
        num.leading() / den.leading()
    } else {
        0.0
    };
    if at_infinity > best.value {
        best = AxisSup {
            value: at_infinity,
            omega: f64::INFINITY,
        };
    }
    let (dn, dd) = (num.derivative(), den.derivative());
    let stationary = &(&dn * den) - &(num * &dd);
    let abs = |p: &Poly| Poly::new(p.coeffs().iter().map(|c| c.abs()).collect());
    let magnitude = &(&abs(&dn) * &abs(den)) + &(&abs(num) * &abs(&dd));
    let points = match positive_roots_by_signs(&stationary, &magnitude) {
        Some(xs) => xs,
        None => crate::model::roots::roots_unpolished(&stationary)
            .iter()
            .map(|r| r.re.max(0.0))
            .collect(),
    };
    for x in points {
        let v = ratio(x);
        if v > best.value {
            best = AxisSup {
                value: v,
                omega: x.sqrt(),
            };
        }
    }
    best
}

/// Rounding in a computed coefficient, relative to the sum of the
/// magnitudes of its terms (a few ulps for the sums of products forming
/// `N′D − ND′`).
const COEFF_ROUNDING: f64 = 8.0 * f64::EPSILON;

/// Newton or bisection steps allowed for the single positive root.
const SINGLE_ROOT_STEPS: usize = 200;

/// The positive roots of `p` when Descartes' rule of signs settles them:
/// no sign change, none; one sign change, exactly one, found by
/// safeguarded Newton in its Cauchy bracket. `None` when there are more
/// sign changes, or when a coefficient is within rounding of zero
/// (`magnitude` holds the sums of the term magnitudes of each coefficient),
/// so that its sign is not known: the caller then takes all roots.
fn positive_roots_by_signs(p: &Poly, magnitude: &Poly) -> Option<Vec<f64>> {
    let c = p.coeffs();
    let mut changes = 0;
    let mut last_sign = 0.0;
    for (k, &ck) in c.iter().enumerate() {
        if ck.abs() <= COEFF_ROUNDING * magnitude.coeff(k) {
            if ck == 0.0 && magnitude.coeff(k) == 0.0 {
                continue; // an exact zero
            }
            return None;
        }
        let sign = ck.signum();
        if last_sign != 0.0 && sign != last_sign {
            changes += 1;
        }
        last_sign = sign;
    }
    match changes {
        0 => Some(Vec::new()),
        1 => single_positive_root(p).map(|x| vec![x]),
        _ => None,
    }
}

/// The only positive root of `p` (one sign change in its coefficients),
/// between the Cauchy bounds of `p` and of its reversal, by Newton steps
/// kept inside a shrinking bracket, with geometric bisection otherwise.
fn single_positive_root(p: &Poly) -> Option<f64> {
    let c = p.coeffs();
    let low = c.iter().position(|&x| x != 0.0)?;
    let (c0, cn) = (c[low], p.leading());
    let hi_bound = 1.0 + c[low..].iter().map(|x| (x / cn).abs()).fold(0.0, f64::max);
    let lo_bound = 1.0 / (1.0 + c[low..].iter().map(|x| (x / c0).abs()).fold(0.0, f64::max));
    let (mut lo, mut hi) = (lo_bound, hi_bound);
    let sign_lo = p.eval(lo).signum();
    let dp = p.derivative();
    let mut x = (lo * hi).sqrt();
    for _ in 0..SINGLE_ROOT_STEPS {
        let v = p.eval(x);
        if v == 0.0 {
            return Some(x);
        }
        if v.signum() == sign_lo {
            lo = x;
        } else {
            hi = x;
        }
        if hi - lo <= 4.0 * f64::EPSILON * hi {
            return Some(x);
        }
        let newton = x - v / dp.eval(x);
        x = if newton > lo && newton < hi {
            newton
        } else {
            (lo * hi).sqrt()
        };
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn factor_reproduces_a_known_stable_polynomial() {
        let d = Poly::from_desc(&[2.0, 3.0, 5.0, 1.0]);
        let e = &d * &d.adjoint();
        let got = spectral_factor(&e).unwrap();
        for (g, w) in got.coeffs().iter().zip(d.coeffs()) {
            assert!((g - w).abs() < 1e-12 * d.norm_inf(), "{got} vs {d}");
        }
        assert!(got.is_hurwitz());
    }

    #[test]
    fn warm_start_finds_the_roots_or_declines() {
        let want = [
            Complex64::new(-1.0, 0.0),
            Complex64::new(-0.5, 2.0),
            Complex64::new(-0.5, -2.0),
            Complex64::new(3.0, 0.0),
        ];
        let q = Poly::from_roots(&want);
        let guess: Vec<Complex64> = want.iter().map(|z| z * 1.01).collect();
        let got = warm_roots(&q, &guess).unwrap();
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).norm() < 1e-13, "{g} vs {w}");
        }
        // Two starts that fall into the same root: declined.
        let bad = [want[0], want[0] * 1.001, want[1], want[2]];
        assert!(warm_roots(&q, &bad).is_none());
        // The factor from a warm start equals the cold one.
        let e = &q * &q.adjoint();
        let (cold, xs) = spectral_factor_x_warm(&e.even_in_x(), None).unwrap();
        let shifted: Vec<Complex64> = xs.iter().map(|x| x * 1.001).collect();
        let (warm, _) = spectral_factor_x_warm(&e.even_in_x(), Some(&shifted)).unwrap();
        assert!((&warm - &cold).norm_inf() < 1e-12 * cold.norm_inf());
    }

    #[test]
    fn axis_root_is_reported() {
        // (s² + 4)(s² + 4)* = (s² + 4)²: roots ±2j, no strict factor.
        let p = Poly::from_desc(&[1.0, 0.0, 4.0]);
        let e = &p * &p.adjoint();
        assert!(matches!(
            spectral_factor(&e),
            Err(SpectralError::OnAxis { .. })
        ));
    }

    #[test]
    fn negative_spectrum_is_rejected() {
        assert_eq!(
            spectral_factor(&Poly::constant(-1.0)),
            Err(SpectralError::NotPositive)
        );
    }

    #[test]
    fn descartes_shortcut_agrees_with_all_roots() {
        // One positive root at x = 3 among negative ones: one sign change.
        let p = Poly::from_roots(&[3.0, -1.0, -20.0, -0.01].map(|r| Complex64::new(r, 0.0)));
        let mag = Poly::new(p.coeffs().iter().map(|c| c.abs()).collect());
        let xs = positive_roots_by_signs(&p, &mag).unwrap();
        assert_eq!(xs.len(), 1);
        assert!((xs[0] - 3.0).abs() < 1e-14 * 3.0, "{xs:?}");
        // Only negative roots: no sign change, no positive root.
        let q = Poly::from_roots(&[-2.0, -5.0].map(|r| Complex64::new(r, 0.0)));
        let mag = Poly::new(q.coeffs().iter().map(|c| c.abs()).collect());
        assert_eq!(positive_roots_by_signs(&q, &mag), Some(Vec::new()));
        // Two sign changes: left to the general root finder.
        let r = Poly::from_roots(&[1.0, 2.0, -3.0].map(|r| Complex64::new(r, 0.0)));
        let mag = Poly::new(r.coeffs().iter().map(|c| c.abs()).collect());
        assert_eq!(positive_roots_by_signs(&r, &mag), None);
    }

    #[test]
    fn sup_at_zero_infinity_and_interior() {
        // 1/(1+x): sup 1 at x = 0.
        let s = sup_ratio_in_x(&Poly::one(), &Poly::from_desc(&[1.0, 1.0]));
        assert_eq!((s.value, s.omega), (1.0, 0.0));
        // (2x+1)/(x+1): sup 2 at ∞.
        let s = sup_ratio_in_x(&Poly::from_desc(&[2.0, 1.0]), &Poly::from_desc(&[1.0, 1.0]));
        assert_eq!(s.value, 2.0);
        assert!(s.omega.is_infinite());
        // x/(x²+1): sup 1/2 at x = 1.
        let s = sup_ratio_in_x(
            &Poly::from_desc(&[1.0, 0.0]),
            &Poly::from_desc(&[1.0, 0.0, 1.0]),
        );
        assert!((s.value - 0.5).abs() < 1e-15 && (s.omega - 1.0).abs() < 1e-7);
    }
}
