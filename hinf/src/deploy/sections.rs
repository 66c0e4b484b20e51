//! Second-order sections: pairing, ordering and scaling.
//!
//! Sections use controller-core's sign convention (documented once, in
//! `controller_core::coefficients`): `H(z) = (b0 + b1z⁻¹ + b2z⁻²)/(1 + a1z⁻¹ + a2z⁻²)`.
//!
//! - **Pairing**: poles are grouped in conjugate pairs, real poles two by two
//!   in order of their distance to the unit circle (one first-order section
//!   for an odd count). Starting with the group closest to the unit circle,
//!   each group takes the still-free zeros nearest to its poles, so that
//!   sections are as flat as possible (low peak gain).
//! - **Ordering**: poles farthest from the unit circle first, closest last
//!   (MATLAB's "up" order): the narrow-band, high-gain sections come last, so
//!   little of the cascade amplifies their rounding noise, and the integrator
//!   section (`z = 1`), whose output is not bounded for a bounded input, is the
//!   last one: its output is the controller's output, bounded by saturation.
//! - **Scaling** (the norm used): the **ℓ1 norm of the impulse response** from
//!   the cascade input to the output of every section but the last is made 1,
//!   so `|node| ≤ ‖h‖₁·max|x| ≤ max|x|`: no node between sections can leave
//!   the input's range, for *any* input within the range (a worst-case, not an
//!   RMS, bound). The last section carries the remaining gain.
//! - **The integrator** stays exact: in a section with poles `1` and `p`,
//!   `a1 = −(1 + p)` is rounded once and `a2 = −(1 + a1)`, so
//!   `(1 + a1) + a2 == 0` holds exactly in f64 (controller-core's test).

use controller_core::coefficients::Section;
use num_complex::Complex64;

use crate::deploy::discretise::ZTf;

/// The impulse response is summed until this many samples …
const L1_MAX_SAMPLES: usize = 2_000_000;
/// … or until a whole window of this many samples adds less than
/// [`L1_REL_TOL`] of the sum.
const L1_TAIL_WINDOW: usize = 4096;
/// Relative size of the neglected tail of an ℓ1 norm.
const L1_REL_TOL: f64 = 1e-13;

/// A problem building sections.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SectionsError {
    /// More zeros than poles.
    #[error("improper transfer function: {zeros} zeros, {poles} poles")]
    Improper {
        /// Zeros.
        zeros: usize,
        /// Poles.
        poles: usize,
    },
    /// A pole on or outside the unit circle that is not the integrator at z = 1,
    /// or more than one integrator.
    #[error(
        "pole at {re} + {im}j is not strictly inside the unit circle (only one pole at z = 1 is allowed)"
    )]
    UnstablePole {
        /// Real part.
        re: f64,
        /// Imaginary part.
        im: f64,
    },
    /// An ℓ1 norm that is zero, infinite or did not converge.
    #[error("the ℓ1 norm to section {index}'s output is {value} (not finite and > 0)")]
    Norm {
        /// The section index.
        index: usize,
        /// The value.
        value: f64,
    },
}

/// Poles and zeros of one section.
#[derive(Clone, Debug, PartialEq)]
pub struct Group {
    /// One or two poles (a conjugate pair or reals).
    pub poles: Vec<Complex64>,
    /// Zero, one or two zeros.
    pub zeros: Vec<Complex64>,
}

fn is_one(p: Complex64) -> bool {
    p == Complex64::new(1.0, 0.0)
}

/// Units of roots: a conjugate pair (represented by its upper member) or a real root.
fn units(roots: &[Complex64]) -> Vec<Vec<Complex64>> {
    let mut out = Vec::new();
    for &r in roots {
        if r.im == 0.0 {
            out.push(vec![r]);
        } else if r.im > 0.0 {
            out.push(vec![r, r.conj()]);
        }
    }
    out
}

fn dist_to_circle(p: &[Complex64]) -> f64 {
    p.iter()
        .map(|r| 1.0 - r.norm())
        .fold(f64::INFINITY, f64::min)
}

/// Pair poles with nearest zeros; the result is in cascade order (poles
/// farthest from the unit circle first).
pub fn pair(tf: &ZTf) -> Result<Vec<Group>, SectionsError> {
    if tf.zeros.len() > tf.poles.len() {
        return Err(SectionsError::Improper {
            zeros: tf.zeros.len(),
            poles: tf.poles.len(),
        });
    }
    let mut integrators = 0;
    for &p in &tf.poles {
        if is_one(p) {
            integrators += 1;
        }
        if (!is_one(p) && p.norm() >= 1.0) || integrators > 1 {
            return Err(SectionsError::UnstablePole { re: p.re, im: p.im });
        }
    }
    let pole_units = units(&tf.poles);
    let (complex, mut real): (Vec<_>, Vec<_>) = pole_units.into_iter().partition(|u| u.len() == 2);
    // Reals closest to the circle first (the integrator first of all).
    real.sort_by(|a, b| dist_to_circle(a).total_cmp(&dist_to_circle(b)));
    let mut groups: Vec<Vec<Complex64>> = complex;
    let mut it = real.into_iter();
    while let Some(a) = it.next() {
        match it.next() {
            Some(b) => groups.push(vec![a[0], b[0]]),
            None => groups.push(a),
        }
    }
    // Closest to the unit circle first while choosing zeros.
    groups.sort_by(|a, b| dist_to_circle(a).total_cmp(&dist_to_circle(b)));
    let mut free = units(&tf.zeros);
    let mut out = Vec::with_capacity(groups.len());
    for poles in groups {
        let mut zeros = Vec::new();
        let near = |u: &Vec<Complex64>| {
            u.iter()
                .map(|z| {
                    poles
                        .iter()
                        .map(|p| (z - p).norm())
                        .fold(f64::INFINITY, f64::min)
                })
                .fold(f64::INFINITY, f64::min)
        };
        while zeros.len() < poles.len() {
            let room = poles.len() - zeros.len();
            let best = free
                .iter()
                .enumerate()
                .filter(|(_, u)| u.len() <= room)
                .min_by(|a, b| near(a.1).total_cmp(&near(b.1)))
                .map(|(i, _)| i);
            match best {
                Some(i) => zeros.extend(free.swap_remove(i)),
                None => break,
            }
        }
        out.push(Group { poles, zeros });
    }
    // Leftover real zeros (possible when complex zeros could not fit a group):
    // put them into groups with a free slot.
    for u in free {
        for r in u {
            if let Some(g) = out
                .iter_mut()
                .find(|g| g.zeros.len() < g.poles.len() && r.im == 0.0)
            {
                g.zeros.push(r);
            } else if let Some(g) = out.iter_mut().find(|g| g.zeros.len() < 2) {
                g.zeros.push(r);
            }
        }
    }
    // Cascade order: farthest from the circle first.
    out.reverse();
    Ok(out)
}

/// Monic polynomial coefficients in z⁻¹ of `Π(1 − rᵢz⁻¹)`, at most 2 roots.
fn monic2(r: &[Complex64]) -> [f64; 3] {
    match r {
        [] => [1.0, 0.0, 0.0],
        [a] => [1.0, -a.re, 0.0],
        [a, b] => {
            if a.im != 0.0 {
                [1.0, -2.0 * a.re, a.norm_sqr()]
            } else {
                [1.0, -(a.re + b.re), a.re * b.re]
            }
        }
        _ => [f64::NAN; 3],
    }
}

/// The unscaled section of a group: monic numerator (shifted by z⁻¹ for each
/// missing zero) and monic denominator, with the integrator kept exact.
pub fn group_section(g: &Group) -> Section {
    let mut a = monic2(&g.poles);
    if let Some(k) = g.poles.iter().position(|&p| is_one(p)) {
        match g.poles.len() {
            1 => a = [1.0, -1.0, 0.0],
            _ => {
                let other = g.poles[1 - k].re;
                let a1 = -(1.0 + other);
                a = [1.0, a1, -(1.0 + a1)];
            }
        }
    }
    let num = monic2(&g.zeros);
    // z^(−missing) shift: the group has `poles.len()` poles and fewer zeros.
    let missing = g.poles.len() - g.zeros.len().min(g.poles.len());
    let mut b = [0.0; 3];
    for i in 0..3 {
        if i + missing < 3 {
            b[i + missing] = num[i];
        }
    }
    Section::new(b[0], b[1], b[2], a[1], a[2])
}

/// Run `x` through `sections` (DF1 in f64), returning each section's output.
pub fn run_f64(sections: &[Section], state: &mut [[f64; 4]], x: f64, nodes: &mut [f64]) {
    let mut v = x;
    for (i, s) in sections.iter().enumerate() {
        let st = &mut state[i];
        let y = s.b0 * v + s.b1 * st[0] + s.b2 * st[1] - s.a1 * st[2] - s.a2 * st[3];
        *st = [v, st[0], y, st[2]];
        nodes[i] = y;
        v = y;
    }
}

/// ℓ1 norms of the impulse responses from the input to every section's output
/// (∞ downstream of an integrator).
pub fn node_l1_norms(sections: &[Section]) -> Vec<f64> {
    let n = sections.len();
    let mut sums = vec![0.0; n];
    let mut window = vec![0.0; n];
    let mut state = vec![[0.0; 4]; n];
    let mut nodes = vec![0.0; n];
    let first_integrator = sections.iter().position(|s| s.is_integrator()).unwrap_or(n);
    for k in 0..L1_MAX_SAMPLES {
        run_f64(
            sections,
            &mut state,
            if k == 0 { 1.0 } else { 0.0 },
            &mut nodes,
        );
        for i in 0..first_integrator {
            sums[i] += nodes[i].abs();
            window[i] += nodes[i].abs();
        }
        if (k + 1) % L1_TAIL_WINDOW == 0 {
            let done = (0..first_integrator).all(|i| window[i] <= L1_REL_TOL * sums[i]);
            window.iter_mut().for_each(|w| *w = 0.0);
            if done {
                break;
            }
        }
    }
    for s in sums.iter_mut().skip(first_integrator) {
        *s = f64::INFINITY;
    }
    sums
}

/// A cascade: `gain·Π sections` in list order.
#[derive(Clone, Debug, PartialEq)]
pub struct Sos {
    /// Overall gain.
    pub gain: f64,
    /// Sections in cascade order.
    pub sections: Vec<Section>,
    /// ℓ1 norm from the input to each section's output after scaling (∞ at
    /// and after the integrator).
    pub node_l1: Vec<f64>,
}

/// Pair, order and scale `tf·input_gain` so that every node but the last has
/// unit ℓ1 gain from the input (see the module docs). `gain` of the result
/// is 1: the whole gain is in the sections, as the Q31 tables need.
pub fn build(tf: &ZTf, input_gain: f64) -> Result<Sos, SectionsError> {
    let groups = pair(tf)?;
    let mut sections: Vec<Section> = groups.iter().map(group_section).collect();
    if sections.is_empty() {
        // A constant law: one pass-through section carries the gain.
        sections.push(Section::IDENTITY);
    }
    let mut remaining = tf.gain * input_gain;
    let last = sections.len() - 1;
    for i in 0..last {
        let norms = node_l1_norms(&sections[..=i]);
        let v = norms[i];
        if !(v.is_finite() && v > 0.0) {
            return Err(SectionsError::Norm { index: i, value: v });
        }
        let s = 1.0 / v;
        scale_num(&mut sections[i], s);
        remaining /= s;
    }
    scale_num(&mut sections[last], remaining);
    let node_l1 = node_l1_norms(&sections);
    Ok(Sos {
        gain: 1.0,
        sections,
        node_l1,
    })
}

fn scale_num(s: &mut Section, k: f64) {
    s.b0 *= k;
    s.b1 *= k;
    s.b2 *= k;
}

/// The cascade's transfer function evaluated at `z`.
pub fn eval(sections: &[Section], gain: f64, z: Complex64) -> Complex64 {
    let zi = 1.0 / z;
    sections.iter().fold(Complex64::new(gain, 0.0), |acc, s| {
        acc * (s.b0 + zi * (s.b1 + zi * s.b2)) / (1.0 + zi * (s.a1 + zi * s.a2))
    })
}

/// The cascade as a [`ZTf`] (roots of each section, so exact section
/// properties such as the integrator survive).
pub fn to_ztf(sections: &[Section], gain: f64) -> ZTf {
    let mut zeros = Vec::new();
    let mut poles = Vec::new();
    let mut k = gain;
    for s in sections {
        // z²·H(z) = (b0z² + b1z + b2)/(z² + a1z + a2).
        let num = crate::model::poly::Poly::new(vec![s.b2, s.b1, s.b0]);
        k *= num.leading();
        zeros.extend(num.roots());
        if s.is_integrator() {
            // (z − 1)(z − a2): keep the integrator exactly at 1.
            poles.push(Complex64::new(1.0, 0.0));
            poles.push(Complex64::new(s.a2, 0.0));
        } else {
            poles.extend(crate::model::poly::Poly::new(vec![s.a2, s.a1, 1.0]).roots());
        }
    }
    // First-order sections (b2 = a2 = 0) give a zero and a pole at exactly 0: cancel them.
    let origin = Complex64::new(0.0, 0.0);
    while let (Some(i), Some(j)) = (
        zeros.iter().position(|&z| z == origin),
        poles.iter().position(|&p| p == origin),
    ) {
        zeros.swap_remove(i);
        poles.swap_remove(j);
    }
    ZTf {
        zeros,
        poles,
        gain: k,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c(re: f64, im: f64) -> Complex64 {
        Complex64::new(re, im)
    }

    fn law() -> ZTf {
        ZTf {
            zeros: vec![
                c(0.95, 0.0),
                c(0.9, 0.0),
                c(-1.0, 0.0),
                c(0.5, 0.3),
                c(0.5, -0.3),
            ],
            poles: vec![
                c(1.0, 0.0),
                c(0.93, 0.0),
                c(0.92, 0.0),
                c(0.7, 0.2),
                c(0.7, -0.2),
            ],
            gain: 0.004,
        }
    }

    #[test]
    fn sections_reproduce_the_law() {
        let tf = law();
        let sos = build(&tf, 3.0).unwrap();
        for th in [1e-3, 0.05, 0.7, 2.0, 3.1] {
            let z = Complex64::from_polar(1.0, th);
            let want = tf.eval(z) * 3.0;
            let got = eval(&sos.sections, sos.gain, z);
            // Evaluating 1 + a1z⁻¹ + a2z⁻² near the integrator cancels terms of
            // size ~2 down to ~θ: the rounding error grows like ε/θ.
            let tol = 1e-13 / th.min(1.0);
            assert!((got - want).norm() <= tol * want.norm(), "θ = {th}");
        }
    }

    #[test]
    fn integrator_is_exact_and_last() {
        let sos = build(&law(), 1.0).unwrap();
        let last = sos.sections.last().unwrap();
        assert!(last.is_integrator());
        assert_eq!((1.0 + last.a1) + last.a2, 0.0);
        assert!(
            sos.sections[..sos.sections.len() - 1]
                .iter()
                .all(|s| !s.is_integrator())
        );
    }

    #[test]
    fn scaled_nodes_stay_in_range_for_the_worst_input() {
        // The worst input for node i is sign(h_i[K − k]): drive each node with it
        // and check it reaches (nearly) but never exceeds the input range 1.
        let sos = build(&law(), 1.0).unwrap();
        let n = sos.sections.len();
        for i in 0..n - 1 {
            let k_len = 3000;
            let mut state = vec![[0.0; 4]; n];
            let mut nodes = vec![0.0; n];
            let mut h = Vec::with_capacity(k_len);
            for k in 0..k_len {
                run_f64(
                    &sos.sections,
                    &mut state,
                    if k == 0 { 1.0 } else { 0.0 },
                    &mut nodes,
                );
                h.push(nodes[i]);
            }
            let mut state = vec![[0.0; 4]; n];
            let mut peak = 0.0f64;
            for k in 0..k_len {
                let x = h[k_len - 1 - k].signum();
                run_f64(&sos.sections, &mut state, x, &mut nodes);
                peak = peak.max(nodes[i].abs());
            }
            assert!(peak <= 1.0 + 1e-12, "node {i}: {peak}");
            assert!(peak > 0.99, "node {i}: scaling is loose ({peak})");
        }
    }

    #[test]
    fn odd_order_gets_one_first_order_section() {
        let tf = ZTf {
            zeros: vec![c(0.5, 0.0), c(-1.0, 0.0), c(0.2, 0.0)],
            poles: vec![c(1.0, 0.0), c(0.9, 0.0), c(0.8, 0.0)],
            gain: 1.0,
        };
        let g = pair(&tf).unwrap();
        assert_eq!(g.len(), 2);
        assert_eq!(g.iter().filter(|g| g.poles.len() == 1).count(), 1);
    }
}
