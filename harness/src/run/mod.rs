//! Evaluation runs: a policy over seeded episodes of tasks, with workers, results written as they
//! finish, resuming, shards and merging. [`execute`] runs an [`Evaluation`]; `harness run` and
//! `harness nightly` are its clients.
//!
//! - [`args`]: the raw options and the TOML file; [`config`]: the typed [`config::RunConfig`]
//!   they resolve into;
//! - [`plan`]: the episodes and their seeds;
//! - [`output`]: the run folder and `run.json`;
//! - [`policies`]: the policy instances workers act with (MinD built from its settings);
//! - [`workers`]: episodes in parallel, each worker with its own world, renderer and policy;
//! - [`merge`]: `harness merge`.

pub mod args;
pub mod config;
pub mod merge;
pub mod output;
pub mod plan;
pub mod policies;
pub mod scheduler;
pub mod workers;

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use results::{EpisodeKey, EpisodeRecord, Summary};

use crate::failure::Failure;
use config::{RunConfig, Shard};
use plan::PlannedEpisode;

/// `--workers`: at least 1; by default one per core.
pub fn worker_count(requested: Option<usize>) -> Result<usize, Failure> {
    match requested {
        Some(0) => Err(Failure::Input("--workers must be at least 1".into())),
        Some(n) => Ok(n),
        None => Ok(std::thread::available_parallelism().map_or(1, |n| n.get())),
    }
}

/// An evaluation ready to run: the experiment, the slice of it, where it goes, what is done.
#[derive(Debug, Clone)]
pub struct Evaluation {
    pub config: RunConfig,
    pub shard: Option<Shard>,
    /// The run folder (created, empty or resumed).
    pub out: PathBuf,
    pub workers: usize,
    /// Episodes already finished there (`--resume`).
    pub done: Vec<EpisodeRecord>,
    pub started_utc: String,
    /// Whether [`Evaluation::new`] created `out`: a run refused before its first episode removes
    /// the folder again, so that it leaves nothing behind.
    created_out: bool,
}

impl Evaluation {
    /// A new run of `config` in the fresh folder `out` (created here).
    pub fn new(config: RunConfig, out: PathBuf, workers: usize) -> Result<Evaluation, Failure> {
        let created_out = !out.exists();
        output::create(&out)?;
        Ok(Evaluation {
            config,
            shard: None,
            out,
            workers,
            done: Vec::new(),
            started_utc: output::utc_now().1,
            created_out,
        })
    }

    /// The interrupted run in `dir`, with its own settings.
    pub fn resume(dir: &Path, workers: usize) -> Result<Evaluation, Failure> {
        let file = output::load(dir)?;
        Ok(Evaluation {
            done: read_finished(dir)?,
            config: file.config,
            shard: file.shard,
            out: dir.to_path_buf(),
            workers,
            started_utc: file.started_utc,
            created_out: false,
        })
    }
}

/// What a finished evaluation produced (all of it is already in its folder).
#[derive(Debug, Clone)]
pub struct Outcome {
    /// Every episode of the run (the earlier ones included), in plan order.
    pub records: Vec<EpisodeRecord>,
    pub summary: Summary,
    /// Episodes run now, and the wall seconds they took.
    pub ran: usize,
    pub wall_seconds: f64,
}

/// The evaluation's planned episodes and those of them still to run; a finished record the plan
/// does not hold (a folder edited by hand, or another run's) is an input error.
pub fn pending(eval: &Evaluation) -> Result<(Vec<PlannedEpisode>, Vec<PlannedEpisode>), Failure> {
    let planned = plan::plan(&eval.config, eval.shard)?;
    let planned_keys: HashSet<&EpisodeKey> = planned.iter().map(|p| &p.key).collect();
    if let Some(stray) = eval.done.iter().find(|r| !planned_keys.contains(&r.key())) {
        return Err(Failure::Input(format!(
            "{}: episodes.csv holds {} run {} trial {}, which this run's settings do not plan; \
             the folder was changed by hand or belongs to another run",
            eval.out.display(),
            stray.task,
            stray.run,
            stray.trial
        )));
    }
    let finished: HashSet<EpisodeKey> = eval.done.iter().map(|r| r.key()).collect();
    let todo = planned
        .iter()
        .filter(|p| !finished.contains(&p.key))
        .cloned()
        .collect();
    Ok((planned, todo))
}

/// Runs (or finishes) an evaluation: every planned episode is run and written as it finishes,
/// then the summary. A planned episode left without a record is an error, never silence.
pub fn execute(eval: &Evaluation) -> Result<Outcome, Failure> {
    let (config, out) = (&eval.config, &eval.out);
    let checked = pending(eval).and_then(|(planned, todo)| {
        let reads_images = workers::preflight(config, &planned)?;
        let rendering = workers::renders(config, reads_images);
        let adapter = workers::probe_renderer(rendering)?;
        Ok((planned, todo, rendering, adapter))
    });
    let (planned, todo, rendering, adapter) = match checked {
        Ok(checked) => checked,
        Err(refused) => {
            if eval.created_out {
                // Empty still: remove_dir leaves a folder that holds anything.
                let _ = std::fs::remove_dir(out);
            }
            return Err(refused);
        }
    };
    let run_file = output::RunFile {
        format: output::FORMAT.to_string(),
        config: config.clone(),
        shard: eval.shard,
        workers: eval.workers,
        started_utc: eval.started_utc.clone(),
        versions: output::versions(),
        git_commit: output::git_commit(),
        adapter,
        machine: output::machine(),
        merged_from: Vec::new(),
    };
    output::write_json(&out.join("run.json"), &run_file)?;
    let _signals = crate::interrupt::on_signals_stop_the_run();
    let began = std::time::Instant::now();
    let fresh = workers::run_all(config, rendering, &todo, eval.workers, out, &eval.done)?;
    let wall_seconds = began.elapsed().as_secs_f64();
    let ran = fresh.len();
    let mut records = eval.done.clone();
    records.extend(fresh);
    check_complete(&planned, &records)?;
    let records = in_plan_order(records, &planned);
    let summary = write_summary(out, &records)?;
    Ok(Outcome {
        records,
        summary,
        ran,
        wall_seconds,
    })
}

/// Every planned episode has exactly one record.
pub fn check_complete(
    planned: &[PlannedEpisode],
    records: &[EpisodeRecord],
) -> Result<(), Failure> {
    let have: HashSet<EpisodeKey> = records.iter().map(|r| r.key()).collect();
    let missing: Vec<&PlannedEpisode> = planned.iter().filter(|p| !have.contains(&p.key)).collect();
    match missing.first() {
        None => Ok(()),
        Some(first) => Err(Failure::Negative(format!(
            "{} of {} planned episodes have no record (the first: {} run {} trial {}); the \
             finished ones are written, finish the rest with --resume",
            missing.len(),
            planned.len(),
            first.key.task,
            first.key.run,
            first.key.trial
        ))),
    }
}

/// The finished episodes of a run folder, dropping a last line a kill cut short.
pub fn read_finished(dir: &Path) -> Result<Vec<EpisodeRecord>, Failure> {
    let path = dir.join("episodes.csv");
    if !path.exists() {
        return Ok(Vec::new());
    }
    let (records, truncated) = results::episodes_csv::read(&path).map_err(crate::failure::input)?;
    if truncated {
        tracing::warn!(
            "{}: dropping a last line cut short (the run was killed while writing it)",
            path.display()
        );
        results::episodes_csv::rewrite(&path, &records)
            .map_err(|e| Failure::Io(format!("cannot write {e}")))?;
    }
    // A duplicated key means the file was edited or two runs wrote to it.
    let mut seen = HashSet::new();
    if let Some(dup) = records.iter().find(|r| !seen.insert(r.key())) {
        return Err(Failure::Input(format!(
            "{}: {} run {} trial {} appears twice",
            path.display(),
            dup.task,
            dup.run,
            dup.trial
        )));
    }
    Ok(records)
}

/// Records sorted in the plan's canonical order.
pub fn in_plan_order(
    mut records: Vec<EpisodeRecord>,
    planned: &[PlannedEpisode],
) -> Vec<EpisodeRecord> {
    let index: std::collections::HashMap<&EpisodeKey, usize> = planned
        .iter()
        .enumerate()
        .map(|(i, p)| (&p.key, i))
        .collect();
    records.sort_by_key(|r| index.get(&r.key()).copied().unwrap_or(usize::MAX));
    records
}

pub fn write_summary(dir: &Path, records: &[EpisodeRecord]) -> Result<Summary, Failure> {
    let summary = Summary::of(records);
    output::write_json(&dir.join("summary.json"), &summary)?;
    let path: PathBuf = dir.join("summary.csv");
    std::fs::write(&path, summary.to_csv()).map_err(|e| Failure::io(&path, e))?;
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run::config::{resolve, RunArgs};

    #[test]
    fn a_planned_episode_without_a_record_fails_the_run() {
        let config = resolve(&RunArgs {
            tasks: vec!["close_box".into()],
            trials: Some(3),
            ..RunArgs::default()
        })
        .unwrap();
        let planned = plan::plan(&config, None).unwrap();
        let record = |p: &PlannedEpisode| workers::not_run(&config, p, "test");
        let all: Vec<EpisodeRecord> = planned.iter().map(record).collect();
        assert!(check_complete(&planned, &all).is_ok());
        let error = check_complete(&planned, &all[..2]).unwrap_err();
        assert_eq!(error.exit_code(), 1);
        let message = error.to_string();
        assert!(
            message.contains("1 of 3 planned episodes have no record"),
            "{message}"
        );
        assert!(message.contains("close_box run 0 trial 2"), "{message}");
    }
}
