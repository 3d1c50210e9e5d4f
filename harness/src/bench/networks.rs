//! `harness bench policy --networks`: each of MinD's five networks alone, an inference call at the
//! batch the policy uses and a training step (forward, backward, AdamW with clipping) at the
//! training batch, on synthetic inputs of the configuration's shapes. `scripts/bench_mind_torch.py`
//! times the same networks, layer for layer, in PyTorch from this report's `config`.

use std::time::Instant;

use burn::module::Module;
use burn::optim::grad_clipping::GradientClippingConfig;
use burn::optim::{AdamWConfig, GradientsParams};
use burn::tensor::{Device, Tensor};
use mind::burn;
use mind::config::MindConfig;
use mind::layers::from_vec;
use mind::model::Mind;
use serde::Serialize;

#[derive(Debug, Serialize)]
pub struct Timing {
    pub median_ms: f64,
    pub min_ms: f64,
    pub max_ms: f64,
}

#[derive(Debug, Serialize)]
pub struct Network {
    pub name: &'static str,
    pub parameters: usize,
    /// What one inference call computes.
    pub inference_input: String,
    pub inference: Timing,
    /// What one training step computes (its loss is the mean square of the output, or the
    /// reconstruction error for the autoencoder).
    pub train_input: String,
    pub train_step: Timing,
}

fn timing(mut samples: Vec<f64>) -> Timing {
    samples.sort_by(f64::total_cmp);
    Timing {
        median_ms: samples[samples.len() / 2],
        min_ms: samples[0],
        max_ms: samples[samples.len() - 1],
    }
}

/// `calls` timed runs of `f` after `warmup` untimed ones; the device is synchronised inside each
/// timed run so that a GPU's queued work is counted.
fn time(device: &Device, calls: usize, warmup: usize, mut f: impl FnMut()) -> Timing {
    for _ in 0..warmup {
        f();
        let _ = device.sync();
    }
    timing(
        (0..calls)
            .map(|_| {
                let began = Instant::now();
                f();
                let _ = device.sync();
                1e3 * began.elapsed().as_secs_f64()
            })
            .collect(),
    )
}

/// A deterministic pattern in [-1, 1] of `shape` (content does not change the work).
fn pattern<const D: usize>(shape: [usize; D], device: &Device) -> Tensor<D> {
    let n: usize = shape.iter().product();
    let values = (0..n)
        .map(|i| ((i * 7919 % 2003) as f32 / 1001.0) - 1.0)
        .collect();
    from_vec(values, shape, device)
}

/// Training steps of `module` on `loss`: forward, backward and AdamW (weight decay 1e-4, gradient
/// norm clipped to 1, as `harness train`).
fn time_training<M: Module>(
    module: M,
    device: &Device,
    calls: usize,
    warmup: usize,
    loss: impl Fn(&M) -> Tensor<1>,
) -> Timing {
    let mut optimizer = AdamWConfig::new()
        .with_weight_decay(1e-4)
        .with_grad_clipping(Some(GradientClippingConfig::Norm(1.0)))
        .init();
    let mut module = Some(module);
    time(device, calls, warmup, || {
        let m = module.take().expect("module between steps");
        let grads = GradientsParams::from_grads(loss(&m).backward(), &m);
        module = Some(optimizer.step(1e-4, m, grads));
    })
}

fn mean_square<const D: usize>(x: Tensor<D>) -> Tensor<1> {
    x.powf_scalar(2.0).mean()
}

/// Every network of `config` timed for inference on `device` and for a training step at `batch`
/// on `device` with autodiff. Weights are random (drawn from seed 0): speed does not depend on them.
pub fn measure(
    config: &MindConfig,
    device: &Device,
    batch: usize,
    calls: usize,
    warmup: usize,
) -> Result<Vec<Network>, String> {
    let inference =
        Mind::random_init_on(config.clone(), 0, device.clone()).map_err(|e| e.to_string())?;
    let training = Mind::random_init_on(config.clone(), 0, device.clone().autodiff())
        .map_err(|e| e.to_string())?;
    let counts = inference.parameter_counts();
    let side = config.image_size;
    let latent_side = side / 8;
    let c = config.autoencoder.latent_channels;
    let frames = config.frames;
    let (l, context_dim) = (config.text.context_length, config.text.context_dim);
    let tokens = if config.matcher.query_tokens {
        config.matcher.tokens
    } else {
        frames
    };
    let (chunk, action_dim, hidden) = (config.dit.chunk, config.actions.dim(), config.dit.hidden);
    let condition_dim = config.condition_state_dim() + config.text.width;
    let t_unet = config.lodiff.timestep as f32;
    let instruction = "close the lid on the box";
    let crop = 64.min(side);
    let clip = |b: usize| format!("[{b}, {c}, {frames}, {latent_side}, {latent_side}]");

    let mut networks = Vec::new();

    // The text encoder: once per episode in inference; in training, a batch of instructions.
    let net = &inference.net.text;
    let texts: Vec<&str> = (0..batch).map(|_| instruction).collect();
    networks.push(Network {
        name: "text encoder",
        parameters: counts.text,
        inference_input: format!("1 instruction, {l} tokens"),
        inference: time(device, calls, warmup, || {
            let f = net.forward(&[instruction], device);
            std::hint::black_box((f.tokens.into_data(), f.pooled.into_data()));
        }),
        train_input: format!("{batch} instructions, {l} tokens"),
        train_step: time_training(
            training.net.text.clone(),
            &training.device,
            calls,
            warmup,
            |m| {
                let f = m.forward(&texts, &training.device);
                mean_square(f.tokens) + mean_square(f.pooled)
            },
        ),
    });

    // The autoencoder: one frame encoded per LoDiff call; trained on 64 px crops (stage one of
    // `harness train`: batch x frames crops).
    let image = pattern([1, 3, side, side], device);
    let crops = batch * frames;
    let crop_images = pattern([crops, 3, crop, crop], &training.device);
    networks.push(Network {
        name: "autoencoder",
        parameters: counts.autoencoder,
        inference_input: format!("encode [1, 3, {side}, {side}]"),
        inference: time(device, calls, warmup, || {
            let z = inference.net.autoencoder.encode(image.clone());
            std::hint::black_box(z.into_data());
        }),
        train_input: format!("encode + decode [{crops}, 3, {crop}, {crop}]"),
        train_step: time_training(
            training.net.autoencoder.clone(),
            &training.device,
            calls,
            warmup,
            |m| mean_square(m.decode(m.encode(crop_images.clone())) - crop_images.clone()),
        ),
    });

    // The 3-D UNet: one call per LoDiff refresh; co-training runs it on the batch's clips.
    let unet_input =
        |b: usize, d: &Device| pattern([b, 2 * c, frames, latent_side, latent_side], d);
    let unet_context = |b: usize, d: &Device| pattern([b, l, context_dim], d);
    let (x1, ctx1) = (unet_input(1, device), unet_context(1, device));
    let (xb, ctxb) = (
        unet_input(batch, &training.device),
        unet_context(batch, &training.device),
    );
    let steps_b = vec![t_unet; batch];
    networks.push(Network {
        name: "3-D UNet",
        parameters: counts.unet,
        inference_input: format!(
            "[1, {}, {frames}, {latent_side}, {latent_side}] + context [1, {l}, {context_dim}]",
            2 * c
        ),
        inference: time(device, calls, warmup, || {
            let v = inference
                .net
                .unet
                .forward(x1.clone(), &[t_unet], ctx1.clone());
            std::hint::black_box(v.into_data());
        }),
        train_input: format!("batch {batch} of the same"),
        train_step: time_training(
            training.net.unet.clone(),
            &training.device,
            calls,
            warmup,
            |m| mean_square(m.forward(xb.clone(), &steps_b, ctxb.clone())),
        ),
    });

    // DiffMatcher: once per LoDiff refresh; in co-training twice per sample (v_t and v_0 for the
    // alignment loss), timed here once per sample.
    let clip1 = pattern([1, c, frames, latent_side, latent_side], device);
    let clipb = pattern(
        [batch, c, frames, latent_side, latent_side],
        &training.device,
    );
    let t_matcher = config.lodiff.timestep.saturating_sub(1);
    let matcher_steps = vec![t_matcher; batch];
    networks.push(Network {
        name: "DiffMatcher",
        parameters: counts.matcher,
        inference_input: clip(1),
        inference: time(device, calls, warmup, || {
            let z = inference.net.matcher.forward(clip1.clone(), &[t_matcher]);
            std::hint::black_box(z.into_data());
        }),
        train_input: clip(batch),
        train_step: time_training(
            training.net.matcher.clone(),
            &training.device,
            calls,
            warmup,
            |m| mean_square(m.forward(clipb.clone(), &matcher_steps)),
        ),
    });

    // The DiT: one call per DDIM step, two rows with classifier-free guidance.
    let rows = if config.hidiff.cfg_scale == 1.0 { 1 } else { 2 };
    let dit_inputs = |b: usize, d: &Device| {
        (
            pattern([b, chunk, action_dim], d),
            pattern([b, condition_dim], d),
            pattern([b, tokens, hidden], d),
        )
    };
    let (a1, cond1, video1) = dit_inputs(rows, device);
    let (ab, condb, videob) = dit_inputs(batch, &training.device);
    let dit_steps = vec![50.0; rows];
    let dit_steps_b = vec![50.0; batch];
    networks.push(Network {
        name: "DiT",
        parameters: counts.dit,
        inference_input: format!(
            "[{rows}, {chunk}, {action_dim}] + condition [{rows}, {condition_dim}] + z_t [{rows}, {tokens}, {hidden}] (one DDIM step)"
        ),
        inference: time(device, calls, warmup, || {
            let eps = inference
                .net
                .dit
                .forward(a1.clone(), &dit_steps, cond1.clone(), video1.clone());
            std::hint::black_box(eps.into_data());
        }),
        train_input: format!("batch {batch} of the same"),
        train_step: time_training(
            training.net.dit.clone(),
            &training.device,
            calls,
            warmup,
            |m| mean_square(m.forward(ab.clone(), &dit_steps_b, condb.clone(), videob.clone())),
        ),
    });
    Ok(networks)
}
