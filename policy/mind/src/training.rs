//! The training loop behind `harness train`: MinD co-trained on `harness collect` demonstrations (the paper's recipe:
//! video, action and alignment losses, AdamW with warmup and cosine decay, gradient clipping,
//! q01/q99 action normalisation, random-crop and colour-jitter augmentation), with a CSV loss log,
//! a PNG plot of the curves, periodic checkpoints and `--resume`. Ablations train the paper's
//! Table 3 baselines with the same command.

use std::collections::HashMap;
use std::io::Write;
use std::path::Path;
use std::time::Instant;

use crate::config::MindConfig;
use crate::dataset::{action_space, all_moments, load_data, ClipSource, Sampler};
use crate::ema::Ema;
use crate::micro_batch;
use crate::model::{Mind, MindNet};
use crate::recipe::{check_resume, recipe, Recipe};
use crate::train::{autoencoder_losses, losses, LossValues, LossWeights};
use burn::module::Module;
use burn::optim::grad_clipping::GradientClippingConfig;
use burn::optim::AdamWConfig;
use policy::ActionMode;
use robots::random::{ChaCha8Rng, SeedableRng};
use serde::{Deserialize, Serialize};

pub use crate::train_args::{parse_duration, Ablation, TrainArgs};

/// Why a training did not run or stopped.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// The options or the data cannot be used; the message names which.
    #[error("{0}")]
    Input(String),
    /// An output (the log, a checkpoint, the plot, the latent cache) cannot be written; the
    /// message names it.
    #[error("{0}")]
    Io(String),
    /// The training ran and went wrong (a non-finite loss).
    #[error("{0}")]
    Negative(String),
}

/// How a call to [`train`] ended without an error.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrainEnd {
    /// The training reached --steps.
    Finished,
    /// `--time-limit` was reached; the checkpoint holds the step it got to.
    TimeLimit,
    /// The caller asked it to stop (a signal); the checkpoint holds the step it got to.
    Stopped,
    /// `--pause-at` was reached; the checkpoint holds that step.
    PauseAt,
}

/// What a call to [`train`] did: how it ended, and the lines that sum it up for its caller to
/// show (the library prints nothing; its progress goes to `tracing` at level info).
#[derive(Debug, Clone, PartialEq)]
pub struct Trained {
    pub end: TrainEnd,
    pub summary: Vec<String>,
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
    /// A resume without optimizer state: the learning rate's ramp back to the schedule.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    rewarm: Option<Rewarm>,
}

/// The learning rate ramps from zero over `steps` steps of `stage` (1 the autoencoder, 2
/// co-training), from its step `from` on, while a fresh AdamW rebuilds its moments.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
struct Rewarm {
    stage: u8,
    from: usize,
    steps: usize,
}

impl Rewarm {
    fn factor(rewarm: Option<Rewarm>, stage: u8, step: usize) -> f64 {
        match rewarm {
            Some(r) if r.stage == stage && step >= r.from && step < r.from + r.steps => {
                (step - r.from + 1) as f64 / r.steps as f64
            }
            _ => 1.0,
        }
    }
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

/// The autoencoder stage's learning rate: a linear warmup to --lr, then constant.
fn autoencoder_learning_rate(args: &TrainArgs, step: usize) -> f64 {
    let ramp = args.autoencoder_warmup.unwrap_or(args.warmup).max(1);
    args.lr * ((step + 1) as f64 / ramp as f64).min(1.0)
}

/// `stage`: 1 for the autoencoder alone, 2 for co-training; `step` counts within the stage.
const LOG_HEADER: &str = "step,lr,total,video,action,align,reconstruction,kl,samples_per_s,stage";

/// Trains as `args` says. `stop_requested` is asked after every step; when it says yes, the
/// checkpoint is written at the step reached and [`TrainEnd::Stopped`] returned.
pub fn train(args: TrainArgs, stop_requested: &dyn Fn() -> bool) -> Result<Trained, TrainError> {
    let invoked = Instant::now();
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
            None => tracing::warn!(
                "{} does not record the options this training was started with; \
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
        let restored = match optimizer_path.is_file() {
            false => 0,
            true => {
                let (loaded, matched) = crate::adamw_state::load(
                    optimizer,
                    &optimizer_path,
                    &mind.net,
                )
                .map_err(|e| {
                    TrainError::Input(format!("--resume: {}: {e}", optimizer_path.display()))
                })?;
                optimizer = loaded;
                tracing::info!(
                    "--resume: AdamW's moments restored for {} of the {} parameters from {}{}",
                    matched.matched,
                    matched.parameters,
                    optimizer_path.display(),
                    match matched.dropped {
                        0 => String::new(),
                        n => format!(" ({n} stale entries dropped)"),
                    }
                );
                matched.matched
            }
        };
        if restored == 0 && args.rewarm > 0 {
            let (stage, from) = match state.autoencoder_step < args.autoencoder_steps {
                true => (1, state.autoencoder_step),
                false => (2, state.step),
            };
            tracing::info!(
                "--resume: {} has no optimizer state (a snapshot), or none for these \
                 parameters: AdamW starts afresh and the learning rate ramps back to the \
                 schedule over {} steps (--rewarm)",
                args.out.display(),
                args.rewarm
            );
            state.rewarm = Some(Rewarm {
                stage,
                from,
                steps: args.rewarm,
            });
        }
        (mind, state)
    } else {
        std::fs::create_dir_all(&args.out)
            .map_err(|e| TrainError::Io(format!("--out {}: {e}", args.out.display())))?;
        std::fs::write(&log_path, format!("{LOG_HEADER}\n"))
            .map_err(|e| TrainError::Io(format!("{}: {e}", log_path.display())))?;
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
                rewarm: None,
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
    tracing::info!(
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
    if args.resume {
        trim_log(&log_path, &state)?;
    }
    let mut log = std::fs::OpenOptions::new()
        .append(true)
        .open(&log_path)
        .map_err(|e| TrainError::Io(format!("{}: {e}", log_path.display())))?;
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
        .map_err(|e| TrainError::Io(format!("{}: {e}", log_path.display())))
    };
    let reads_frames = weights.use_video || weights.observation_tokens;
    let two_stage = reads_frames && args.autoencoder_steps > 0;
    // Every step's randomness from (seed, stage, step): a resumed run continues the same sequence.
    let step_rng = |stage: u64, step: usize| {
        ChaCha8Rng::seed_from_u64(
            args.seed ^ (stage << 60) ^ (step as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15),
        )
    };
    // Whether to stop after a step that took `last` seconds: asked to, or the next one would end
    // past --time-limit.
    let pause = |last: f64| -> Option<TrainEnd> {
        if stop_requested() {
            return Some(TrainEnd::Stopped);
        }
        match args.time_limit {
            Some(limit) if invoked.elapsed().as_secs_f64() + last > limit => {
                Some(TrainEnd::TimeLimit)
            }
            _ => None,
        }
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
            let lr = autoencoder_learning_rate(&args, state.autoencoder_step)
                * Rewarm::factor(state.rewarm, 1, state.autoencoder_step);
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
                tracing::info!(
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
            if let Some(end) = pause(seconds) {
                save(&mut mind, None, &optimizer, &state, &args.out)?;
                return Ok(Trained {
                    end,
                    summary: vec![paused(end, &state, &args)],
                });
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
                    TrainError::Io(format!("{}: {e}", args.out.join(RESUME_DIR).display()))
                })?;
                sampler.save_latents(&cache_path, &key)?;
                "encoded"
            }
        };
        tracing::info!(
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
        let lr = learning_rate(&args, state.step) * Rewarm::factor(state.rewarm, 2, state.step);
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
            tracing::info!(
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
        let end = match state.step < args.steps {
            true => pause(seconds).or(match args.pause_at {
                Some(at) if state.step >= at => Some(TrainEnd::PauseAt),
                _ => None,
            }),
            false => None,
        };
        let due = state.step % args.checkpoint_every == 0 || state.step == args.steps;
        if due || keep || end.is_some() {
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
        if let Some(end) = end {
            let summary = video_share(&weights, &video_time, &state, run_start, run_seconds)
                .into_iter()
                .chain([paused(end, &state, &args)])
                .collect();
            return Ok(Trained { end, summary });
        }
    }
    let summary = video_share(&weights, &video_time, &state, run_start, run_seconds)
        .into_iter()
        .chain([format!(
            "trained {} autoencoder steps and {} co-training steps ({} samples) in {:.1} s: {:.2} \
             samples/s; checkpoint in {}",
            state.autoencoder_step,
            state.step,
            state.samples,
            state.seconds,
            state.samples as f64 / state.seconds.max(1e-9),
            args.out.display()
        )])
        .collect();
    Ok(Trained {
        end: TrainEnd::Finished,
        summary,
    })
}

/// The video loss's share of this invocation's co-training time.
fn video_share(
    weights: &LossWeights,
    video_time: &(usize, f64),
    state: &TrainState,
    run_start: usize,
    run_seconds: f64,
) -> Option<String> {
    let run_steps = state.step - run_start;
    if weights.video == 0.0 || run_steps == 0 {
        return None;
    }
    let seconds = state.seconds - run_seconds;
    Some(format!(
        "co-training with the video loss: {} of {run_steps} steps, {:.1} of {:.1} s ({:.0}% of \
         this run's co-training time)",
        video_time.0,
        video_time.1,
        seconds,
        100.0 * video_time.1 / seconds.max(1e-9)
    ))
}

/// Where a paused training stands and how to go on.
fn paused(end: TrainEnd, state: &TrainState, args: &TrainArgs) -> String {
    let why = match end {
        TrainEnd::TimeLimit => "--time-limit reached",
        TrainEnd::PauseAt => "--pause-at reached",
        _ => "asked to stop",
    };
    format!(
        "paused ({why}) at autoencoder step {}/{} and co-training step {}/{} ({:.1} s of training \
         so far); the checkpoint in {} continues with the same options and --resume",
        state.autoencoder_step,
        args.autoencoder_steps,
        state.step,
        args.steps,
        state.seconds,
        args.out.display()
    )
}

/// Drops the log's rows past the checkpoint being resumed: a training killed between two
/// checkpoints logged steps that the resumed run trains and logs again.
fn trim_log(path: &Path, state: &TrainState) -> Result<(), TrainError> {
    let error = |e: std::io::Error| TrainError::Input(format!("{}: {e}", path.display()));
    let text = std::fs::read_to_string(path).map_err(error)?;
    let kept = |line: &str| {
        let fields: Vec<&str> = line.split(',').collect();
        let step = fields.first().and_then(|s| s.parse::<usize>().ok());
        match (step, fields.last().copied()) {
            (Some(step), Some("1")) => step <= state.autoencoder_step,
            (Some(step), Some("2")) => step <= state.step,
            _ => true,
        }
    };
    let lines: Vec<&str> = text.lines().collect();
    let trimmed: Vec<&str> = lines.iter().copied().filter(|l| kept(l)).collect();
    if trimmed.len() == lines.len() {
        return Ok(());
    }
    std::fs::write(path, trimmed.join("\n") + "\n").map_err(error)
}

/// Copies the checkpoint just saved in `out` (what `--checkpoint` reads) to `out/steps/<step>`.
fn keep_checkpoint(out: &Path, step: usize) -> Result<(), TrainError> {
    let dir = out.join(KEPT_DIR).join(format!("{step:06}"));
    let error = |e: std::io::Error| TrainError::Io(format!("{}: {e}", dir.display()));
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
    let error = |e: crate::model::MindError| TrainError::Io(e.to_string());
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
    optimizer
        .save(out.join("optimizer.bpk"))
        .map_err(|e| TrainError::Io(format!("{}: {e:?}", out.join("optimizer.bpk").display())))?;
    let json = serde_json::to_string_pretty(state).expect("serialisable");
    std::fs::write(out.join("train_state.json"), json + "\n")
        .map_err(|e| TrainError::Io(format!("{}: {e}", out.join("train_state.json").display())))?;
    crate::train_plot::plot(&out.join("train_log.csv"), &out.join("train_loss.png"))
        .map_err(|e| TrainError::Io(format!("{}: {e}", out.join("train_loss.png").display())))
}

#[cfg(test)]
mod tests {
    use super::{autoencoder_learning_rate, Rewarm, TrainArgs};
    use clap::Parser;

    #[derive(Parser)]
    struct Command {
        #[command(flatten)]
        args: TrainArgs,
    }

    fn args(extra: &[&str]) -> TrainArgs {
        let base = [
            "train", "--data", "d", "--out", "o", "--lr", "1e-3", "--warmup", "500",
        ];
        Command::parse_from(base.iter().chain(extra)).args
    }

    #[test]
    fn the_autoencoder_stage_warms_up_over_its_own_steps_when_told() {
        // As before the option: --warmup, so 100 autoencoder steps end at a fifth of --lr.
        let lr = |a: &TrainArgs, step| autoencoder_learning_rate(a, step);
        let default = args(&[]);
        assert!((lr(&default, 99) - 2e-4).abs() < 1e-12);
        let own = args(&["--autoencoder-warmup", "30"]);
        assert!((lr(&own, 14) - 5e-4).abs() < 1e-12);
        assert_eq!(lr(&own, 29), 1e-3);
        assert_eq!(lr(&own, 299), 1e-3);
    }

    #[test]
    fn the_rewarm_ramps_its_own_stage_from_its_step_and_leaves_the_rest_alone() {
        let rewarm = Some(Rewarm {
            stage: 2,
            from: 100,
            steps: 4,
        });
        let factors: Vec<f64> = (99..106).map(|s| Rewarm::factor(rewarm, 2, s)).collect();
        assert_eq!(factors, [1.0, 0.25, 0.5, 0.75, 1.0, 1.0, 1.0]);
        assert_eq!(Rewarm::factor(rewarm, 1, 101), 1.0, "the other stage");
        assert_eq!(
            Rewarm::factor(None, 2, 101),
            1.0,
            "a resume with its optimizer"
        );
    }
}
