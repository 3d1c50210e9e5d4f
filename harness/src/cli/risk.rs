//! `harness risk RUN_DIR`: MinD's implicit risk analysis on a run recorded with
//! `--record latents` (PCA plots by outcome, a cross-validated failure predictor beside
//! predictors without latents), written to RUN_DIR/risk/ and shown by `harness report`.

use std::path::PathBuf;

use clap::Args;

use crate::failure::Failure;

#[derive(Debug, Args)]
pub struct RiskArgs {
    /// A run folder recorded with `--policy mind --record latents`.
    pub dir: PathBuf,
    /// Predict from the planning calls made for the first K actions; one table block per K
    /// (comma-separated).
    #[arg(long, value_name = "K,...", value_delimiter = ',', default_values_t = [1usize, 9])]
    pub first_steps: Vec<usize>,
    /// Principal components kept of each latent as the predictor's inputs.
    #[arg(long, default_value_t = 8)]
    pub components: usize,
    /// Cross-validation folds (fewer when a class has fewer episodes).
    #[arg(long, default_value_t = 5)]
    pub folds: usize,
    /// Failure probability at or above which an episode is predicted to fail.
    #[arg(long, default_value_t = 0.5)]
    pub threshold: f64,
    /// Bootstrap resamples for the intervals.
    #[arg(long, default_value_t = 2000)]
    pub resamples: usize,
    /// Where the plots and tables go [default: DIR/risk/].
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub fn risk(args: RiskArgs) -> Result<(), Failure> {
    if args.first_steps.is_empty() || args.first_steps.contains(&0) {
        return Err(Failure::Input(
            "--first-steps: give action counts of 1 or more, e.g. 1,4,8".into(),
        ));
    }
    if args.components == 0 || args.folds < 2 || !(0.0..=1.0).contains(&args.threshold) {
        return Err(Failure::Input(
            "--components must be 1 or more, --folds 2 or more, --threshold in 0..=1".into(),
        ));
    }
    let out = args.out.clone().unwrap_or_else(|| args.dir.join("risk"));
    let options = risk::Options {
        first_steps: args.first_steps.clone(),
        components: args.components,
        folds: args.folds,
        lambda: 1.0,
        threshold: args.threshold,
        resamples: args.resamples.max(1),
    };
    let report = risk::analyse(&args.dir, &out, &options).map_err(Failure::Input)?;
    risk::write(&report, &out).map_err(Failure::Io)?;
    print!("{}", risk::markdown(&report));
    println!(
        "wrote {} (risk.json, risk.md, {} PCA plots); `harness report {}` shows them",
        out.display(),
        report.panels.len(),
        args.dir.display()
    );
    Ok(())
}
