//! MinD's implicit risk analysis (`harness risk RUN_DIR`), from a run recorded with
//! `--record latents`:
//! - [`episodes`]: the run's episodes, outcomes and per-call features;
//! - the PCA of each latent's per-call vectors by outcome, overall and per task, as PNGs
//!   ([`plot`]) in the manner of the paper's Appendix A;
//! - [`predict`]: a failure predictor on the features of the first k actions, cross-validated
//!   by episode, with bootstrap intervals, beside predictors that see no latents;
//! - [`linalg`]: the PCA and the logistic regression, with faer.

pub mod episodes;
pub mod linalg;
pub mod metrics;
pub mod plot;
pub mod predict;

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use serde::Serialize;

pub use predict::Options;

/// One PCA panel: a latent's calls of one task (or all), on its first two components.
#[derive(Debug, Clone, Serialize)]
pub struct Panel {
    pub feature: String,
    /// A task's name, or `all`.
    pub scope: String,
    /// The PNG's name in the output folder.
    pub file: String,
    pub calls: usize,
    pub success_calls: usize,
    pub failure_calls: usize,
    pub features: usize,
    /// The share of the variance on PC1 and PC2.
    pub explained: [f64; 2],
    /// AUROC of PC1 for failure (0.5: the outcomes overlap on it, far from 0.5 either way: they
    /// differ), a plain measure of the difference the plot shows.
    pub pc1_auroc: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct Report {
    pub run: String,
    pub policy: String,
    pub episodes: usize,
    pub successes: usize,
    pub failures: usize,
    /// Episodes without latents (errors, recordings dropped).
    pub skipped: usize,
    pub tasks: Vec<String>,
    pub options: Options,
    pub panels: Vec<Panel>,
    pub horizons: Vec<predict::Horizon>,
    /// The largest PCA's matrix (rows x columns) and its wall time.
    pub largest_pca: (usize, usize),
    pub largest_pca_ms: f64,
    pub predictor: String,
}

pub const PREDICTOR: &str = "logistic regression (L2 penalty on standardised inputs, classes \
    weighted by inverse frequency) on the task one-hot and the mean over the calls before action k \
    of each input (a latent by its first principal components, fitted on the training folds \
    only); stratified k-fold cross-validation with one sample per episode; failure predicted at \
    probability >= threshold; 95% intervals: percentile bootstrap over episodes of the \
    out-of-fold predictions";

/// The analysis of the run in `run`; the PNGs are written into `out`.
pub fn analyse(run: &Path, out: &Path, options: &Options) -> Result<Report, String> {
    let recorded = episodes::load(run)?;
    let all = &recorded.episodes;
    if all.is_empty() {
        return Err(format!(
            "{}: no finished episode has latents",
            run.display()
        ));
    }
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut tasks: Vec<String> = all.iter().map(|e| e.task.clone()).collect();
    tasks.sort();
    tasks.dedup();
    let mut panels = Vec::new();
    let mut largest = ((0, 0), 0.0);
    for (i, name) in episodes::LATENT_FEATURES.iter().enumerate() {
        let scopes = std::iter::once("all".to_string()).chain(tasks.iter().cloned());
        for scope in scopes {
            let chosen: Vec<&episodes::Episode> = all
                .iter()
                .filter(|e| scope == "all" || e.task == scope)
                .collect();
            let mut rows = Vec::new();
            let mut failed = Vec::new();
            for e in &chosen {
                for c in &e.calls {
                    if !c.latents[i].is_empty() {
                        rows.push(c.latents[i].clone());
                        failed.push(!e.success);
                    }
                }
            }
            if rows.len() < 3 {
                continue;
            }
            let started = Instant::now();
            let pca = linalg::Pca::fit(&rows, 2)?;
            let ms = started.elapsed().as_secs_f64() * 1e3;
            if rows.len() * rows[0].len() > largest.0 .0 * largest.0 .1 {
                largest = ((rows.len(), rows[0].len()), ms);
            }
            let projected: Vec<Vec<f64>> = rows.iter().map(|r| pca.project(r)).collect();
            let points: Vec<(f64, f64, bool)> = projected
                .iter()
                .zip(&failed)
                .map(|(p, &f)| (p[0], p.get(1).copied().unwrap_or(0.0), f))
                .collect();
            let file = format!("pca-{name}-{scope}.png");
            let png = plot::scatter(&points)?;
            std::fs::write(out.join(&file), png).map_err(|e| format!("{}: {e}", out.display()))?;
            let pc1: Vec<f64> = projected.iter().map(|p| p[0]).collect();
            let failures = failed.iter().filter(|f| **f).count();
            panels.push(Panel {
                feature: name.to_string(),
                scope,
                file,
                calls: rows.len(),
                success_calls: rows.len() - failures,
                failure_calls: failures,
                features: rows[0].len(),
                explained: [
                    pca.explained.first().copied().unwrap_or(0.0),
                    pca.explained.get(1).copied().unwrap_or(0.0),
                ],
                pc1_auroc: metrics::auroc(&pc1, &failed),
            });
        }
    }
    let horizons = predict::evaluate(all, &tasks, options)?;
    let successes = all.iter().filter(|e| e.success).count();
    Ok(Report {
        run: run.display().to_string(),
        policy: recorded.policy.clone(),
        episodes: all.len(),
        successes,
        failures: all.len() - successes,
        skipped: recorded.skipped,
        tasks,
        options: options.clone(),
        panels,
        horizons,
        largest_pca: largest.0,
        largest_pca_ms: largest.1,
        predictor: PREDICTOR.to_string(),
    })
}

/// The predictor table in Markdown, beside the paper's human study.
pub fn markdown(report: &Report) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "Failure prediction for {} on {} episodes ({} successes, {} failures; {} without latents \
         left out), tasks: {}.\n",
        report.policy,
        report.episodes,
        report.successes,
        report.failures,
        report.skipped,
        report.tasks.join(", ")
    );
    let _ = writeln!(
        md,
        "| before action | n (success / failure) | inputs | AUROC | failures recognised (TPR) | successes recognised (TNR) |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|");
    let _ = writeln!(
        md,
        "| - | 100 videos | paper: humans judging LoDiff's videos | - | 74% | 76% |"
    );
    for h in &report.horizons {
        if !h.not_evaluated.is_empty() {
            let _ = writeln!(
                md,
                "| {} | {} / {} | not evaluated: {} | | | |",
                h.first_steps, h.successes, h.failures, h.not_evaluated
            );
            continue;
        }
        for s in &h.scores {
            let _ = writeln!(
                md,
                "| {} | {} / {} | {} | {} | {} | {} |",
                h.first_steps,
                h.successes,
                h.failures,
                s.label,
                s.auroc.plain(2),
                s.tpr.percent(),
                s.tnr.percent()
            );
        }
    }
    let _ = writeln!(md);
    for h in &report.horizons {
        if h.failures > 0 {
            let _ = writeln!(
                md,
                "- Before action {}: the failed episodes ran a median of {} more actions ({} \
                 episodes had already ended and are left out; {} folds).",
                h.first_steps,
                h.lead_actions.plain(1),
                h.ended_before,
                h.folds
            );
        }
    }
    let _ = writeln!(
        md,
        "- Predictor: {}, threshold {}.",
        report.predictor, report.options.threshold
    );
    let _ = writeln!(
        md,
        "- PCA: the largest ({} calls x {} features) took {:.1} ms (faer: a randomized range \
         finder, 4 power iterations, then a thin SVD).",
        report.largest_pca.0, report.largest_pca.1, report.largest_pca_ms
    );
    md
}

/// Writes `risk.json` and `risk.md` beside the plots.
pub fn write(report: &Report, out: &Path) -> Result<(), String> {
    let json = serde_json::to_string_pretty(report).map_err(|e| e.to_string())?;
    std::fs::write(out.join("risk.json"), json).map_err(|e| format!("{}: {e}", out.display()))?;
    std::fs::write(out.join("risk.md"), markdown(report))
        .map_err(|e| format!("{}: {e}", out.display()))
}
