//! Designs and problems the exact tests share.

use hinf::design::{Design, Problem, Scenario};
use hinf::model::poly::Poly;

/// A design of the repository's designs/ folder.
pub fn load(name: &str) -> Design {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../designs/{name}.toml"));
    Design::load(&path).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// `problem` with Wq = s_num/s_den, Wr = m_num/m_den (descending
/// coefficients) and delay `delay`.
pub fn with_weights(
    problem: &Problem,
    s: (&[f64], &[f64]),
    m: (&[f64], &[f64]),
    delay: f64,
) -> Problem {
    let mut p = problem.clone();
    p.weights.s_num = Poly::from_desc(s.0);
    p.weights.s_den = Poly::from_desc(s.1);
    p.weights.m_num = Poly::from_desc(m.0);
    p.weights.m_den = Poly::from_desc(m.1);
    p.weights.m_shorthand = None;
    p.plant.delay = delay;
    p
}

/// `problem` with a Padé model of order `order` for its delay.
pub fn pade(problem: &Problem, order: usize) -> Problem {
    let mut p = problem.clone();
    p.scenario = Scenario::Pade {
        order,
        delay_bound: p.plant.delay,
    };
    p
}

/// |got − want| ≤ rel·|want|.
pub fn close(got: f64, want: f64, rel: f64) -> bool {
    (got - want).abs() <= rel * want.abs()
}
