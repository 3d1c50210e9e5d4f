//! The noise schedules and the deterministic sampler of MinD's two diffusion models, on plain
//! numbers: HiDiff's DDIM runs on these directly (its chunk is 16 x 7 values), LoDiff's single
//! step uses the same alpha-bars on tensors.
//!
//! - LoDiff-Visual (DynamiCrafter): 1000 steps, scaled-linear betas 0.00085..0.012, rescaled to a
//!   zero terminal SNR (Lin et al. 2024, "Common Diffusion Noise Schedules and Sample Steps Are
//!   Flawed", Algorithm 1), v-prediction.
//! - HiDiff-Policy (Diffusion Policy / CogACT): 100 steps, the cosine schedule of Nichol & Dhariwal
//!   (2021) with s = 0.008 and betas capped at 0.999, epsilon prediction, DDIM sampling.

/// A discrete diffusion schedule: `betas[t]` and `alphas_cumprod[t]` (alpha-bar) for t in 0..T.
#[derive(Debug, Clone, PartialEq)]
pub struct Schedule {
    pub betas: Vec<f64>,
    pub alphas_cumprod: Vec<f64>,
}

/// What a denoiser outputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Prediction {
    #[default]
    /// The noise added (DDPM's epsilon).
    Epsilon,
    /// v = sqrt(alpha-bar) * noise - sqrt(1 - alpha-bar) * sample (Salimans & Ho 2022).
    V,
}

impl Prediction {
    pub fn is_epsilon(&self) -> bool {
        *self == Prediction::Epsilon
    }

    /// The training target at a step with alpha-bar `ab`, for a sample and the noise added.
    pub fn target_coefficients(self, ab: f64) -> (f64, f64) {
        // target = noise_coefficient * noise + sample_coefficient * sample
        match self {
            Prediction::Epsilon => (1.0, 0.0),
            Prediction::V => (ab.sqrt(), -(1.0 - ab).sqrt()),
        }
    }
}

fn cumprod(betas: &[f64]) -> Vec<f64> {
    let mut product = 1.0;
    betas
        .iter()
        .map(|b| {
            product *= 1.0 - b;
            product
        })
        .collect()
}

impl Schedule {
    /// Betas linear in their square root from `start` to `end` over `steps` (Stable Diffusion's and
    /// DynamiCrafter's "scaled_linear").
    pub fn scaled_linear(steps: usize, start: f64, end: f64) -> Schedule {
        let (a, b) = (start.sqrt(), end.sqrt());
        let betas: Vec<f64> = (0..steps)
            .map(|t| {
                let f = if steps > 1 {
                    t as f64 / (steps - 1) as f64
                } else {
                    0.0
                };
                (a + f * (b - a)).powi(2)
            })
            .collect();
        Schedule {
            alphas_cumprod: cumprod(&betas),
            betas,
        }
    }

    /// The cosine schedule: alpha-bar(t) = cos(((t / T) + s) / (1 + s) * pi / 2)^2, betas from its
    /// ratios, each capped at `max_beta` (Diffusion Policy's "squaredcos_cap_v2": s = 0.008, 0.999).
    pub fn cosine(steps: usize) -> Schedule {
        const S: f64 = 0.008;
        const MAX_BETA: f64 = 0.999;
        let alpha_bar = |t: f64| {
            ((t + S) / (1.0 + S) * std::f64::consts::FRAC_PI_2)
                .cos()
                .powi(2)
        };
        let betas: Vec<f64> = (0..steps)
            .map(|i| {
                let (t1, t2) = (i as f64 / steps as f64, (i + 1) as f64 / steps as f64);
                (1.0 - alpha_bar(t2) / alpha_bar(t1)).min(MAX_BETA)
            })
            .collect();
        Schedule {
            alphas_cumprod: cumprod(&betas),
            betas,
        }
    }

    /// Rescales the schedule so that the last step has zero signal (alpha-bar = 0) while the first
    /// keeps its own: sqrt(alpha-bar) is shifted and scaled linearly (Lin et al. 2024, Algorithm 1).
    pub fn rescaled_to_zero_terminal_snr(&self) -> Schedule {
        let sqrt_ab: Vec<f64> = self.alphas_cumprod.iter().map(|a| a.sqrt()).collect();
        let (first, last) = (sqrt_ab[0], *sqrt_ab.last().expect("a schedule has steps"));
        let scaled: Vec<f64> = sqrt_ab
            .iter()
            .map(|s| (s - last) * first / (first - last))
            .collect();
        let alphas_cumprod: Vec<f64> = scaled.iter().map(|s| s * s).collect();
        let mut betas = Vec::with_capacity(alphas_cumprod.len());
        let mut previous = 1.0;
        for &ab in &alphas_cumprod {
            betas.push(1.0 - ab / previous);
            previous = ab;
        }
        Schedule {
            betas,
            alphas_cumprod,
        }
    }

    pub fn steps(&self) -> usize {
        self.betas.len()
    }

    /// The `count` timesteps a sampler visits, from the last step down, evenly spaced and always
    /// including the last ("trailing" spacing, which a zero-terminal-SNR schedule needs).
    pub fn sampling_timesteps(&self, count: usize) -> Vec<usize> {
        let steps = self.steps();
        let count = count.clamp(1, steps);
        (0..count)
            .map(|i| {
                let t = steps as f64 - i as f64 * steps as f64 / count as f64;
                (t.round() as usize).clamp(1, steps) - 1
            })
            .collect()
    }

    /// Noised sample x_t = sqrt(alpha-bar_t) x0 + sqrt(1 - alpha-bar_t) noise.
    pub fn add_noise(&self, x0: &[f64], noise: &[f64], t: usize) -> Vec<f64> {
        let ab = self.alphas_cumprod[t];
        x0.iter()
            .zip(noise)
            .map(|(x, n)| ab.sqrt() * x + (1.0 - ab).sqrt() * n)
            .collect()
    }

    /// The sample and the noise a model output implies at x_t.
    pub fn sample_and_noise(
        &self,
        prediction: Prediction,
        output: &[f64],
        x_t: &[f64],
        t: usize,
    ) -> (Vec<f64>, Vec<f64>) {
        let ab = self.alphas_cumprod[t];
        let (a, s) = (ab.sqrt(), (1.0 - ab).sqrt());
        match prediction {
            Prediction::Epsilon => {
                let x0 = x_t
                    .iter()
                    .zip(output)
                    .map(|(x, e)| (x - s * e) / a)
                    .collect();
                (x0, output.to_vec())
            }
            Prediction::V => {
                let x0 = x_t.iter().zip(output).map(|(x, v)| a * x - s * v).collect();
                let eps = x_t.iter().zip(output).map(|(x, v)| s * x + a * v).collect();
                (x0, eps)
            }
        }
    }

    /// One deterministic DDIM step (eta = 0) from x_t to the previous visited timestep (`None`:
    /// the clean sample). With `clip = Some(bound)` the predicted clean sample is clamped to
    /// [-bound, bound] and the noise made consistent with it (Diffusion Policy's and diffusers'
    /// `clip_sample`): a small error in a noise prediction at a step with almost no signal left
    /// cannot throw the sample out of the data's range.
    pub fn ddim_step(
        &self,
        prediction: Prediction,
        output: &[f64],
        x_t: &[f64],
        t: usize,
        previous: Option<usize>,
        clip: Option<f64>,
    ) -> Vec<f64> {
        let (x0, eps) = self.sample_and_noise(prediction, output, x_t, t);
        let Some(bound) = clip else {
            return self.ddim_from(&x0, &eps, previous);
        };
        let ab = self.alphas_cumprod[t];
        let x0: Vec<f64> = x0.iter().map(|x| x.clamp(-bound, bound)).collect();
        let eps = match ab < 1.0 {
            true => x_t
                .iter()
                .zip(&x0)
                .map(|(x, c)| (x - ab.sqrt() * c) / (1.0 - ab).sqrt())
                .collect(),
            false => eps,
        };
        self.ddim_from(&x0, &eps, previous)
    }

    fn ddim_from(&self, x0: &[f64], eps: &[f64], previous: Option<usize>) -> Vec<f64> {
        let ab_prev = previous.map_or(1.0, |p| self.alphas_cumprod[p]);
        x0.iter()
            .zip(eps)
            .map(|(x, e)| ab_prev.sqrt() * x + (1.0 - ab_prev).sqrt() * e)
            .collect()
    }
}

/// Classifier-free guidance, u + scale (c - u), written as c + (scale - 1)(c - u) so that scale 1
/// gives the conditional prediction exactly.
pub fn guided(conditional: &[f64], unconditional: &[f64], scale: f64) -> Vec<f64> {
    conditional
        .iter()
        .zip(unconditional)
        .map(|(c, u)| c + (scale - 1.0) * (c - u))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lodiff_schedule_has_its_endpoints_and_zero_terminal_snr() {
        let base = Schedule::scaled_linear(1000, 0.00085, 0.012);
        assert!((base.betas[0] - 0.00085).abs() < 1e-15);
        assert!((base.betas[999] - 0.012).abs() < 1e-15);
        assert!(
            base.alphas_cumprod[999] > 1e-3,
            "unrescaled, signal remains at T"
        );
        let zero = base.rescaled_to_zero_terminal_snr();
        assert!(
            zero.alphas_cumprod[999].abs() < 1e-20,
            "{}",
            zero.alphas_cumprod[999]
        );
        assert!((zero.betas[999] - 1.0).abs() < 1e-12);
        assert!((zero.alphas_cumprod[0] - base.alphas_cumprod[0]).abs() < 1e-15);
        assert!(zero.alphas_cumprod.windows(2).all(|w| w[1] < w[0]));
    }

    #[test]
    fn hidiff_cosine_schedule_decreases_with_capped_betas() {
        let s = Schedule::cosine(100);
        assert_eq!(s.steps(), 100);
        assert!(s.betas.iter().all(|&b| b > 0.0 && b <= 0.999));
        assert!(s.alphas_cumprod[0] > 0.999);
        assert!(s.alphas_cumprod[99] < 1e-3);
        assert!(s.alphas_cumprod.windows(2).all(|w| w[1] < w[0]));
    }

    #[test]
    fn sampling_timesteps_are_trailing_and_descending() {
        let s = Schedule::cosine(100);
        assert_eq!(
            s.sampling_timesteps(10),
            vec![99, 89, 79, 69, 59, 49, 39, 29, 19, 9]
        );
        assert_eq!(s.sampling_timesteps(1), vec![99]);
        assert_eq!(s.sampling_timesteps(500).len(), 100);
    }

    /// DDIM driven by an oracle that knows the clean sample recovers it from pure noise.
    fn recovers(schedule: &Schedule, prediction: Prediction, steps: usize) {
        let x0: Vec<f64> = (0..16).map(|i| (i as f64 * 0.37).sin()).collect();
        let noise: Vec<f64> = (0..16).map(|i| (i as f64 * 1.91).cos()).collect();
        let timesteps = schedule.sampling_timesteps(steps);
        let mut x = schedule.add_noise(&x0, &noise, timesteps[0]);
        for (k, &t) in timesteps.iter().enumerate() {
            let ab = schedule.alphas_cumprod[t];
            // What a perfect denoiser outputs at x_t = sqrt(ab) x0 + sqrt(1 - ab) eps.
            let eps: Vec<f64> = x
                .iter()
                .zip(&x0)
                .map(|(xt, x0)| {
                    if ab < 1.0 {
                        (xt - ab.sqrt() * x0) / (1.0 - ab).sqrt()
                    } else {
                        0.0
                    }
                })
                .collect();
            let output: Vec<f64> = match prediction {
                Prediction::Epsilon => eps,
                Prediction::V => eps
                    .iter()
                    .zip(&x0)
                    .map(|(e, x)| ab.sqrt() * e - (1.0 - ab).sqrt() * x)
                    .collect(),
            };
            let previous = timesteps.get(k + 1).copied();
            x = schedule.ddim_step(prediction, &output, &x, t, previous, None);
        }
        let error = x
            .iter()
            .zip(&x0)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(error < 1e-9, "{prediction:?}: off by {error}");
    }

    #[test]
    fn ddim_with_an_oracle_recovers_a_known_sample() {
        recovers(&Schedule::cosine(100), Prediction::Epsilon, 10);
        let lodiff = Schedule::scaled_linear(1000, 0.00085, 0.012).rescaled_to_zero_terminal_snr();
        // From pure noise (alpha-bar = 0 at the last step) only v-prediction defines the sample.
        recovers(&lodiff, Prediction::V, 25);
        recovers(&lodiff, Prediction::V, 1);
    }

    /// An oracle whose noise is off by a little (a trained model's error) and that, like a
    /// network, saturates on inputs far outside what it was trained on (|x_t| > 4): plain DDIM
    /// amplifies the error at the first step (alpha-bar 2.4e-7) out of the oracle's range and
    /// never returns, the clipped step stays in range and ends near the sample.
    #[test]
    fn clipped_ddim_keeps_a_slightly_wrong_oracle_in_range() {
        let schedule = Schedule::cosine(100);
        let x0: Vec<f64> = (0..16).map(|i| 0.9 * (i as f64 * 0.37).sin()).collect();
        let noise: Vec<f64> = (0..16).map(|i| (i as f64 * 1.91).cos()).collect();
        let timesteps = schedule.sampling_timesteps(10);
        let run = |clip: bool| {
            let mut x = schedule.add_noise(&x0, &noise, timesteps[0]);
            for (k, &t) in timesteps.iter().enumerate() {
                let ab = schedule.alphas_cumprod[t];
                let eps: Vec<f64> = x
                    .iter()
                    .zip(&x0)
                    .enumerate()
                    .map(|(i, (xt, x0))| {
                        let seen = xt.clamp(-4.0, 4.0);
                        (seen - ab.sqrt() * x0) / (1.0 - ab).sqrt() + 0.05 * (i as f64).cos()
                    })
                    .collect();
                let previous = timesteps.get(k + 1).copied();
                let clip = clip.then_some(1.0);
                x = schedule.ddim_step(Prediction::Epsilon, &eps, &x, t, previous, clip);
            }
            x
        };
        let plain = run(false);
        assert!(
            plain.iter().any(|v| v.abs() > 10.0),
            "the unclipped sample stayed in range: {plain:?}"
        );
        let clipped = run(true);
        assert!(clipped.iter().all(|v| v.abs() <= 1.0), "{clipped:?}");
        let error = clipped
            .iter()
            .zip(&x0)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(error < 0.1, "clipped DDIM is {error} from the sample");
    }

    #[test]
    fn guidance_scale_one_is_the_conditional_prediction() {
        let (c, u) = ([0.3, -1.2, 2.0], [1.0, 0.5, -0.25]);
        assert_eq!(guided(&c, &u, 1.0), c.to_vec());
        let none = guided(&c, &u, 0.0);
        assert!(none.iter().zip(&u).all(|(a, b)| (a - b).abs() < 1e-15));
        let g = guided(&c, &u, 1.5);
        assert!((g[0] - (1.0 + 1.5 * (0.3 - 1.0))).abs() < 1e-15);
    }
}
