//! Scores of a failure predictor: AUROC, the rates at a threshold, stratified folds and bootstrap
//! intervals over episodes.

use robots::random::{index, ChaCha8Rng, SeedableRng};
use serde::Serialize;

/// The area under the ROC curve of `scores` for `positive` (the Mann-Whitney statistic, ties
/// counted half); NaN without both classes.
pub fn auroc(scores: &[f64], positive: &[bool]) -> f64 {
    let mut order: Vec<usize> = (0..scores.len()).collect();
    order.sort_by(|&a, &b| scores[a].total_cmp(&scores[b]));
    // Mid-ranks over ties.
    let mut ranks = vec![0.0; scores.len()];
    let mut i = 0;
    while i < order.len() {
        let mut j = i;
        while j + 1 < order.len() && scores[order[j + 1]] == scores[order[i]] {
            j += 1;
        }
        let rank = (i + j) as f64 / 2.0 + 1.0;
        for k in i..=j {
            ranks[order[k]] = rank;
        }
        i = j + 1;
    }
    let p = positive.iter().filter(|v| **v).count();
    let n = positive.len() - p;
    if p == 0 || n == 0 {
        return f64::NAN;
    }
    let rank_sum: f64 = ranks
        .iter()
        .zip(positive)
        .filter(|(_, v)| **v)
        .map(|(r, _)| r)
        .sum();
    (rank_sum - (p * (p + 1)) as f64 / 2.0) / (p * n) as f64
}

/// The share of positives scored at or above `threshold` (true-positive rate) and of negatives
/// below it (true-negative rate).
pub fn rates(scores: &[f64], positive: &[bool], threshold: f64) -> (f64, f64) {
    let (mut tp, mut p, mut tn, mut n) = (0usize, 0usize, 0usize, 0usize);
    for (s, &label) in scores.iter().zip(positive) {
        if label {
            p += 1;
            tp += usize::from(*s >= threshold);
        } else {
            n += 1;
            tn += usize::from(*s < threshold);
        }
    }
    let share = |a: usize, b: usize| {
        if b == 0 {
            f64::NAN
        } else {
            a as f64 / b as f64
        }
    };
    (share(tp, p), share(tn, n))
}

/// `folds` folds with each class spread evenly over them, in an order drawn from `seed`: each
/// sample's fold index.
pub fn stratified_folds(positive: &[bool], folds: usize, seed: u64) -> Vec<usize> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut fold = vec![0; positive.len()];
    for class in [true, false] {
        let mut members: Vec<usize> = (0..positive.len())
            .filter(|&i| positive[i] == class)
            .collect();
        for i in (1..members.len()).rev() {
            let j = index(&mut rng, i + 1);
            members.swap(i, j);
        }
        for (k, &i) in members.iter().enumerate() {
            fold[i] = k % folds;
        }
    }
    fold
}

/// A figure with its 95% percentile interval.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct Estimate {
    pub value: f64,
    pub low: f64,
    pub high: f64,
}

impl Estimate {
    pub fn percent(&self) -> String {
        if self.value.is_finite() {
            format!(
                "{:.0}% [{:.0}, {:.0}]",
                100.0 * self.value,
                100.0 * self.low,
                100.0 * self.high
            )
        } else {
            "-".into()
        }
    }

    pub fn plain(&self, digits: usize) -> String {
        if self.value.is_finite() {
            format!(
                "{:.digits$} [{:.digits$}, {:.digits$}]",
                self.value, self.low, self.high
            )
        } else {
            "-".into()
        }
    }
}

/// `statistic` on the samples and its bootstrap interval: `resamples` draws of the samples with
/// replacement (from `seed`), the 2.5th and 97.5th percentiles of the statistic's finite values.
pub fn bootstrap(
    n: usize,
    resamples: usize,
    seed: u64,
    statistic: impl Fn(&[usize]) -> f64,
) -> Estimate {
    if n == 0 {
        return Estimate {
            value: f64::NAN,
            low: f64::NAN,
            high: f64::NAN,
        };
    }
    let all: Vec<usize> = (0..n).collect();
    let value = statistic(&all);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut values: Vec<f64> = (0..resamples)
        .map(|_| {
            let draw: Vec<usize> = (0..n).map(|_| index(&mut rng, n)).collect();
            statistic(&draw)
        })
        .filter(|v| v.is_finite())
        .collect();
    values.sort_by(f64::total_cmp);
    let at = |q: f64| {
        if values.is_empty() {
            f64::NAN
        } else {
            values[((q * (values.len() - 1) as f64).round() as usize).min(values.len() - 1)]
        }
    };
    Estimate {
        value,
        low: at(0.025),
        high: at(0.975),
    }
}

pub fn median(values: &mut [f64]) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    values.sort_by(f64::total_cmp);
    let m = values.len() / 2;
    if values.len() % 2 == 1 {
        values[m]
    } else {
        0.5 * (values[m - 1] + values[m])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auroc_of_perfect_reversed_and_tied_scores() {
        let labels = [false, false, true, true];
        assert_eq!(auroc(&[0.1, 0.2, 0.8, 0.9], &labels), 1.0);
        assert_eq!(auroc(&[0.9, 0.8, 0.2, 0.1], &labels), 0.0);
        assert_eq!(auroc(&[0.5; 4], &labels), 0.5);
        assert!(auroc(&[0.5; 2], &[true, true]).is_nan());
    }

    #[test]
    fn folds_spread_each_class() {
        let labels: Vec<bool> = (0..23).map(|i| i % 3 == 0).collect();
        let folds = stratified_folds(&labels, 4, 7);
        for f in 0..4 {
            let positives = (0..23).filter(|&i| folds[i] == f && labels[i]).count();
            assert!((1..=2).contains(&positives), "fold {f}: {positives}");
        }
    }

    #[test]
    fn a_bootstrap_interval_holds_its_value() {
        let xs: Vec<f64> = (0..50).map(|i| i as f64).collect();
        let e = bootstrap(50, 500, 1, |idx| {
            idx.iter().map(|&i| xs[i]).sum::<f64>() / idx.len() as f64
        });
        assert!(e.low < e.value && e.value < e.high);
        assert!((e.value - 24.5).abs() < 1e-9);
    }
}
