//! MinD's co-training objective (the paper's Eq. 3 and its Method section) on one batch:
//! L = lambda_v L_video + lambda_a L_action + lambda_align L_align (+ the autoencoder's own
//! reconstruction and KL terms, since no pretrained autoencoder exists to freeze).
//!
//! - L_video: LoDiff's v-prediction MSE on future frames of the clip, frame 0 kept clean (the
//!   conditional mask), t ~ U{0..T'}, over the zero-terminal-SNR schedule;
//! - L_action: HiDiff's epsilon (or v, as `hidiff.prediction` says) MSE on the action chunk,
//!   t ~ U{0..100} over the cosine schedule, with CogACT's condition dropout (0.1: the null
//!   condition) and MinD's video dropout (0.2: zeroed tokens), conditioned on z_t = phi(v_t, t) of
//!   the same noisy clip (or, in the action-only model, on phi of the clean current frame);
//! - L_align (diffusion forcing): ||phi(v_t, t) - sg(phi(v_0, 0))||^2.
//!
//! The two diffusion models draw their timesteps from their own schedules. Each term is returned
//! with its value so that the trainer logs them apart; ablations zero their weight (and
//! `use_video = false` removes the video pathway: the action-only baseline).

use burn::tensor::{Device, Tensor};
use robots::random::{index, unit_interval, ChaCha8Rng};
use serde::{Deserialize, Serialize};

use super::layers::from_vec;
use super::model::Mind;

/// One training batch, already normalised: frames in [-1, 1], actions in [-1, 1].
pub struct Batch {
    /// [B, T, 3, H, W]: the observation and the future frames of each clip, when the autoencoder
    /// trains with the rest.
    pub frames: Option<Tensor<5>>,
    /// [B, C, T, h, w]: the clip's latents from a frozen autoencoder, instead of `frames` (the
    /// latent-diffusion recipe: a first stage trained apart, then fixed).
    pub latents: Option<Tensor<5>>,
    pub instructions: Vec<String>,
    /// [B, condition_state_dim]: the condition features (`model::condition_features`).
    pub states: Tensor<2>,
    /// [B, chunk, A].
    pub actions: Tensor<3>,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LossWeights {
    pub video: f64,
    pub action: f64,
    pub align: f64,
    /// The autoencoder's reconstruction MSE (on frame 0) and its KL term.
    pub reconstruction: f64,
    pub kl: f64,
    /// Probability of the null condition, and of zeroed video tokens, per sample.
    pub condition_dropout: f64,
    pub video_dropout: f64,
    /// The video pathway at all (false: the action-only ablation).
    pub use_video: bool,
    /// Without the video pathway: DiffMatcher on the clip's clean frame 0 (Table 3 row A)
    /// rather than zero tokens.
    pub observation_tokens: bool,
}

impl Default for LossWeights {
    fn default() -> Self {
        LossWeights {
            video: 1.0,
            action: 1.0,
            align: 0.1,
            reconstruction: 1.0,
            kl: 1e-6,
            condition_dropout: 0.1,
            video_dropout: 0.2,
            use_video: true,
            observation_tokens: false,
        }
    }
}

/// The terms' values (unweighted) and the weighted total; a term not computed is NaN.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct LossValues {
    pub total: f64,
    pub video: f64,
    pub action: f64,
    pub align: f64,
    pub reconstruction: f64,
    pub kl: f64,
}

impl LossValues {
    /// `self + other * share`, term by term (a NaN term, one not computed, stays NaN).
    pub fn add_scaled(self, other: &LossValues, share: f64) -> LossValues {
        LossValues {
            total: self.total + other.total * share,
            video: self.video + other.video * share,
            action: self.action + other.action * share,
            align: self.align + other.align * share,
            reconstruction: self.reconstruction + other.reconstruction * share,
            kl: self.kl + other.kl * share,
        }
    }
}

fn mse<const D: usize>(a: Tensor<D>, b: Tensor<D>) -> Tensor<1> {
    (a - b).powi_scalar(2).mean()
}

fn scalar(x: &Tensor<1>) -> f64 {
    x.clone().into_scalar::<f32>() as f64
}

/// Per-sample values broadcast as [B, 1, ..., 1].
fn per_sample<const D: usize>(values: &[f64], device: &Device) -> Tensor<D> {
    let mut shape = [1usize; D];
    shape[0] = values.len();
    from_vec(values.iter().map(|&v| v as f32).collect(), shape, device)
}

/// Per sample, 0 with probability `dropout` and 1 otherwise.
fn keep_mask(samples: usize, dropout: f64, rng: &mut ChaCha8Rng) -> Vec<f64> {
    (0..samples)
        .map(|_| match unit_interval(rng) < dropout {
            true => 0.0,
            false => 1.0,
        })
        .collect()
}

/// The loss of `batch` (a graph to call `backward` on) and its terms' values. All randomness
/// (timesteps, noise, dropout) comes from `rng`.
pub fn losses(
    mind: &Mind,
    batch: &Batch,
    weights: &LossWeights,
    rng: &mut ChaCha8Rng,
) -> (Tensor<1>, LossValues) {
    let device = &mind.device;
    let net = &mind.net;
    let b = batch.states.dims()[0];
    let frames = mind.config.frames;
    let text = net.text.forward(
        &batch
            .instructions
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>(),
        device,
    );
    // The autoencoder's terms are computed only when it trains inside the step (from frames).
    let mut values = LossValues {
        reconstruction: f64::NAN,
        kl: f64::NAN,
        ..LossValues::default()
    };
    let mut total: Option<Tensor<1>> = None;
    let mut add = |term: Tensor<1>, weight: f64, slot: &mut f64| {
        *slot = scalar(&term);
        if weight != 0.0 {
            let weighted = term * weight;
            total = Some(match total.take() {
                Some(t) => t + weighted,
                None => weighted,
            });
        }
    };

    let reads_frames = weights.use_video || weights.observation_tokens;
    let v0 = match reads_frames {
        false => None,
        true => Some(match (&batch.latents, &batch.frames) {
            (Some(latents), _) => latents.clone(),
            (None, Some(clips)) => {
                // The autoencoder: every frame encoded (sampled from its Gaussian), frame 0
                // decoded; latents detached, so that it learns to reconstruct, not to ease the
                // diffusion loss.
                let [_, _, _, height, width] = clips.dims();
                let images = clips.clone().reshape([b * frames, 3, height, width]);
                let (sampled, ae) = autoencoder_terms(mind, images, rng, Some(b));
                add(ae.0, weights.reconstruction, &mut values.reconstruction);
                add(ae.1, weights.kl, &mut values.kl);
                let [_, c, h, w] = sampled.dims();
                sampled
                    .detach()
                    .reshape([b, frames, c, h, w])
                    .swap_dims(1, 2)
            }
            (None, None) => panic!("a batch has frames or latents"),
        }),
    };
    let video_keep =
        |rng: &mut ChaCha8Rng| per_sample::<3>(&keep_mask(b, weights.video_dropout, rng), device);
    let tokens = if let (true, Some(v0)) = (weights.use_video, v0.clone()) {
        let [_, c, _, h, w] = v0.dims();
        // LoDiff: v-prediction on the clip.
        let schedule = &mind.lodiff_schedule;
        let steps: Vec<usize> = (0..b).map(|_| index(rng, schedule.steps())).collect();
        let ab: Vec<f64> = steps.iter().map(|&t| schedule.alphas_cumprod[t]).collect();
        let a = per_sample::<5>(&ab.iter().map(|v| v.sqrt()).collect::<Vec<_>>(), device);
        let s = per_sample::<5>(
            &ab.iter().map(|v| (1.0 - v).sqrt()).collect::<Vec<_>>(),
            device,
        );
        let noise = mind.gaussian([b, c, frames, h, w], rng);
        let noisy = v0.clone() * a.clone() + noise.clone() * s.clone();
        let observed = v0.clone().slice([0..b, 0..c, 0..1, 0..h, 0..w]);
        let x_t = if frames > 1 {
            Tensor::cat(
                vec![
                    observed.clone(),
                    noisy.slice([0..b, 0..c, 1..frames, 0..h, 0..w]),
                ],
                2,
            )
        } else {
            noisy
        };
        if weights.video != 0.0 {
            let input = Tensor::cat(vec![x_t.clone(), observed.repeat_dim(2, frames)], 1);
            let timesteps: Vec<f32> = steps.iter().map(|&t| t as f32).collect();
            let v_pred = net.unet.forward(input, &timesteps, text.tokens.clone());
            let v_target = noise * a - v0.clone() * s;
            let future = |x: Tensor<5>| {
                let start = if frames > 1 { 1 } else { 0 };
                x.slice([0..b, 0..c, start..frames, 0..h, 0..w])
            };
            add(
                mse(future(v_pred), future(v_target)),
                weights.video,
                &mut values.video,
            );
        } else {
            // LoDiff's UNet is the costliest network and nothing else reads its output here:
            // without the video loss it is not run (its term is not measured: NaN). The noise
            // above is still drawn, so the other terms see the same randomness either way.
            values.video = f64::NAN;
        }

        // DiffMatcher on the noisy clip, aligned to its clean clip (diffusion forcing).
        let z_t = net.matcher.forward(x_t, &steps);
        let z_0 = net.matcher.forward(v0, &vec![0; b]).detach();
        add(mse(z_t.clone(), z_0), weights.align, &mut values.align);
        z_t * video_keep(rng)
    } else if let Some(v0) = v0 {
        // Row A: the scene as it is, frame 0 of each clip held over the clip, clean.
        let [_, c, _, h, w] = v0.dims();
        let observed = v0
            .slice([0..b, 0..c, 0..1, 0..h, 0..w])
            .repeat_dim(2, frames);
        values.video = f64::NAN;
        values.align = f64::NAN;
        net.matcher.forward(observed, &vec![0; b]) * video_keep(rng)
    } else {
        values.video = f64::NAN;
        values.align = f64::NAN;
        let [tokens, hidden] = [mind.config.matcher.tokens, mind.config.dit.hidden];
        let count = if mind.config.matcher.query_tokens {
            tokens
        } else {
            frames
        };
        Tensor::zeros([b, count, hidden], device)
    };

    // HiDiff: epsilon or v prediction on the chunk.
    let schedule = &mind.hidiff_schedule;
    let prediction = mind.config.hidiff.prediction;
    let [_, chunk, dim] = batch.actions.dims();
    let steps: Vec<usize> = (0..b).map(|_| index(rng, schedule.steps())).collect();
    let ab: Vec<f64> = steps.iter().map(|&t| schedule.alphas_cumprod[t]).collect();
    let a = per_sample::<3>(&ab.iter().map(|v| v.sqrt()).collect::<Vec<_>>(), device);
    let s = per_sample::<3>(
        &ab.iter().map(|v| (1.0 - v).sqrt()).collect::<Vec<_>>(),
        device,
    );
    let noise = mind.gaussian([b, chunk, dim], rng);
    let noisy = batch.actions.clone() * a + noise.clone() * s;
    let condition = Tensor::cat(vec![batch.states.clone(), text.pooled], 1);
    let keep = per_sample::<2>(&keep_mask(b, weights.condition_dropout, rng), device);
    let condition = condition * keep.clone() + net.dit.null_condition(b) * (keep.neg() + 1.0);
    let timesteps: Vec<f32> = steps.iter().map(|&t| t as f32).collect();
    let predicted = net.dit.forward(noisy, &timesteps, condition, tokens);
    // Epsilon's coefficients are 1 and 0: the noise, bit for bit.
    let (n, x): (Vec<f64>, Vec<f64>) = ab
        .iter()
        .map(|&v| prediction.target_coefficients(v))
        .unzip();
    let target =
        noise * per_sample::<3>(&n, device) + batch.actions.clone() * per_sample::<3>(&x, device);
    add(mse(predicted, target), weights.action, &mut values.action);

    let total = total.expect("at least the action loss has weight");
    values.total = scalar(&total);
    (total, values)
}

/// The autoencoder's terms on `images` [N, 3, H, W] in [-1, 1]: the sampled, scaled latents, and
/// (reconstruction MSE, KL). With `clips = Some(B)` the images are B clips of N / B frames and
/// only each clip's frame 0 is decoded; with `None` every image is.
fn autoencoder_terms(
    mind: &Mind,
    images: Tensor<4>,
    rng: &mut ChaCha8Rng,
    clips: Option<usize>,
) -> (Tensor<4>, (Tensor<1>, Tensor<1>)) {
    let net = &mind.net;
    let [n, _, height, width] = images.dims();
    let (mean, logvar) = net.autoencoder.encode_distribution(images.clone());
    let [_, c, h, w] = mean.dims();
    let eps = mind.gaussian([n, c, h, w], rng);
    let sampled =
        (mean.clone() + (logvar.clone() * 0.5).exp() * eps) * net.autoencoder.scale_factor;
    let kl = ((mean.powi_scalar(2) + logvar.clone().exp() - logvar - 1.0) * 0.5).mean();
    // Frame 0 of each clip (rows 0, T, 2T, ...) when given clips; every image otherwise.
    let (decoded_in, target) = match clips {
        Some(b) => {
            let frames = n / b;
            let pick = |x: Tensor<4>, ch: usize, hh: usize, ww: usize| {
                x.reshape([b, frames, ch, hh, ww])
                    .slice([0..b, 0..1, 0..ch, 0..hh, 0..ww])
                    .reshape([b, ch, hh, ww])
            };
            (
                pick(sampled.clone(), c, h, w),
                pick(images, 3, height, width),
            )
        }
        None => (sampled.clone(), images),
    };
    let reconstruction = mse(net.autoencoder.decode(decoded_in), target);
    (sampled, (reconstruction, kl))
}

/// Stage one of the latent-diffusion recipe: the autoencoder alone on `images` [N, 3, H, W]
/// (reconstruction + weighted KL).
pub fn autoencoder_losses(
    mind: &Mind,
    images: Tensor<4>,
    weights: &LossWeights,
    rng: &mut ChaCha8Rng,
) -> (Tensor<1>, LossValues) {
    let (_, (reconstruction, kl)) = autoencoder_terms(mind, images, rng, None);
    let total = reconstruction.clone() * weights.reconstruction + kl.clone() * weights.kl;
    let values = LossValues {
        reconstruction: scalar(&reconstruction),
        kl: scalar(&kl),
        video: f64::NAN,
        action: f64::NAN,
        align: f64::NAN,
        total: scalar(&total),
    };
    (total, values)
}

#[cfg(test)]
mod tests {
    use super::{losses, Batch, LossWeights};
    use crate::config::MindConfig;
    use crate::device::MindDevice;
    use crate::model::Mind;
    use burn::module::{Module, ModuleVisitor, Param};
    use burn::optim::GradientsParams;
    use burn::tensor::Tensor;
    use policy::ActionMode;
    use robots::random::{ChaCha8Rng, SeedableRng};

    /// Counts the parameters of a module that have a gradient.
    struct WithGradient<'a>(&'a GradientsParams, usize);

    impl ModuleVisitor for WithGradient<'_> {
        fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
            self.1 += usize::from(self.0.get::<D>(param.id).is_some());
        }
    }

    /// The paths of the parameters that would not be trained.
    #[derive(Default)]
    struct Frozen(Vec<String>, Vec<String>);

    impl ModuleVisitor for Frozen {
        fn enter_module(&mut self, name: &str, _container_type: &str) {
            self.0.push(name.to_string());
        }

        fn exit_module(&mut self, _name: &str, _container_type: &str) {
            self.0.pop();
        }

        fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
            if !param.val().is_require_grad() {
                self.1.push(self.0.join("."));
            }
        }
    }

    #[test]
    fn every_parameter_of_a_new_training_model_is_trained() {
        let config = MindConfig::preset("tiny", ActionMode::EePose).unwrap();
        let device = MindDevice::Cpu.open().unwrap().autodiff();
        let mind = Mind::random_init_on(config, 3, device).unwrap();
        let mut frozen = Frozen::default();
        mind.net.visit(&mut frozen);
        assert!(frozen.1.is_empty(), "not autodiff leaves: {:?}", frozen.1);
    }

    #[test]
    fn without_the_video_loss_the_unet_is_left_out_and_the_other_terms_are_unchanged() {
        let config = MindConfig::preset("tiny", ActionMode::EeDelta).unwrap();
        let device = MindDevice::Cpu.open().unwrap().autodiff();
        let mind = Mind::random_init_on(config, 3, device).unwrap();
        let c = &mind.config;
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let side = c.image_size / 8;
        let batch = Batch {
            frames: None,
            latents: Some(mind.gaussian(
                [2, c.autoencoder.latent_channels, c.frames, side, side],
                &mut rng,
            )),
            instructions: vec!["close the box".into(), "unplug the charger".into()],
            states: mind.gaussian([2, c.condition_state_dim()], &mut rng),
            actions: mind.gaussian([2, c.dit.chunk, c.actions.dim()], &mut rng),
        };
        let run = |weights: &LossWeights| {
            let (total, values) = losses(&mind, &batch, weights, &mut ChaCha8Rng::seed_from_u64(7));
            let grads = GradientsParams::from_grads(total.backward(), &mind.net);
            let mut unet = WithGradient(&grads, 0);
            mind.net.unet.visit(&mut unet);
            (values, unet.1)
        };
        let full = LossWeights::default();
        let (total, _) = losses(&mind, &batch, &full, &mut ChaCha8Rng::seed_from_u64(7));
        let grads = GradientsParams::from_grads(total.backward(), &mind.net);
        let head = &mind.net.dit.action_head.weight;
        assert!(
            grads.get::<2>(head.id).is_some(),
            "the action head, started from small random values, has no gradient"
        );
        let (with_video, unet_with) = run(&full);
        let (without, unet_without) = run(&LossWeights { video: 0.0, ..full });
        assert!(with_video.video > 0.0 && unet_with > 0);
        assert!(without.video.is_nan(), "not computed: {}", without.video);
        assert_eq!(unet_without, 0, "the UNet had gradients without its loss");
        assert_eq!(without.action, with_video.action);
        assert_eq!(without.align, with_video.align);
        let rest = with_video.action + full.align * with_video.align;
        assert!((without.total - rest).abs() < 1e-5 * rest.max(1.0));
    }
}
