//! The continuous simulation against closed-form responses.

use hinf::analysis::simulate::{LoopSpec, SimOptions, simulate_loop};
use hinf::model::poly::Poly;
use hinf::model::rational::Rational;

fn tf(num: &[f64], den: &[f64]) -> Rational {
    Rational::new(Poly::from_desc(num), Poly::from_desc(den))
}

/// RK4 at 1 ms on time constants of 1 s: the local error is ~1e-15, the
/// interpolated delay exact on the grid; 1e-9 leaves room for round-off.
const CLOSED_FORM_TOL: f64 = 1e-9;

/// RK4 with a 1 ms step against the closed-loop pole at −4 s⁻¹: the global
/// error is O((4·1e-3)⁴) ≈ 3e-10 relative; 1e-6 is a safe ceiling.
const RK4_TOL: f64 = 1e-6;
/// Integral action removes the offset: what is left after 60 s is the tail
/// of the slowest closed-loop mode still decaying (4e-5 of the step for
/// design (i)); the claim checked is "below 0.1 % of the step".
const OFFSET_TOL: f64 = 1e-3;

fn opts(t_end: f64) -> SimOptions {
    SimOptions {
        t_end,
        dt: 1e-3,
        reference: 1.0,
        load_step: 0.0,
        load_time: 30.0,
    }
}

/// P control k of 1/(s+1) with delay T: y = 0 before T, and on [T, 2T) the
/// open-loop response to u = k (y has not come back yet): y = k·(1 − e^(−(t−T))).
#[test]
fn first_delay_interval_is_the_open_loop_response() {
    let (k, big_t) = (0.8, 2.0);
    let spec = LoopSpec {
        plant: tf(&[1.0], &[1.0, 1.0]),
        delay: big_t,
        controller: tf(&[k], &[1.0]),
        smith: None,
    };
    let run = simulate_loop(&spec, &opts(2.0 * big_t)).unwrap();
    for (t, y) in run.t.iter().zip(&run.y) {
        let exact = if *t < big_t {
            0.0
        } else {
            k * (1.0 - (-(t - big_t)).exp())
        };
        assert!(
            (y - exact).abs() < CLOSED_FORM_TOL,
            "t = {t}: {y} vs {exact}"
        );
    }
}

/// Without delay, P control k of 1/(s+1): y = k/(1+k)·(1 − e^(−(1+k)t)).
#[test]
fn delay_free_loop_matches_closed_form() {
    let k = 3.0;
    let spec = LoopSpec {
        plant: tf(&[1.0], &[1.0, 1.0]),
        delay: 0.0,
        controller: tf(&[k], &[1.0]),
        smith: None,
    };
    let run = simulate_loop(&spec, &opts(5.0)).unwrap();
    for (t, y) in run.t.iter().zip(&run.y) {
        let exact = k / (1.0 + k) * (1.0 - (-(1.0 + k) * t).exp());
        assert!((y - exact).abs() < RK4_TOL, "t = {t}: {y} vs {exact}");
    }
    let ss = 1.0 - k / (1.0 + k);
    assert!((run.metrics.steady_state_error - ss).abs() < RK4_TOL);
}

/// Design (i), k = 50: integral action removes the offset; the loop is stable.
#[test]
fn design_i_settles() {
    let spec = LoopSpec {
        plant: tf(&[2.0], &[1.0, 3.0, 2.0]),
        delay: 3.0,
        controller: tf(
            &[0.156899, 0.470697, 0.313798],
            &[1.0, 3.152733, 2.461738, 0.0],
        ),
        smith: None,
    };
    let run = simulate_loop(&spec, &opts(60.0)).unwrap();
    eprintln!("{:?}", run.metrics);
    assert!(!run.metrics.diverged);
    assert!(run.metrics.steady_state_error.abs() < OFFSET_TOL);
}

/// The run's length is bounded where the run is sized: exactly
/// `MAX_SIM_SAMPLES` samples are accepted, one more is not, and the refusal
/// names both figures.
#[test]
fn the_sample_count_is_bounded_at_its_limit() {
    use hinf::analysis::simulate::{MAX_SIM_SAMPLES, SimError, run_samples};
    let dt = 1e-3;
    // round(t_end/dt) + 1 (both ends of the continuous grid).
    let t_last = (MAX_SIM_SAMPLES - 1) as f64 * dt;
    assert_eq!(run_samples(t_last, dt, 1), Ok(MAX_SIM_SAMPLES));
    let e = run_samples(t_last + dt, dt, 1).unwrap_err();
    assert!(
        matches!(e, SimError::TooManySamples { samples, .. } if samples == (MAX_SIM_SAMPLES + 1) as f64),
        "{e}"
    );
    // 1e12 s is refused without an allocation; the simulation says so.
    let spec = LoopSpec {
        plant: tf(&[1.0], &[1.0, 1.0]),
        delay: 0.0,
        controller: tf(&[1.0], &[1.0]),
        smith: None,
    };
    let e = simulate_loop(&spec, &opts(1e12)).unwrap_err();
    assert!(matches!(e, SimError::TooManySamples { .. }), "{e}");
    assert!(e.to_string().contains("MAX_SIM_SAMPLES"), "{e}");
}
