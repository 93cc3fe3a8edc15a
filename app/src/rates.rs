//! Success rates and their comparison, for the benchmarks that count successes: the
//! Wilson score interval of a rate and the exact McNemar test of two rates measured on
//! the same trials; and the median of the times they report.

/// The Wilson score interval at 95 % of `success` successes in `n` trials, which stays
/// inside [0, 1] and keeps its coverage near 0 and 1 and at small `n`. Its bound is
/// exactly 0 with no success and exactly 1 with no failure.
pub fn wilson_95(success: u64, n: u64) -> Option<[f64; 2]> {
    if n == 0 {
        return None;
    }
    let (z, trials) = (1.959_964, n as f64);
    let p = success as f64 / trials;
    let scale = 1.0 + z * z / trials;
    let centre = (p + z * z / (2.0 * trials)) / scale;
    let half = z * (p * (1.0 - p) / trials + z * z / (4.0 * trials * trials)).sqrt() / scale;
    let lo = if success == 0 { 0.0 } else { (centre - half).max(0.0) };
    let hi = if success >= n { 1.0 } else { (centre + half).min(1.0) };
    Some([lo, hi])
}

/// The median of `sorted` (ascending): its middle value, or the mean of its two middle
/// values; `None` when empty.
pub fn median(sorted: &[f64]) -> Option<f64> {
    let n = sorted.len();
    match n {
        0 => None,
        _ if n % 2 == 1 => Some(sorted[n / 2]),
        _ => Some(0.5 * (sorted[n / 2 - 1] + sorted[n / 2])),
    }
}

/// An interval of [`wilson_95`] in words: `79-96 % at 95 %`.
pub fn percent([lo, hi]: [f64; 2]) -> String {
    format!("{:.0}-{:.0} % at 95 %", 100.0 * lo, 100.0 * hi)
}

/// Two-sided exact McNemar p-value of `b` discordant pairs one way and `c` the other:
/// twice the binomial(b + c, 1/2) tail at the smaller count, at most 1.
pub fn mcnemar_exact(b: u64, c: u64) -> f64 {
    let n = (b + c) as f64;
    let mut log_term = -n * std::f64::consts::LN_2;
    let mut tail = 0.0;
    for i in 0..=b.min(c) {
        tail += log_term.exp();
        log_term += ((n - i as f64) / (i as f64 + 1.0)).ln();
    }
    (2.0 * tail).min(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_success_interval_is_wilsons_and_stays_in_the_unit_interval() {
        let [lo, hi] = wilson_95(45, 50).unwrap();
        assert!((lo - 0.7864).abs() < 1e-4 && (hi - 0.9565).abs() < 1e-4, "{lo} {hi}");
        let [lo, hi] = wilson_95(50, 50).unwrap();
        assert!((lo - 0.9287).abs() < 1e-4 && hi.to_bits() == 1.0_f64.to_bits(), "{lo} {hi}");
        let [lo, hi] = wilson_95(0, 50).unwrap();
        assert!(lo.to_bits() == 0.0_f64.to_bits() && (hi - 0.0713).abs() < 1e-4, "{lo} {hi}");
        assert_eq!(percent(wilson_95(45, 50).unwrap()), "79-96 % at 95 %");
    }

    #[test]
    fn the_exact_mcnemar_test_is_twice_the_smaller_binomial_tail() {
        // 2 (1 + 8 + 28) / 256, and an even split is no evidence either way.
        assert!((mcnemar_exact(2, 6) - 74.0 / 256.0).abs() < 1e-12);
        assert!((mcnemar_exact(6, 2) - 74.0 / 256.0).abs() < 1e-12);
        assert!((mcnemar_exact(5, 5) - 1.0).abs() < 1e-12 && (mcnemar_exact(0, 0) - 1.0).abs() < 1e-12);
        assert!(mcnemar_exact(0, 3000) < 1e-300, "no overflow far out: {}", mcnemar_exact(0, 3000));
    }

    #[test]
    fn the_median_of_an_even_count_is_the_mean_of_the_middle_two() {
        assert_eq!(median(&[]), None);
        assert!(median(&[0.1, 0.2, 0.7]).is_some_and(|m| (m - 0.2).abs() < 1e-15));
        assert!(median(&[0.5, 1.0, 2.0, 9.0]).is_some_and(|m| (m - 1.5).abs() < 1e-15));
    }
}
