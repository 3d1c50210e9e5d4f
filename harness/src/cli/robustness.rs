//! `harness robustness`: one policy over perturbation factors at stated levels, each an ordinary
//! run on the same seeds as an unperturbed run, then success per condition against the unperturbed
//! run (exact paired McNemar, Holm across the conditions) as a table and a plot. The runs are run
//! folders under OUT (`none/`, `FACTOR=LEVEL/`); run again with the same options, a killed
//! campaign finishes what it had left.

use std::path::{Path, PathBuf};

use clap::Args;
use results::EpisodeRecord;

use crate::failure::Failure;
use crate::perturb::{parse_factor_list, Perturbations};
use crate::run::args::RunArgs;
use crate::run::{config, execute, output, worker_count, Evaluation};

#[derive(Debug, Args)]
pub struct RobustnessArgs {
    /// The experiment every condition runs: the options of `harness run`.
    #[command(flatten)]
    pub run: RunArgs,
    /// The factors, comma-separated: names as `harness run --help` lists them under --perturb, or
    /// all, visual, physical.
    #[arg(long, default_value = "all", value_name = "LIST")]
    pub factors: String,
    /// The levels every factor runs at, comma-separated, each in (0, 2].
    #[arg(long, default_value = "1", value_name = "LIST")]
    pub levels: String,
    /// Family-wise significance level over the conditions (Holm).
    #[arg(long, default_value_t = 0.05)]
    pub alpha: f64,
}

/// The conditions of a campaign: the unperturbed run first, then every factor at every level.
pub fn conditions(factors: &str, levels: &str) -> Result<Vec<(String, Perturbations)>, Failure> {
    let factors = parse_factor_list(factors).map_err(Failure::Input)?;
    let mut out = vec![("none".to_string(), Perturbations::default())];
    for level in levels.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        for factor in &factors {
            let item = format!("{}={level}", factor.name());
            let p = Perturbations::parse(&item)
                .map_err(|e| Failure::Input(format!("--levels {levels}: {e}")))?;
            // `--levels 1,1.0` names one condition twice: it runs once.
            let name = p.to_string();
            if !out.iter().any(|(n, _)| *n == name) {
                out.push((name, p));
            }
        }
    }
    if out.len() == 1 {
        return Err(Failure::Input(format!(
            "--levels '{levels}' names no level"
        )));
    }
    Ok(out)
}

/// The condition's run in `dir`: resumed when it is there (and the same experiment), else new.
fn evaluation(
    config: config::RunConfig,
    dir: PathBuf,
    workers: usize,
) -> Result<Evaluation, Failure> {
    if !dir.join("run.json").exists() {
        return Evaluation::new(config, dir, workers);
    }
    let eval = Evaluation::resume(&dir, workers)?;
    if eval.config != config {
        return Err(Failure::Input(format!(
            "{} holds a run of other settings than this campaign's; give another --out",
            dir.display()
        )));
    }
    Ok(eval)
}

fn write(path: &Path, text: &str) -> Result<(), Failure> {
    std::fs::write(path, text).map_err(|e| Failure::io(&path, e))
}

pub fn robustness(args: RobustnessArgs) -> Result<(), Failure> {
    for (given, flag) in [
        (args.run.perturb.is_some(), "--perturb"),
        (args.run.resume.is_some(), "--resume"),
        (args.run.shard.is_some(), "--shard"),
    ] {
        if given {
            return Err(Failure::Input(format!(
                "harness robustness sets its runs' perturbations and folders itself; {flag} is \
                 not allowed (run it again with the same --out to finish a killed campaign)"
            )));
        }
    }
    if !(args.alpha > 0.0 && args.alpha < 1.0) {
        return Err(Failure::Input(format!(
            "--alpha must be in (0, 1), got {}",
            args.alpha
        )));
    }
    let conditions = conditions(&args.factors, &args.levels)?;
    let workers = worker_count(args.run.workers)?;
    let run = args.run.with_file()?;
    let base = config::resolve(&run)?;
    if !base.perturb.is_empty() {
        return Err(Failure::Input(
            "the config file sets perturb; harness robustness sets it per condition".into(),
        ));
    }
    let out = run.out.clone().unwrap_or_else(|| {
        PathBuf::from("runs").join(format!("robustness-{}", output::utc_now().0))
    });
    let mut runs: Vec<(String, Vec<EpisodeRecord>)> = Vec::new();
    for (i, (name, perturbations)) in conditions.iter().enumerate() {
        eprintln!("[{}/{}] {name}", i + 1, conditions.len());
        let config = config::RunConfig {
            perturb: perturbations.clone(),
            ..base.clone()
        };
        let eval = evaluation(config, out.join(name), workers)?;
        runs.push((name.clone(), execute(&eval)?.records));
    }
    let (unperturbed, perturbed) = runs.split_first().expect("the unperturbed run is first");
    let analysis = results::robustness::robustness(&unperturbed.1, perturbed, args.alpha)
        .map_err(|e| Failure::Input(format!("{}: {e}", out.display())))?;
    let markdown = analysis.to_markdown();
    let title = format!(
        "{}: success under each perturbation, {} episodes per condition (bars: 95% Wilson)",
        base.policy.name(),
        analysis.rows[0].n
    );
    write(&out.join("robustness.md"), &markdown)?;
    write(&out.join("robustness.csv"), &analysis.to_csv())?;
    write(&out.join("robustness.svg"), &analysis.to_svg(&title))?;
    write(
        &out.join("robustness.json"),
        &(serde_json::to_string_pretty(&analysis).expect("serialisable") + "\n"),
    )?;
    print!("{markdown}");
    println!(
        "p: exact two-sided McNemar on the paired seeds, Holm-adjusted across the {} perturbed \
         conditions (* below alpha {}); results in {}",
        perturbed.len(),
        args.alpha,
        out.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conditions_run_each_factor_level_once_after_the_unperturbed_run() {
        let names: Vec<String> = conditions("object_mass,robot_pose", "1, 1.0,2")
            .unwrap()
            .into_iter()
            .map(|(name, _)| name)
            .collect();
        assert_eq!(
            names,
            [
                "none",
                "object_mass=1",
                "robot_pose=1",
                "object_mass=2",
                "robot_pose=2"
            ]
        );
        assert!(conditions("object_mass", " , ").is_err());
        assert!(conditions("object_mass", "3").is_err());
    }
}
