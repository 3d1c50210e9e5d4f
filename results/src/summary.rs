//! `summary.json` and `summary.csv`: per task (and variation) and overall, the success rate with its
//! n and Wilson 95% interval, per-run rates with their mean and standard deviation (the paper's
//! "averaged over three runs"), and medians of the speed figures.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::record::{EpisodeRecord, Status};
use crate::stats::{mean_std, median, wilson, Z_95};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SummaryRow {
    /// The task, or `overall`.
    pub task: String,
    /// The variation's name; empty on the overall row.
    pub variation: String,
    /// Episodes, successes (`success_once`) and their rate.
    pub n: usize,
    pub successes: usize,
    pub rate: f64,
    /// Wilson score 95% interval of the rate.
    pub ci95_low: f64,
    pub ci95_high: f64,
    /// Success rate of each run, and their mean and sample standard deviation. On the overall row a
    /// run's rate is the mean of the task rates in that run (the paper's average over tasks).
    pub run_rates: Vec<f64>,
    pub run_mean: f64,
    pub run_std: f64,
    pub timeouts: usize,
    pub errors: usize,
    /// Medians over the episodes: whole-loop actions per second, policy calls per second, and
    /// milliseconds per action in the simulation and the renderer.
    pub median_control_hz: f64,
    pub median_policy_hz: f64,
    pub median_sim_ms_per_step: f64,
    pub median_render_ms_per_step: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// The policies the episodes ran (as results name them: `mind-tiny (random init)` says that
    /// the weights were random).
    #[serde(default)]
    pub policies: Vec<String>,
    pub rows: Vec<SummaryRow>,
}

fn row(
    task: &str,
    variation: &str,
    episodes: &[&EpisodeRecord],
    run_rates: Vec<f64>,
) -> SummaryRow {
    let n = episodes.len();
    let successes = episodes.iter().filter(|e| e.success_once).count();
    let (ci95_low, ci95_high) = wilson(successes, n, Z_95);
    let (run_mean, run_std) = mean_std(&run_rates);
    let column =
        |f: fn(&EpisodeRecord) -> f64| median(&episodes.iter().map(|e| f(e)).collect::<Vec<_>>());
    SummaryRow {
        task: task.to_string(),
        variation: variation.to_string(),
        n,
        successes,
        rate: if n == 0 {
            f64::NAN
        } else {
            successes as f64 / n as f64
        },
        ci95_low,
        ci95_high,
        run_rates,
        run_mean,
        run_std,
        timeouts: episodes
            .iter()
            .filter(|e| e.status == Status::Timeout)
            .count(),
        errors: episodes
            .iter()
            .filter(|e| e.status == Status::Error)
            .count(),
        median_control_hz: column(|e| e.control_hz),
        median_policy_hz: column(|e| e.policy_hz),
        median_sim_ms_per_step: column(|e| e.sim_ms_per_step),
        median_render_ms_per_step: column(|e| e.render_ms_per_step),
    }
}

fn rate(episodes: &[&EpisodeRecord]) -> f64 {
    episodes.iter().filter(|e| e.success_once).count() as f64 / episodes.len() as f64
}

impl Summary {
    /// Rows per (task, variation) in the order they first appear in `records` (the runner passes
    /// them in plan order), then the overall row.
    pub fn of(records: &[EpisodeRecord]) -> Summary {
        let mut groups: BTreeMap<(String, usize), Vec<&EpisodeRecord>> = BTreeMap::new();
        let mut order: Vec<(String, usize)> = Vec::new();
        for r in records {
            let key = (r.task.clone(), r.variation_index);
            if !groups.contains_key(&key) {
                order.push(key.clone());
            }
            groups.entry(key).or_default().push(r);
        }
        let runs: Vec<usize> = {
            let mut runs: Vec<usize> = records.iter().map(|r| r.run).collect();
            runs.sort_unstable();
            runs.dedup();
            runs
        };
        let mut rows = Vec::new();
        // Per run: the rate of each group that has episodes in it.
        let mut per_run_group_rates: Vec<Vec<f64>> = vec![Vec::new(); runs.len()];
        for key in &order {
            let episodes = &groups[key];
            let mut run_rates = Vec::new();
            for (k, run) in runs.iter().enumerate() {
                let in_run: Vec<&EpisodeRecord> =
                    episodes.iter().copied().filter(|e| e.run == *run).collect();
                if !in_run.is_empty() {
                    let r = rate(&in_run);
                    run_rates.push(r);
                    per_run_group_rates[k].push(r);
                }
            }
            rows.push(row(&key.0, &episodes[0].variation, episodes, run_rates));
        }
        let all: Vec<&EpisodeRecord> = records.iter().collect();
        let overall_runs: Vec<f64> = per_run_group_rates
            .iter()
            .filter(|rates| !rates.is_empty())
            .map(|rates| rates.iter().sum::<f64>() / rates.len() as f64)
            .collect();
        rows.push(row("overall", "", &all, overall_runs));
        let mut policies: Vec<String> = Vec::new();
        for r in records {
            if !policies.contains(&r.policy) {
                policies.push(r.policy.clone());
            }
        }
        Summary { policies, rows }
    }

    pub fn to_csv(&self) -> String {
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record([
            "task",
            "variation",
            "n",
            "successes",
            "rate",
            "ci95_low",
            "ci95_high",
            "run_rates",
            "run_mean",
            "run_std",
            "timeouts",
            "errors",
            "median_control_hz",
            "median_policy_hz",
            "median_sim_ms_per_step",
            "median_render_ms_per_step",
        ])
        .expect("in memory");
        for r in &self.rows {
            let runs: Vec<String> = r.run_rates.iter().map(|v| format!("{v:.4}")).collect();
            w.write_record([
                r.task.clone(),
                r.variation.clone(),
                r.n.to_string(),
                r.successes.to_string(),
                format!("{:.4}", r.rate),
                format!("{:.4}", r.ci95_low),
                format!("{:.4}", r.ci95_high),
                runs.join(";"),
                format!("{:.4}", r.run_mean),
                format!("{:.4}", r.run_std),
                r.timeouts.to_string(),
                r.errors.to_string(),
                format!("{:.2}", r.median_control_hz),
                format!("{:.2}", r.median_policy_hz),
                format!("{:.3}", r.median_sim_ms_per_step),
                format!("{:.3}", r.median_render_ms_per_step),
            ])
            .expect("in memory");
        }
        String::from_utf8(w.into_inner().expect("in memory")).expect("utf-8")
    }

    /// A plain-text table for the terminal.
    pub fn to_table(&self) -> String {
        let mut lines = Vec::new();
        if !self.policies.is_empty() {
            lines.push(format!("policy: {}", self.policies.join(", ")));
        }
        lines.push(format!(
            "{:<38} {:>4} {:>5}  {:<22} {:<15} {:>9} {:>9}",
            "task", "n", "succ", "rate [95% CI]", "runs mean+-std", "loop Hz", "policy Hz"
        ));
        for r in &self.rows {
            let name = if r.variation.is_empty() || r.variation == "0" {
                r.task.clone()
            } else {
                format!("{} ({})", r.task, r.variation)
            };
            let runs = if r.run_rates.len() > 1 {
                format!("{:.1}% +- {:.1}", 100.0 * r.run_mean, 100.0 * r.run_std)
            } else {
                "-".to_string()
            };
            lines.push(format!(
                "{:<38} {:>4} {:>5}  {:<22} {:<15} {:>9.1} {:>9}",
                name,
                r.n,
                r.successes,
                format!(
                    "{:.1}% [{:.1}, {:.1}]",
                    100.0 * r.rate,
                    100.0 * r.ci95_low,
                    100.0 * r.ci95_high
                ),
                runs,
                r.median_control_hz,
                policy_rate(r.median_policy_hz)
            ));
        }
        lines.join("\n")
    }
}

/// The fastest policy rate a record keeps: above it (under a microsecond per action, a scripted
/// policy) the rate would only measure the clock, and the record says NaN instead.
pub const MEASURABLE_POLICY_HZ: f64 = 1e6;

/// A policy's rate for the terminal table: `-` where none was measured.
pub fn policy_rate(hz: f64) -> String {
    if hz.is_finite() && hz <= MEASURABLE_POLICY_HZ {
        format!("{hz:.1}")
    } else {
        "-".to_string()
    }
}
