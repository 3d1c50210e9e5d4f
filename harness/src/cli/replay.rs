//! `harness replay FILE.mcap [--verify]`: what a recording holds, and with `--verify` the episode
//! re-run from its recorded task, seed and actions, checking the world's state hash after every
//! action against the recorded one (bit-identical physics or a clear report of the first step that
//! differs).

use std::path::{Path, PathBuf};

use clap::Args;

use crate::engine::{Env, EnvError, EpisodeConfig};
use crate::failure::Failure;
use crate::sim::{GraspMode, SimConfig};

#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// An episode recorded with `--record mcap`.
    pub file: PathBuf,
    /// Re-run the episode and compare the state hash after every action.
    #[arg(long)]
    pub verify: bool,
}

/// A recording read and checked, ready to re-run.
pub struct Replay {
    pub recorded: results::mcap_log::Recorded,
    pub task: Box<dyn tasks::Task>,
    pub variation: usize,
    pub seed: u64,
    pub config: EpisodeConfig,
}

/// Reads `file` and checks that it can be re-run: its metadata names a task, variation, seed,
/// action mode and perturbation this harness knows, and every action has its state hash. Every
/// error names the file.
pub fn load(file: &Path) -> Result<Replay, Failure> {
    let bad = |why: String| Failure::Input(format!("{}: {why}", file.display()));
    let bytes = std::fs::read(file)
        .map_err(|e| Failure::Input(format!("cannot read {}: {e}", file.display())))?;
    let recorded = results::mcap_log::read(&bytes).map_err(|e| bad(e.to_string()))?;
    let meta = &recorded.metadata;
    let get = |key: &str| {
        meta.get(key)
            .cloned()
            .ok_or_else(|| bad(format!("the episode metadata lacks '{key}'")))
    };
    // What `replay` prints of every recording.
    for key in ["policy", "success_once"] {
        get(key)?;
    }
    let task = crate::cli::list::find_task(&get("task")?).map_err(|e| bad(e.to_string()))?;
    let number = |key: &str| -> Result<u64, Failure> {
        get(key)?
            .parse()
            .map_err(|_| bad(format!("metadata '{key}' is not a number")))
    };
    let variation = number("variation")? as usize;
    if variation >= task.variations() {
        return Err(bad(format!(
            "metadata variation {variation}: {} has {} variation(s)",
            task.name(),
            task.variations()
        )));
    }
    let seed = number("seed")?;
    let mode = crate::run::config::parse_action_mode(&get("action_mode")?)
        .map_err(|e| bad(format!("metadata: {e}")))?;
    // An unknown grasp name is taken as RLBench's (recordings older than the grasp key had only it).
    let grasp = GraspMode::parse(&get("grasp")?).unwrap_or(GraspMode::Attach);
    if recorded.state_hashes.len() != recorded.actions.len() {
        return Err(bad(format!(
            "{} actions but {} state hashes",
            recorded.actions.len(),
            recorded.state_hashes.len()
        )));
    }
    if let Some(i) = recorded.actions.iter().position(|a| a.len() != mode.dim()) {
        return Err(bad(format!(
            "action {} has {} values; {} takes {}",
            i + 1,
            recorded.actions[i].len(),
            mode.name(),
            mode.dim()
        )));
    }
    // Physical perturbations change the world the actions act on (recordings older than the key
    // had none).
    let perturbation = meta.get("perturbation").map_or("", String::as_str);
    let perturbations = crate::perturb::Perturbations::parse(perturbation)
        .map_err(|e| bad(format!("metadata {e}")))?;
    let config = EpisodeConfig {
        sim: SimConfig {
            grasp,
            ..SimConfig::default()
        },
        max_steps: usize::MAX,
        perturbations,
        ..EpisodeConfig::for_task(task.as_ref(), Some(mode))
    };
    Ok(Replay {
        recorded,
        task,
        variation,
        seed,
        config,
    })
}

pub fn replay(args: ReplayArgs) -> Result<(), Failure> {
    let Replay {
        recorded,
        task,
        variation,
        seed,
        config,
    } = load(&args.file)?;
    let meta = &recorded.metadata;
    let get = |key: &str| meta.get(key).map_or("?", String::as_str);
    println!(
        "{}: {} variation {} seed {}, policy {}, {} actions ({}), success {}",
        args.file.display(),
        task.name(),
        variation,
        seed,
        get("policy"),
        recorded.actions.len(),
        get("action_mode"),
        get("success_once")
    );
    for (topic, n) in &recorded.counts {
        println!("  {topic}: {n} messages");
    }
    if !args.verify {
        return Ok(());
    }
    let mut env = Env::new(config, None);
    env.reset(task.as_ref(), variation, seed)
        .map_err(|e| match e {
            EnvError::Task(m) => Failure::Input(m),
            e => Failure::Negative(format!("the episode does not start: {e}")),
        })?;
    for (i, (action, want)) in recorded
        .actions
        .iter()
        .zip(&recorded.state_hashes)
        .enumerate()
    {
        env.step(action)
            .map_err(|e| Failure::Negative(format!("step {}: {e}", i + 1)))?;
        let got = env.world().expect("the episode is running").state_hash();
        if got != *want {
            return Err(Failure::Negative(format!(
                "step {}: state hash {got:016x}, the recording has {want:016x}: the replay \
                 diverged (a different harness version, build or platform?)",
                i + 1
            )));
        }
    }
    println!(
        "verified: {} steps reproduce the recorded state hashes bit for bit",
        recorded.actions.len()
    );
    Ok(())
}
