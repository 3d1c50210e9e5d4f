//! LeRobot's feature statistics: min, max, mean, std, count and the quantiles q01..q99, per
//! episode and over the dataset.
//!
//! Computed exactly in f64 from the values as stored (float32 columns after rounding): the std is
//! numpy's default (ddof = 0) and the quantiles numpy's default linear interpolation, so a numpy
//! recomputation from the parquet data gives the same figures. (LeRobot itself estimates image
//! statistics from a sample of frames and merges episode quantiles approximately.) Image
//! statistics are per channel on pixels scaled to [0, 1], shaped (3, 1, 1) as LeRobot stores them.

use serde_json::{json, Map, Value};

/// LeRobot's `DEFAULT_QUANTILES` and their keys.
pub const QUANTILES: [(&str, f64); 5] = [
    ("q01", 0.01),
    ("q10", 0.10),
    ("q50", 0.50),
    ("q90", 0.90),
    ("q99", 0.99),
];

/// One feature's statistics, each a vector over its values (or channels).
#[derive(Debug, Clone, PartialEq)]
pub struct Stats {
    pub min: Vec<f64>,
    pub max: Vec<f64>,
    pub mean: Vec<f64>,
    pub std: Vec<f64>,
    pub count: u64,
    /// In the order of [`QUANTILES`].
    pub quantiles: Vec<Vec<f64>>,
    /// Per channel of an image: written with shape (3, 1, 1).
    pub image: bool,
}

impl Stats {
    /// The names and values LeRobot stores, `count` included; quantiles only if `with_quantiles`
    /// (v3.0 has them, v2.1 does not).
    pub fn entries(&self, with_quantiles: bool) -> Vec<(&'static str, Vec<f64>)> {
        let mut out = vec![
            ("min", self.min.clone()),
            ("max", self.max.clone()),
            ("mean", self.mean.clone()),
            ("std", self.std.clone()),
        ];
        if with_quantiles {
            for ((name, _), values) in QUANTILES.iter().zip(&self.quantiles) {
                out.push((name, values.clone()));
            }
        }
        out
    }

    pub fn to_json(&self, with_quantiles: bool) -> Value {
        let mut map = Map::new();
        for (name, values) in self.entries(with_quantiles) {
            let value = if self.image {
                json!(values.iter().map(|v| json!([[v]])).collect::<Vec<_>>())
            } else {
                json!(values)
            };
            map.insert(name.into(), value);
        }
        map.insert("count".into(), json!([self.count]));
        Value::Object(map)
    }
}

/// Numeric values of one feature, kept whole so that the quantiles are exact.
#[derive(Debug, Clone, Default)]
pub struct Numeric {
    per_dim: Vec<Vec<f64>>,
}

impl Numeric {
    pub fn push(&mut self, values: &[f64]) {
        if self.per_dim.is_empty() {
            self.per_dim = vec![Vec::new(); values.len()];
        }
        for (dim, &v) in self.per_dim.iter_mut().zip(values) {
            dim.push(v);
        }
    }

    pub fn extend(&mut self, other: &Numeric) {
        if self.per_dim.is_empty() {
            self.per_dim = vec![Vec::new(); other.per_dim.len()];
        }
        for (dim, o) in self.per_dim.iter_mut().zip(&other.per_dim) {
            dim.extend_from_slice(o);
        }
    }

    pub fn stats(&self) -> Stats {
        let count = self.per_dim.first().map_or(0, Vec::len) as u64;
        let mut stats = Stats {
            min: Vec::new(),
            max: Vec::new(),
            mean: Vec::new(),
            std: Vec::new(),
            count,
            quantiles: vec![Vec::new(); QUANTILES.len()],
            image: false,
        };
        for values in &self.per_dim {
            let mut sorted = values.clone();
            sorted.sort_by(f64::total_cmp);
            let n = sorted.len() as f64;
            let mean = sorted.iter().sum::<f64>() / n;
            let var = sorted.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
            stats.min.push(sorted[0]);
            stats.max.push(sorted[sorted.len() - 1]);
            stats.mean.push(mean);
            stats.std.push(var.sqrt());
            for (q, (_, level)) in stats.quantiles.iter_mut().zip(QUANTILES) {
                q.push(linear_quantile(sorted.len(), level, |i| sorted[i]));
            }
        }
        stats
    }
}

/// numpy's default quantile: linear between the order statistics around `level * (n - 1)`.
fn linear_quantile(n: usize, level: f64, value_at: impl Fn(usize) -> f64) -> f64 {
    let position = level * (n - 1) as f64;
    let (low, high) = (position.floor() as usize, position.ceil() as usize);
    let (a, b) = (value_at(low), value_at(high));
    a + (b - a) * (position - low as f64)
}

/// RGB frames of one camera: a histogram per channel, which gives every statistic exactly.
#[derive(Debug, Clone)]
pub struct Pixels {
    histogram: [[u64; 256]; 3],
    frames: u64,
}

impl Default for Pixels {
    fn default() -> Self {
        Pixels {
            histogram: [[0; 256]; 3],
            frames: 0,
        }
    }
}

impl Pixels {
    pub fn push(&mut self, rgb: &[u8]) {
        for pixel in rgb.chunks_exact(3) {
            for (histogram, &value) in self.histogram.iter_mut().zip(pixel) {
                histogram[value as usize] += 1;
            }
        }
        self.frames += 1;
    }

    pub fn extend(&mut self, other: &Pixels) {
        for c in 0..3 {
            for v in 0..256 {
                self.histogram[c][v] += other.histogram[c][v];
            }
        }
        self.frames += other.frames;
    }

    pub fn stats(&self) -> Stats {
        let mut stats = Stats {
            min: Vec::new(),
            max: Vec::new(),
            mean: Vec::new(),
            std: Vec::new(),
            count: self.frames,
            quantiles: vec![Vec::new(); QUANTILES.len()],
            image: true,
        };
        for histogram in &self.histogram {
            let n: u64 = histogram.iter().sum();
            let (sum, squares) =
                histogram
                    .iter()
                    .enumerate()
                    .fold((0u128, 0u128), |(s, q), (v, &count)| {
                        let (v, count) = (v as u128, count as u128);
                        (s + v * count, q + v * v * count)
                    });
            let mean = sum as f64 / n as f64;
            let variance = (squares as f64 / n as f64 - mean * mean).max(0.0);
            let first = histogram.iter().position(|&c| c > 0).unwrap_or(0);
            let last = histogram.iter().rposition(|&c| c > 0).unwrap_or(0);
            stats.min.push(first as f64 / 255.0);
            stats.max.push(last as f64 / 255.0);
            stats.mean.push(mean / 255.0);
            stats.std.push(variance.sqrt() / 255.0);
            let cumulative: Vec<u64> = histogram
                .iter()
                .scan(0, |total, &c| {
                    *total += c;
                    Some(*total)
                })
                .collect();
            // The i-th smallest pixel value: the first level whose cumulative count exceeds i.
            let value_at = |i: usize| cumulative.partition_point(|&c| c <= i as u64) as f64 / 255.0;
            for (q, (_, level)) in stats.quantiles.iter_mut().zip(QUANTILES) {
                q.push(linear_quantile(n as usize, level, value_at));
            }
        }
        stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numeric_statistics_match_numpy() {
        let mut values = Numeric::default();
        for v in [3.0, 1.0, 4.0, 1.0, 5.0] {
            values.push(&[v, -v]);
        }
        let stats = values.stats();
        assert_eq!(stats.count, 5);
        assert_eq!((stats.min[0], stats.max[0], stats.mean[0]), (1.0, 5.0, 2.8));
        // np.std([3, 1, 4, 1, 5]) and np.quantile(..., [0.1, 0.5, 0.9])
        assert!((stats.std[0] - 1.6).abs() < 1e-12);
        assert!((stats.quantiles[1][0] - 1.0).abs() < 1e-12);
        assert!((stats.quantiles[2][0] - 3.0).abs() < 1e-12);
        assert!((stats.quantiles[3][0] - 4.6).abs() < 1e-12);
        assert!((stats.quantiles[3][1] + 1.0).abs() < 1e-12);
    }

    #[test]
    fn pixel_statistics_equal_those_of_the_values() {
        let rgb: Vec<u8> = (0..300u32).map(|i| ((i * 37) % 251) as u8).collect();
        let mut pixels = Pixels::default();
        pixels.push(&rgb);
        let stats = pixels.stats();
        for c in 0..3 {
            let mut numeric = Numeric::default();
            for p in rgb.chunks_exact(3) {
                numeric.push(&[p[c] as f64 / 255.0]);
            }
            let exact = numeric.stats();
            assert!((stats.mean[c] - exact.mean[0]).abs() < 1e-12);
            assert!((stats.std[c] - exact.std[0]).abs() < 1e-9);
            assert_eq!((stats.min[c], stats.max[c]), (exact.min[0], exact.max[0]));
            for q in 0..QUANTILES.len() {
                assert!((stats.quantiles[q][c] - exact.quantiles[q][0]).abs() < 1e-12);
            }
        }
    }
}
