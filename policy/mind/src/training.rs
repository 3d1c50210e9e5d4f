//! The training loop behind `harness train`: MinD co-trained on `harness collect` demonstrations (the paper's recipe:
//! video, action and alignment losses, AdamW with warmup and cosine decay, gradient clipping,
//! q01/q99 action normalisation, random-crop and colour-jitter augmentation), with a CSV loss log,
//! a PNG plot of the curves, periodic checkpoints and `--resume`. Ablations train the paper's
//! Table 3 baselines with the same command.

use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::config::{MindConfig, RotationEncoding};
use crate::dataset::{action_space, all_moments, load_data, ClipSource, Sampler};
use crate::device::MindDevice;
use crate::micro_batch;
use crate::model::{Mind, MindNet};
use crate::recipe::{check_resume, recipe, Recipe};
use crate::train::{autoencoder_losses, losses, LossValues, LossWeights};
use burn::module::{Module, ModuleMapper, ModuleVisitor, Param};
use burn::optim::grad_clipping::GradientClippingConfig;
use burn::optim::AdamWConfig;
use burn::tensor::Tensor;
use clap::{Args, ValueEnum};
use policy::ActionMode;
use robots::random::{ChaCha8Rng, SeedableRng};
use serde::{Deserialize, Serialize};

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
    /// No video pathway (Table 3's row A): no LoDiff, no video or alignment loss; DiffMatcher
    /// reads the current frame's latent from the autoencoder of stage one, and HiDiff plans from
    /// its tokens, the state and the instruction.
    ActionOnly,
    /// LoDiff and DiffMatcher kept but L_video off.
    NoVideoLoss,
    /// L_align (diffusion forcing) off.
    NoAlign,
}

#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Dataset folders written by `harness collect` (repeatable); all in one action mode. A LeRobot
    /// dataset (v3.0 or v2.1, frames as PNG or AV1, such as `harness export` writes) is converted
    /// into `--out`/lerobot-import first.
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
    /// How an `ee_pose` model predicts orientations: six-d (continuous) or euler (roll/pitch/yaw,
    /// as checkpoints before it).
    #[arg(long, value_enum, default_value_t = RotationEncoding::SixD)]
    pub rotation: RotationEncoding,
    /// Train on the keyframes alone, leaving out the intermediate moments an `ee_pose` dataset
    /// was collected with (`collect --intermediate-every`).
    #[arg(long)]
    pub keyframes_only: bool,
    /// Micro-batches per step, run on parallel threads with their gradients summed (burn's CPU
    /// backend keeps most of a small model's operations on one core). A training depends on this
    /// number, never on the machine's cores; 1 is the training before the option existed.
    #[arg(long, default_value_t = 2, value_name = "N")]
    pub micro_batches: usize,
    /// The random shift's reach in pixels (DrQ's +-4 at 128 px; 0: none).
    #[arg(long, default_value_t = 4, value_name = "PX")]
    pub shift: usize,
    /// Augmented variants of every frame in the frozen autoencoder's latent cache (the first is
    /// the frame as it is): the co-training stage's image augmentation.
    #[arg(long, default_value_t = 4, value_name = "N")]
    pub latent_variants: usize,
    /// Decay of the exponential moving average of the weights that each checkpoint holds for
    /// evaluation (Diffusion Policy's 0.999, warmed up as timm does); 0: the raw weights. The raw
    /// weights go to `resume/` in --out for `--resume`.
    #[arg(long, default_value_t = 0.999, value_name = "DECAY")]
    pub ema_decay: f64,
    /// LoDiff's video loss on every K-th co-training step only (1: every step, the paper's
    /// co-training). Its 3-D UNet is most of a step's cost and the action pathway does not read
    /// its output in training, so a larger K gives the action pathway and DiffMatcher more
    /// steps for the same compute; the log leaves the video column empty on the other steps.
    #[arg(long, default_value_t = 1, value_name = "K")]
    pub video_every: usize,
    /// Condition HiDiff on the action the policy took last, besides the gripper state and the
    /// end-effector pose it always reads (#20's condition study; off by default, since a model
    /// that sees past actions can learn to repeat them). `--resume` keeps the checkpoint's choice.
    #[arg(long)]
    pub previous_action: bool,
    /// Also keep the checkpoint of every N-th co-training step (its evaluation weights and config)
    /// in `steps/<step>/` under --out, for learning curves (`--checkpoint --out/steps/002000`);
    /// 0: keep only the latest.
    #[arg(long, default_value_t = 0, value_name = "N")]
    pub keep_every: usize,
}

/// The exponential moving average of the co-trained weights.
struct Ema {
    decay: f64,
    net: MindNet,
}

impl Ema {
    /// Folds in the weights after co-training step `step` (0-based); early steps use a lower
    /// decay, (1 + step) / (10 + step), so that the random initialisation fades fast.
    fn update(&mut self, net: &MindNet, step: usize) {
        let decay = self.decay.min((1 + step) as f64 / (10 + step) as f64);
        let mut current = Collect(Vec::new());
        net.valid().visit(&mut current);
        let mut blend = Blend {
            decay,
            current: current.0.into_iter(),
        };
        self.net = self.net.clone().map(&mut blend);
        assert!(
            blend.current.next().is_none(),
            "the average has fewer parameters"
        );
    }
}

/// Every parameter, flattened, in the order a visitor meets them.
struct Collect(Vec<Tensor<1>>);

impl ModuleVisitor for Collect {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let value = param.val();
        let n = value.shape().num_elements();
        self.0.push(value.reshape([n]));
    }
}

/// The average and the current weights paired by their place in the module, not by parameter id:
/// an average loaded from a checkpoint (`--resume`) has ids of its own, and matched by id it was
/// never updated again (every resumed training before this kept the average of its first run).
struct Blend {
    decay: f64,
    current: std::vec::IntoIter<Tensor<1>>,
}

impl ModuleMapper for Blend {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let current = self
            .current
            .next()
            .expect("the average and the weights have the same parameters");
        let decay = self.decay;
        param.map(|average| {
            let dims = average.dims();
            assert_eq!(
                current.dims()[0],
                dims.iter().product::<usize>(),
                "the average and the weights have the same shapes"
            );
            average * decay + current.reshape(dims) * (1.0 - decay)
        })
    }
}

#[derive(Debug, Serialize, Deserialize)]
struct TrainState {
    #[serde(default)]
    autoencoder_step: usize,
    step: usize,
    seconds: f64,
    samples: usize,
    /// The options the training was started with (none in states from before they were kept).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    recipe: Option<Recipe>,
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
    if !(0.0..1.0).contains(&args.ema_decay) {
        return Err(TrainError::Input(format!(
            "--ema-decay {}: a decay is in [0, 1) (0.999 is Diffusion Policy's; 0 keeps the raw \
             weights)",
            args.ema_decay
        )));
    }
    if args.micro_batches == 0 || args.micro_batches > args.batch {
        return Err(TrainError::Input(format!(
            "--micro-batches {}: between 1 and --batch ({})",
            args.micro_batches, args.batch
        )));
    }
    if args.video_every == 0 {
        return Err(TrainError::Input(
            "--video-every must be at least 1 (1: the video loss on every step)".into(),
        ));
    }
    if args.latent_variants == 0 {
        return Err(TrainError::Input(
            "--latent-variants must be at least 1 (the frame as it is)".into(),
        ));
    }
    let (episodes, mode, side) = load_data(&args.data, !args.keyframes_only)?;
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
    config.actions = action_space(&episodes, mode, args.rotation);
    config.video_pathway = args.ablation != Ablation::ActionOnly;
    config.observation_tokens = args.ablation == Ablation::ActionOnly;
    config.previous_action = args.previous_action;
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
        observation_tokens: args.ablation == Ablation::ActionOnly,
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
        let mut state: TrainState = serde_json::from_str(&text)
            .map_err(|e| TrainError::Input(format!("--resume: {}: {e}", state_path.display())))?;
        match &state.recipe {
            Some(recorded) => check_resume(recorded, &recipe(&args))?,
            None => eprintln!(
                "warning: {} does not record the options this training was started with; \
                 continuing with the ones given",
                state_path.display()
            ),
        }
        state.recipe = Some(recipe(&args));
        // Trainings from before the weight average kept their raw weights in --out itself.
        let raw = match args.out.join(RESUME_DIR) {
            dir if dir.join(crate::model::WEIGHTS_FILE).is_file() => dir,
            _ => args.out.clone(),
        };
        let mind = Mind::load_on(&raw, device.clone())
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
                recipe: Some(recipe(&args)),
            },
        )
    };
    let command: Vec<String> = std::env::args().collect();
    mind.provenance = format!("trained: {}", command.join(" "));
    let stride = args
        .frame_stride
        .unwrap_or(if mode == ActionMode::EePose { 1 } else { 4 });
    let samples = all_moments(&episodes);
    let keyframes: usize = episodes.iter().map(|e| e.steps.len()).sum();
    let mut sampler = Sampler {
        episodes: &episodes,
        samples,
        config: mind.config.clone(),
        chunk: mind.config.dit.chunk,
        frames: mind.config.frames,
        stride,
        side,
        shift: args.shift,
        cache: HashMap::new(),
        latents: HashMap::new(),
        latent_variants: args.latent_variants,
        latent_shape: [0; 3],
    };
    eprintln!(
        "training MinD {} on {} episodes ({} samples: {keyframes} recorded steps and {} \
         intermediate moments, {}) for {} steps of {}; ablation {:?}",
        mind.config.name,
        episodes.len(),
        sampler.samples.len(),
        sampler.samples.len() - keyframes,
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
        // A term not computed on this step is an empty field, not a number.
        let term = |x: f64| match x.is_nan() {
            true => String::new(),
            false => format!("{x:.6}"),
        };
        writeln!(
            log,
            "{step},{lr:.3e},{},{},{},{},{},{},{rate:.2},{stage}",
            term(v.total),
            term(v.video),
            term(v.action),
            term(v.align),
            term(v.reconstruction),
            term(v.kl)
        )
        .and_then(|_| log.flush())
        .map_err(|e| TrainError::Input(format!("{}: {e}", log_path.display())))
    };
    let reads_frames = weights.use_video || weights.observation_tokens;
    let two_stage = reads_frames && args.autoencoder_steps > 0;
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
            let (grads, values) = micro_batch::gradients(
                &mind,
                images,
                args.micro_batches,
                &mut rng,
                |mind, range, rng| {
                    let part = frames.clone().narrow(0, range.start, range.len());
                    autoencoder_losses(mind, part, &weights, rng)
                },
            );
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
                save(&mut mind, None, &optimizer, &state, &args.out)?;
            }
        }
        let began = Instant::now();
        let cache_path = args.out.join(RESUME_DIR).join(LATENTS_FILE);
        let key = sampler.latent_key(&mind, args.seed)?;
        let verb = match sampler.load_latents(&cache_path, &key) {
            true => "read",
            false => {
                sampler.cache_latents(&mind, args.seed)?;
                std::fs::create_dir_all(args.out.join(RESUME_DIR)).map_err(|e| {
                    TrainError::Input(format!("{}: {e}", args.out.join(RESUME_DIR).display()))
                })?;
                sampler.save_latents(&cache_path, &key)?;
                "encoded"
            }
        };
        eprintln!(
            "autoencoder frozen: {} frame variants {verb} in {:.1} s",
            sampler.latents.len(),
            began.elapsed().as_secs_f64()
        );
    }
    let mut ema = match (args.ema_decay > 0.0, args.resume && state.step > 0) {
        (false, _) => None,
        (true, false) => Some(mind.net.valid()),
        (true, true) => Some(
            Mind::load_on(&args.out, device.clone().without_autodiff())
                .map_err(|e| TrainError::Input(format!("--resume: {e}")))?
                .net,
        ),
    }
    .map(|net| Ema {
        decay: args.ema_decay,
        net,
    });
    // (co-training steps with the video loss, their seconds): its share of this run's compute.
    let mut video_time = (0usize, 0.0f64);
    let (run_start, run_seconds) = (state.step, state.seconds);
    while state.step < args.steps {
        let began = Instant::now();
        let mut rng = step_rng(2, state.step);
        let source = match (reads_frames, two_stage) {
            (false, _) => None,
            (true, true) => Some(ClipSource::Latents),
            (true, false) => Some(ClipSource::Frames),
        };
        let batch = sampler.batch(args.batch, source, &mut rng, &device)?;
        let video_step = state.step % args.video_every == 0;
        let step_weights = LossWeights {
            video: if video_step { weights.video } else { 0.0 },
            ..weights
        };
        let (grads, values) = micro_batch::gradients(
            &mind,
            args.batch,
            args.micro_batches,
            &mut rng,
            |mind, range, rng| losses(mind, &batch.slice(range), &step_weights, rng),
        );
        if !values.total.is_finite() {
            return Err(TrainError::Negative(format!(
                "the loss became {} at step {}; try a lower --lr (the last checkpoint is in {})",
                values.total,
                state.step,
                args.out.display()
            )));
        }
        let lr = learning_rate(&args, state.step);
        mind.net = optimizer.step(lr, mind.net.clone(), grads);
        if let Some(ema) = ema.as_mut() {
            ema.update(&mind.net, state.step);
        }
        let seconds = began.elapsed().as_secs_f64();
        if step_weights.video != 0.0 {
            video_time.0 += 1;
            video_time.1 += seconds;
        }
        state.step += 1;
        state.seconds += seconds;
        state.samples += args.batch;
        write_log(state.step, lr, &values, args.batch as f64 / seconds, 2)?;
        if state.step % 50 == 0 || state.step == 1 {
            // A term this step did not compute (NaN) reads as "-".
            let term = |x: f64| match x.is_nan() {
                true => "-".to_string(),
                false => format!("{x:.4}"),
            };
            eprintln!(
                "step {}/{}: loss {:.4} (video {}, action {}, align {}, rec {}), {:.1} samples/s",
                state.step,
                args.steps,
                values.total,
                term(values.video),
                term(values.action),
                term(values.align),
                term(values.reconstruction),
                args.batch as f64 / seconds
            );
        }
        let keep = args.keep_every > 0 && state.step % args.keep_every == 0;
        if state.step % args.checkpoint_every == 0 || state.step == args.steps || keep {
            save(
                &mut mind,
                ema.as_ref().map(|e| &e.net),
                &optimizer,
                &state,
                &args.out,
            )?;
        }
        if keep {
            keep_checkpoint(&args.out, state.step)?;
        }
    }
    let run_steps = state.step - run_start;
    if weights.video != 0.0 && run_steps > 0 {
        let seconds = state.seconds - run_seconds;
        println!(
            "co-training with the video loss: {} of {run_steps} steps, {:.1} of {:.1} s ({:.0}% of \
             this run's co-training time)",
            video_time.0,
            video_time.1,
            seconds,
            100.0 * video_time.1 / seconds.max(1e-9)
        );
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

/// Copies the checkpoint just saved in `out` (what `--checkpoint` reads) to `out/steps/<step>`.
fn keep_checkpoint(out: &Path, step: usize) -> Result<(), TrainError> {
    let dir = out.join(KEPT_DIR).join(format!("{step:06}"));
    let error = |e: std::io::Error| TrainError::Input(format!("{}: {e}", dir.display()));
    std::fs::create_dir_all(&dir).map_err(error)?;
    for name in [crate::model::CONFIG_FILE, crate::model::WEIGHTS_FILE] {
        std::fs::copy(out.join(name), dir.join(name)).map_err(error)?;
    }
    Ok(())
}

/// The checkpoints `--keep-every` keeps, under --out.
const KEPT_DIR: &str = "steps";

/// The raw weights, for `--resume`, under --out.
const RESUME_DIR: &str = "resume";
/// The frozen autoencoder's latents of every frame variant, under `RESUME_DIR`.
const LATENTS_FILE: &str = "latents.bin";

/// The checkpoint in `out` (the weight average where there is one, else the raw weights), the raw
/// weights in `out/resume`, the optimizer, the training state and the loss plot.
fn save(
    mind: &mut Mind,
    average: Option<&MindNet>,
    optimizer: &burn::optim::ModuleOptimizer,
    state: &TrainState,
    out: &Path,
) -> Result<(), TrainError> {
    let error = |e: crate::model::MindError| TrainError::Input(e.to_string());
    mind.save(&out.join(RESUME_DIR)).map_err(error)?;
    match average {
        Some(average) => {
            let raw = std::mem::replace(&mut mind.net, average.clone());
            let saved = mind.save(out);
            mind.net = raw;
            saved.map_err(error)?;
        }
        None => mind.save(out).map_err(error)?,
    }
    optimizer.save(out.join("optimizer.bpk")).map_err(|e| {
        TrainError::Input(format!("{}: {e:?}", out.join("optimizer.bpk").display()))
    })?;
    let json = serde_json::to_string_pretty(state).expect("serialisable");
    std::fs::write(out.join("train_state.json"), json + "\n")
        .map_err(|e| TrainError::Input(format!("{}: {e}", out.display())))?;
    crate::train_plot::plot(&out.join("train_log.csv"), &out.join("train_loss.png"))
        .map_err(|e| TrainError::Input(format!("{}: {e}", out.join("train_loss.png").display())))
}
