//! Polynomial roots: eigenvalues of the balanced companion matrix, polished by
//! Newton's method on the polynomial itself.

use nalgebra::DMatrix;
use num_complex::Complex64;

use crate::poly::Poly;

/// Newton polishing steps per root; quadratic convergence from an
/// eigenvalue-accurate start needs two or three, the rest are a guard.
const NEWTON_STEPS: usize = 8;

/// Schur iteration limit handed to nalgebra (its default is 0 = unbounded).
const SCHUR_MAX_ITER: usize = 10_000;

/// The roots of `p` with multiplicity. Exact zero low-order coefficients give
/// exact roots at 0 (the integrator of `Aq = s` stays exactly on the axis).
/// Conjugate pairs stay exact conjugates; real roots stay real.
pub fn roots(p: &Poly) -> Vec<Complex64> {
    let c = p.coeffs();
    if c.len() <= 1 {
        return Vec::new();
    }
    let zeros = c.iter().take_while(|&&x| x == 0.0).count();
    let mut out = vec![Complex64::new(0.0, 0.0); zeros];
    let reduced = Poly::new(c[zeros..].to_vec());
    let n = reduced.degree();
    if n == 0 {
        return out;
    }
    let monic = reduced.monic();
    let mc = monic.coeffs();
    if n == 1 {
        out.push(Complex64::new(-mc[0], 0.0));
        return out;
    }
    // Companion matrix: ones on the subdiagonal, −coefficients in the last column.
    let mut m = DMatrix::<f64>::zeros(n, n);
    for i in 1..n {
        m[(i, i - 1)] = 1.0;
    }
    for i in 0..n {
        m[(i, n - 1)] = -mc[i];
    }
    nalgebra::linalg::balancing::balance_parlett_reinsch(&mut m);
    let eig: Vec<Complex64> =
        match nalgebra::linalg::Schur::try_new(m, f64::EPSILON, SCHUR_MAX_ITER) {
            Some(s) => s.complex_eigenvalues().iter().copied().collect(),
            None => Vec::new(),
        };
    if eig.len() != n {
        // Schur did not converge: fall back to Durand–Kerner from a circle.
        out.extend(durand_kerner(&reduced));
        return out;
    }
    let dp = reduced.derivative();
    for z in eig {
        if z.im < 0.0 {
            continue; // handled as the conjugate of its partner
        }
        let zp = polish(&reduced, &dp, z);
        if z.im == 0.0 {
            out.push(Complex64::new(zp.re, 0.0));
        } else {
            out.push(zp);
            out.push(zp.conj());
        }
    }
    out
}

/// Newton on `p` from `z`, keeping only steps that reduce |p|.
fn polish(p: &Poly, dp: &Poly, z0: Complex64) -> Complex64 {
    let real = z0.im == 0.0;
    let mut z = z0;
    let mut fz = p.eval_c(z).norm();
    for _ in 0..NEWTON_STEPS {
        let d = dp.eval_c(z);
        if d.norm() == 0.0 || fz == 0.0 {
            break;
        }
        let mut zn = z - p.eval_c(z) / d;
        if real {
            zn.im = 0.0;
        }
        let fn_ = p.eval_c(zn).norm();
        if fn_.is_finite() && fn_ < fz {
            z = zn;
            fz = fn_;
        } else {
            break;
        }
    }
    z
}

/// Durand–Kerner (Weierstrass) iteration: a slow but robust fallback.
fn durand_kerner(p: &Poly) -> Vec<Complex64> {
    const ITERATIONS: usize = 500;
    let m = p.monic();
    let n = m.degree();
    let radius = 1.0 + m.coeffs()[..n].iter().fold(0.0f64, |a, c| a.max(c.abs()));
    let mut z: Vec<Complex64> = (0..n)
        .map(|k| {
            Complex64::from_polar(
                radius,
                0.4 + 2.0 * std::f64::consts::PI * k as f64 / n as f64,
            )
        })
        .collect();
    for _ in 0..ITERATIONS {
        for i in 0..n {
            let mut den = Complex64::new(1.0, 0.0);
            for j in 0..n {
                if i != j {
                    den *= z[i] - z[j];
                }
            }
            if den.norm() > 0.0 {
                let step = m.eval_c(z[i]) / den;
                z[i] -= step;
            }
        }
    }
    z
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sorted(mut v: Vec<Complex64>) -> Vec<Complex64> {
        v.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
        v
    }

    #[test]
    fn roots_of_known_product() {
        let want = vec![
            Complex64::new(-3.0, 0.0),
            Complex64::new(-1.0, -2.0),
            Complex64::new(-1.0, 2.0),
            Complex64::new(0.0, 0.0),
            Complex64::new(0.5, 0.0),
        ];
        let p = Poly::from_roots(&want);
        let got = sorted(p.roots());
        for (g, w) in got.iter().zip(sorted(want).iter()) {
            assert!((g - w).norm() < 1e-12, "{g} vs {w}");
        }
    }

    #[test]
    fn exact_zero_root_stays_exact() {
        let p = Poly::from_desc(&[1.0, 3.0, 2.0, 0.0]);
        assert!(p.roots().contains(&Complex64::new(0.0, 0.0)));
    }

    #[test]
    fn wide_dynamic_range() {
        let want = [1e-4, 1.0, 1e4].map(|r| Complex64::new(-r, 0.0));
        let got = sorted(Poly::from_roots(&want).roots());
        for (g, w) in got.iter().zip(sorted(want.to_vec()).iter()) {
            assert!((g - w).norm() <= 1e-9 * w.norm(), "{g} vs {w}");
        }
    }
}
