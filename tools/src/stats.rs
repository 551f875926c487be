//! Summary statistics of repeated trials: the Wilson score interval of a success
//! rate and the median.

/// z of the two-sided 95 % normal interval.
pub const Z_95: f64 = 1.959963984540054;

/// The Wilson score interval [lo, hi] of `successes` out of `trials` at normal quantile `z`
/// (Wilson 1927): centre (p + z²/2n)/(1 + z²/n), half-width z/(1 + z²/n)·√(p(1−p)/n + z²/4n²).
/// [0, 1] for no trials.
pub fn wilson_interval(successes: u64, trials: u64, z: f64) -> [f64; 2] {
    if trials == 0 {
        return [0.0, 1.0];
    }
    let n = trials as f64;
    let p = successes as f64 / n;
    let z2 = z * z;
    let denominator = 1.0 + z2 / n;
    let centre = (p + z2 / (2.0 * n)) / denominator;
    let half = z / denominator * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    [(centre - half).max(0.0), (centre + half).min(1.0)]
}

/// The median (mean of the middle two for an even count); `None` for no values.
pub fn median(values: &[f64]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let mid = sorted.len() / 2;
    let even = sorted.len() & 1 == 0;
    Some(if even { 0.5 * (sorted[mid - 1] + sorted[mid]) } else { sorted[mid] })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 5e-5
    }

    #[test]
    fn wilson_of_half_matches_the_textbook_value() {
        // 5 of 10: the standard tables give [0.2366, 0.7634].
        let [lo, hi] = wilson_interval(5, 10, Z_95);
        assert!(close(lo, 0.2366) && close(hi, 0.7634), "{lo} {hi}");
    }

    #[test]
    fn wilson_of_none_and_all_touch_the_bounds() {
        // 0 of 10: [0, z²/(n + z²)] = [0, 0.2775]; 10 of 10 mirrors it.
        let [lo, hi] = wilson_interval(0, 10, Z_95);
        assert_eq!(lo, 0.0);
        assert!(close(hi, 0.2775), "{hi}");
        let [lo, hi] = wilson_interval(10, 10, Z_95);
        assert!(close(lo, 1.0 - 0.2775), "{lo}");
        assert!(close(hi, 1.0), "{hi}");
    }

    #[test]
    fn wilson_contains_the_rate_and_narrows_with_more_trials() {
        for (k, n) in [(1u64, 7u64), (30, 40), (180, 200), (3, 1000)] {
            let [lo, hi] = wilson_interval(k, n, Z_95);
            let p = k as f64 / n as f64;
            assert!(lo <= p && p <= hi, "{k}/{n}: {lo} {p} {hi}");
            let [lo10, hi10] = wilson_interval(10 * k, 10 * n, Z_95);
            assert!(hi10 - lo10 < hi - lo);
        }
    }

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(median(&[]), None);
        assert_eq!(median(&[3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), Some(2.5));
    }
}
