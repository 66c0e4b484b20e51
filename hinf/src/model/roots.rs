//! Polynomial roots: eigenvalues of the balanced companion matrix, polished by
//! Newton's method on the polynomial itself.

use nalgebra::DMatrix;
use num_complex::Complex64;

use crate::model::poly::Poly;

/// Newton polishing steps per root; quadratic convergence from an
/// eigenvalue-accurate start needs two or three, the rest are a guard.
const NEWTON_STEPS: usize = 8;

/// Schur iteration limit handed to nalgebra (its default is 0 = unbounded).
const SCHUR_MAX_ITER: usize = 10_000;

/// The roots of `p` with multiplicity. Exact zero low-order coefficients give
/// exact roots at 0 (the integrator of `Aq = s` stays exactly on the axis).
/// Conjugate pairs stay exact conjugates; real roots stay real.
pub fn roots(p: &Poly) -> Vec<Complex64> {
    roots_with(p, true)
}

/// [`roots`] without the Newton polish: eigenvalue accuracy (backward
/// stable for the balanced companion matrix), for callers that only need
/// points near the roots, such as the stationary points of a sup, where
/// an error δ in the point moves the value by O(δ²).
pub fn roots_unpolished(p: &Poly) -> Vec<Complex64> {
    roots_with(p, false)
}

fn roots_with(p: &Poly, polished: bool) -> Vec<Complex64> {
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
    // nalgebra's balancing compares squared row and column norms and loops
    // for ever once one of them overflows to +inf (`inf/2 = inf`): a
    // coefficient ratio past ~1e154 (`den = [1, 1e300, 2]`) spun here. Such a
    // matrix is left unbalanced; the eigenvalue solvers below are bounded
    // (QR sweeps, Schur iterations, Durand–Kerner steps) whatever it holds.
    if m.norm_squared().is_finite() {
        nalgebra::linalg::balancing::balance_parlett_reinsch(&mut m);
    }
    let mut eig = Vec::with_capacity(n);
    // The balanced companion matrix is still upper Hessenberg. hqr works in place, so it
    // gets a copy: a fallback must start from the untouched matrix.
    let mut h = m.clone();
    if !hessenberg_eigenvalues(h.as_mut_slice(), n, &mut eig) {
        eig = match nalgebra::linalg::Schur::try_new(m, f64::EPSILON, SCHUR_MAX_ITER) {
            Some(s) => s.complex_eigenvalues().iter().copied().collect(),
            None => Vec::new(),
        };
    }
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
        let zp = if polished {
            polish(&reduced, &dp, z)
        } else {
            z
        };
        if z.im == 0.0 {
            out.push(Complex64::new(zp.re, 0.0));
        } else {
            out.push(zp);
            out.push(zp.conj());
        }
    }
    out
}

/// Double-shift QR sweeps allowed per eigenvalue before
/// [`hessenberg_eigenvalues`] gives up (EISPACK's limit).
const QR_SWEEPS_PER_EIGENVALUE: usize = 30;

/// The eigenvalues of the upper Hessenberg matrix `h` (n×n, column-major,
/// destroyed) by the implicit double-shift QR method of EISPACK's `hqr`
/// (Martin, Peters and Wilkinson), appended to `out`; conjugate pairs are
/// exact conjugates. Only the active block is updated, as no Schur vectors
/// are wanted. Returns false, with `out` cleared, when it does not
/// converge or meets a non-finite value.
pub fn hessenberg_eigenvalues(h: &mut [f64], n: usize, out: &mut Vec<Complex64>) -> bool {
    debug_assert_eq!(h.len(), n * n);
    let start_len = out.len();
    let ix = |i: usize, j: usize| i + j * n;
    let mut norm = 0.0;
    for j in 0..n {
        for i in 0..n.min(j + 2) {
            norm += h[ix(i, j)].abs();
        }
    }
    if !norm.is_finite() {
        return false;
    }
    let mut sweeps_left = QR_SWEEPS_PER_EIGENVALUE * n;
    let mut exshift = 0.0;
    let mut iter = 0;
    let mut en = n;
    while en > 0 {
        let e = en - 1;
        // A negligible subdiagonal element splits off the block l..=e.
        let mut l = e;
        while l > 0 {
            let mut s = h[ix(l - 1, l - 1)].abs() + h[ix(l, l)].abs();
            if s == 0.0 {
                s = norm;
            }
            if h[ix(l, l - 1)].abs() < f64::EPSILON * s {
                break;
            }
            l -= 1;
        }
        if l == e {
            out.push(Complex64::new(h[ix(e, e)] + exshift, 0.0));
            en -= 1;
            iter = 0;
            continue;
        }
        if l + 1 == e {
            // A 2×2 block: two real roots or a conjugate pair.
            let w = h[ix(e, e - 1)] * h[ix(e - 1, e)];
            let p = 0.5 * (h[ix(e - 1, e - 1)] - h[ix(e, e)]);
            let q = p * p + w;
            let z = q.abs().sqrt();
            let x = h[ix(e, e)] + exshift;
            if q >= 0.0 {
                let z = if p >= 0.0 { p + z } else { p - z };
                let r1 = x + z;
                let r2 = if z != 0.0 { x - w / z } else { r1 };
                out.push(Complex64::new(r1, 0.0));
                out.push(Complex64::new(r2, 0.0));
            } else {
                out.push(Complex64::new(x + p, z));
                out.push(Complex64::new(x + p, -z));
            }
            en -= 2;
            iter = 0;
            continue;
        }
        if sweeps_left == 0 {
            out.truncate(start_len);
            return false;
        }
        sweeps_left -= 1;
        // Shifts: the trailing 2×2 block, or Wilkinson's exceptional shift.
        let mut x = h[ix(e, e)];
        let mut y = h[ix(e - 1, e - 1)];
        let mut w = h[ix(e, e - 1)] * h[ix(e - 1, e)];
        if iter == 10 || iter == 20 {
            exshift += x;
            for i in 0..=e {
                h[ix(i, i)] -= x;
            }
            let s = h[ix(e, e - 1)].abs() + h[ix(e - 1, e - 2)].abs();
            x = 0.75 * s;
            y = x;
            w = -0.4375 * s * s;
        }
        iter += 1;
        // Two consecutive small subdiagonal elements: start the sweep at m.
        let mut m = e - 2;
        let (mut p, mut q, mut r);
        loop {
            let z = h[ix(m, m)];
            let rr = x - z;
            let ss = y - z;
            p = (rr * ss - w) / h[ix(m + 1, m)] + h[ix(m, m + 1)];
            q = h[ix(m + 1, m + 1)] - z - rr - ss;
            r = h[ix(m + 2, m + 1)];
            let inv = 1.0 / (p.abs() + q.abs() + r.abs());
            p *= inv;
            q *= inv;
            r *= inv;
            if m == l {
                break;
            }
            let u = h[ix(m, m - 1)].abs() * (q.abs() + r.abs());
            let v = p.abs() * (h[ix(m - 1, m - 1)].abs() + z.abs() + h[ix(m + 1, m + 1)].abs());
            if u < f64::EPSILON * v {
                break;
            }
            m -= 1;
        }
        for i in m + 2..=e {
            h[ix(i, i - 2)] = 0.0;
            if i > m + 2 {
                h[ix(i, i - 3)] = 0.0;
            }
        }
        // The double QR sweep on rows l..=e and columns m..=e.
        for k in m..e {
            let not_last = k + 1 != e;
            let mut scale = 1.0;
            if k != m {
                p = h[ix(k, k - 1)];
                q = h[ix(k + 1, k - 1)];
                r = if not_last { h[ix(k + 2, k - 1)] } else { 0.0 };
                scale = p.abs() + q.abs() + r.abs();
                if scale == 0.0 {
                    continue;
                }
                let inv = 1.0 / scale;
                p *= inv;
                q *= inv;
                r *= inv;
            }
            let s = (p * p + q * q + r * r).sqrt().copysign(p);
            if k != m {
                h[ix(k, k - 1)] = -s * scale;
            } else if l != m {
                h[ix(k, k - 1)] = -h[ix(k, k - 1)];
            }
            p += s;
            let inv_s = 1.0 / s;
            let (hx, hy, hz) = (p * inv_s, q * inv_s, r * inv_s);
            let inv_p = 1.0 / p;
            q *= inv_p;
            r *= inv_p;
            // Rows k, k+1 (and k+2) of columns k..=e: adjacent in each column.
            for j in k..=e {
                let col = &mut h[ix(k, j)..ix(k, j) + if not_last { 3 } else { 2 }];
                let mut t = col[0] + q * col[1];
                if not_last {
                    t += r * col[2];
                    col[2] -= t * hz;
                }
                col[0] -= t * hx;
                col[1] -= t * hy;
            }
            // Columns k, k+1 (and k+2) of rows l..=min(e, k+3).
            let rows = l..=e.min(k + 3);
            let (left, right) = h.split_at_mut(ix(0, k + 1));
            let ck = &mut left[ix(0, k)..ix(0, k) + n];
            let (ck1, ck2) = right.split_at_mut(n);
            for i in rows {
                let mut t = hx * ck[i] + hy * ck1[i];
                if not_last {
                    t += hz * ck2[i];
                    ck2[i] -= t * r;
                }
                ck[i] -= t;
                ck1[i] -= t * q;
            }
        }
    }
    if out[start_len..]
        .iter()
        .all(|z| z.re.is_finite() && z.im.is_finite())
    {
        true
    } else {
        out.truncate(start_len);
        false
    }
}

/// The eigenvalues of a square matrix: Hessenberg reduction, then
/// [`hessenberg_eigenvalues`]; nalgebra's Schur iteration if that fails.
pub fn matrix_eigenvalues(m: DMatrix<f64>) -> Vec<Complex64> {
    let n = m.nrows();
    let mut h = nalgebra::linalg::Hessenberg::new(m.clone()).h();
    let mut out = Vec::with_capacity(n);
    if hessenberg_eigenvalues(h.as_mut_slice(), n, &mut out) {
        out
    } else {
        m.complex_eigenvalues().iter().copied().collect()
    }
}

/// A Newton step at most this relative to |z| (a few ulps) ends the polish.
const POLISH_STEP_TOL: f64 = 4.0 * f64::EPSILON;

/// Newton on `p` from `z`, keeping only steps that reduce |p|.
fn polish(p: &Poly, dp: &Poly, z0: Complex64) -> Complex64 {
    let real = z0.im == 0.0;
    let mut z = z0;
    let mut pz = p.eval_c(z);
    let mut fz = pz.norm();
    for _ in 0..NEWTON_STEPS {
        let d = dp.eval_c(z);
        if d.norm() == 0.0 || fz == 0.0 {
            break;
        }
        let mut step = pz / d;
        if real {
            step.im = 0.0;
        }
        if step.norm() <= POLISH_STEP_TOL * z.norm() {
            break; // below rounding: the next value would not be smaller
        }
        let zn = z - step;
        let pzn = p.eval_c(zn);
        let fn_ = pzn.norm();
        if fn_.is_finite() && fn_ < fz {
            z = zn;
            pz = pzn;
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
    fn hessenberg_qr_agrees_with_nalgebra_schur() {
        // A dense matrix reduced to Hessenberg form, with real and complex
        // eigenvalues of mixed scale.
        let a = DMatrix::from_row_slice(
            6,
            6,
            &[
                4.0, -2.0, 1.0, 0.5, 3.0, -1.0, //
                1.0, 3.0, -4.0, 2.0, 0.0, 1.5, //
                0.0, 2.0, 1.0, -3.0, 1.0, 2.0, //
                -1.0, 0.5, 2.0, 5.0, -2.0, 0.0, //
                2.0, 1.0, 0.0, 1.0, -6.0, 4.0, //
                0.5, -1.0, 3.0, 0.0, 2.0, 0.1,
            ],
        );
        let want = sorted(a.complex_eigenvalues().iter().copied().collect());
        let mut h = nalgebra::linalg::Hessenberg::new(a).h();
        let mut got = Vec::new();
        assert!(hessenberg_eigenvalues(h.as_mut_slice(), 6, &mut got));
        let got = sorted(got);
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).norm() < 1e-12 * w.norm().max(1.0), "{g} vs {w}");
        }
    }

    #[test]
    fn a_coefficient_spread_past_f64_squares_ends() {
        // The companion matrix of s² + 1e300·s + 2 has squared norms beyond
        // f64: its balancing used to loop for ever. The roots are −1e300 and
        // −2e-300 (their product is 2, their sum −1e300); whatever accuracy
        // the unbalanced solvers reach, the call returns two roots.
        let r = Poly::from_desc(&[1.0, 1e300, 2.0]).roots();
        assert_eq!(r.len(), 2, "{r:?}");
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
