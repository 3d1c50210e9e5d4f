//! `harness replay FILE.mcap [--verify]`: what a recording holds, and with `--verify` the episode
//! re-run from its recorded task, seed and actions, checking the world's state hash after every
//! action against the recorded one (bit-identical physics or a clear report of the first step that
//! differs).

use std::path::PathBuf;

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

pub fn replay(args: ReplayArgs) -> Result<(), Failure> {
    let bytes = std::fs::read(&args.file)
        .map_err(|e| Failure::Input(format!("cannot read {}: {e}", args.file.display())))?;
    let recorded = results::mcap_log::read(&bytes)
        .map_err(|e| Failure::Input(format!("{}: {e}", args.file.display())))?;
    let meta = &recorded.metadata;
    let get = |key: &str| {
        meta.get(key).cloned().ok_or_else(|| {
            Failure::Input(format!(
                "{}: the episode metadata lacks '{key}'",
                args.file.display()
            ))
        })
    };
    println!(
        "{}: {} variation {} seed {}, policy {}, {} actions ({}), success {}",
        args.file.display(),
        get("task")?,
        get("variation")?,
        get("seed")?,
        get("policy")?,
        recorded.actions.len(),
        get("action_mode")?,
        get("success_once")?
    );
    for (topic, n) in &recorded.counts {
        println!("  {topic}: {n} messages");
    }
    if !args.verify {
        return Ok(());
    }
    let task = crate::cli::list::find_task(&get("task")?)?;
    let number = |key: &str| -> Result<u64, Failure> {
        get(key)?
            .parse()
            .map_err(|_| Failure::Input(format!("metadata '{key}' is not a number")))
    };
    let variation = number("variation")? as usize;
    let seed = number("seed")?;
    let mode = crate::run::config::parse_action_mode(&get("action_mode")?)?;
    // An unknown grasp name is taken as RLBench's (recordings older than the grasp key had only it).
    let grasp = GraspMode::parse(&get("grasp")?).unwrap_or(GraspMode::Attach);
    if recorded.state_hashes.len() != recorded.actions.len() {
        return Err(Failure::Input(format!(
            "{}: {} actions but {} state hashes",
            args.file.display(),
            recorded.actions.len(),
            recorded.state_hashes.len()
        )));
    }
    // Physical perturbations change the world the actions act on (recordings older than the key
    // had none).
    let perturbation = meta.get("perturbation").map_or("", String::as_str);
    let perturbations = crate::perturb::Perturbations::parse(perturbation)
        .map_err(|e| Failure::Input(format!("{}: metadata {e}", args.file.display())))?;
    let config = EpisodeConfig {
        sim: SimConfig {
            grasp,
            ..SimConfig::default()
        },
        max_steps: usize::MAX,
        perturbations,
        ..EpisodeConfig::for_task(task.as_ref(), Some(mode))
    };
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
