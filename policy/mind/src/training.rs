//! The training loop behind `harness train`: MinD co-trained on `harness collect` demonstrations (the paper's recipe:
//! video, action and alignment losses, AdamW with warmup and cosine decay, gradient clipping,
//! q01/q99 action normalisation, random-crop and colour-jitter augmentation), with a CSV loss log,
//! a PNG plot of the curves, periodic checkpoints and `--resume`. Ablations train the paper's
//! Table 3 baselines with the same command.

use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::rc::Rc;
use std::time::Instant;

use crate::config::{ActionSpace, MindConfig, STATE_DIM};
use crate::device::MindDevice;
use crate::layers::from_vec;
use crate::model::{state_features, Mind};
use crate::train::{autoencoder_losses, losses, Batch, LossValues, LossWeights};
use burn::module::Module;
use burn::optim::grad_clipping::GradientClippingConfig;
use burn::optim::{AdamWConfig, GradientsParams};
use burn::tensor::{Device, Tensor};
use clap::{Args, ValueEnum};
use nalgebra::{Quaternion, UnitQuaternion};
use policy::ActionMode;
use robots::random::{index, uniform, ChaCha8Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use policy::demos::{read_manifest, read_steps, DemoStep};

/// Why a training did not run or stopped.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// The options or the data cannot be used (or an output cannot be written); the message
    /// names which.
    #[error("{0}")]
    Input(String),
    /// The training ran and went wrong (a non-finite loss).
    #[error("{0}")]
    Negative(String),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Ablation {
    /// The full model (video, action and alignment losses).
    None,
    /// No video pathway at all: HiDiff from state and instruction (Table 3's action-only row).
    ActionOnly,
    /// LoDiff and DiffMatcher kept but L_video off.
    NoVideoLoss,
    /// L_align (diffusion forcing) off.
    NoAlign,
}

#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Dataset folders written by `harness collect` (repeatable); all in one action mode.
    #[arg(long = "data", value_name = "DIR", required = true)]
    pub data: Vec<PathBuf>,
    /// The preset to train: tiny, small or base.
    #[arg(long, default_value = "tiny")]
    pub config: String,
    /// The checkpoint folder (config.json, model.safetensors, optimizer.bpk, train_state.json,
    /// data_manifest.json, train_log.csv, train_loss.png).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    #[arg(long, default_value_t = 2000)]
    pub steps: usize,
    #[arg(long, default_value_t = 16)]
    pub batch: usize,
    /// Peak learning rate (after warmup; cosine decay to a tenth of it).
    #[arg(long, default_value_t = 1e-4)]
    pub lr: f64,
    #[arg(long, default_value_t = 100)]
    pub warmup: usize,
    #[arg(long, default_value_t = 1e-4)]
    pub weight_decay: f64,
    /// Gradient clipping by global norm.
    #[arg(long, default_value_t = 1.0)]
    pub clip: f64,
    #[arg(long = "lambda-video", default_value_t = 1.0)]
    pub lambda_video: f64,
    #[arg(long = "lambda-action", default_value_t = 1.0)]
    pub lambda_action: f64,
    #[arg(long = "lambda-align", default_value_t = 0.1)]
    pub lambda_align: f64,
    #[arg(long, value_enum, default_value_t = Ablation::None)]
    pub ablation: Ablation,
    /// Steps between LoDiff's frames [default: 1 keyframe in ee_pose, 4 actions otherwise].
    #[arg(long)]
    pub frame_stride: Option<usize>,
    /// Stage one: steps training the autoencoder alone (on 64-pixel crops of augmented single
    /// frames, `--batch` times T per step); it is then frozen and every frame's latent computed once, so that the
    /// co-training steps run on latents (latent diffusion's recipe, and the paper's frozen
    /// first stage). 0: the autoencoder trains inside every co-training step instead.
    #[arg(long, default_value_t = 300)]
    pub autoencoder_steps: usize,
    /// Steps between checkpoints (one is always written at the end).
    #[arg(long, default_value_t = 500)]
    pub checkpoint_every: usize,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Continue the training in --out from its last checkpoint.
    #[arg(long)]
    pub resume: bool,
    /// Where to train: cpu (burn's flex backend), wgpu (a Vulkan, Metal or DX12 GPU) or cuda (a
    /// build with --features cuda). The checkpoint is the same on every device.
    #[arg(long, default_value_t = MindDevice::Cpu, value_name = "DEVICE")]
    pub device: MindDevice,
}

struct Episode {
    dir: PathBuf,
    instruction: String,
    steps: Vec<DemoStep>,
}

/// The actions as the model represents them: `ee_pose` with roll/pitch/yaw instead of a quaternion.
fn model_action(step: &DemoStep, mode: ActionMode) -> Vec<f64> {
    let a = step.action_in(mode);
    match mode {
        ActionMode::EePose => {
            let q = UnitQuaternion::from_quaternion(Quaternion::new(a[3], a[4], a[5], a[6]));
            let (r, p, y) = q.euler_angles();
            vec![a[0], a[1], a[2], r, p, y, a[7]]
        }
        _ => a.to_vec(),
    }
}

fn quantile(values: &mut [f64], q: f64) -> f64 {
    values.sort_by(f64::total_cmp);
    values[((values.len() - 1) as f64 * q).round() as usize]
}

/// OpenVLA's bounds: q01 and q99 per dimension; the gripper keeps 0..1.
fn action_space(episodes: &[Episode], mode: ActionMode) -> ActionSpace {
    let rows: Vec<Vec<f64>> = episodes
        .iter()
        .flat_map(|e| e.steps.iter().map(|s| model_action(s, mode)))
        .collect();
    let dim = rows[0].len();
    let (mut low, mut high) = (Vec::new(), Vec::new());
    for d in 0..dim {
        if d == dim - 1 {
            low.push(0.0);
            high.push(1.0);
            continue;
        }
        let mut column: Vec<f64> = rows.iter().map(|r| r[d]).collect();
        let (lo, hi) = (quantile(&mut column, 0.01), quantile(&mut column, 0.99));
        let pad = if hi - lo < 1e-6 { 1e-3 } else { 0.0 };
        low.push(lo - pad);
        high.push(hi + pad);
    }
    ActionSpace { mode, low, high }
}

fn load_data(dirs: &[PathBuf]) -> Result<(Vec<Episode>, ActionMode, usize), TrainError> {
    let mut episodes = Vec::new();
    let mut mode = None;
    let mut image_size = 0;
    for dir in dirs {
        let manifest = read_manifest(dir).map_err(|e| TrainError::Input(format!("--data: {e}")))?;
        image_size = manifest.image_size as usize;
        if !manifest.cameras.iter().any(|c| c == "front") {
            return Err(TrainError::Input(format!(
                "--data {}: MinD trains on the front camera, which it lacks",
                dir.display()
            )));
        }
        for e in manifest.episodes {
            if *mode.get_or_insert(e.action_mode) != e.action_mode {
                return Err(TrainError::Input(format!(
                    "--data: {} is in {}, others in {}; a model predicts one action mode (train \
                     RLBench's ee_pose and the real tasks' ee_delta data apart)",
                    e.dir,
                    e.action_mode.name(),
                    mode.expect("set").name()
                )));
            }
            let path = dir.join(&e.dir);
            let steps = read_steps(&path).map_err(|e| TrainError::Input(format!("--data: {e}")))?;
            if !steps.is_empty() {
                episodes.push(Episode {
                    dir: path,
                    instruction: e.instruction,
                    steps,
                });
            }
        }
    }
    let mode = mode.ok_or_else(|| TrainError::Input("--data: no episodes".into()))?;
    Ok((episodes, mode, image_size))
}

/// A frame as [3, S, S] values in [-1, 1]: cropped at (x0, y0) to `crop` pixels and resized back
/// (nearest), brightness and contrast jittered.
fn augmented(
    rgb: &[u8],
    side: usize,
    crop: usize,
    x0: usize,
    y0: usize,
    gain: f64,
    bias: f64,
) -> Vec<f32> {
    let mut out = vec![0f32; 3 * side * side];
    for y in 0..side {
        let sy = y0 + y * crop / side;
        for x in 0..side {
            let sx = x0 + x * crop / side;
            for c in 0..3 {
                let v = rgb[(sy * side + sx) * 3 + c] as f64 / 255.0;
                let v = ((v - 0.5) * gain + 0.5 + bias).clamp(0.0, 1.0);
                out[c * side * side + y * side + x] = (2.0 * v - 1.0) as f32;
            }
        }
    }
    out
}

struct Sampler<'a> {
    episodes: &'a [Episode],
    index: Vec<(usize, usize)>,
    space: ActionSpace,
    chunk: usize,
    frames: usize,
    stride: usize,
    side: usize,
    cache: HashMap<PathBuf, Rc<Vec<u8>>>,
    /// Frozen-autoencoder latents [C, h, w] of every (episode, step)'s front frame.
    latents: HashMap<(usize, usize), Vec<f32>>,
    latent_shape: [usize; 3],
}

impl Sampler<'_> {
    /// A front frame's RGB bytes, shared with the cache rather than copied.
    fn frame(&mut self, episode: usize, step: usize) -> Result<Rc<Vec<u8>>, TrainError> {
        let path = self.episodes[episode]
            .dir
            .join("front")
            .join(format!("{step:06}.png"));
        if let Some(rgb) = self.cache.get(&path) {
            return Ok(Rc::clone(rgb));
        }
        let (w, h, rgb) = results::png::read_rgb(&path)
            .map_err(|e| TrainError::Input(format!("{}: {e}", path.display())))?;
        if w as usize != self.side || h as usize != self.side {
            return Err(TrainError::Input(format!(
                "{}: {w}x{h}, expected {}px",
                path.display(),
                self.side
            )));
        }
        let rgb = Rc::new(rgb);
        // Small datasets stay in memory (20,000 frames of 128 px: about 1 GB); larger ones are
        // read as needed.
        if self.cache.len() < 20_000 {
            self.cache.insert(path, Rc::clone(&rgb));
        }
        Ok(rgb)
    }

    /// Augmented single frames, random `window`-pixel crops of them [N, 3, window, window] (stage
    /// one: the autoencoder is convolutional, so crops train it at a fraction of the cost).
    fn frames(
        &mut self,
        count: usize,
        window: usize,
        rng: &mut ChaCha8Rng,
        device: &Device,
    ) -> Result<Tensor<4>, TrainError> {
        let side = self.side;
        let window = window.min(side);
        let mut pixels = Vec::with_capacity(count * 3 * window * window);
        for _ in 0..count {
            let (e, t) = self.index[index(rng, self.index.len())];
            let crop = (side as f64 * uniform(rng, 0.9, 1.0)).round() as usize;
            let (x0, y0) = (index(rng, side - crop + 1), index(rng, side - crop + 1));
            let (gain, bias) = (uniform(rng, 0.8, 1.2), uniform(rng, -0.1, 0.1));
            let rgb = self.frame(e, self.episodes[e].steps[t].step)?;
            let full = augmented(&rgb, side, crop, x0, y0, gain, bias);
            let (wx, wy) = (index(rng, side - window + 1), index(rng, side - window + 1));
            for c in 0..3 {
                for y in wy..wy + window {
                    let row = c * side * side + y * side;
                    pixels.extend_from_slice(&full[row + wx..row + wx + window]);
                }
            }
        }
        Ok(from_vec(pixels, [count, 3, window, window], device))
    }

    /// Encodes every front frame once with the (now frozen) autoencoder's mean.
    fn cache_latents(&mut self, mind: &Mind) -> Result<(), TrainError> {
        let side = self.side;
        let all: Vec<(usize, usize)> = self.index.clone();
        // Inference only: off the autodiff graph.
        let autoencoder = mind.net.autoencoder.valid();
        let plain = mind.device.clone().without_autodiff();
        for group in all.chunks(32) {
            let mut pixels = Vec::with_capacity(group.len() * 3 * side * side);
            for &(e, t) in group {
                let rgb = self.frame(e, self.episodes[e].steps[t].step)?;
                pixels.extend(augmented(&rgb, side, side, 0, 0, 1.0, 0.0));
            }
            let images = from_vec(pixels, [group.len(), 3, side, side], &plain);
            let latents = autoencoder.encode(images);
            let [_, c, h, w] = latents.dims();
            self.latent_shape = [c, h, w];
            let size = c * h * w;
            let values = crate::layers::to_vec(latents);
            for (i, key) in group.iter().enumerate() {
                self.latents
                    .insert(*key, values[i * size..(i + 1) * size].to_vec());
            }
        }
        Ok(())
    }

    /// `source`: what the clips are made of; `None` leaves them out (the action-only model never
    /// sees them).
    fn batch(
        &mut self,
        size: usize,
        source: Option<ClipSource>,
        rng: &mut ChaCha8Rng,
        device: &Device,
    ) -> Result<Batch, TrainError> {
        let (side, frames, chunk) = (self.side, self.frames, self.chunk);
        let dim = self.space.dim();
        let (mut pixels, mut states, mut actions, mut instructions) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for _ in 0..size {
            let (e, t) = self.index[index(rng, self.index.len())];
            let steps = &self.episodes[e].steps;
            let crop = (side as f64 * uniform(rng, 0.9, 1.0)).round() as usize;
            let (x0, y0) = (index(rng, side - crop + 1), index(rng, side - crop + 1));
            let (gain, bias) = (uniform(rng, 0.8, 1.2), uniform(rng, -0.1, 0.1));
            for k in 0..frames * usize::from(source.is_some()) {
                let at = (t + k * self.stride).min(steps.len() - 1);
                if source == Some(ClipSource::Latents) {
                    pixels.extend(self.latents[&(e, at)].iter().copied());
                } else {
                    let rgb = self.frame(e, steps[at].step)?;
                    pixels.extend(augmented(&rgb, side, crop, x0, y0, gain, bias));
                }
            }
            states.extend(state_features(&self.episodes[e].steps[t].state));
            let steps = &self.episodes[e].steps;
            let mode = self.space.mode;
            for k in 0..chunk {
                let action = match steps.get(t + k) {
                    Some(s) => model_action(s, mode),
                    // Past the end: hold still (zero deltas, the last pose or targets).
                    None => {
                        let mut last = model_action(steps.last().expect("non-empty"), mode);
                        if matches!(
                            mode,
                            ActionMode::EeDelta
                                | ActionMode::JointPositionDelta
                                | ActionMode::JointVelocity
                        ) {
                            let n = last.len() - 1;
                            last[..n].iter_mut().for_each(|v| *v = 0.0);
                        }
                        last
                    }
                };
                for (d, v) in action.iter().enumerate() {
                    let (lo, hi) = (self.space.low[d], self.space.high[d]);
                    actions.push((2.0 * (v - lo) / (hi - lo) - 1.0).clamp(-1.0, 1.0) as f32);
                }
            }
            instructions.push(self.episodes[e].instruction.clone());
        }
        let [c, h, w] = self.latent_shape;
        let (frames_tensor, latents) = match source {
            // [B, T, C, h, w] -> [B, C, T, h, w]
            Some(ClipSource::Latents) => {
                let clips: Tensor<5> = from_vec(pixels, [size, frames, c, h, w], device);
                (None, Some(clips.swap_dims(1, 2)))
            }
            Some(ClipSource::Frames) => (
                Some(from_vec(pixels, [size, frames, 3, side, side], device)),
                None,
            ),
            None => (None, None),
        };
        Ok(Batch {
            frames: frames_tensor,
            latents,
            instructions,
            states: from_vec(states, [size, STATE_DIM], device),
            actions: from_vec(actions, [size, chunk, dim], device),
        })
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum ClipSource {
    /// The frozen autoencoder's cached latents.
    Latents,
    /// Augmented frames, for an autoencoder that trains with the rest.
    Frames,
}

#[derive(Debug, Serialize, Deserialize)]
struct TrainState {
    #[serde(default)]
    autoencoder_step: usize,
    step: usize,
    seconds: f64,
    samples: usize,
}

/// Peak lr after a linear warmup, then cosine decay to a tenth.
fn learning_rate(args: &TrainArgs, step: usize) -> f64 {
    if step < args.warmup {
        return args.lr * (step + 1) as f64 / args.warmup as f64;
    }
    let span = (args.steps - args.warmup).max(1) as f64;
    let progress = ((step - args.warmup) as f64 / span).min(1.0);
    args.lr * (0.1 + 0.9 * 0.5 * (1.0 + (std::f64::consts::PI * progress).cos()))
}

/// `stage`: 1 for the autoencoder alone, 2 for co-training; `step` counts within the stage.
const LOG_HEADER: &str = "step,lr,total,video,action,align,reconstruction,kl,samples_per_s,stage";

pub fn train(args: TrainArgs) -> Result<(), TrainError> {
    if args.steps == 0 || args.batch == 0 {
        return Err(TrainError::Input(
            "--steps and --batch must be at least 1".into(),
        ));
    }
    if args.lambda_action <= 0.0 {
        return Err(TrainError::Input(
            "--lambda-action must be positive: the policy is the point".into(),
        ));
    }
    let (episodes, mode, side) = load_data(&args.data)?;
    let mut config = MindConfig::preset(&args.config, mode).ok_or_else(|| {
        TrainError::Input(format!(
            "--config '{}': the presets are tiny, small, base",
            args.config
        ))
    })?;
    if side != config.image_size {
        return Err(TrainError::Input(format!(
            "--data: {side}px frames; the {} preset takes {}px (collect with --image-size {})",
            config.name, config.image_size, config.image_size
        )));
    }
    config.actions = action_space(&episodes, mode);
    config.video_pathway = args.ablation != Ablation::ActionOnly;
    let weights = LossWeights {
        video: if matches!(args.ablation, Ablation::NoVideoLoss | Ablation::ActionOnly) {
            0.0
        } else {
            args.lambda_video
        },
        action: args.lambda_action,
        align: if matches!(args.ablation, Ablation::NoAlign | Ablation::ActionOnly) {
            0.0
        } else {
            args.lambda_align
        },
        use_video: args.ablation != Ablation::ActionOnly,
        ..LossWeights::default()
    };
    let device = args
        .device
        .open()
        .map_err(|e| TrainError::Input(e.to_string()))?
        .autodiff();
    let state_path = args.out.join("train_state.json");
    let log_path = args.out.join("train_log.csv");
    let optimizer_path = args.out.join("optimizer.bpk");
    let mut optimizer = AdamWConfig::new()
        .with_weight_decay(args.weight_decay as f32)
        .with_grad_clipping(Some(GradientClippingConfig::Norm(args.clip as f32)))
        .init();
    let (mut mind, mut state) = if args.resume {
        let text = std::fs::read_to_string(&state_path)
            .map_err(|e| TrainError::Input(format!("--resume: {}: {e}", state_path.display())))?;
        let state: TrainState = serde_json::from_str(&text)
            .map_err(|e| TrainError::Input(format!("--resume: {}: {e}", state_path.display())))?;
        let mind = Mind::load_on(&args.out, device.clone())
            .map_err(|e| TrainError::Input(format!("--resume: {e}")))?;
        optimizer = optimizer.load(&optimizer_path).map_err(|e| {
            TrainError::Input(format!("--resume: {}: {e:?}", optimizer_path.display()))
        })?;
        (mind, state)
    } else {
        std::fs::create_dir_all(&args.out)
            .map_err(|e| TrainError::Input(format!("--out {}: {e}", args.out.display())))?;
        std::fs::write(&log_path, format!("{LOG_HEADER}\n"))
            .map_err(|e| TrainError::Input(format!("{}: {e}", log_path.display())))?;
        // The checkpoint names the demonstrations it learnt from.
        for (i, dir) in args.data.iter().enumerate() {
            let name = match args.data.len() {
                1 => "data_manifest.json".to_string(),
                _ => format!("data_manifest_{i}.json"),
            };
            std::fs::copy(dir.join("manifest.json"), args.out.join(&name)).map_err(|e| {
                TrainError::Input(format!("{}: {e}", dir.join("manifest.json").display()))
            })?;
        }
        let mut mind = Mind::random_init_on(config.clone(), args.seed, device.clone())
            .map_err(|e| TrainError::Input(e.to_string()))?;
        mind.random_init = false;
        (
            mind,
            TrainState {
                autoencoder_step: 0,
                step: 0,
                seconds: 0.0,
                samples: 0,
            },
        )
    };
    let command: Vec<String> = std::env::args().collect();
    mind.provenance = format!("trained: {}", command.join(" "));
    let stride = args
        .frame_stride
        .unwrap_or(if mode == ActionMode::EePose { 1 } else { 4 });
    let index: Vec<(usize, usize)> = episodes
        .iter()
        .enumerate()
        .flat_map(|(e, ep)| (0..ep.steps.len()).map(move |t| (e, t)))
        .collect();
    let mut sampler = Sampler {
        episodes: &episodes,
        index,
        space: mind.config.actions.clone(),
        chunk: mind.config.dit.chunk,
        frames: mind.config.frames,
        stride,
        side,
        cache: HashMap::new(),
        latents: HashMap::new(),
        latent_shape: [0; 3],
    };
    eprintln!(
        "training MinD {} on {} episodes ({} samples, {}) for {} steps of {}; ablation {:?}",
        mind.config.name,
        episodes.len(),
        sampler.index.len(),
        mode.name(),
        args.steps,
        args.batch,
        args.ablation
    );
    let mut log = std::fs::OpenOptions::new()
        .append(true)
        .open(&log_path)
        .map_err(|e| TrainError::Input(format!("{}: {e}", log_path.display())))?;
    let mut write_log = |step: usize, lr: f64, v: &LossValues, rate: f64, stage: u8| {
        writeln!(
            log,
            "{step},{lr:.3e},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{rate:.2},{stage}",
            v.total, v.video, v.action, v.align, v.reconstruction, v.kl
        )
        .and_then(|_| log.flush())
        .map_err(|e| TrainError::Input(format!("{}: {e}", log_path.display())))
    };
    let two_stage = weights.use_video && args.autoencoder_steps > 0;
    // Every step's randomness from (seed, stage, step): a resumed run continues the same sequence.
    let step_rng = |stage: u64, step: usize| {
        ChaCha8Rng::seed_from_u64(
            args.seed ^ (stage << 60) ^ (step as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15),
        )
    };
    if two_stage {
        let images = args.batch * mind.config.frames;
        while state.autoencoder_step < args.autoencoder_steps {
            let began = Instant::now();
            let mut rng = step_rng(1, state.autoencoder_step);
            let frames = sampler.frames(images, 64, &mut rng, &device)?;
            let (loss, values) = autoencoder_losses(&mind, frames, &weights, &mut rng);
            let grads = GradientsParams::from_grads(loss.backward(), &mind.net);
            let warm = (state.autoencoder_step + 1) as f64 / args.warmup.max(1) as f64;
            let lr = args.lr * warm.min(1.0);
            mind.net = optimizer.step(lr, mind.net.clone(), grads);
            let seconds = began.elapsed().as_secs_f64();
            state.autoencoder_step += 1;
            state.seconds += seconds;
            write_log(
                state.autoencoder_step,
                lr,
                &values,
                images as f64 / seconds,
                1,
            )?;
            if state.autoencoder_step % 50 == 0 || state.autoencoder_step == 1 {
                eprintln!(
                    "autoencoder step {}/{}: reconstruction {:.4}, KL {:.2}, {:.1} frames/s",
                    state.autoencoder_step,
                    args.autoencoder_steps,
                    values.reconstruction,
                    values.kl,
                    images as f64 / seconds
                );
            }
            if state.autoencoder_step % args.checkpoint_every == 0 {
                save(&mind, &optimizer, &state, &args.out)?;
            }
        }
        let began = Instant::now();
        sampler.cache_latents(&mind)?;
        eprintln!(
            "autoencoder frozen: {} frames encoded in {:.1} s",
            sampler.latents.len(),
            began.elapsed().as_secs_f64()
        );
    }
    while state.step < args.steps {
        let began = Instant::now();
        let mut rng = step_rng(2, state.step);
        let source = match (weights.use_video, two_stage) {
            (false, _) => None,
            (true, true) => Some(ClipSource::Latents),
            (true, false) => Some(ClipSource::Frames),
        };
        let batch = sampler.batch(args.batch, source, &mut rng, &device)?;
        let (loss, values): (_, LossValues) = losses(&mind, &batch, &weights, &mut rng);
        if !values.total.is_finite() {
            return Err(TrainError::Negative(format!(
                "the loss became {} at step {}; try a lower --lr (the last checkpoint is in {})",
                values.total,
                state.step,
                args.out.display()
            )));
        }
        let grads = GradientsParams::from_grads(loss.backward(), &mind.net);
        let lr = learning_rate(&args, state.step);
        mind.net = optimizer.step(lr, mind.net.clone(), grads);
        let seconds = began.elapsed().as_secs_f64();
        state.step += 1;
        state.seconds += seconds;
        state.samples += args.batch;
        write_log(state.step, lr, &values, args.batch as f64 / seconds, 2)?;
        if state.step % 50 == 0 || state.step == 1 {
            eprintln!(
                "step {}/{}: loss {:.4} (video {:.4}, action {:.4}, align {:.4}, rec {:.4}), {:.1} samples/s",
                state.step, args.steps, values.total, values.video, values.action, values.align,
                values.reconstruction, args.batch as f64 / seconds
            );
        }
        if state.step % args.checkpoint_every == 0 || state.step == args.steps {
            save(&mind, &optimizer, &state, &args.out)?;
        }
    }
    println!(
        "trained {} autoencoder steps and {} co-training steps ({} samples) in {:.1} s: {:.2} \
         samples/s; checkpoint in {}",
        state.autoencoder_step,
        state.step,
        state.samples,
        state.seconds,
        state.samples as f64 / state.seconds.max(1e-9),
        args.out.display()
    );
    Ok(())
}

fn save(
    mind: &Mind,
    optimizer: &burn::optim::ModuleOptimizer,
    state: &TrainState,
    out: &Path,
) -> Result<(), TrainError> {
    mind.save(out)
        .map_err(|e| TrainError::Input(e.to_string()))?;
    optimizer.save(out.join("optimizer.bpk")).map_err(|e| {
        TrainError::Input(format!("{}: {e:?}", out.join("optimizer.bpk").display()))
    })?;
    let json = serde_json::to_string_pretty(state).expect("serialisable");
    std::fs::write(out.join("train_state.json"), json + "\n")
        .map_err(|e| TrainError::Input(format!("{}: {e}", out.display())))?;
    crate::train_plot::plot(&out.join("train_log.csv"), &out.join("train_loss.png"))
        .map_err(|e| TrainError::Input(format!("{}: {e}", out.join("train_loss.png").display())))
}
