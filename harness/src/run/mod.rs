//! `harness run` (the default subcommand): a policy over seeded episodes of tasks, with workers,
//! results written as they finish, `--resume`, `--shard` and `harness merge`.
//!
//! - [`config`]: the options, the TOML file, the resolved [`config::RunConfig`];
//! - [`plan`]: the episodes and their seeds;
//! - [`output`]: the run folder and `run.json`;
//! - [`policies`]: the policy instances workers act with (MinD built from its settings);
//! - [`workers`]: episodes in parallel, each worker with its own world, renderer and policy;
//! - [`merge`]: `harness merge`.

pub mod config;
pub mod merge;
pub mod output;
pub mod plan;
pub mod policies;
pub mod workers;

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use results::{EpisodeKey, EpisodeRecord, Summary};

use crate::failure::Failure;
use config::{RunArgs, RunConfig, Shard};
use plan::PlannedEpisode;

pub use config::RunArgs as Args;

/// Runs (or resumes) an evaluation and prints its table.
pub fn evaluate(args: RunArgs) -> Result<(), Failure> {
    let workers = match args.workers {
        Some(0) => return Err(Failure::Input("--workers must be at least 1".into())),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let (config, shard, out, done, started) = match &args.resume {
        Some(dir) => {
            if args.defines_experiment() {
                return Err(Failure::Input(format!(
                    "--resume {} continues that run with its own settings (its run.json); only \
                     --workers may be given with it",
                    dir.display()
                )));
            }
            let file = output::load(dir)?;
            let done = read_finished(dir)?;
            (file.config, file.shard, dir.clone(), done, file.started_utc)
        }
        None => {
            let args = args.clone().with_file()?;
            let config = config::resolve(&args)?;
            let shard = args.shard.as_deref().map(Shard::parse).transpose()?;
            let out = args
                .out
                .clone()
                .unwrap_or_else(|| output::default_out(&config, &args.tasks));
            output::create(&out)?;
            (config, shard, out, Vec::new(), output::utc_now().1)
        }
    };
    let planned = plan::plan(&config, shard)?;
    let planned_keys: HashSet<&EpisodeKey> = planned.iter().map(|p| &p.key).collect();
    if let Some(stray) = done.iter().find(|r| !planned_keys.contains(&r.key())) {
        return Err(Failure::Input(format!(
            "{}: episodes.csv holds {} run {} trial {}, which this run's settings do not plan; \
             the folder was changed by hand or belongs to another run",
            out.display(),
            stray.task,
            stray.run,
            stray.trial
        )));
    }
    let finished: HashSet<EpisodeKey> = done.iter().map(|r| r.key()).collect();
    let todo: Vec<PlannedEpisode> = planned
        .iter()
        .filter(|p| !finished.contains(&p.key))
        .cloned()
        .collect();
    workers::preflight(&config, &planned)?;
    let adapter = workers::probe_renderer(&config)?;
    let run_file = output::RunFile {
        format: output::FORMAT.to_string(),
        config: config.clone(),
        shard,
        workers,
        started_utc: started,
        versions: output::versions(),
        git_commit: output::git_commit(),
        adapter,
        machine: output::machine(),
        merged_from: Vec::new(),
    };
    output::write_json(&out.join("run.json"), &run_file)?;
    if !done.is_empty() {
        eprintln!(
            "resuming {}: {} of {} episodes already finished, {} to run",
            out.display(),
            done.len(),
            planned.len(),
            todo.len()
        );
    }
    let began = std::time::Instant::now();
    let fresh = workers::run_all(&config, &todo, workers, &out, &done)?;
    let wall = began.elapsed().as_secs_f64();
    let mut records = done;
    records.extend(fresh);
    let records = in_plan_order(records, &planned);
    let summary = write_summary(&out, &records)?;
    println!("{}", summary.to_table());
    println!(
        "{} episodes ({} run now in {wall:.1} s with {workers} worker{}); results in {}",
        records.len(),
        todo.len(),
        if workers == 1 { "" } else { "s" },
        out.display()
    );
    Ok(())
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
        results::episodes_csv::rewrite(&path, &records).map_err(crate::failure::input)?;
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
    std::fs::write(&path, summary.to_csv())
        .map_err(|e| Failure::Input(format!("cannot write {}: {e}", path.display())))?;
    Ok(summary)
}
