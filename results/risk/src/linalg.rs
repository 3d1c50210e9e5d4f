//! The dense linear algebra, with faer: principal components by a thin SVD of the centred data,
//! and an L2-regularised, class-balanced logistic regression fitted by Newton's method.

use faer::linalg::solvers::Solve;
use faer::{Mat, Side};

/// Rows are samples, columns features.
pub fn matrix(rows: &[Vec<f64>]) -> Mat<f64> {
    let cols = rows.first().map_or(0, Vec::len);
    Mat::from_fn(rows.len(), cols, |i, j| rows[i][j])
}

/// The principal axes of a set of rows: their mean, the first `components` right singular
/// vectors of the centred data, and the share of the variance each explains.
#[derive(Debug, Clone)]
pub struct Pca {
    pub mean: Vec<f64>,
    /// `components` x features.
    pub axes: Vec<Vec<f64>>,
    pub explained: Vec<f64>,
}

impl Pca {
    pub fn fit(rows: &[Vec<f64>], components: usize) -> Result<Pca, String> {
        let (n, d) = (rows.len(), rows.first().map_or(0, Vec::len));
        if n < 2 || d == 0 {
            return Err(format!(
                "a PCA needs 2 or more rows with features, got {n} x {d}"
            ));
        }
        let mean: Vec<f64> = (0..d)
            .map(|j| rows.iter().map(|r| r[j]).sum::<f64>() / n as f64)
            .collect();
        let centred = Mat::from_fn(n, d, |i, j| rows[i][j] - mean[j]);
        let total: f64 = rows
            .iter()
            .flat_map(|r| r.iter().zip(&mean).map(|(x, m)| (x - m) * (x - m)))
            .sum();
        let sketch = components + OVERSAMPLING;
        let (singular, v) = if n.min(d) > 2 * sketch {
            randomized_svd(&centred, sketch)?
        } else {
            thin_svd(&centred)?
        };
        let k = components.min(singular.len());
        let axes = (0..k)
            .map(|c| (0..d).map(|j| v[(j, c)]).collect())
            .collect();
        let explained = (0..k)
            .map(|c| {
                if total > 0.0 {
                    singular[c] * singular[c] / total
                } else {
                    0.0
                }
            })
            .collect();
        Ok(Pca {
            mean,
            axes,
            explained,
        })
    }

    pub fn project(&self, row: &[f64]) -> Vec<f64> {
        self.axes
            .iter()
            .map(|axis| {
                axis.iter()
                    .zip(row.iter().zip(&self.mean))
                    .map(|(a, (x, m))| a * (x - m))
                    .sum()
            })
            .collect()
    }
}

/// Extra directions the randomized SVD's sketch keeps beyond the components asked for.
const OVERSAMPLING: usize = 10;
/// Power iterations of the randomized SVD (each sharpens the sketch towards the top directions).
const POWER_ITERATIONS: usize = 4;

/// The singular values and right singular vectors (as columns) of `x`.
fn thin_svd(x: &Mat<f64>) -> Result<(Vec<f64>, Mat<f64>), String> {
    let svd = x
        .thin_svd()
        .map_err(|e| format!("the SVD did not converge: {e:?}"))?;
    let s = svd.S().column_vector();
    Ok(((0..s.nrows()).map(|i| s[i]).collect(), svd.V().to_owned()))
}

/// The top `sketch` singular values and right singular vectors of `x` by Halko, Martinsson and
/// Tropp's randomized range finder: an orthonormal basis Q of x's range from a Gaussian sketch
/// sharpened by power iterations, then the exact thin SVD of the small Q^T x. The full thin SVD
/// of a 4,044 x 4,096 run took 30 s; the leading axes agree with it where the spectrum decays
/// (tested against the full SVD).
fn randomized_svd(x: &Mat<f64>, sketch: usize) -> Result<(Vec<f64>, Mat<f64>), String> {
    use robots::random::{gaussian, ChaCha8Rng, SeedableRng};
    let mut rng = ChaCha8Rng::seed_from_u64(0x0050_4341);
    let omega = Mat::from_fn(x.ncols(), sketch, |_, _| gaussian(&mut rng));
    let mut q = (x * &omega).qr().compute_thin_Q();
    for _ in 0..POWER_ITERATIONS {
        let back = (x.transpose() * &q).qr().compute_thin_Q();
        q = (x * &back).qr().compute_thin_Q();
    }
    let small = q.transpose() * x;
    thin_svd(&small)
}

/// Per-column mean and standard deviation; a constant column gets a scale of 1 (it stays 0).
#[derive(Debug, Clone)]
pub struct Standardise {
    mean: Vec<f64>,
    scale: Vec<f64>,
}

impl Standardise {
    pub fn fit(rows: &[Vec<f64>]) -> Standardise {
        let (n, d) = (rows.len().max(1) as f64, rows.first().map_or(0, Vec::len));
        let mean: Vec<f64> = (0..d)
            .map(|j| rows.iter().map(|r| r[j]).sum::<f64>() / n)
            .collect();
        let scale = (0..d)
            .map(|j| {
                let var = rows.iter().map(|r| (r[j] - mean[j]).powi(2)).sum::<f64>() / n;
                if var > 1e-12 {
                    var.sqrt()
                } else {
                    1.0
                }
            })
            .collect();
        Standardise { mean, scale }
    }

    pub fn apply(&self, row: &[f64]) -> Vec<f64> {
        row.iter()
            .zip(self.mean.iter().zip(&self.scale))
            .map(|(x, (m, s))| (x - m) / s)
            .collect()
    }
}

fn sigmoid(z: f64) -> f64 {
    if z >= 0.0 {
        1.0 / (1.0 + (-z).exp())
    } else {
        let e = z.exp();
        e / (1.0 + e)
    }
}

/// Logistic regression of `y` (true = 1) on standardised rows, with an unpenalised intercept, an
/// L2 penalty `lambda` on the weights, and each class weighted by the inverse of its frequency, so
/// that a probability of 0.5 is the balanced decision point.
#[derive(Debug, Clone)]
pub struct Logistic {
    scaling: Standardise,
    intercept: f64,
    weights: Vec<f64>,
}

impl Logistic {
    pub fn fit(rows: &[Vec<f64>], y: &[bool], lambda: f64) -> Result<Logistic, String> {
        let scaling = Standardise::fit(rows);
        let x: Vec<Vec<f64>> = rows.iter().map(|r| scaling.apply(r)).collect();
        let (n, d) = (x.len(), x.first().map_or(0, Vec::len));
        let positives = y.iter().filter(|v| **v).count();
        if positives == 0 || positives == n {
            return Err("the training rows hold one class only".into());
        }
        let weight = |label: bool| {
            let count = if label { positives } else { n - positives };
            n as f64 / (2.0 * count as f64)
        };
        // beta[0] is the intercept.
        let mut beta = vec![0.0; d + 1];
        for _ in 0..100 {
            let mut gradient = Mat::<f64>::zeros(d + 1, 1);
            let mut hessian = Mat::<f64>::zeros(d + 1, d + 1);
            for (row, &label) in x.iter().zip(y) {
                let z = beta[0] + row.iter().zip(&beta[1..]).map(|(a, b)| a * b).sum::<f64>();
                let p = sigmoid(z);
                let w = weight(label);
                let residual = w * (p - f64::from(u8::from(label)));
                let curvature = w * p * (1.0 - p);
                let feature = |j: usize| if j == 0 { 1.0 } else { row[j - 1] };
                for a in 0..=d {
                    gradient[(a, 0)] += residual * feature(a);
                    for b in 0..=a {
                        hessian[(a, b)] += curvature * feature(a) * feature(b);
                    }
                }
            }
            for a in 0..=d {
                for b in 0..a {
                    hessian[(b, a)] = hessian[(a, b)];
                }
            }
            for j in 1..=d {
                gradient[(j, 0)] += lambda * beta[j];
                hessian[(j, j)] += lambda;
            }
            // A tiny ridge on the intercept keeps the system positive definite when the classes
            // are separable.
            hessian[(0, 0)] += 1e-9;
            let llt = hessian
                .llt(Side::Lower)
                .map_err(|e| format!("the Newton step's system is singular: {e:?}"))?;
            let step = llt.solve(&gradient);
            let mut change = 0.0f64;
            for j in 0..=d {
                beta[j] -= step[(j, 0)];
                change = change.max(step[(j, 0)].abs());
            }
            if change < 1e-8 {
                break;
            }
        }
        Ok(Logistic {
            scaling,
            intercept: beta[0],
            weights: beta[1..].to_vec(),
        })
    }

    /// The probability of class 1.
    pub fn probability(&self, row: &[f64]) -> f64 {
        let x = self.scaling.apply(row);
        sigmoid(self.intercept + x.iter().zip(&self.weights).map(|(a, b)| a * b).sum::<f64>())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_axis_follows_the_spread() {
        let rows: Vec<Vec<f64>> = (0..20)
            .map(|i| vec![i as f64, 0.1 * ((i * 7) % 3) as f64, 5.0])
            .collect();
        let pca = Pca::fit(&rows, 2).unwrap();
        assert!(pca.axes[0][0].abs() > 0.99, "{:?}", pca.axes[0]);
        assert!(pca.explained[0] > 0.99);
        let a = pca.project(&rows[0]);
        let b = pca.project(&rows[19]);
        assert!((a[0] - b[0]).abs() > 18.0);
    }

    #[test]
    fn the_randomized_svd_finds_the_full_svds_leading_axes() {
        use robots::random::{gaussian, ChaCha8Rng, SeedableRng};
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        // 300 rows in 120 dimensions: three strong directions over isotropic noise.
        let rows: Vec<Vec<f64>> = (0..300)
            .map(|_| {
                let (a, b, c) = (gaussian(&mut rng), gaussian(&mut rng), gaussian(&mut rng));
                (0..120)
                    .map(|j| {
                        let j = j as f64;
                        9.0 * a * (j / 7.0).sin()
                            + 5.0 * b * (j / 3.0).cos()
                            + 3.0 * c * (j / 11.0).sin()
                            + 0.3 * gaussian(&mut rng)
                    })
                    .collect()
            })
            .collect();
        let pca = Pca::fit(&rows, 3).unwrap();
        let mean = pca.mean.clone();
        let centred = Mat::from_fn(300, 120, |i, j| rows[i][j] - mean[j]);
        let (full_s, full_v) = thin_svd(&centred).unwrap();
        let total: f64 = full_s.iter().map(|s| s * s).sum();
        for c in 0..3 {
            let dot: f64 = (0..120).map(|j| pca.axes[c][j] * full_v[(j, c)]).sum();
            assert!(dot.abs() > 0.9999, "axis {c}: {dot}");
            let full = full_s[c] * full_s[c] / total;
            assert!((pca.explained[c] - full).abs() < 1e-6, "axis {c}");
        }
    }

    #[test]
    fn logistic_regression_separates_a_shifted_class() {
        let rows: Vec<Vec<f64>> = (0..40)
            .map(|i| vec![(i % 20) as f64 + if i < 20 { 0.0 } else { 15.0 }])
            .collect();
        let y: Vec<bool> = (0..40).map(|i| i >= 20).collect();
        let model = Logistic::fit(&rows, &y, 1.0).unwrap();
        assert!(model.probability(&[0.0]) < 0.2);
        assert!(model.probability(&[34.0]) > 0.8);
    }
}
