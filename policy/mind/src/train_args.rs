//! The options of `harness train` (clap's derive), and the duration they are given in.

use std::path::PathBuf;

use clap::{Args, ValueEnum};
use serde::{Deserialize, Serialize};

use crate::config::RotationEncoding;
use crate::device::MindDevice;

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
    /// Steps over which the autoencoder stage's learning rate ramps up to --lr [default:
    /// --warmup]. A --warmup longer than --autoencoder-steps leaves that stage below --lr
    /// throughout (a 500-step warmup over 100 steps ends at a fifth of it).
    #[arg(long, value_name = "N")]
    pub autoencoder_warmup: Option<usize>,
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
    /// Stop this invocation after about this much wall time (`5400`, `90s`, `85m`, `1.5h`), with
    /// a checkpoint at the step it reached; `--resume` goes on with the same schedule, which
    /// still runs to --steps (how a training longer than a working session is done in stages).
    #[arg(long, value_name = "DURATION", value_parser = parse_duration)]
    pub time_limit: Option<f64>,
    /// Stop this invocation with a checkpoint once co-training reaches this step (a stage that
    /// ends at a step chosen in advance); `--resume` goes on to --steps with the same schedule.
    #[arg(long, value_name = "STEP")]
    pub pause_at: Option<usize>,
    /// When `--resume` finds no optimizer state (a snapshot, `harness checkpoint --snapshot`):
    /// AdamW's moments start from zero and the learning rate ramps from zero back to the schedule
    /// over this many steps, so that the first steps of a fresh AdamW do not jolt the weights.
    #[arg(long, default_value_t = 250, value_name = "N")]
    pub rewarm: usize,
}

/// Seconds from `5400`, `90s`, `85m` or `1.5h`.
pub fn parse_duration(text: &str) -> Result<f64, String> {
    let text = text.trim();
    let (number, unit) = match text.find(|c: char| c.is_ascii_alphabetic()) {
        Some(i) => text.split_at(i),
        None => (text, "s"),
    };
    let scale = match unit {
        "s" => 1.0,
        "m" | "min" => 60.0,
        "h" => 3600.0,
        _ => {
            return Err(format!(
                "'{text}': a duration is a number with s, m or h (85m, 1.5h)"
            ))
        }
    };
    match number.trim().parse::<f64>() {
        Ok(value) if value.is_finite() && value > 0.0 => Ok(value * scale),
        _ => Err(format!(
            "'{text}': a duration is a positive number with s, m or h (85m, 1.5h)"
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::parse_duration;

    #[test]
    fn durations_read_in_seconds_minutes_and_hours_and_nonsense_is_named() {
        assert_eq!(parse_duration("5400"), Ok(5400.0));
        assert_eq!(parse_duration("90s"), Ok(90.0));
        assert_eq!(parse_duration("85m"), Ok(5100.0));
        assert_eq!(parse_duration("1.5h"), Ok(5400.0));
        for bad in ["", "0", "-3m", "5 days", "m", "nan"] {
            let message = parse_duration(bad).unwrap_err();
            assert!(message.contains(&format!("'{bad}'")), "{message}");
        }
    }
}
