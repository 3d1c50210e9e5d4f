//! `harness compare BASE CURRENT`: per task, an exact test of whether CURRENT succeeds less than
//! BASE (McNemar on flipped seeds when the runs pair by seed, Fisher otherwise; Holm across
//! tasks), and speed regressions beyond `--fps-tolerance`. Exit 1 on a regression, 0 otherwise,
//! 2 when the runs cannot be compared.

use std::path::{Path, PathBuf};

use clap::Args;
use results::compare::{compare, CompareOptions};
use results::EpisodeRecord;

use crate::failure::Failure;

#[derive(Debug, Args)]
pub struct CompareArgs {
    /// The reference run folder (its episodes.csv).
    pub base: PathBuf,
    /// The run to judge.
    pub current: PathBuf,
    /// Family-wise significance level (Holm across tasks).
    #[arg(long, default_value_t = 0.05)]
    pub alpha: f64,
    /// Relative FPS drop (or policy-latency rise) that counts as a regression.
    #[arg(long, default_value_t = 0.2)]
    pub fps_tolerance: f64,
    /// Print JSON.
    #[arg(long, conflicts_with = "markdown")]
    pub json: bool,
    /// Print a Markdown table.
    #[arg(long)]
    pub markdown: bool,
}

/// A run folder's episodes (or an episodes.csv file itself).
fn read_run(path: &Path) -> Result<Vec<EpisodeRecord>, Failure> {
    results::episodes_csv::read_run(path).map_err(Failure::Input)
}

/// Whether the comparison found a regression (the caller exits 1).
pub fn compare_runs(args: &CompareArgs) -> Result<bool, Failure> {
    let valid = args.alpha > 0.0 && args.alpha < 1.0 && args.fps_tolerance >= 0.0;
    if !valid {
        return Err(Failure::Input(
            "--alpha must be in (0, 1) and --fps-tolerance at least 0".into(),
        ));
    }
    let (base, current) = (read_run(&args.base)?, read_run(&args.current)?);
    let comparison = compare(
        &base,
        &current,
        CompareOptions {
            alpha: args.alpha,
            fps_tolerance: args.fps_tolerance,
        },
    )
    .map_err(|e| {
        Failure::Input(format!(
            "{} vs {}: {e}",
            args.base.display(),
            args.current.display()
        ))
    })?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&comparison).expect("serialisable")
        );
    } else {
        print!("{}", comparison.to_table(args.markdown));
    }
    Ok(comparison.regression)
}
