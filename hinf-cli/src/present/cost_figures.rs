//! The achieved cost against the weight gain: the true cost of each
//! scenario's design as the M weight's gain k varies (the paper's Figs 5–6
//! weights), with an optional reference series (the exact dead-time optimum).

use crate::present::plot::{LinePlot, Series};
use hinf::analysis::exact_loop::exact_gain_series;
use hinf::analysis::true_cost::{GainSeries, SweepError, exact_gain_sweep, weight_gain_sweep};
use hinf::design::Problem;
use hinf::design::m_weight::MWeightForm;

/// Gains of the k·s weight drawn, the paper's Fig 5 range (50…100) widened
/// by a decade: 20 points a decade from 10 to 1000.
pub const KS_GAINS: (f64, f64) = (10.0, 1000.0);
/// Gains of the Padé-form weight k·(1 + (π/T)·s), the paper's Fig 6 range
/// (5…20) widened: 1 to 100.
pub const PADE_GAINS: (f64, f64) = (1.0, 100.0);
/// Points per decade of k.
pub const GAIN_POINTS_PER_DECADE: f64 = 20.0;
/// The exact design's series takes every this-th gain (5 a decade): its
/// points sit on γ_exact, and each costs an exact synthesis and a 2000-point
/// sweep of the structure (about 40 ms).
pub const EXACT_GAIN_STRIDE: usize = 4;

/// The figure's file stem.
pub const STEM: &str = "true-cost-vs-k";

/// The gains of a weight form's figure.
pub fn gains(form: MWeightForm) -> Vec<f64> {
    let (lo, hi) = match form {
        MWeightForm::Ks => KS_GAINS,
        MWeightForm::Pade => PADE_GAINS,
    };
    hinf::numeric::grid::log_grid(lo, hi, GAIN_POINTS_PER_DECADE)
}

/// The weight's formula for the title.
fn weight_formula(form: MWeightForm, delay: f64) -> String {
    match form {
        MWeightForm::Ks => "k·s".to_string(),
        MWeightForm::Pade => format!("k·(1 + (π/{delay})·s)"),
    }
}

/// The true cost of each scenario against k (gaps where the real loop is
/// unstable), and `exact` as a dashed series of (k, cost) when given (the
/// infimum over every stabilising controller, for the same weights).
pub fn true_cost_vs_k(
    form: MWeightForm,
    delay: f64,
    sweep: &[GainSeries],
    exact: Option<&[(f64, f64)]>,
) -> LinePlot {
    let mut p = LinePlot::new(
        format!(
            "Cost achieved on the real plant (delay {delay} s), M weight {}",
            weight_formula(form, delay)
        ),
        "weight gain k",
        "sup_ω sqrt(|Wq·S|² + |Wr·M|²) on the real plant",
    )
    // Log in the cost too: a neglect design near instability costs 100× λ.
    .log(true, true);
    let weight = weight_formula(form, delay);
    for s in sweep {
        // The weight in the label keeps the panels apart in the stacked CSV.
        let label = match s.scenario {
            "neglect" => format!("delay neglected, {weight}"),
            "pade" => format!("Padé 1, {weight}"),
            "smith" => format!("Smith (T2 = T), {weight}"),
            "exact" => format!("exact design, {weight}"),
            other => format!("{other}, {weight}"),
        };
        p = p.with_series(Series::new(
            label,
            s.points.iter().map(|q| q.k).collect(),
            s.points
                .iter()
                .map(|q| q.true_cost.map_or(f64::NAN, |t| t.value))
                .collect(),
        ));
    }
    if let Some(e) = exact {
        p = p.with_series(
            Series::new(
                format!("exact optimum, {weight}"),
                e.iter().map(|q| q.0).collect(),
                e.iter().map(|q| q.1).collect(),
            )
            .dashed(),
        );
    }
    p
}

/// One panel's data: the weight form, each scenario's series, and the
/// exact optimum (k, γ_exact) at the same gains.
pub type PaperSweep = (MWeightForm, Vec<GainSeries>, Vec<(f64, f64)>);

/// The sweep of both paper weights for `base`'s plant: the three polynomial
/// scenarios at every gain, the exact design at every
/// [`EXACT_GAIN_STRIDE`]-th.
pub fn paper_sweeps(base: &Problem) -> Result<Vec<PaperSweep>, SweepError> {
    [MWeightForm::Ks, MWeightForm::Pade]
        .into_iter()
        .map(|form| {
            let ks = gains(form);
            let mut sweep = weight_gain_sweep(base, form, &ks)?;
            let thinned: Vec<f64> = ks.iter().copied().step_by(EXACT_GAIN_STRIDE).collect();
            sweep.push(exact_gain_series(base, form, &thinned)?);
            Ok((form, sweep, exact_gain_sweep(base, form, &ks)?))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use hinf::analysis::true_cost::{GainPoint, TrueCost};

    fn series(scenario: &'static str) -> GainSeries {
        GainSeries {
            scenario,
            points: [(1.0, Some(3.0)), (2.0, None), (4.0, Some(5.0))]
                .map(|(k, v)| GainPoint {
                    k,
                    lambda: 1.0,
                    true_cost: v.map(|value| TrueCost { value, omega: 1.0 }),
                })
                .to_vec(),
        }
    }

    /// One solid series a scenario, an unstable point as a gap (NaN), and
    /// the exact optimum as a dashed extra series only when given.
    #[test]
    fn the_exact_series_is_optional_and_dashed() {
        let sweep = [series("neglect"), series("pade"), series("smith")];
        let without = true_cost_vs_k(MWeightForm::Ks, 3.0, &sweep, None);
        assert_eq!(without.series.len(), 3);
        assert!(without.series[0].y[1].is_nan());
        assert!(without.to_svg().is_ok());
        let exact = [(1.0, 2.0), (4.0, 4.0)];
        let with = true_cost_vs_k(MWeightForm::Pade, 3.0, &sweep, Some(&exact));
        assert_eq!(with.series.len(), 4);
        let last = &with.series[3];
        assert_eq!(last.style, crate::present::plot::Style::Dashed);
        assert_eq!(
            (last.x.clone(), last.y.clone()),
            (vec![1.0, 4.0], vec![2.0, 4.0])
        );
        assert!(with.to_svg().is_ok());
    }
}
