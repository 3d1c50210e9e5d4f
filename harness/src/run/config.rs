//! The options of `harness run`: from the command line, from a TOML `--config` file (the command
//! line wins), resolved into the [`RunConfig`] that `run.json` records and `--resume` and `merge`
//! compare.

use std::path::{Path, PathBuf};

use clap::Args;
use policy::ActionMode;
use serde::{Deserialize, Serialize};

use crate::failure::Failure;
use crate::sim::GraspMode;

/// Everything optional, so that a config file can fill what the command line leaves out.
#[derive(Debug, Clone, Default, Args, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub struct RunArgs {
    /// Task to evaluate (repeatable): a name from `harness list`, or `all`, `rlbench`, `real`.
    #[arg(long = "task", value_name = "TASK")]
    #[serde(default)]
    pub tasks: Vec<String>,
    /// The policy: expert (the default), random, zero, mind (the shipped tiny checkpoint, or
    /// --checkpoint DIR, or --random-init), or remote (an openpi-protocol server at --policy-url).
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
    /// Keep acting after the first success until the step limit (RLBench stops there).
    #[arg(long)]
    #[serde(default)]
    pub continue_after_success: bool,
    /// Record episodes under DIR/episodes/, comma-separated: `mcap` (MCAP files for Foxglove),
    /// `video` (animated GIFs of the cameras), `failures` (only episodes that did not succeed;
    /// alone it means mcap of failures). Recording renders the cameras.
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
    #[arg(long, value_name = "i/N")]
    pub shard: Option<String>,
    /// A TOML file with any of these options (keys as the long names with `_`: trials = 25,
    /// tasks = ["close_box"], ...); the command line wins.
    #[arg(long, value_name = "FILE")]
    #[serde(skip)]
    pub config: Option<PathBuf>,
}

/// What makes two runs the same experiment: `--resume` and `merge` require these to be equal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunConfig {
    pub tasks: Vec<String>,
    pub policy: String,
    pub checkpoint: Option<PathBuf>,
    pub checkpoint_hash: String,
    /// MinD with random weights: the preset it was built from.
    #[serde(default)]
    pub random_init: Option<String>,
    /// MinD's intervention, as given to --intervention.
    #[serde(default)]
    pub intervention: Option<String>,
    /// The policy server of `--policy remote`.
    #[serde(default)]
    pub remote: Option<policy::remote::client::RemoteConfig>,
    pub trials: usize,
    pub runs: usize,
    pub seed: u64,
    /// `None`: every variation of every task.
    pub variation: Option<String>,
    pub max_steps: Option<usize>,
    /// `None`: each task's own mode.
    pub action_mode: Option<ActionMode>,
    pub cameras: Vec<String>,
    pub image_size: u32,
    pub grasp: GraspMode,
    pub continue_after_success: bool,
    /// What is recorded of each episode.
    #[serde(default)]
    pub record: Option<Record>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Record {
    pub mcap: bool,
    pub video: bool,
    /// Keep the recordings of failed episodes only.
    pub failures_only: bool,
}

/// A slice of the episodes: those whose index in the full plan is `index` modulo `count`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    pub fn parse(spec: &str) -> Result<Shard, Failure> {
        let bad = || {
            Failure::Input(format!(
                "--shard '{spec}' is not i/N with 0 <= i < N (e.g. --shard 0/4)"
            ))
        };
        let (i, n) = spec.split_once('/').ok_or_else(bad)?;
        let (index, count) = (
            i.trim().parse::<usize>().map_err(|_| bad())?,
            n.trim().parse::<usize>().map_err(|_| bad())?,
        );
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl RunArgs {
    /// The command line over the config file's values.
    pub fn with_file(self) -> Result<RunArgs, Failure> {
        let Some(path) = self.config.clone() else {
            return Ok(self);
        };
        let file = read_file(&path)?;
        Ok(RunArgs {
            tasks: if self.tasks.is_empty() {
                file.tasks
            } else {
                self.tasks
            },
            policy: self.policy.or(file.policy),
            checkpoint: self.checkpoint.or(file.checkpoint),
            random_init: self.random_init || file.random_init,
            mind_config: self.mind_config.or(file.mind_config),
            intervention: self.intervention.or(file.intervention),
            policy_url: self.policy_url.or(file.policy_url),
            replan_steps: self.replan_steps.or(file.replan_steps),
            policy_timeout: self.policy_timeout.or(file.policy_timeout),
            obs_keys: self.obs_keys.or(file.obs_keys),
            trials: self.trials.or(file.trials),
            runs: self.runs.or(file.runs),
            seed: self.seed.or(file.seed),
            variation: self.variation.or(file.variation),
            workers: self.workers.or(file.workers),
            max_steps: self.max_steps.or(file.max_steps),
            action_mode: self.action_mode.or(file.action_mode),
            cameras: self.cameras.or(file.cameras),
            image_size: self.image_size.or(file.image_size),
            grasp: self.grasp.or(file.grasp),
            continue_after_success: self.continue_after_success || file.continue_after_success,
            record: self.record.or(file.record),
            out: self.out.or(file.out),
            resume: self.resume,
            shard: self.shard.or(file.shard),
            config: Some(path),
        })
    }

    /// Whether any option that defines the experiment was given (not allowed with --resume).
    pub fn defines_experiment(&self) -> bool {
        !self.tasks.is_empty()
            || self.policy.is_some()
            || self.checkpoint.is_some()
            || self.random_init
            || self.mind_config.is_some()
            || self.intervention.is_some()
            || self.policy_url.is_some()
            || self.replan_steps.is_some()
            || self.policy_timeout.is_some()
            || self.obs_keys.is_some()
            || self.trials.is_some()
            || self.runs.is_some()
            || self.seed.is_some()
            || self.variation.is_some()
            || self.max_steps.is_some()
            || self.action_mode.is_some()
            || self.cameras.is_some()
            || self.image_size.is_some()
            || self.grasp.is_some()
            || self.continue_after_success
            || self.record.is_some()
            || self.shard.is_some()
            || self.config.is_some()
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

/// `--task` values expanded: `all`, `rlbench` and `real` name suites; names are checked.
pub fn expand_tasks(names: &[String]) -> Result<Vec<String>, Failure> {
    if names.is_empty() {
        return Err(Failure::Input(
            "no task given: pass --task NAME (or all, rlbench, real); `harness list` shows the tasks"
                .to_string(),
        ));
    }
    let mut out: Vec<String> = Vec::new();
    for name in names {
        let selected: Vec<String> = match name.as_str() {
            "all" => tasks::all().iter().map(|t| t.name().to_string()).collect(),
            "rlbench" | "real" => tasks::all()
                .iter()
                .filter(|t| t.suite().name() == name)
                .map(|t| t.name().to_string())
                .collect(),
            _ => vec![crate::list_cmd::find_task(name)?.name().to_string()],
        };
        for t in selected {
            if !out.contains(&t) {
                out.push(t);
            }
        }
    }
    Ok(out)
}

pub fn parse_action_mode(name: &str) -> Result<ActionMode, Failure> {
    ActionMode::ALL
        .into_iter()
        .find(|m| m.name() == name)
        .ok_or_else(|| {
            let all: Vec<&str> = ActionMode::ALL.iter().map(|m| m.name()).collect();
            Failure::Input(format!(
                "unknown action mode '{name}'; the modes are {}",
                all.join(", ")
            ))
        })
}

/// A `--cameras` list: comma-separated names, or `none`.
pub fn parse_cameras(list: &str) -> Vec<String> {
    match list.trim() {
        "none" | "" => Vec::new(),
        list => list.split(',').map(|c| c.trim().to_string()).collect(),
    }
}

pub fn parse_grasp(name: &str) -> Result<GraspMode, Failure> {
    match name {
        "attach" => Ok(GraspMode::Attach),
        "physical" => Ok(GraspMode::Physical),
        _ => Err(Failure::Input(format!(
            "unknown grasp mode '{name}'; use attach or physical"
        ))),
    }
}

/// Resolves the experiment's settings (defaults filled, every value checked).
pub fn resolve(args: &RunArgs) -> Result<RunConfig, Failure> {
    let tasks = expand_tasks(&args.tasks)?;
    let policy = args.policy.clone().unwrap_or_else(|| "expert".to_string());
    let mind = resolve_mind(args, &policy)?;
    let remote = resolve_remote(args, &policy)?;
    let positive = |value: Option<usize>, default: usize, what: &str| match value {
        Some(0) => Err(Failure::Input(format!("--{what} must be at least 1"))),
        Some(v) => Ok(v),
        None => Ok(default),
    };
    let trials = positive(args.trials, 25, "trials")?;
    let runs = positive(args.runs, 1, "runs")?;
    let max_steps = match args.max_steps {
        Some(0) => return Err(Failure::Input("--max-steps must be at least 1".into())),
        other => other,
    };
    let action_mode = args
        .action_mode
        .as_deref()
        .map(parse_action_mode)
        .transpose()?;
    let cameras = parse_cameras(args.cameras.as_deref().unwrap_or("front,wrist"));
    let image_size = args.image_size.unwrap_or(128);
    if image_size == 0 || image_size > 2048 {
        return Err(Failure::Input(format!(
            "--image-size must be in 1..=2048, got {image_size}"
        )));
    }
    let grasp = parse_grasp(args.grasp.as_deref().unwrap_or("attach"))?;
    let record = match args.record.as_deref() {
        None => None,
        Some(list) => {
            let mut r = Record {
                mcap: false,
                video: false,
                failures_only: false,
            };
            for item in list.split(',').map(str::trim) {
                match item {
                    "mcap" => r.mcap = true,
                    "video" => r.video = true,
                    "failures" => r.failures_only = true,
                    other => {
                        return Err(Failure::Input(format!(
                            "--record '{other}': use mcap, video and/or failures (comma-separated)"
                        )))
                    }
                }
            }
            if !r.mcap && !r.video {
                r.mcap = true;
            }
            Some(r)
        }
    };
    if record.is_some() && cameras.is_empty() {
        tracing::warn!("--record with --cameras none: the recordings hold no images");
    }
    for name in &tasks {
        let task = crate::list_cmd::find_task(name)?;
        if let Some(v) = &args.variation {
            crate::list_cmd::find_variation(task.as_ref(), v)?;
        }
        let episode = tasks::episode(task.as_ref(), 0, 0).map_err(Failure::Input)?;
        for camera in &cameras {
            if !episode.scene.cameras.iter().any(|c| &c.name == camera) {
                let known: Vec<&str> = episode
                    .scene
                    .cameras
                    .iter()
                    .map(|c| c.name.as_str())
                    .collect();
                return Err(Failure::Input(format!(
                    "--cameras: {name} has no camera '{camera}'; its cameras are {} (or none)",
                    known.join(", ")
                )));
            }
        }
    }
    Ok(RunConfig {
        tasks,
        policy,
        checkpoint: mind.checkpoint,
        checkpoint_hash: mind.checkpoint_hash,
        random_init: mind.random_init,
        intervention: mind.intervention,
        remote,
        trials,
        runs,
        seed: args.seed.unwrap_or(0),
        variation: args.variation.clone(),
        max_steps,
        action_mode,
        cameras,
        image_size,
        grasp,
        continue_after_success: args.continue_after_success,
        record,
    })
}

struct MindSettings {
    checkpoint: Option<PathBuf>,
    checkpoint_hash: String,
    random_init: Option<String>,
    intervention: Option<String>,
}

/// Checks the policy and the options that only MinD takes; loads a MinD checkpoint once to
/// refuse a broken one before any episode runs.
fn resolve_mind(args: &RunArgs, policy: &str) -> Result<MindSettings, Failure> {
    use policy::mind::{config::PRESETS, model::Mind, policy::Intervention};
    match policy {
        p if policy::BUILT_IN.contains(&p) || p == "mind" || p == "remote" => {}
        other => {
            return Err(Failure::Input(format!(
                "unknown policy '{other}'; the policies are mind, remote, expert, random, zero"
            )))
        }
    }
    if policy != "mind" {
        let only_mind = [
            (args.checkpoint.is_some(), "--checkpoint"),
            (args.random_init, "--random-init"),
            (args.mind_config.is_some(), "--mind-config"),
            (args.intervention.is_some(), "--intervention"),
        ];
        if let Some((_, flag)) = only_mind.iter().find(|(given, _)| *given) {
            return Err(Failure::Input(format!(
                "{flag}: only --policy mind takes it, not {policy}"
            )));
        }
        return Ok(MindSettings {
            checkpoint: None,
            checkpoint_hash: String::new(),
            random_init: None,
            intervention: None,
        });
    }
    let intervention = match &args.intervention {
        Some(text) => {
            Intervention::parse(text)
                .map_err(|e| Failure::Input(format!("--intervention: {e}")))?;
            Some(text.clone())
        }
        None => None,
    };
    match (&args.checkpoint, args.random_init) {
        (Some(dir), _) => {
            if args.mind_config.is_some() {
                return Err(Failure::Input(
                    "--mind-config: a checkpoint brings its own configuration; it goes with \
                     --random-init only"
                        .into(),
                ));
            }
            let models =
                Mind::load_all(dir).map_err(|e| Failure::Input(format!("--checkpoint: {e}")))?;
            let hash = Mind::checkpoint_hash(dir)
                .map_err(|e| Failure::Input(format!("--checkpoint: {e}")))?;
            Ok(MindSettings {
                checkpoint: Some(dir.clone()),
                checkpoint_hash: hash,
                // Random weights saved as a checkpoint are still random, and results say so.
                random_init: models
                    .iter()
                    .any(|m| m.random_init)
                    .then(|| models[0].config.name.clone()),
                intervention,
            })
        }
        (None, true) => {
            let preset = args
                .mind_config
                .clone()
                .unwrap_or_else(|| "tiny".to_string());
            if !PRESETS.contains(&preset.as_str()) {
                return Err(Failure::Input(format!(
                    "--mind-config '{preset}': the presets are {}",
                    PRESETS.join(", ")
                )));
            }
            tracing::warn!(
                "--random-init: MinD runs with random weights (preset {preset}); its results \
                 measure speed and plumbing, not a trained policy"
            );
            Ok(MindSettings {
                checkpoint: None,
                checkpoint_hash: String::new(),
                random_init: Some(preset),
                intervention,
            })
        }
        (None, false) => {
            // The shipped checkpoint; results record no path (it is the repository's own, found
            // wherever the repository is), only its hash.
            if args.mind_config.is_some() {
                return Err(Failure::Input(
                    "--mind-config: the shipped checkpoint is tiny; --mind-config goes with \
                     --random-init"
                        .into(),
                ));
            }
            let dir = policy::mind::model::shipped_checkpoint();
            let hash = Mind::checkpoint_hash(&dir).map_err(|e| {
                Failure::Input(format!(
                    "--policy mind without --checkpoint runs the shipped checkpoint, which is not \
                     readable here ({e}); this binary looks for it in the repository it was built \
                     from. Pass --checkpoint DIR, or --random-init"
                ))
            })?;
            Mind::load_all(&dir)
                .map_err(|e| Failure::Input(format!("the shipped MinD checkpoint: {e}")))?;
            Ok(MindSettings {
                checkpoint: None,
                checkpoint_hash: hash,
                random_init: None,
                intervention,
            })
        }
    }
}

impl RunConfig {
    /// The policy as results name it: MinD's preset or checkpoint, random weights and the
    /// intervention say so.
    pub fn policy_label(&self) -> String {
        if self.policy != "mind" {
            return self.policy.clone();
        }
        let mut label = match &self.random_init {
            Some(preset) => format!("mind-{preset} (random init)"),
            None if self.checkpoint.is_none() => "mind-tiny (shipped)".to_string(),
            None => "mind".to_string(),
        };
        if let Some(intervention) = &self.intervention {
            label.push_str(&format!(" [{intervention}]"));
        }
        label
    }
}

/// The server settings of `--policy remote`; the options are refused with any other policy.
fn resolve_remote(
    args: &RunArgs,
    policy: &str,
) -> Result<Option<policy::remote::client::RemoteConfig>, Failure> {
    use policy::remote::client::{check_url, RemoteConfig, RemoteKeys};
    if policy != "remote" {
        let only_remote = [
            (args.policy_url.is_some(), "--policy-url"),
            (args.replan_steps.is_some(), "--replan-steps"),
            (args.policy_timeout.is_some(), "--policy-timeout"),
            (args.obs_keys.is_some(), "--obs-keys"),
        ];
        if let Some((_, flag)) = only_remote.iter().find(|(given, _)| *given) {
            return Err(Failure::Input(format!(
                "{flag}: only --policy remote takes it, not {policy}"
            )));
        }
        return Ok(None);
    }
    let url = args.policy_url.clone().ok_or_else(|| {
        Failure::Input("--policy remote needs --policy-url ws://HOST:PORT".into())
    })?;
    check_url(&url).map_err(Failure::Input)?;
    let replan_steps = args.replan_steps.unwrap_or(5);
    if replan_steps == 0 {
        return Err(Failure::Input("--replan-steps must be at least 1".into()));
    }
    let timeout_s = args.policy_timeout.unwrap_or(30.0);
    if !(timeout_s.is_finite() && timeout_s > 0.0) {
        return Err(Failure::Input(format!(
            "--policy-timeout must be a positive number of seconds, got {timeout_s}"
        )));
    }
    let mut keys = RemoteKeys::default();
    if let Some(list) = &args.obs_keys {
        for item in list.split(',').map(str::trim).filter(|i| !i.is_empty()) {
            let (name, key) = item
                .split_once('=')
                .ok_or_else(|| Failure::Input(format!("--obs-keys '{item}': expected NAME=KEY")))?;
            let slot = match name {
                "image" => &mut keys.image,
                "wrist_image" => &mut keys.wrist_image,
                "state" => &mut keys.state,
                "prompt" => &mut keys.prompt,
                other => {
                    return Err(Failure::Input(format!(
                        "--obs-keys: unknown name '{other}'; the names are image, wrist_image, \
                         state, prompt"
                    )))
                }
            };
            *slot = key.to_string();
        }
    }
    Ok(Some(RemoteConfig {
        url,
        replan_steps,
        timeout_s,
        connect_attempts: 3,
        keys,
    }))
}
