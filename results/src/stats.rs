//! Statistics for success rates: Wilson score intervals, means and standard deviations, medians.

/// The two-sided 95% normal quantile.
pub const Z_95: f64 = 1.959_963_984_540_054;

/// The Wilson score interval for `successes` out of `n` at normal quantile `z`; (0, 1) for n = 0.
pub fn wilson(successes: usize, n: usize, z: f64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let n = n as f64;
    let p = successes as f64 / n;
    let z2 = z * z;
    let denominator = 1.0 + z2 / n;
    let centre = (p + z2 / (2.0 * n)) / denominator;
    let half = z * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt() / denominator;
    // At 0 or n successes the bound is exactly 0 or 1 (rounding would leave 1e-17 off it).
    let low = if successes == 0 {
        0.0
    } else {
        (centre - half).max(0.0)
    };
    let high = if successes as f64 == n {
        1.0
    } else {
        (centre + half).min(1.0)
    };
    (low, high)
}

/// Mean and sample standard deviation (n - 1 in the denominator; 0 for fewer than two values).
pub fn mean_std(values: &[f64]) -> (f64, f64) {
    if values.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    if values.len() < 2 {
        return (mean, 0.0);
    }
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, var.sqrt())
}

/// The median of the finite values (NaN when there are none).
pub fn median(values: &[f64]) -> f64 {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(|a, b| a.partial_cmp(b).expect("finite"));
    let m = v.len() / 2;
    if v.len() % 2 == 1 {
        v[m]
    } else {
        (v[m - 1] + v[m]) / 2.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_matches_published_values() {
        // 20 of 25: 0.609 .. 0.911 (Wilson 1927 / statsmodels proportion_confint method="wilson").
        let (lo, hi) = wilson(20, 25, Z_95);
        assert!(
            (lo - 0.6087).abs() < 1e-4 && (hi - 0.9114).abs() < 1e-4,
            "{lo} {hi}"
        );
        let (lo, hi) = wilson(0, 25, Z_95);
        assert!(lo == 0.0 && (hi - 0.1332).abs() < 1e-4, "{lo} {hi}");
        let (lo, hi) = wilson(25, 25, Z_95);
        assert!((lo - 0.8668).abs() < 1e-4 && hi == 1.0, "{lo} {hi}");
        assert_eq!(wilson(0, 0, Z_95), (0.0, 1.0));
        // ../shared/reference/peer-harnesses.md §5.1 (exact computations, three decimals).
        for (k, n, lo, hi) in [
            (5, 25, 0.089, 0.391),
            (10, 25, 0.234, 0.593),
            (13, 25, 0.335, 0.700),
            (15, 25, 0.407, 0.766),
            (23, 25, 0.750, 0.978),
            (38, 75, 0.396, 0.617),
            (60, 75, 0.696, 0.875),
        ] {
            let (l, h) = wilson(k, n, Z_95);
            assert!(
                (l - lo).abs() < 5e-4 && (h - hi).abs() < 5e-4,
                "{k}/{n}: [{l:.4}, {h:.4}] vs [{lo}, {hi}]"
            );
        }
    }

    #[test]
    fn mean_std_and_median() {
        let (m, s) = mean_std(&[0.6, 0.64, 0.68]);
        assert!((m - 0.64).abs() < 1e-12 && (s - 0.04).abs() < 1e-12);
        assert_eq!(mean_std(&[0.5]), (0.5, 0.0));
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(median(&[]).is_nan());
    }
}
