//! Frequency grids, rad/s. Each stage keeps its own range and density (named
//! where it is used, with the reason); the generators live here, once.

/// Points from `lo` to `hi` evenly spaced in log ω: `ceil(decades·per_decade)`
/// intervals, both ends included, each point computed from `lo` directly.
pub fn log_grid(lo: f64, hi: f64, per_decade: f64) -> Vec<f64> {
    let decades = (hi / lo).log10();
    let n = (decades * per_decade).ceil().max(1.0) as usize;
    (0..=n)
        .map(|i| lo * 10f64.powf(decades * i as f64 / n as f64))
        .collect()
}

/// `lo` to `hi` in `round(decades·per_decade)` equal log steps, both ends
/// included, each point the previous one times the step (a running product:
/// the equalizing check's grid, kept bit for bit as it was).
pub fn geometric_points(lo: f64, hi: f64, per_decade: usize) -> impl Iterator<Item = f64> {
    let decades = (hi / lo).log10();
    let count = (decades * per_decade as f64).round() as usize;
    let step = 10f64.powf(decades / count as f64);
    (0..=count).scan(lo / step, move |w, _| {
        *w *= step;
        Some(*w)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_generators_cover_the_range_in_order() {
        let g = log_grid(1e-2, 1e2, 10.0);
        assert_eq!(g.len(), 41);
        assert_eq!((g[0], *g.last().unwrap()), (1e-2, 1e2));
        assert!(g.windows(2).all(|w| w[0] < w[1]));
        let p: Vec<f64> = geometric_points(1e-4, 1e4, 50).collect();
        assert_eq!(p.len(), 401);
        assert!((p[0] / 1e-4 - 1.0).abs() < 1e-15);
        assert!((p[400] / 1e4 - 1.0).abs() < 1e-12);
        assert!(p.windows(2).all(|w| w[0] < w[1]));
    }
}
