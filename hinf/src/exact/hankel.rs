//! The Hankel operator of a delayed rational symbol `e^(sT)·N(s)`: the test
//! whether 1 is one of its singular values (a two-point boundary-value
//! problem on [0, T] whose determinant is built from `e^(𝓗T)`), and a
//! Hilbert–Schmidt bound on its norm (docs/exact-dead-time.md, §3–§4).

use nalgebra::DMatrix;

use super::realization::Split;

/// The most a segment of the boundary-value march may grow a vector,
/// `‖𝓗‖₁·T/m ≤` this (so `‖e^(𝓗T/m)‖ ≤ e^8 ≈ 3000`): the orthonormalisation
/// after each segment then loses at most ~3.5 digits in the weakest
/// direction, so the determinant of eq. (17) keeps ~12 of f64's digits
/// however long the delay (eq. (18)). Measured: 4 instead of 8 doubles the
/// cost and moves γ_exact of the paper's designs by < 1e-13 relative.
pub const SEGMENT_GROWTH: f64 = 8.0;

/// Smallest reciprocal pivot ratio of a Kronecker (Sylvester/Lyapunov)
/// system accepted: the two spectra are separated by the jω axis, so the
/// system is well conditioned unless a root is within rounding of it.
pub const KRONECKER_RCOND_MIN: f64 = 1e-13;

/// Solve `a·X + X·b = c` (a: p×p, b: q×q) through the Kronecker form
/// `(I⊗a + bᵀ⊗I)·vec X = vec c`; `None` when singular (a and −b share an
/// eigenvalue, up to [`KRONECKER_RCOND_MIN`]).
pub fn sylvester(a: &DMatrix<f64>, b: &DMatrix<f64>, c: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    Kronecker::new(a, b)?.solve(c)
}

/// The Sylvester operator `X ↦ a·X + X·b` with its Kronecker system
/// factored once, for several right-hand sides.
struct Kronecker {
    shape: (usize, usize),
    lu: Option<nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>>,
}

impl Kronecker {
    /// `None` when singular (up to [`KRONECKER_RCOND_MIN`], as [`sylvester`]).
    fn new(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Option<Kronecker> {
        let (p, q) = (a.nrows(), b.nrows());
        if p == 0 || q == 0 {
            return Some(Kronecker {
                shape: (p, q),
                lu: None,
            });
        }
        let lu = (DMatrix::<f64>::identity(q, q).kronecker(a)
            + b.transpose().kronecker(&DMatrix::<f64>::identity(p, p)))
        .lu();
        (pivot_ratio(&lu) > KRONECKER_RCOND_MIN).then_some(Kronecker {
            shape: (p, q),
            lu: Some(lu),
        })
    }

    /// X with `a·X + X·b = c`.
    fn solve(&self, c: &DMatrix<f64>) -> Option<DMatrix<f64>> {
        let (p, q) = self.shape;
        let Some(lu) = &self.lu else {
            return Some(DMatrix::zeros(p, q));
        };
        let x = lu.solve(&DMatrix::from_column_slice(p * q, 1, c.as_slice()))?;
        Some(DMatrix::from_column_slice(p, q, x.as_slice()))
    }
}

/// The cross-Gramian equation (15), `A_a·P + P·A_a = R`, for one A_a with
/// its Kronecker system factored once: A_a (the companion matrix of Dc*)
/// is the same at every γ, only the right-hand side `B_a·C_a` moves.
pub struct CrossGramian {
    a: DMatrix<f64>,
    system: Kronecker,
}

impl CrossGramian {
    /// Factor the system of `a·X + X·a = ·`; `None` when it is singular (up
    /// to [`KRONECKER_RCOND_MIN`], as [`sylvester`]).
    pub fn new(a: &DMatrix<f64>) -> Option<CrossGramian> {
        Some(CrossGramian {
            a: a.clone(),
            system: Kronecker::new(a, a)?,
        })
    }

    /// P with `A_a·P + P·A_a = rhs`, for the A_a it was built for.
    fn solve(&self, rhs: &DMatrix<f64>) -> Option<DMatrix<f64>> {
        self.system.solve(rhs)
    }
}

/// The norm the segment exponential's argument is scaled to before its
/// Taylor series: 4 squarings for `‖𝓗h‖₁ ≤` [`SEGMENT_GROWTH`] = 8.
pub const TAYLOR_NORM: f64 = 0.5;

/// Taylor terms of the scaled segment exponential: the remainder after
/// degree 15 at norm 0.5 is below 0.5¹⁶/16! ≈ 7e-19, under f64's ε; four
/// Paterson–Stockmeyer blocks of four terms.
pub const SEGMENT_TAYLOR_DEGREE: usize = 15;

/// k! as f64.
fn factorial(k: usize) -> f64 {
    (1..=k).map(|i| i as f64).product()
}

/// The 1-norm (largest column sum).
fn norm1(m: &DMatrix<f64>) -> f64 {
    (0..m.ncols())
        .map(|j| m.column(j).iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// `acc += f·m`, element-wise.
fn add_scaled(acc: &mut DMatrix<f64>, f: f64, m: &DMatrix<f64>) {
    for (a, &v) in acc.as_mut_slice().iter_mut().zip(m.as_slice()) {
        *a += f * v;
    }
}

/// `Σ_{j≤7} c_j·M^j` for the powers `[M, M², M³]` and `M⁴` of an n×n `M`
/// (Paterson–Stockmeyer: one product besides the shared powers).
fn poly7(c: &[f64; 8], powers: &[&DMatrix<f64>; 3], m4: &DMatrix<f64>) -> DMatrix<f64> {
    let n = m4.nrows();
    let block = |k: usize| {
        let mut acc = DMatrix::<f64>::zeros(n, n);
        for i in 0..n {
            acc[(i, i)] = c[4 * k];
        }
        for (i, p) in powers.iter().enumerate() {
            add_scaled(&mut acc, c[4 * k + i + 1], p);
        }
        acc
    };
    let mut out = m4 * block(1);
    add_scaled(&mut out, 1.0, &block(0));
    out
}

/// `e^m` for `m = 𝓗·h` of the coupling form `[[A, K], [−K, −A]]` (eq. (14)),
/// by scaling and squaring. In the orthogonal basis `P = [[I, I], [I, −I]]/√2`
/// it is `m′ = P·m·P = [[0, X], [Y, 0]]`, `X = A − K`, `Y = A + K`, whose even
/// powers are block diagonal: `m′^(2j) = diag((XY)^j, (YX)^j)`. So the
/// Taylor series of degree [`SEGMENT_TAYLOR_DEGREE`] = 15 of `m′/2^s`
/// (`‖m′/2^s‖₁ ≤` [`TAYLOR_NORM`]) is
/// `[[C(XY), X·S(YX)], [Y·S(XY), C(YX)]]` with `C(M) = Σ_{j≤7} M^j/(2j)!`,
/// `S(M) = Σ_{j≤7} M^j/(2j+1)!`: 14 products of n×n matrices (under two of
/// 2n×2n) instead of six of 2n×2n; then `s` squarings (eq. (18)) and back
/// by P.
fn segment_exp(m: &DMatrix<f64>) -> DMatrix<f64> {
    let n = m.nrows() / 2;
    debug_assert!(
        (m.view((n, n), (n, n)) + m.view((0, 0), (n, n))).amax() == 0.0
            && (m.view((n, 0), (n, n)) + m.view((0, n), (n, n))).amax() == 0.0
    );
    let x = DMatrix::from_fn(n, n, |i, j| m[(i, j)] - m[(i, j + n)]);
    let y = DMatrix::from_fn(n, n, |i, j| m[(i, j)] + m[(i, j + n)]);
    let squarings = (norm1(&x).max(norm1(&y)) / TAYLOR_NORM)
        .log2()
        .ceil()
        .max(0.0) as i32;
    let scale = 0.5f64.powi(squarings);
    let (x, y) = (x * scale, y * scale);
    let even: [f64; 8] = std::array::from_fn(|j| 1.0 / factorial(2 * j));
    let odd: [f64; 8] = std::array::from_fn(|j| 1.0 / factorial(2 * j + 1));
    debug_assert_eq!(2 * 7 + 1, SEGMENT_TAYLOR_DEGREE);
    // [C(M), S(M)] from the shared powers of M.
    let series = |mm: &DMatrix<f64>| {
        let m2 = mm * mm;
        let m3 = &m2 * mm;
        let m4 = &m2 * &m2;
        let powers = [mm, &m2, &m3];
        [poly7(&even, &powers, &m4), poly7(&odd, &powers, &m4)]
    };
    let [c_xy, s_xy] = series(&(&x * &y));
    let [c_yx, s_yx] = series(&(&y * &x));
    let mut e = DMatrix::zeros(2 * n, 2 * n);
    e.view_mut((0, 0), (n, n)).copy_from(&c_xy);
    e.view_mut((0, n), (n, n)).copy_from(&(&x * s_yx));
    e.view_mut((n, 0), (n, n)).copy_from(&(&y * s_xy));
    e.view_mut((n, n), (n, n)).copy_from(&c_yx);
    for _ in 0..squarings {
        e = &e * &e;
    }
    // P·e·P with e = [[p, q], [r, t]]: ½[[p+q+r+t, p−q+r−t], [p+q−r−t, p−q−r+t]].
    DMatrix::from_fn(2 * n, 2 * n, |i, j| {
        let (i0, j0) = (i % n, j % n);
        let (p, q, r, t) = (
            e[(i0, j0)],
            e[(i0, j0 + n)],
            e[(i0 + n, j0)],
            e[(i0 + n, j0 + n)],
        );
        let (sq, sr) = (
            if j < n { 1.0 } else { -1.0 },
            if i < n { 1.0 } else { -1.0 },
        );
        0.5 * ((p + sq * q) + sr * (r + sq * t))
    })
}

/// |min pivot|/|max pivot| of an LU factorisation (0 for a singular or
/// non-finite one).
pub fn pivot_ratio(lu: &nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>) -> f64 {
    let u = lu.u();
    let d = u.diagonal();
    let max = d.iter().map(|v| v.abs()).fold(0.0, f64::max);
    let min = d.iter().map(|v| v.abs()).fold(f64::INFINITY, f64::min);
    let ratio = min / max;
    if ratio.is_finite() { ratio } else { 0.0 }
}

/// `e^m`, with the empty matrix handled.
fn expm(m: &DMatrix<f64>) -> DMatrix<f64> {
    if m.nrows() == 0 { m.clone() } else { m.exp() }
}

/// `Σ aᵢ·bᵢ` with four partial sums (independent chains the CPU can
/// overlap; the order of the additions is fixed, so the result is
/// deterministic).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let (a4, b4) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = a4
        .remainder()
        .iter()
        .zip(b4.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in a4.zip(b4) {
        for k in 0..4 {
            acc[k] += x[k] * y[k];
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// The orthonormal basis of the column span of `m` (full column rank):
/// classical Gram–Schmidt with reorthogonalisation (each column projected
/// out twice; "twice is enough": orthonormal to rounding for any condition
/// below 1/ε). It is the Q of the QR factorisation with a positive
/// diagonal of R, which is continuous in `m`, so eq. (17) stays continuous
/// in γ.
fn orthonormal(mut m: DMatrix<f64>) -> DMatrix<f64> {
    let rows = m.nrows();
    if rows == 0 {
        return m;
    }
    let mut coeffs = Vec::with_capacity(m.ncols());
    // Column-major storage: column j is `data[j·rows..(j + 1)·rows]`.
    let data = m.as_mut_slice();
    for j in 0..data.len() / rows {
        let (done, rest) = data.split_at_mut(j * rows);
        let col = &mut rest[..rows];
        for _pass in 0..2 {
            coeffs.clear();
            coeffs.extend(done.chunks_exact(rows).map(|prev| dot(prev, col)));
            for (prev, &r) in done.chunks_exact(rows).zip(&coeffs) {
                for (c, p) in col.iter_mut().zip(prev) {
                    *c -= r * p;
                }
            }
        }
        let norm = dot(col, col).sqrt();
        if norm > 0.0 {
            col.iter_mut().for_each(|c| *c /= norm);
        }
    }
    m
}

/// The data of the singularity test at one γ: the realisation of N (stable
/// and anti-stable parts) and the delay, with the march's segment count.
pub struct BoundaryProblem<'a> {
    /// N = N_s + N_a.
    pub split: &'a Split,
    /// The delay T (in the problem's frequency scale), s.
    pub delay: f64,
}

/// The number of segments (even, ≥ 2) of the march for a coupling matrix
/// 𝓗 and delay T: `‖𝓗‖₁·T/m ≤` [`SEGMENT_GROWTH`].
pub fn segments(h: &DMatrix<f64>, delay: f64) -> usize {
    let m = (norm1(h) * delay / SEGMENT_GROWTH).ceil();
    let m = if m.is_finite() { m as usize } else { 2 };
    (m.max(2) + 1) & !1
}

impl BoundaryProblem<'_> {
    /// 𝓗 of eq. (14): `[[A, B·C], [−B·C, −A]]` for the realisation
    /// (A, B, C) of N = N_s + N_a, at singular value 1.
    pub fn coupling(&self) -> DMatrix<f64> {
        let (s, a) = (&self.split.stable, &self.split.anti);
        let (ns, na) = (s.order(), a.order());
        let n = ns + na;
        let mut ad = DMatrix::zeros(n, n);
        ad.view_mut((0, 0), (ns, ns)).copy_from(&s.a);
        ad.view_mut((ns, ns), (na, na)).copy_from(&a.a);
        let mut b = DMatrix::zeros(n, 1);
        b.view_mut((0, 0), (ns, 1)).copy_from(&s.b);
        b.view_mut((ns, 0), (na, 1)).copy_from(&a.b);
        let mut c = DMatrix::zeros(1, n);
        c.view_mut((0, 0), (1, ns)).copy_from(&s.c);
        c.view_mut((0, ns), (1, na)).copy_from(&a.c);
        let k = &b * &c;
        let mut h = DMatrix::zeros(2 * n, 2 * n);
        h.view_mut((0, 0), (n, n)).copy_from(&ad);
        h.view_mut((0, n), (n, n)).copy_from(&k);
        h.view_mut((n, 0), (n, n)).copy_from(&(-&k));
        h.view_mut((n, n), (n, n)).copy_from(&(-&ad));
        h
    }

    /// The determinant of eq. (17): zero exactly when 1 is a singular value
    /// of the Hankel operator with symbol `e^(sT)·N(s)`, continuous in the
    /// data, in [−1, 1]. `segments` is the (even) number of march segments.
    /// `None` when the cross-Gramian equation (15) is singular.
    pub fn determinant(&self, segments: usize) -> Option<f64> {
        self.determinant_with(segments, None)
    }

    /// [`BoundaryProblem::determinant`] with the cross-Gramian system of
    /// eq. (15) factored beforehand (used when it is for this A_a; solved
    /// afresh otherwise).
    pub fn determinant_with(&self, segments: usize, gramian: Option<&CrossGramian>) -> Option<f64> {
        if self.split.stable.order() + self.split.anti.order() == 0 {
            return Some(1.0);
        }
        let [plus, minus] = self.march(segments, gramian)?.factors();
        Some(plus.determinant() * minus.determinant())
    }

    /// The boundary subspaces of eq. (16) marched to the midpoint.
    fn march(&self, segments: usize, gramian: Option<&CrossGramian>) -> Option<March> {
        let (s, a) = (&self.split.stable, &self.split.anti);
        let (ns, na) = (s.order(), a.order());
        let n = ns + na;
        // Eq. (15): A_a·P + P·A_a = B_a·C_a.
        let rhs = &a.b * &a.c;
        let px = match gramian {
            Some(g) if g.a == a.a => g.solve(&rhs)?,
            _ => sylvester(&a.a, &a.a, &rhs)?,
        };
        // Eq. (16): the boundary subspace at z = 0, in the coordinates
        // w = [y_s; y_a; ŷ_s; ŷ_a] (the one at z = T is its mirror).
        let mut n0 = DMatrix::zeros(2 * n, n);
        for i in 0..na {
            n0[(ns + i, i)] = 1.0;
        }
        for i in 0..ns {
            n0[(n + i, na + i)] = 1.0;
        }
        n0.view_mut((n + ns, 0), (na, na)).copy_from(&(-&px));
        // N_T = S·N₀ and e^(−𝓗z) = S·e^(𝓗z)·S (S the mirror): the march
        // from z = T backward is the mirror of the march from z = 0
        // forward, so only the latter is computed.
        let h = self.coupling();
        let m = segments.max(2) & !1;
        let step = self.delay / m as f64;
        let forward = segment_exp(&(&h * step));
        let mut u = orthonormal(n0);
        for _ in 0..m / 2 {
            u = orthonormal(&forward * &u);
        }
        Some(March {
            u,
            forward,
            half_steps: m / 2,
        })
    }

    /// The two smallest singular values of the matrix of eq. (17) (the two
    /// marched orthonormal bases side by side): at a singular value 1 of
    /// the Hankel operator the smallest vanishes, and the second one
    /// measures how far that singular value is from being multiple.
    pub fn smallest_singular_values(&self, segments: usize) -> Option<(f64, f64)> {
        let [plus, minus] = self.march(segments, None)?.factors();
        let mut sv: Vec<f64> = plus.singular_values().iter().copied().collect();
        sv.extend(minus.singular_values().iter());
        sv.sort_by(f64::total_cmp);
        Some((*sv.first()?, *sv.get(1)?))
    }

    /// At a γ where eq. (17) vanishes: the solution of the boundary-value
    /// problem (14), (16) at both ends, `w(0)` and `w(T)`, normalised to
    /// unit midpoint norm, and the eigenvalue λ = ±1 of the Hankel operator
    /// it belongs to (+1 for a solution symmetric under the mirror
    /// `w ↦ [ŷ(T − z); y(T − z)]`, −1 for an antisymmetric one).
    pub fn null_solution(&self, segments: usize) -> Option<NullSolution> {
        let n = self.split.stable.order() + self.split.anti.order();
        let march = self.march(segments, None)?;
        // The null vector of [u, S·u] is [z; ±z]/√2 for the null vector z
        // of u₁ ± u₂ (the factor with the smaller least singular value).
        let smallest = |f: DMatrix<f64>| -> Option<(f64, nalgebra::DVector<f64>)> {
            let svd = f.svd(false, true);
            let k = (0..n)
                .min_by(|&i, &j| svd.singular_values[i].total_cmp(&svd.singular_values[j]))?;
            Some((svd.singular_values[k], svd.v_t?.row(k).transpose()))
        };
        let [plus, minus] = march.factors();
        let (sp, zp) = smallest(plus)?;
        let (sm, zm) = smallest(minus)?;
        let z = if sp <= sm { zp } else { zm };
        let mid = &march.u * z * std::f64::consts::FRAC_1_SQRT_2;
        let (mut w0, mut wt) = (mid.clone(), mid);
        let swap = |w: &nalgebra::DVector<f64>| {
            let mut out = w.clone();
            out.rows_mut(0, n).copy_from(&w.rows(n, n));
            out.rows_mut(n, n).copy_from(&w.rows(0, n));
            out
        };
        for _ in 0..march.half_steps {
            // e^(−𝓗h)·w = S·e^(𝓗h)·S·w.
            w0 = swap(&(&march.forward * swap(&w0)));
            wt = &march.forward * &wt;
        }
        let lambda = if wt.dot(&swap(&w0)) >= 0.0 { 1.0 } else { -1.0 };
        Some(NullSolution { w0, wt, lambda })
    }
}

/// The march of eq. (18): the forward orthonormal basis at the midpoint
/// (the backward one is its mirror `S·u`), with the segment map used.
struct March {
    u: DMatrix<f64>,
    forward: DMatrix<f64>,
    half_steps: usize,
}

impl March {
    /// `u₁ ± u₂` for `u = [u₁; u₂]`: the matrix of eq. (17), `[u, S·u] =
    /// [[u₁, u₂], [u₂, u₁]]`, is orthogonally similar to
    /// `diag(u₁ + u₂, u₁ − u₂)` (by `[[I, I], [I, −I]]/√2` on both sides),
    /// so its determinant is the product of theirs and its singular values
    /// the union of theirs.
    fn factors(&self) -> [DMatrix<f64>; 2] {
        let n = self.u.ncols();
        let u = &self.u;
        [
            DMatrix::from_fn(n, n, |i, j| u[(i, j)] + u[(i + n, j)]),
            DMatrix::from_fn(n, n, |i, j| u[(i, j)] - u[(i + n, j)]),
        ]
    }
}

/// A solution of the boundary-value problem at a singular value 1.
#[derive(Clone, Debug)]
pub struct NullSolution {
    /// w(0).
    pub w0: nalgebra::DVector<f64>,
    /// w(T).
    pub wt: nalgebra::DVector<f64>,
    /// The Hankel operator's eigenvalue, ±1.
    pub lambda: f64,
}

/// The Hilbert–Schmidt norm of the Hankel operator with symbol
/// `e^(sT)·(N_s + N_a)` (eq. (20)): `sqrt(∫₀^∞ x·h(x)² dx)` for its kernel
/// `h(x) = n(T − x)`. An upper bound on the operator norm. `None` when a
/// Lyapunov equation is singular.
pub fn hilbert_schmidt(split: &Split, delay: f64) -> Option<f64> {
    let (s, a) = (&split.stable, &split.anti);
    // ∫₀^T (T − z)·(c e^(Az) b)² dz: the state v⊗v of d(v⊗v)/dz = (A⊕A)(v⊗v)
    // integrated twice (Van Loan), v(0) = b.
    let ns = s.order();
    let finite = if ns == 0 || delay == 0.0 {
        0.0
    } else {
        let n2 = ns * ns;
        let i = DMatrix::<f64>::identity(ns, ns);
        let mut z = DMatrix::zeros(n2 + 2, n2 + 2);
        z.view_mut((0, 0), (n2, n2))
            .copy_from(&(s.a.kronecker(&i) + i.kronecker(&s.a)));
        z.view_mut((n2, 0), (1, n2)).copy_from(&s.c.kronecker(&s.c));
        z[(n2 + 1, n2)] = 1.0;
        let e = expm(&(z * delay));
        let x0 = s.b.kronecker(&s.b);
        (0..n2).map(|j| e[(n2 + 1, j)] * x0[(j, 0)]).sum::<f64>()
    };
    // ∫₀^∞ (y + T)·(c_a e^(−A_a y) b_a)² dy = c_a (P₁ + T·P₀) c_aᵀ with
    // A_a P₀ + P₀ A_aᵀ = b_a b_aᵀ and A_a P₁ + P₁ A_aᵀ = P₀.
    let tail = if a.order() == 0 {
        0.0
    } else {
        // One factorisation of the Lyapunov operator for both solves.
        let lyap = Kronecker::new(&a.a, &a.a.transpose())?;
        let p0 = lyap.solve(&(&a.b * a.b.transpose()))?;
        let p1 = lyap.solve(&p0)?;
        (&a.c * (p1 + p0 * delay) * a.c.transpose())[(0, 0)]
    };
    let total = finite + tail;
    (total.is_finite() && total >= 0.0).then(|| total.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two exponentials of a matrix of norm 8 (entries of e^8 ≈ 3000) by
    /// different methods agree to a few ε times that growth; 1e-12
    /// relative to the largest entry is far above it.
    const EXP_REL: f64 = 1e-12;

    /// The mirror `S = [[0, I], [I, 0]]` applied to the rows of `m` (2n rows):
    /// `[y; ŷ] ↦ [ŷ; y]`. `S·𝓗·S = −𝓗` (eq. (14)), so `e^(−𝓗z) = S·e^(𝓗z)·S`,
    /// and `N_T = S·N₀` (eq. (16)).
    fn mirror(m: &DMatrix<f64>) -> DMatrix<f64> {
        let n = m.nrows() / 2;
        let mut out = m.clone();
        out.rows_mut(0, n).copy_from(&m.rows(n, n));
        out.rows_mut(n, n).copy_from(&m.rows(0, n));
        out
    }

    /// A deterministic non-normal matrix with entries in [−1, 1].
    fn test_matrix(size: usize) -> DMatrix<f64> {
        DMatrix::from_fn(size, size, |i, j| {
            ((i * 7 + j * 13 + i * j) % 17) as f64 / 8.0 - 1.0
        })
    }

    /// The segment exponential (the block Taylor series in the basis P,
    /// scaling and squaring) against nalgebra's Padé expm, on a matrix of
    /// the coupling form `[[A, K], [−K, −A]]` with a non-normal A.
    #[test]
    fn the_segment_exponential_matches_a_pade_exponential() {
        let n = 9;
        let a = test_matrix(n);
        let k = test_matrix(n).transpose() * 0.5;
        let mut m = DMatrix::zeros(2 * n, 2 * n);
        m.view_mut((0, 0), (n, n)).copy_from(&a);
        m.view_mut((0, n), (n, n)).copy_from(&k);
        m.view_mut((n, 0), (n, n)).copy_from(&(-&k));
        m.view_mut((n, n), (n, n)).copy_from(&(-&a));
        let m = &m * (SEGMENT_GROWTH / norm1(&m));
        let (got, want) = (segment_exp(&m), m.exp());
        let scale = want.amax();
        assert!(
            (&got - &want).amax() <= EXP_REL * scale,
            "{:e}",
            (&got - &want).amax() / scale
        );
    }

    /// The mirror identity the march relies on: S·𝓗·S = −𝓗 for the
    /// coupling matrix of a split with both parts.
    #[test]
    fn the_coupling_matrix_is_similar_to_its_negative_under_the_mirror() {
        use crate::model::poly::Poly;
        let split = super::super::realization::split(
            &Poly::from_desc(&[1.0, 0.5, 2.0]),
            &Poly::from_desc(&[1.0, 3.0, 2.0]),
            &Poly::from_desc(&[1.0, -1.5]),
        )
        .expect("split");
        let bvp = BoundaryProblem {
            split: &split,
            delay: 1.0,
        };
        let h = bvp.coupling();
        assert_eq!(mirror(&mirror(&h).transpose()).transpose(), -h);
    }
}
