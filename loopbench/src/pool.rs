//! Pooling the rounds of one mode into one distribution, from what the
//! processes report ([`LatencyDistribution`]: percentiles and CDF points whose
//! fractions are exact at their latencies).
//!
//! The pooled CDF at a latency x is the sample-weighted mean of the rounds'
//! CDFs at x, each round's taken at its last point at or below x: exact where
//! every round has a point, a lower bound in between (so the percentiles read
//! off it are upper bounds, within the CDF's point spacing). The sample count
//! and the maximum are exact.

use hinf_loop::latency::{LatencyDistribution, LatencySummary};

/// The quantiles of a [`LatencySummary`], in its field order (p50 … p99.99).
const SUMMARY_QUANTILES: [f64; 5] = [0.5, 0.9, 0.99, 0.999, 0.9999];

/// The distribution of every round's samples together.
pub fn pool(rounds: &[LatencyDistribution]) -> LatencyDistribution {
    let total: u64 = rounds.iter().map(|d| d.summary.samples).sum();
    let mut xs: Vec<f64> = rounds
        .iter()
        .flat_map(|d| d.cdf.iter().map(|&(us, _)| us))
        .collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    let mut cursors = vec![0usize; rounds.len()];
    let mut cdf = Vec::with_capacity(xs.len());
    if total > 0 {
        for x in xs {
            let mut weighted = 0.0;
            for (d, at) in rounds.iter().zip(cursors.iter_mut()) {
                while *at < d.cdf.len() && d.cdf[*at].0 <= x {
                    *at += 1;
                }
                let fraction = if *at == 0 { 0.0 } else { d.cdf[*at - 1].1 };
                weighted += fraction * d.summary.samples as f64;
            }
            cdf.push((x, weighted / total as f64));
        }
    }
    let at = |q: f64| {
        cdf.iter()
            .find(|&&(_, f)| f >= q)
            .or(cdf.last())
            .map_or(0.0, |&(us, _)| us)
    };
    let [p50_us, p90_us, p99_us, p999_us, p9999_us] = SUMMARY_QUANTILES.map(at);
    let summary = LatencySummary {
        samples: total,
        p50_us,
        p90_us,
        p99_us,
        p999_us,
        p9999_us,
        max_us: rounds.iter().map(|d| d.summary.max_us).fold(0.0, f64::max),
    };
    LatencyDistribution { summary, cdf }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hinf_loop::latency::LatencyHistogram;

    fn hist(samples: impl Iterator<Item = u64>) -> LatencyHistogram {
        let mut h = LatencyHistogram::new();
        samples.for_each(|ns| h.record_ns(ns));
        h
    }

    #[test]
    fn one_round_pools_to_itself() {
        let d = hist((1..=10_000u64).map(|i| 1_000 + i * 7)).distribution();
        let p = pool(std::slice::from_ref(&d));
        assert_eq!(p.cdf, d.cdf);
        assert_eq!(p.summary.samples, d.summary.samples);
        assert_eq!(p.summary.max_us, d.summary.max_us);
        // Read off the CDF points: at or above the histogram's own percentile.
        assert!(p.summary.p50_us >= d.summary.p50_us);
        assert!(p.summary.p99_us <= d.summary.max_us);
    }

    #[test]
    fn pooled_rounds_are_close_to_one_histogram_of_all_samples() {
        // Two rounds, one fast and one slow: the pooled median lies between.
        let fast: Vec<u64> = (0..20_000u64).map(|i| 2_000 + (i * 31) % 1_000).collect();
        let slow: Vec<u64> = (0..20_000u64).map(|i| 5_000 + (i * 17) % 4_000).collect();
        let rounds = [
            hist(fast.iter().copied()).distribution(),
            hist(slow.iter().copied()).distribution(),
        ];
        let p = pool(&rounds);
        let all = hist(fast.iter().chain(&slow).copied()).summary();
        assert_eq!(p.summary.samples, all.samples);
        assert_eq!(p.summary.max_us, all.max_us);
        let s = &p.summary;
        assert!(s.p50_us <= s.p90_us && s.p90_us <= s.p99_us && s.p99_us <= s.p999_us);
        assert!(s.p999_us <= s.p9999_us && s.p9999_us <= s.max_us);
        // Upper bounds of the true percentiles, within a CDF step (≤ 10 % here).
        for (pooled, exact) in [(s.p50_us, all.p50_us), (s.p99_us, all.p99_us)] {
            assert!(pooled >= exact * (1.0 - 1e-3), "{pooled} vs {exact}");
            assert!(pooled <= exact * 1.1, "{pooled} vs {exact}");
        }
        assert!(
            p.cdf
                .windows(2)
                .all(|w| w[0].0 < w[1].0 && w[0].1 <= w[1].1)
        );
        assert_eq!(p.cdf.last().map(|c| c.1), Some(1.0));
    }
}
