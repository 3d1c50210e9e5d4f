//! The typed configuration of an evaluation run: the raw options ([`super::args::RunArgs`])
//! resolved once, every value checked, into the [`RunConfig`] that everything downstream takes
//! (workers, nightly, serve, collect) and that `run.json` records and `--resume` and `merge`
//! compare.

use std::path::PathBuf;

use mind::device::MindDevice;
use policy::remote::client::RemoteConfig;
use policy::ActionMode;
use serde::{Deserialize, Serialize};

pub use super::args::RunArgs;
use crate::failure::Failure;
use crate::perturb::Perturbations;
use crate::render::Appearance;
use crate::sim::GraspMode;

/// The policy of a run, resolved and checked.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "StoredPolicy", into = "StoredPolicy")]
pub enum PolicySpec {
    /// The scripted expert (privileged: it reads the task's plan).
    Expert,
    /// RLBench's random agent in every mode: small Gaussian steps from the episode's seed.
    Random,
    /// Actions drawn uniformly from each mode's whole box, from the episode's seed (gymnasium's
    /// `action_space.sample()`).
    Uniform,
    /// All-zero actions (the gripper closed).
    Zero,
    Mind(MindSpec),
    /// A policy server speaking openpi's protocol.
    Remote(RemoteConfig),
}

/// Which MinD weights a run acts with.
#[derive(Debug, Clone, PartialEq)]
pub struct MindSpec {
    /// `None`: the shipped checkpoint (results record no path, only its hash).
    pub checkpoint: Option<PathBuf>,
    /// The checkpoint's hash (empty for random weights drawn from the seed).
    pub checkpoint_hash: String,
    /// Random weights: the preset they were built from (drawn from the run's base seed when
    /// there is no checkpoint; a saved checkpoint of random weights says so too).
    pub random_init: Option<String>,
    /// The causal intervention, as given to `--intervention` (checked when resolved).
    pub intervention: Option<String>,
    /// Where MinD computes.
    pub device: MindDevice,
}

impl PolicySpec {
    /// The `--policy` value.
    pub fn name(&self) -> &'static str {
        match self {
            PolicySpec::Expert => "expert",
            PolicySpec::Random => "random",
            PolicySpec::Uniform => "uniform",
            PolicySpec::Zero => "zero",
            PolicySpec::Mind(_) => "mind",
            PolicySpec::Remote(_) => "remote",
        }
    }

    /// The policy as results name it: MinD's preset or checkpoint, random weights, the
    /// intervention and a device other than the CPU say so.
    pub fn label(&self) -> String {
        let PolicySpec::Mind(mind) = self else {
            return self.name().to_string();
        };
        let mut label = match &mind.random_init {
            Some(preset) => format!("mind-{preset} (random init)"),
            None if mind.checkpoint.is_none() => "mind-tiny (shipped)".to_string(),
            None => "mind".to_string(),
        };
        if let Some(intervention) = &mind.intervention {
            label.push_str(&format!(" [{intervention}]"));
        }
        // The CPU is the reference device; another one is part of what was measured.
        if mind.device != MindDevice::Cpu {
            label.push_str(&format!(" on {}", mind.device));
        }
        label
    }

    /// The weights' hash that results record (empty for policies without weights).
    pub fn checkpoint_hash(&self) -> &str {
        match self {
            PolicySpec::Mind(mind) => &mind.checkpoint_hash,
            _ => "",
        }
    }
}

/// What makes two runs the same experiment: `--resume` and `merge` require these to be equal,
/// and `harness nightly` re-runs a baseline from it. `run.json` and the committed baselines store
/// it as it serialises (the policy's fields flat beside the others, the layout since the first
/// run folders, so that old folders resume and baselines re-run).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunConfig {
    /// Task names, each checked.
    pub tasks: Vec<String>,
    #[serde(flatten)]
    pub policy: PolicySpec,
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
    /// Run folders and baselines written before appearances existed rendered the legacy look.
    #[serde(default = "appearance_before_it_was_recorded")]
    pub appearance: Appearance,
    /// Visual perturbations (`--perturb`; none in folders from before it).
    #[serde(default, skip_serializing_if = "Perturbations::is_empty")]
    pub perturb: Perturbations,
    pub continue_after_success: bool,
    /// What is recorded of each episode.
    #[serde(default)]
    pub record: Option<Record>,
}

/// A [`PolicySpec`] as `run.json` stores it: the `--policy` name and the fields only MinD or a
/// remote policy fill.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct StoredPolicy {
    policy: String,
    checkpoint: Option<PathBuf>,
    checkpoint_hash: String,
    #[serde(default)]
    random_init: Option<String>,
    #[serde(default)]
    intervention: Option<String>,
    /// MinD's device (runs from before `--device` ran on the CPU).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    device: Option<MindDevice>,
    #[serde(default)]
    remote: Option<RemoteConfig>,
}

impl From<PolicySpec> for StoredPolicy {
    fn from(spec: PolicySpec) -> StoredPolicy {
        let policy = spec.name().to_string();
        let (mind, remote) = match spec {
            PolicySpec::Mind(mind) => (Some(mind), None),
            PolicySpec::Remote(remote) => (None, Some(remote)),
            _ => (None, None),
        };
        StoredPolicy {
            policy,
            checkpoint: mind.as_ref().and_then(|m| m.checkpoint.clone()),
            checkpoint_hash: mind
                .as_ref()
                .map(|m| m.checkpoint_hash.clone())
                .unwrap_or_default(),
            random_init: mind.as_ref().and_then(|m| m.random_init.clone()),
            device: mind.as_ref().map(|m| m.device),
            intervention: mind.and_then(|m| m.intervention),
            remote,
        }
    }
}

impl TryFrom<StoredPolicy> for PolicySpec {
    type Error = String;

    fn try_from(f: StoredPolicy) -> Result<PolicySpec, String> {
        Ok(match f.policy.as_str() {
            "expert" => PolicySpec::Expert,
            "random" => PolicySpec::Random,
            "uniform" => PolicySpec::Uniform,
            "zero" => PolicySpec::Zero,
            "mind" => PolicySpec::Mind(MindSpec {
                checkpoint: f.checkpoint,
                checkpoint_hash: f.checkpoint_hash,
                random_init: f.random_init,
                intervention: f.intervention,
                device: f.device.unwrap_or_default(),
            }),
            "remote" => PolicySpec::Remote(
                f.remote
                    .ok_or("policy \"remote\" without its server settings (\"remote\")")?,
            ),
            other => return Err(format!("unknown policy {other:?}")),
        })
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Record {
    pub mcap: bool,
    pub video: bool,
    /// MinD's features at each HiDiff call ([`results::latents`]), and with `frames` its
    /// single-step latent decoded to images.
    #[serde(default)]
    pub latents: bool,
    #[serde(default)]
    pub latent_frames: bool,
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

/// `--task` values expanded: each a name or a comma-separated list of them; `all`, `rlbench` and
/// `real` name suites; names are checked, and a task named twice runs once.
pub fn expand_tasks(names: &[String]) -> Result<Vec<String>, Failure> {
    if names.is_empty() {
        return Err(Failure::Input(
            "no task given: pass --task NAME (or all, rlbench, real); `harness list` shows the tasks"
                .to_string(),
        ));
    }
    let mut out: Vec<String> = Vec::new();
    let pieces = names
        .iter()
        .flat_map(|list| list.split(',').map(move |name| (list, name.trim())));
    for (list, name) in pieces {
        if name.is_empty() {
            return Err(Failure::Input(format!(
                "--task '{list}': an empty name in the list; give names separated by commas, as \
                 in --task close_box,phone_on_base"
            )));
        }
        let selected: Vec<String> = match name {
            "all" => tasks::all().iter().map(|t| t.name().to_string()).collect(),
            "rlbench" | "real" => tasks::all()
                .iter()
                .filter(|t| t.suite().name() == name)
                .map(|t| t.name().to_string())
                .collect(),
            _ => vec![tasks::lookup(name)
                .map_err(Failure::Input)?
                .name()
                .to_string()],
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

/// A `--cameras` list: comma-separated names, or `none`; each name once, and no more than the
/// renderer draws at once.
pub fn parse_cameras(list: &str) -> Result<Vec<String>, String> {
    let cameras: Vec<String> = match list.trim() {
        "none" | "" => Vec::new(),
        list => list.split(',').map(|c| c.trim().to_string()).collect(),
    };
    for (i, camera) in cameras.iter().enumerate() {
        if cameras[..i].contains(camera) {
            return Err(format!("'{camera}' is listed twice"));
        }
    }
    let most = crate::render::pipelines::MAX_CAMERAS;
    if cameras.len() > most {
        return Err(format!("at most {most} cameras, got {}", cameras.len()));
    }
    Ok(cameras)
}

pub fn parse_grasp(name: &str) -> Result<GraspMode, Failure> {
    GraspMode::parse(name).map_err(|e| Failure::Input(format!("--grasp {name}: {e}")))
}

/// Resolves the experiment's settings (defaults filled, every value checked).
pub fn resolve(args: &RunArgs) -> Result<RunConfig, Failure> {
    let tasks = expand_tasks(&args.tasks)?;
    let policy = resolve_policy(args)?;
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
        .map(|name| {
            parse_action_mode(name)
                .map_err(|e| Failure::Input(format!("--action-mode {name}: {e}")))
        })
        .transpose()?;
    let list = args.cameras.as_deref().unwrap_or("front,wrist");
    let cameras =
        parse_cameras(list).map_err(|e| Failure::Input(format!("--cameras {list}: {e}")))?;
    let image_size = args.image_size.unwrap_or(128);
    if image_size == 0 || image_size > 2048 {
        return Err(Failure::Input(format!(
            "--image-size must be in 1..=2048, got {image_size}"
        )));
    }
    let grasp = parse_grasp(args.grasp.as_deref().unwrap_or("attach"))?;
    let appearance = parse_appearance(args.appearance.as_deref().unwrap_or("rlbench"))?;
    let perturb =
        Perturbations::parse(args.perturb.as_deref().unwrap_or("")).map_err(Failure::Input)?;
    let visual = perturb.factors.iter().filter(|(f, _)| !f.is_physical());
    if visual.count() > 0 && cameras.is_empty() {
        tracing::warn!(
            "--perturb with --cameras none: no camera renders, so the visual factors change nothing"
        );
    }
    if let PolicySpec::Mind(mind) = &policy {
        if mind.checkpoint.is_none()
            && mind.random_init.is_none()
            && appearance != Appearance::Legacy
        {
            tracing::warn!(
                "the shipped mind-tiny was trained on the legacy appearance; with --appearance \
                 {appearance} it sees scenes unlike its training images (--appearance legacy \
                 evaluates it as trained)"
            );
        }
    }
    let record = match args.record.as_deref() {
        None => None,
        Some(list) => {
            let mut r = Record {
                mcap: false,
                video: false,
                latents: false,
                latent_frames: false,
                failures_only: false,
            };
            for item in list.split(',').map(str::trim) {
                match item {
                    "mcap" => r.mcap = true,
                    "video" => r.video = true,
                    "latents" => r.latents = true,
                    "latent-frames" => (r.latents, r.latent_frames) = (true, true),
                    "failures" => r.failures_only = true,
                    other => {
                        return Err(Failure::Input(format!(
                            "--record '{other}': use mcap, video, latents, latent-frames and/or \
                             failures (comma-separated)"
                        )))
                    }
                }
            }
            if !r.mcap && !r.video && !r.latents {
                r.mcap = true;
            }
            if r.latents && !matches!(policy, PolicySpec::Mind(_)) {
                return Err(Failure::Input(format!(
                    "--record latents: the {} policy has no latents to record; only mind does",
                    policy.name()
                )));
            }
            Some(r)
        }
    };
    if record.is_some() && cameras.is_empty() {
        tracing::warn!("--record with --cameras none: the recordings hold no images");
    }
    for name in &tasks {
        let task = tasks::lookup(name).map_err(Failure::Input)?;
        if let Some(v) = &args.variation {
            tasks::find_variation(task.as_ref(), v).map_err(Failure::Input)?;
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
        trials,
        runs,
        seed: args.seed.unwrap_or(0),
        variation: args.variation.clone(),
        max_steps,
        action_mode,
        cameras,
        image_size,
        grasp,
        appearance,
        perturb,
        continue_after_success: args.continue_after_success,
        record,
    })
}

impl RunConfig {
    /// Checks a configuration read back from a file (`run.json`, a baseline) by the rules
    /// [`resolve`] applies to options: a hand-edited or corrupt file is refused here, with the
    /// field at fault, not at the first episode or by an allocation the size of its numbers.
    pub fn check(&self) -> Result<(), String> {
        if self.tasks.is_empty() {
            return Err("tasks is empty".into());
        }
        for (value, what) in [(self.trials, "trials"), (self.runs, "runs")] {
            if value == 0 {
                return Err(format!("{what} must be at least 1"));
            }
        }
        if self.max_steps == Some(0) {
            return Err("max_steps must be at least 1".into());
        }
        if self.image_size == 0 || self.image_size > 2048 {
            return Err(format!(
                "image_size must be in 1..=2048, got {}",
                self.image_size
            ));
        }
        for name in &self.tasks {
            let task = tasks::lookup(name)?;
            if let Some(v) = &self.variation {
                tasks::find_variation(task.as_ref(), v)?;
            }
        }
        super::plan::plan(self, None).map_err(|e| e.to_string())?;
        Ok(())
    }
}

fn appearance_before_it_was_recorded() -> Appearance {
    Appearance::Legacy
}

pub fn parse_appearance(name: &str) -> Result<Appearance, Failure> {
    match name {
        "rlbench" => Ok(Appearance::Rlbench),
        "legacy" => Ok(Appearance::Legacy),
        other => Err(Failure::Input(format!(
            "--appearance '{other}': use rlbench or legacy"
        ))),
    }
}

/// The `--policy` values.
pub const POLICIES: [&str; 6] = ["mind", "remote", "expert", "random", "uniform", "zero"];

/// The policy and the options only it takes (each refused with another policy).
pub fn resolve_policy(args: &RunArgs) -> Result<PolicySpec, Failure> {
    let name = args.policy.as_deref().unwrap_or("expert");
    if !POLICIES.contains(&name) {
        return Err(Failure::Input(format!(
            "--policy {name}: unknown policy '{name}'; the policies are {}",
            POLICIES.join(", ")
        )));
    }
    let only_mind = [
        (args.checkpoint.is_some(), "--checkpoint"),
        (args.random_init, "--random-init"),
        (args.mind_config.is_some(), "--mind-config"),
        (args.intervention.is_some(), "--intervention"),
        (args.device.is_some(), "--device"),
    ];
    let only_remote = [
        (args.policy_url.is_some(), "--policy-url"),
        (args.replan_steps.is_some(), "--replan-steps"),
        (args.policy_timeout.is_some(), "--policy-timeout"),
        (args.obs_keys.is_some(), "--obs-keys"),
    ];
    let refuse = |owner: &str, flags: &[(bool, &str)]| match flags.iter().find(|(given, _)| *given)
    {
        Some((_, flag)) => Err(Failure::Input(format!(
            "{flag}: only --policy {owner} takes it, not {name}"
        ))),
        None => Ok(()),
    };
    if name != "mind" {
        refuse("mind", &only_mind)?;
    }
    if name != "remote" {
        refuse("remote", &only_remote)?;
    }
    match name {
        "expert" => Ok(PolicySpec::Expert),
        "random" => Ok(PolicySpec::Random),
        "uniform" => Ok(PolicySpec::Uniform),
        "zero" => Ok(PolicySpec::Zero),
        "mind" => resolve_mind(args).map(PolicySpec::Mind),
        _ => resolve_remote(args).map(PolicySpec::Remote),
    }
}

/// Checks the policy and the options that only MinD takes; loads a MinD checkpoint once to
/// refuse a broken one before any episode runs.
fn resolve_mind(args: &RunArgs) -> Result<MindSpec, Failure> {
    use mind::{config::PRESETS, model::Mind, policy::Intervention};
    let intervention = match &args.intervention {
        Some(text) => {
            Intervention::parse(text)
                .map_err(|e| Failure::Input(format!("--intervention: {e}")))?;
            Some(text.clone())
        }
        None => None,
    };
    let device = args.device.unwrap_or_default();
    device.open().map_err(|e| Failure::Input(e.to_string()))?;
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
            Ok(MindSpec {
                checkpoint: Some(dir.clone()),
                checkpoint_hash: hash,
                // Random weights saved as a checkpoint are still random, and results say so.
                random_init: models
                    .iter()
                    .any(|m| m.random_init)
                    .then(|| models[0].config.name.clone()),
                intervention,
                device,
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
            Ok(MindSpec {
                checkpoint: None,
                checkpoint_hash: String::new(),
                random_init: Some(preset),
                intervention,
                device,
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
            let dir = mind::model::shipped_checkpoint();
            let hash = Mind::checkpoint_hash(&dir).map_err(|e| {
                Failure::Input(format!(
                    "--policy mind without --checkpoint runs the shipped checkpoint, which is not \
                     readable here ({e}); this binary looks for it in the repository it was built \
                     from. Pass --checkpoint DIR, or --random-init"
                ))
            })?;
            Mind::load_all(&dir)
                .map_err(|e| Failure::Input(format!("the shipped MinD checkpoint: {e}")))?;
            Ok(MindSpec {
                checkpoint: None,
                checkpoint_hash: hash,
                random_init: None,
                intervention,
                device,
            })
        }
    }
}

/// The server settings of `--policy remote`; the options are refused with any other policy.
fn resolve_remote(args: &RunArgs) -> Result<RemoteConfig, Failure> {
    use policy::remote::client::{check_url, RemoteKeys};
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
    Ok(RemoteConfig {
        url,
        replan_steps,
        timeout_s,
        connect_attempts: 3,
        keys,
    })
}

#[cfg(test)]
#[path = "config_tests.rs"]
mod tests;
