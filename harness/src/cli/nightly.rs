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
use crate::run::output::{Adapter, RunFile};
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
    /// The CPU and the renderer's adapter it was made on (absent in baselines written before
    /// 2026-12-23): nightly notes where this run's differ.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub made_on: Option<MadeOn>,
    pub episodes: Vec<EpisodeRecord>,
}

/// What, beyond the settings, can change the outcomes of a policy that reads images: the CPU
/// (MinD's CPU kernels and a software rasteriser's code follow it) and the adapter that renders.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MadeOn {
    pub cpu_model: String,
    /// `None` when the run rendered nothing (the expert's).
    pub adapter: Option<Adapter>,
}

impl MadeOn {
    fn of(run: &RunFile) -> MadeOn {
        MadeOn {
            cpu_model: run.machine.cpu_model.clone(),
            adapter: run.adapter.clone(),
        }
    }
}

/// Where this run and the baseline were made differently in a way that can change an
/// image-reading policy's outcomes without any regression (README, Hardening: determinism across
/// CPUs). The verdict stands; these qualify it.
pub fn setting_notes(baseline: Option<&MadeOn>, now: &MadeOn, mind_on_cpu: bool) -> Vec<String> {
    let mut notes = Vec::new();
    let Some(base) = baseline else {
        if now.adapter.is_some() || mind_on_cpu {
            notes.push(
                "the baseline does not record the CPU and adapter it was made on (written before \
                 they were recorded); `harness nightly --update` records them"
                    .to_string(),
            );
        }
        return notes;
    };
    let other_cpu = base.cpu_model != now.cpu_model;
    let describe = |a: &Adapter| format!("{} ({}, {})", a.name, a.backend, a.driver);
    if let (Some(b), Some(n)) = (&base.adapter, &now.adapter) {
        let capped = |a: &Adapter| a.portable_across_cpus == Some(true);
        if (&b.name, &b.backend, &b.driver) != (&n.name, &n.backend, &n.driver) {
            notes.push(format!(
                "this run rendered on {}, the baseline on {}: the images differ, so a policy \
                 that reads them can change outcomes without a regression",
                describe(n),
                describe(b)
            ));
        } else if other_cpu && n.device_type == "Cpu" && !(capped(b) && capped(n)) {
            notes.push(format!(
                "the baseline was rendered on {:?}, this run on {:?}, by a software adapter \
                 whose code follows the CPU: single pixels can differ by a level; with \
                 GALLIUM_OVERRIDE_CPU_CAPS=sse4.1 set for both the baseline and the nightly, \
                 they render the same on any x86-64 CPU",
                base.cpu_model, now.cpu_model
            ));
        }
    }
    if mind_on_cpu && other_cpu {
        notes.push(format!(
            "the baseline was made on {:?}, this run on {:?}: MinD's CPU kernels pick their \
             vector code at run time, so an action can differ in the fourth decimal (in the \
             episodes measured, no outcome changed)",
            base.cpu_model, now.cpu_model
        ));
    }
    notes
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
            made_on: Some(MadeOn::of(&file)),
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
    let mut comparison = compare(
        &base,
        &current,
        CompareOptions {
            alpha: args.alpha,
            fps_tolerance: args.fps_tolerance,
        },
    )
    .map_err(|e| Failure::Input(format!("{} vs the new run: {e}", args.baseline.display())))?;
    let mind_on_cpu = matches!(&baseline.config.policy,
        PolicySpec::Mind(spec) if spec.device == mind::device::MindDevice::Cpu);
    comparison.notes = setting_notes(
        baseline.made_on.as_ref(),
        &MadeOn::of(&crate::run::output::load(&out)?),
        mind_on_cpu,
    );
    write(
        &out.join("comparison.json"),
        &(serde_json::to_string_pretty(&comparison).expect("serialisable") + "\n"),
    )?;
    let markdown = comparison.to_table(true);
    write(&out.join("comparison.md"), &markdown)?;
    print!("{markdown}");
    Ok(comparison.regression)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn made_on(cpu: &str, adapter: Option<(&str, Option<bool>)>) -> MadeOn {
        MadeOn {
            cpu_model: cpu.into(),
            adapter: adapter.map(|(name, portable)| Adapter {
                name: name.into(),
                backend: "Gl".into(),
                device_type: if name == "H100" { "DiscreteGpu" } else { "Cpu" }.into(),
                driver: "Mesa 22.3.6".into(),
                portable_across_cpus: portable,
            }),
        }
    }

    #[test]
    fn notes_say_what_differs_from_where_the_baseline_was_made() {
        let llvmpipe = Some(("llvmpipe", Some(false)));
        let here = made_on("AMD EPYC", llvmpipe);
        assert!(setting_notes(Some(&here), &here, true).is_empty());
        // The expert renders nothing: another CPU changes none of its outcomes.
        let expert = made_on("AMD EPYC", None);
        assert!(setting_notes(Some(&expert), &made_on("Intel Xeon", None), false).is_empty());
        assert!(setting_notes(None, &expert, false).is_empty());

        let unrecorded = setting_notes(None, &here, true);
        assert_eq!(unrecorded.len(), 1);
        assert!(unrecorded[0].contains("--update"), "{unrecorded:?}");

        let gpu = setting_notes(
            Some(&here),
            &made_on("AMD EPYC", Some(("H100", None))),
            false,
        );
        assert_eq!(gpu.len(), 1);
        assert!(
            gpu[0].contains("H100") && gpu[0].contains("llvmpipe"),
            "{gpu:?}"
        );

        let other_cpu = made_on("Intel Xeon", llvmpipe);
        let notes = setting_notes(Some(&here), &other_cpu, true);
        assert_eq!(notes.len(), 2, "{notes:?}");
        assert!(notes[0].contains("GALLIUM_OVERRIDE_CPU_CAPS"), "{notes:?}");
        assert!(notes[1].contains("MinD"), "{notes:?}");

        // Mesa capped on both sides: the renders do not follow the CPU, MinD's kernels still do.
        let capped = Some(("llvmpipe", Some(true)));
        let notes = setting_notes(
            Some(&made_on("AMD EPYC", capped)),
            &made_on("Intel Xeon", capped),
            true,
        );
        assert_eq!(notes.len(), 1, "{notes:?}");
        assert!(notes[0].contains("MinD"), "{notes:?}");
        assert!(setting_notes(
            Some(&made_on("AMD EPYC", capped)),
            &made_on("Intel Xeon", capped),
            false
        )
        .is_empty());
    }
}
