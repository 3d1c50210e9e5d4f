//! The raw options of `harness run`: flags and the TOML `--config` file, merged (the command line
//! wins) before [`super::config::resolve`] validates them into the typed
//! [`super::config::RunConfig`]. An option is one field here (its flag and its TOML key) and one
//! field of the typed configuration.

use std::path::{Path, PathBuf};

use clap::Args;
use mind::device::MindDevice;
use serde::{Deserialize, Serialize};

use crate::failure::Failure;

/// Everything optional, so that a config file can fill what the command line leaves out.
#[derive(Debug, Clone, Default, Args, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub struct RunArgs {
    /// Task to evaluate (repeatable, or a comma-separated list): a name from `harness list`, or
    /// `all`, `rlbench`, `real`.
    #[arg(long = "task", value_name = "TASK")]
    #[serde(default)]
    pub tasks: Vec<String>,
    /// The policy: expert (the default), random (RLBench's random agent: small Gaussian steps),
    /// uniform (actions drawn from the whole action space, as gymnasium's `action_space.sample()`),
    /// zero, mind (the shipped tiny checkpoint, or --checkpoint DIR, or --random-init), or remote
    /// (an openpi-protocol server at --policy-url).
    #[arg(long)]
    pub policy: Option<String>,
    /// A policy checkpoint folder (MinD: config.json + model.safetensors, or one such folder per
    /// action mode) [default for mind: the shipped tiny checkpoint, policy/checkpoints/mind-tiny].
    #[arg(long, value_name = "DIR")]
    pub checkpoint: Option<PathBuf>,
    /// Run MinD with random weights (for timing and plumbing; it has learned nothing). Every
    /// output of such a run says so.
    #[arg(long, conflicts_with = "checkpoint")]
    #[serde(default)]
    pub random_init: bool,
    /// The MinD preset --random-init builds: tiny (CPU-sized), small (MinD-S, DiT-S) or base
    /// (MinD-B, DiT-B) [default: tiny].
    #[arg(long, value_name = "PRESET")]
    pub mind_config: Option<String>,
    /// A causal intervention on MinD (the paper's Appendix F): lodiff-noise, mask-latent,
    /// random-latent, freeze-lodiff or swap-instruction=TEXT.
    #[arg(long, value_name = "WHAT")]
    pub intervention: Option<String>,
    /// Where MinD computes: cpu (burn's flex backend), wgpu (a Vulkan, Metal or DX12 GPU), cuda
    /// (a build with --features cuda) or libtorch (PyTorch's CPU kernels, a build with --features
    /// tch). An episode is a pure function of its seed on one device;
    /// devices differ in the last bits [default: cpu].
    #[arg(long, value_name = "DEVICE")]
    pub device: Option<MindDevice>,
    /// The policy server of --policy remote: ws://HOST:PORT (openpi's websocket + msgpack-numpy
    /// protocol).
    #[arg(long, value_name = "URL")]
    pub policy_url: Option<String>,
    /// Actions of each remote response's chunk executed before the next request [default: 5].
    #[arg(long, value_name = "N")]
    pub replan_steps: Option<usize>,
    /// Seconds to wait for the policy server to connect or answer [default: 30].
    #[arg(long, value_name = "SECONDS")]
    pub policy_timeout: Option<f64>,
    /// The remote observation's key names, comma-separated NAME=KEY for image (the front camera),
    /// wrist_image, state and prompt [default: image=observation/image,
    /// wrist_image=observation/wrist_image, state=observation/state, prompt=prompt].
    #[arg(long, value_name = "NAME=KEY,...")]
    pub obs_keys: Option<String>,
    /// Trials (seeded episodes) per task variation and run [default: 25].
    #[arg(long)]
    pub trials: Option<usize>,
    /// Independent runs, each with its own seeds; the paper averages 3 [default: 1].
    #[arg(long)]
    pub runs: Option<usize>,
    /// Base seed: every episode's seed derives from it, the task, variation, run and trial [default: 0].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Only this variation (index or name) of every task [default: all of them].
    #[arg(long)]
    pub variation: Option<String>,
    /// Episodes run in parallel, each worker with its own world and renderer [default: the cores].
    #[arg(long)]
    pub workers: Option<usize>,
    /// Most actions per episode [default: the task's limit in the action mode].
    #[arg(long)]
    pub max_steps: Option<usize>,
    /// joint_velocity, joint_position, joint_position_delta, ee_delta or ee_pose [default: the
    /// task's own: ee_pose for RLBench, ee_delta for the real-world tasks].
    #[arg(long)]
    pub action_mode: Option<String>,
    /// Cameras in each observation, comma-separated, or `none` [default: front,wrist].
    #[arg(long)]
    pub cameras: Option<String>,
    /// Image width and height in pixels [default: 128].
    #[arg(long)]
    pub image_size: Option<u32>,
    /// attach (RLBench's) or physical (friction only) [default: attach].
    #[arg(long)]
    pub grasp: Option<String>,
    /// How the cameras see the scene: `rlbench` (RLBench's camera rig, the room, procedural
    /// materials, shadows) or `legacy` (the flat look and estimated cameras from before them, which
    /// the shipped mind-tiny was trained on) [default: rlbench].
    #[arg(long)]
    pub appearance: Option<String>,
    /// Perturbations, FACTOR[=LEVEL] comma-separated (LEVEL in (0, 2], default 1), or `all`,
    /// `visual`, `physical`: visual table_color, table_texture, object_color, background_color,
    /// light_direction, light_intensity, light_color, camera_pose, distractors; physical
    /// object_size, object_mass, object_friction, robot_pose. Drawn from each episode's seed.
    #[arg(long)]
    pub perturb: Option<String>,
    /// Keep acting after the first success until the step limit (RLBench stops there).
    #[arg(long)]
    #[serde(default)]
    pub continue_after_success: bool,
    /// Record episodes under DIR/episodes/, comma-separated: `mcap` (MCAP files for Foxglove),
    /// `video` (animated GIFs of the cameras), `latents` (MinD's features at each HiDiff call, for
    /// `harness risk`), `latent-frames` (latents and LoDiff's single-step latent decoded to
    /// images), `failures` (only episodes that did not succeed; alone it means mcap of failures).
    /// Recording renders the cameras.
    #[arg(long, value_name = "WHAT")]
    pub record: Option<String>,
    /// Where the results go [default: runs/<utc-time>-<tasks>-<policy>/].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Finish an interrupted run in DIR with its own settings (only --workers may change).
    #[arg(long, value_name = "DIR", conflicts_with = "out")]
    #[serde(skip)]
    pub resume: Option<PathBuf>,
    /// Run only slice i of N of all episodes (i in 0..N), for job arrays; `harness merge` joins them.
    /// `auto` takes i and N from the scheduler: Slurm's SLURM_ARRAY_TASK_ID with the array's
    /// SLURM_ARRAY_TASK_MIN/MAX/STEP or COUNT, a Kubernetes Indexed Job's JOB_COMPLETION_INDEX
    /// (with --shard-count), or RANK and WORLD_SIZE (torchrun; the Ray example sets them).
    #[arg(long, value_name = "i/N|auto")]
    pub shard: Option<String>,
    /// The number of shards for `--shard auto` where the scheduler does not export it (a
    /// Kubernetes Indexed Job's completions); elsewhere it must agree with the scheduler's.
    #[arg(long, value_name = "N", requires = "shard")]
    pub shard_count: Option<usize>,
    /// A TOML file with any of these options (keys as the long names with `_`: trials = 25,
    /// tasks = ["close_box"], ...); the command line wins.
    #[arg(long, value_name = "FILE")]
    #[serde(skip)]
    pub config: Option<PathBuf>,
}

/// The options that are not part of the experiment: where and how fast it runs.
const NOT_THE_EXPERIMENT: [&str; 3] = ["workers", "out", "resume"];

impl RunArgs {
    /// The command line over the config file's values: a field the command line leaves unset
    /// (none, false, empty) takes the file's.
    pub fn with_file(self) -> Result<RunArgs, Failure> {
        let Some(path) = self.config.clone() else {
            return Ok(self);
        };
        let file = read_file(&path)?;
        let (mut merged, file) = (fields(&self), fields(&file));
        for (key, value) in merged.iter_mut() {
            if unset(value) {
                if let Some(from_file) = file.get(key) {
                    *value = from_file.clone();
                }
            }
        }
        let mut args: RunArgs = serde_json::from_value(serde_json::Value::Object(merged))
            .expect("the merged fields are RunArgs' own");
        args.resume = self.resume;
        args.config = Some(path);
        Ok(args)
    }

    /// Whether any option that defines the experiment was given (not allowed with --resume).
    pub fn defines_experiment(&self) -> bool {
        self.config.is_some()
            || fields(self)
                .iter()
                .any(|(key, value)| !NOT_THE_EXPERIMENT.contains(&key.as_str()) && !unset(value))
    }
}

fn fields(args: &RunArgs) -> serde_json::Map<String, serde_json::Value> {
    match serde_json::to_value(args).expect("RunArgs serialise") {
        serde_json::Value::Object(map) => map,
        _ => unreachable!("a struct serialises to an object"),
    }
}

fn unset(value: &serde_json::Value) -> bool {
    match value {
        serde_json::Value::Null | serde_json::Value::Bool(false) => true,
        serde_json::Value::Array(items) => items.is_empty(),
        _ => false,
    }
}

fn read_file(path: &Path) -> Result<RunArgs, Failure> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        Failure::Input(format!(
            "cannot read the config file {}: {e}",
            path.display()
        ))
    })?;
    toml::from_str(&text).map_err(|e| {
        Failure::Input(format!(
            "the config file {} is not a valid run config: {}",
            path.display(),
            e.to_string().trim_end()
        ))
    })
}
