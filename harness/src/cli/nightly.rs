//! `harness nightly`: the regression job. It runs the experiment a committed baseline
//! (`results/baselines/NAME.json`) records, with the same settings and seeds, compares the new run
//! to it (`harness compare`'s tests: McNemar on the paired seeds, Holm across tasks, speed within a
//! tolerance), and writes the comparison (JSON and Markdown) and a Bencher Metric Format file for
//! dashboards into the run folder. Exit 1 on a regression. `--update` writes the baseline from the
//! run instead.

use std::path::{Path, PathBuf};

use clap::Args;
use results::compare::{compare, CompareOptions};
use results::{EpisodeRecord, Summary};
use serde::{Deserialize, Serialize};

use crate::failure::Failure;
use crate::run::args::RunArgs;
use crate::run::config::{PolicySpec, RunConfig};
use crate::run::Evaluation;

pub const BASELINE_FORMAT: &str = "harness-baseline/1";

/// A committed baseline: the run's settings, how it was produced, and every episode.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Baseline {
    pub format: String,
    /// The command that produced it, and where (machine, commit).
    pub produced_by: String,
    pub git_commit: String,
    pub config: RunConfig,
    pub episodes: Vec<EpisodeRecord>,
}

#[derive(Debug, Args)]
pub struct NightlyArgs {
    /// Tasks: all, rlbench, real, or task names separated by commas (the baseline must cover
    /// them).
    #[arg(long, default_value = "all")]
    pub suite: String,
    /// The baseline file.
    #[arg(long, value_name = "FILE")]
    pub baseline: PathBuf,
    /// Where the run, the comparison and the dashboard file go [default: runs/nightly-<utc>].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Family-wise significance level of the success tests (McNemar on the paired seeds, Holm
    /// across tasks).
    #[arg(long, default_value_t = 0.05)]
    pub alpha: f64,
    /// The relative drop of median loop FPS (or rise of policy milliseconds per action) taken as a
    /// speed regression.
    #[arg(long, default_value_t = 0.2)]
    pub fps_tolerance: f64,
    /// Episodes in parallel [default: the cores].
    #[arg(long)]
    pub workers: Option<usize>,
    /// Write (or overwrite) the baseline from this run instead of comparing; the experiment is
    /// `--policy` (default expert) over `--suite` with 25 trials.
    #[arg(long)]
    pub update: bool,
    /// With --update: the policy of the new baseline.
    #[arg(long, default_value = "expert")]
    pub policy: String,
    /// With --update and --policy mind: the checkpoint [default: the shipped one].
    #[arg(long, value_name = "DIR", requires = "update")]
    pub checkpoint: Option<PathBuf>,
    /// With --update: trials per task.
    #[arg(long, default_value_t = 25)]
    pub trials: usize,
    /// With --update: the look the cameras render, rlbench or legacy [default: rlbench]. The
    /// shipped mind-tiny was trained on legacy, so its baseline is written with legacy.
    #[arg(long, value_name = "NAME", requires = "update")]
    pub appearance: Option<String>,
}

fn read_baseline(path: &Path) -> Result<Baseline, Failure> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        Failure::Input(format!(
            "--baseline {}: {e} (write one with `harness nightly --update --baseline FILE`)",
            path.display()
        ))
    })?;
    let baseline: Baseline = serde_json::from_str(&text)
        .map_err(|e| Failure::Input(format!("--baseline {}: {e}", path.display())))?;
    if baseline.format != BASELINE_FORMAT {
        return Err(Failure::Input(format!(
            "--baseline {}: format {:?}, expected {BASELINE_FORMAT:?}",
            path.display(),
            baseline.format
        )));
    }
    baseline
        .config
        .check()
        .map_err(|e| Failure::Input(format!("--baseline {}: {e}", path.display())))?;
    Ok(baseline)
}

/// Bencher Metric Format: per task (and `overall`), the success rate with its Wilson bounds and the
/// median loop FPS.
pub fn bmf(summary: &Summary) -> serde_json::Value {
    let mut out = serde_json::Map::new();
    for row in &summary.rows {
        let name = if row.variation.is_empty() || row.variation == "0" {
            row.task.clone()
        } else {
            format!("{}/{}", row.task, row.variation)
        };
        let mut measures = serde_json::Map::new();
        measures.insert(
            "success_rate".into(),
            serde_json::json!({"value": row.rate, "lower_value": row.ci95_low, "upper_value": row.ci95_high}),
        );
        if row.median_control_hz.is_finite() {
            measures.insert(
                "fps".into(),
                serde_json::json!({"value": row.median_control_hz}),
            );
        }
        out.insert(name, serde_json::Value::Object(measures));
    }
    serde_json::Value::Object(out)
}

fn write(path: &Path, text: &str) -> Result<(), Failure> {
    std::fs::write(path, text).map_err(|e| Failure::io(&path, e))
}

/// A baseline of a MinD checkpoint compares only against the same weights: other weights are a
/// different policy, for which the baseline has to be rewritten, not a regression.
fn check_same_weights(config: &RunConfig, baseline: &Path) -> Result<(), Failure> {
    let PolicySpec::Mind(spec) = &config.policy else {
        return Ok(());
    };
    // Random weights drawn from the seed (no checkpoint) need no check.
    if spec.checkpoint.is_none() && spec.random_init.is_some() {
        return Ok(());
    }
    let dir = spec
        .checkpoint
        .clone()
        .unwrap_or_else(mind::model::shipped_checkpoint);
    let hash = mind::model::Mind::checkpoint_hash(&dir)
        .map_err(|e| Failure::Input(format!("--baseline {}: {e}", baseline.display())))?;
    if hash != spec.checkpoint_hash {
        return Err(Failure::Input(format!(
            "--baseline {} was made with MinD weights {}, but {} now holds {}; rewrite it with \
             `harness nightly --update --policy mind --baseline {}`",
            baseline.display(),
            &spec.checkpoint_hash[..spec.checkpoint_hash.len().min(12)],
            dir.display(),
            &hash[..12],
            baseline.display()
        )));
    }
    Ok(())
}

/// Whether a regression was found (the caller exits 1).
pub fn nightly(args: NightlyArgs) -> Result<bool, Failure> {
    let tasks = crate::run::config::expand_tasks(std::slice::from_ref(&args.suite))?;
    let out = args.out.clone().unwrap_or_else(|| {
        PathBuf::from("runs").join(format!("nightly-{}", crate::run::output::utc_now().0))
    });
    let baseline = if args.update {
        None
    } else {
        Some(read_baseline(&args.baseline)?)
    };
    let workers = crate::run::worker_count(args.workers)?;
    // The baseline's own experiment, restricted to the suite's tasks: its typed configuration,
    // not a command line rebuilt from it.
    let config = match &baseline {
        Some(b) => {
            let missing: Vec<&String> = tasks
                .iter()
                .filter(|t| !b.config.tasks.contains(t))
                .collect();
            if !missing.is_empty() {
                return Err(Failure::Input(format!(
                    "--baseline {} has no episodes of {missing:?}; its tasks are {:?}",
                    args.baseline.display(),
                    b.config.tasks
                )));
            }
            check_same_weights(&b.config, &args.baseline)?;
            RunConfig {
                tasks: tasks.clone(),
                ..b.config.clone()
            }
        }
        None => crate::run::config::resolve(&RunArgs {
            tasks: tasks.clone(),
            policy: Some(args.policy.clone()),
            checkpoint: args.checkpoint.clone(),
            trials: Some(args.trials),
            appearance: args.appearance.clone(),
            ..RunArgs::default()
        })?,
    };
    let outcome = crate::run::execute(&Evaluation::new(config, out.clone(), workers)?)?;
    println!("{}", outcome.summary.to_table());
    let current = outcome.records;
    let summary = outcome.summary;
    write(
        &out.join("bmf.json"),
        &(serde_json::to_string_pretty(&bmf(&summary)).expect("serialisable") + "\n"),
    )?;
    let Some(baseline) = baseline else {
        let file = crate::run::output::load(&out)?;
        let command: Vec<String> = std::env::args().collect();
        let new = Baseline {
            format: BASELINE_FORMAT.into(),
            produced_by: format!("{} (on {})", command.join(" "), file.machine.cpu_model),
            git_commit: file.git_commit,
            config: file.config,
            episodes: {
                let mut e = current;
                e.sort_by_key(|r| r.key());
                e
            },
        };
        write(
            &args.baseline,
            &(serde_json::to_string_pretty(&new).expect("serialisable") + "\n"),
        )?;
        println!("baseline written to {}", args.baseline.display());
        return Ok(false);
    };
    let base: Vec<EpisodeRecord> = baseline
        .episodes
        .into_iter()
        .filter(|e| tasks.contains(&e.task))
        .collect();
    let comparison = compare(
        &base,
        &current,
        CompareOptions {
            alpha: args.alpha,
            fps_tolerance: args.fps_tolerance,
        },
    )
    .map_err(|e| Failure::Input(format!("{} vs the new run: {e}", args.baseline.display())))?;
    write(
        &out.join("comparison.json"),
        &(serde_json::to_string_pretty(&comparison).expect("serialisable") + "\n"),
    )?;
    let markdown = comparison.to_table(true);
    write(&out.join("comparison.md"), &markdown)?;
    print!("{markdown}");
    Ok(comparison.regression)
}
