//! Exact tests for comparing two runs' success: McNemar's on seeds paired across the runs (b
//! seeds went pass -> fail, c fail -> pass), Fisher's on unpaired runs, and Holm's step-down
//! correction across tasks. Computed exactly (binomial and hypergeometric sums in log space), as
//! `../shared/reference/peer-harnesses.md` §5.3 does.

fn ln_choose(n: u64, k: u64) -> f64 {
    (1..=k)
        .map(|i| ((n - k + i) as f64).ln() - (i as f64).ln())
        .sum()
}

/// One-sided exact McNemar: P(Bin(b + c, 1/2) >= b), the chance of at least `b` pass -> fail
/// flips among the `b + c` discordant seeds if the change did nothing.
pub fn mcnemar_one_sided(b: u64, c: u64) -> f64 {
    let n = b + c;
    if n == 0 {
        return 1.0;
    }
    let half_n = n as f64 * 0.5f64.ln();
    (b..=n)
        .map(|k| (ln_choose(n, k) + half_n).exp())
        .sum::<f64>()
        .min(1.0)
}

/// One-sided Fisher exact test that the current run's success rate is lower: the probability, with
/// both runs' successes pooled and the margins fixed, that the current run gets `current_k` or fewer
/// of them.
pub fn fisher_lower(base_k: u64, base_n: u64, current_k: u64, current_n: u64) -> f64 {
    let total = base_n + current_n;
    let successes = base_k + current_k;
    let ln_all = ln_choose(total, current_n);
    let low = successes.saturating_sub(base_n);
    (low..=current_k.min(successes))
        .filter(|&x| successes - x <= base_n)
        .map(|x| {
            (ln_choose(successes, x) + ln_choose(total - successes, current_n - x) - ln_all).exp()
        })
        .sum::<f64>()
        .min(1.0)
}

/// Holm-Bonferroni adjusted p-values (step-down, monotone), in the order given.
pub fn holm(p: &[f64]) -> Vec<f64> {
    let m = p.len();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&a, &b| p[a].total_cmp(&p[b]));
    let mut adjusted = vec![0.0; m];
    let mut running: f64 = 0.0;
    for (rank, &i) in order.iter().enumerate() {
        running = running.max(((m - rank) as f64 * p[i]).min(1.0));
        adjusted[i] = running;
    }
    adjusted
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mcnemar_matches_the_reference_values() {
        // peer-harnesses.md §5.3: b = 5, c = 0 -> 0.031; b = 4, c = 0 -> 0.0625; b = 6, c = 1 -> 0.0625.
        assert!((mcnemar_one_sided(5, 0) - 1.0 / 32.0).abs() < 1e-12);
        assert!((mcnemar_one_sided(4, 0) - 0.0625).abs() < 1e-12);
        assert!((mcnemar_one_sided(6, 1) - 0.0625).abs() < 1e-12);
        assert_eq!(mcnemar_one_sided(0, 0), 1.0);
        assert!((mcnemar_one_sided(0, 3) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn fisher_reproduces_the_regression_thresholds() {
        // peer-harnesses.md §5.3: with 25 vs 25 trials at alpha 0.05, a regression is flagged when
        // the new count is at most the threshold, and not one above it.
        for (base, threshold) in [
            (25, 20),
            (24, 19),
            (22, 16),
            (20, 13),
            (18, 11),
            (15, 8),
            (12, 5),
        ] {
            assert!(
                fisher_lower(base, 25, threshold, 25) < 0.05,
                "{base}/{threshold}"
            );
            assert!(
                fisher_lower(base, 25, threshold + 1, 25) >= 0.05,
                "{base}/{}",
                threshold + 1
            );
        }
        // Equal counts sit at the centre of a symmetric distribution: at least half of it below.
        for k in [0, 5, 10, 20, 25] {
            let p = fisher_lower(k, 25, k, 25);
            assert!((0.5..=1.0).contains(&p), "{k}: {p}");
        }
        assert!(fisher_lower(10, 25, 25, 25) > 0.99);
    }

    #[test]
    fn holm_steps_down_and_stays_monotone() {
        let adjusted = holm(&[0.01, 0.04, 0.03, 0.5]);
        let expected = [0.04, 0.09, 0.09, 0.5];
        for (a, e) in adjusted.iter().zip(expected) {
            assert!((a - e).abs() < 1e-12, "{adjusted:?}");
        }
        assert_eq!(holm(&[]), Vec::<f64>::new());
    }
}
