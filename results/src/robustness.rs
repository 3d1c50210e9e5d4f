//! A robustness campaign's analysis: one policy's runs under perturbations, each against the
//! unperturbed run on the same seeds. Per condition: the success count with its Wilson interval,
//! the seeds that flipped either way, an exact two-sided McNemar test on them, and Holm's
//! correction across the conditions; per task, the success counts side by side.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::paired::{holm, mcnemar_one_sided};
use crate::record::EpisodeRecord;
use crate::stats::{wilson, Z_95};

/// Exact two-sided McNemar: twice the smaller tail of Bin(b + c, 1/2) at `b` (at most 1).
pub fn mcnemar_two_sided(b: u64, c: u64) -> f64 {
    (2.0 * mcnemar_one_sided(b, c).min(mcnemar_one_sided(c, b))).min(1.0)
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConditionRow {
    /// `none` for the unperturbed run, else the perturbation (`factor=level`).
    pub condition: String,
    pub n: usize,
    pub successes: usize,
    pub rate: f64,
    pub ci95_low: f64,
    pub ci95_high: f64,
    /// Success rate minus the unperturbed run's.
    pub change: f64,
    /// Paired episodes that succeeded unperturbed and failed here, and the other way round.
    pub pass_to_fail: usize,
    pub fail_to_pass: usize,
    /// Exact two-sided McNemar p-value, and after Holm across the perturbed conditions
    /// (NaN for the unperturbed row).
    pub p_value: f64,
    pub p_holm: f64,
    /// Whether `p_holm` is below the campaign's alpha.
    pub significant: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TaskRow {
    pub task: String,
    /// Successes and episodes per condition, in the rows' order.
    pub successes: Vec<usize>,
    pub n: Vec<usize>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Robustness {
    pub alpha: f64,
    /// The unperturbed run first, then each perturbed one.
    pub rows: Vec<ConditionRow>,
    pub tasks: Vec<TaskRow>,
}

type Key = (String, usize, usize, usize);

fn keyed(records: &[EpisodeRecord]) -> BTreeMap<Key, &EpisodeRecord> {
    records
        .iter()
        .map(|r| ((r.task.clone(), r.variation_index, r.run, r.trial), r))
        .collect()
}

fn row(condition: &str, successes: usize, n: usize, base_rate: f64) -> ConditionRow {
    let (ci95_low, ci95_high) = wilson(successes, n, Z_95);
    let rate = successes as f64 / n.max(1) as f64;
    ConditionRow {
        condition: condition.to_string(),
        n,
        successes,
        rate,
        ci95_low,
        ci95_high,
        change: rate - base_rate,
        pass_to_fail: 0,
        fail_to_pass: 0,
        p_value: f64::NAN,
        p_holm: f64::NAN,
        significant: false,
    }
}

/// The analysis of `perturbed` runs (condition, episodes) against `base`. Every run must hold the
/// same episodes (task, variation, run, trial) with the same seeds, or the error says which differs.
pub fn robustness(
    base: &[EpisodeRecord],
    perturbed: &[(String, Vec<EpisodeRecord>)],
    alpha: f64,
) -> Result<Robustness, String> {
    if base.is_empty() {
        return Err("the unperturbed run has no episodes".into());
    }
    let base_keyed = keyed(base);
    let n = base_keyed.len();
    let base_successes = base.iter().filter(|r| r.success_once).count();
    let base_rate = base_successes as f64 / n as f64;
    let mut rows = vec![row("none", base_successes, n, base_rate)];
    for (condition, records) in perturbed {
        let current = keyed(records);
        if current.len() != n || current.keys().ne(base_keyed.keys()) {
            return Err(format!(
                "{condition}: its episodes are not the unperturbed run's ({} against {n})",
                current.len()
            ));
        }
        let (mut b, mut c, mut successes) = (0, 0, 0);
        for (key, base_record) in &base_keyed {
            let record = current[key];
            if record.seed != base_record.seed {
                return Err(format!(
                    "{condition}: {} run {} trial {} has seed {}, the unperturbed run {}",
                    key.0, key.2, key.3, record.seed, base_record.seed
                ));
            }
            successes += record.success_once as usize;
            match (base_record.success_once, record.success_once) {
                (true, false) => b += 1,
                (false, true) => c += 1,
                _ => {}
            }
        }
        let mut r = row(condition, successes, n, base_rate);
        r.pass_to_fail = b;
        r.fail_to_pass = c;
        r.p_value = mcnemar_two_sided(b as u64, c as u64);
        rows.push(r);
    }
    let p: Vec<f64> = rows[1..].iter().map(|r| r.p_value).collect();
    for (r, adjusted) in rows[1..].iter_mut().zip(holm(&p)) {
        r.p_holm = adjusted;
        r.significant = adjusted < alpha;
    }
    let mut tasks: BTreeMap<String, TaskRow> = BTreeMap::new();
    let all = std::iter::once(base).chain(perturbed.iter().map(|(_, r)| r.as_slice()));
    for (i, records) in all.enumerate() {
        for r in records {
            let entry = tasks.entry(r.task.clone()).or_insert_with(|| TaskRow {
                task: r.task.clone(),
                successes: vec![0; rows.len()],
                n: vec![0; rows.len()],
            });
            entry.successes[i] += r.success_once as usize;
            entry.n[i] += 1;
        }
    }
    Ok(Robustness {
        alpha,
        rows,
        tasks: tasks.into_values().collect(),
    })
}

fn p_text(p: f64) -> String {
    if p.is_nan() {
        String::new()
    } else if p < 0.001 {
        "<0.001".into()
    } else {
        format!("{p:.3}")
    }
}

impl Robustness {
    /// The per-condition table and the per-task counts, in Markdown.
    pub fn to_markdown(&self) -> String {
        let mut out = format!(
            "| condition | success (n) | 95% Wilson | change | pass->fail | fail->pass | McNemar p | Holm p (alpha {}) |\n|---|---|---|---|---|---|---|---|\n",
            self.alpha
        );
        for r in &self.rows {
            let unperturbed = r.condition == "none";
            out.push_str(&format!(
                "| {} | {}/{} ({:.0}%) | {:.0}-{:.0}% | {} | {} | {} | {} | {}{} |\n",
                r.condition,
                r.successes,
                r.n,
                100.0 * r.rate,
                100.0 * r.ci95_low,
                100.0 * r.ci95_high,
                if unperturbed {
                    String::new()
                } else {
                    format!("{:+.0} pts", 100.0 * r.change)
                },
                if unperturbed {
                    String::new()
                } else {
                    r.pass_to_fail.to_string()
                },
                if unperturbed {
                    String::new()
                } else {
                    r.fail_to_pass.to_string()
                },
                p_text(r.p_value),
                p_text(r.p_holm),
                if r.significant { " *" } else { "" },
            ));
        }
        out.push_str("\n| task |");
        for r in &self.rows {
            out.push_str(&format!(" {} |", r.condition));
        }
        out.push_str("\n|---|");
        out.push_str(&"---|".repeat(self.rows.len()));
        out.push('\n');
        for t in &self.tasks {
            out.push_str(&format!("| {} |", t.task));
            for (k, n) in t.successes.iter().zip(&t.n) {
                out.push_str(&format!(" {k}/{n} |"));
            }
            out.push('\n');
        }
        out
    }

    pub fn to_csv(&self) -> String {
        let mut out = String::from(
            "condition,n,successes,rate,ci95_low,ci95_high,change,pass_to_fail,fail_to_pass,p_value,p_holm,significant\n",
        );
        for r in &self.rows {
            let number = |x: f64| {
                if x.is_nan() {
                    String::new()
                } else {
                    x.to_string()
                }
            };
            out.push_str(&format!(
                "{},{},{},{},{},{},{},{},{},{},{},{}\n",
                r.condition,
                r.n,
                r.successes,
                r.rate,
                r.ci95_low,
                r.ci95_high,
                r.change,
                r.pass_to_fail,
                r.fail_to_pass,
                number(r.p_value),
                number(r.p_holm),
                r.significant
            ));
        }
        out
    }

    /// A bar per condition (success rate with its Wilson interval), the unperturbed rate as a
    /// dashed line, significant changes in red; `title` above it.
    pub fn to_svg(&self, title: &str) -> String {
        let (left, top, bar, gap, width) = (190.0, 40.0, 18.0, 6.0, 420.0);
        let height = top + self.rows.len() as f64 * (bar + gap) + 40.0;
        let x = |rate: f64| left + rate * width;
        let mut svg = format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{height}\" font-family=\"sans-serif\" font-size=\"12\">\n\
             <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n\
             <text x=\"10\" y=\"20\" font-size=\"14\">{}</text>\n",
            left + width + 30.0,
            escape(title)
        );
        for tick in 0..=4 {
            let rate = tick as f64 / 4.0;
            svg.push_str(&format!(
                "<line x1=\"{0}\" y1=\"{top}\" x2=\"{0}\" y2=\"{1}\" stroke=\"#ddd\"/><text x=\"{0}\" y=\"{2}\" text-anchor=\"middle\">{3}%</text>\n",
                x(rate),
                height - 30.0,
                height - 14.0,
                tick * 25
            ));
        }
        for (i, r) in self.rows.iter().enumerate() {
            let y = top + i as f64 * (bar + gap);
            let middle = y + bar / 2.0;
            let color = match (r.condition.as_str(), r.significant) {
                ("none", _) => "#555",
                (_, true) => "#c0392b",
                _ => "#2e86c1",
            };
            svg.push_str(&format!(
                "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">{} ({}/{})</text>\n",
                left - 6.0,
                y + bar * 0.7,
                escape(&r.condition),
                r.successes,
                r.n
            ));
            svg.push_str(&format!(
                "<rect x=\"{left}\" y=\"{y}\" width=\"{}\" height=\"{bar}\" fill=\"{color}\"/>\n",
                r.rate * width
            ));
            svg.push_str(&format!(
                "<line x1=\"{}\" y1=\"{middle}\" x2=\"{}\" y2=\"{middle}\" stroke=\"black\"/>\n",
                x(r.ci95_low),
                x(r.ci95_high)
            ));
        }
        let base = x(self.rows[0].rate);
        svg.push_str(&format!(
            "<line x1=\"{base}\" y1=\"{top}\" x2=\"{base}\" y2=\"{}\" stroke=\"black\" stroke-dasharray=\"4 3\"/>\n</svg>\n",
            height - 30.0
        ));
        svg
    }
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_sided_mcnemar_is_symmetric_and_exact() {
        assert_eq!(mcnemar_two_sided(0, 0), 1.0);
        assert!((mcnemar_two_sided(5, 0) - 2.0 / 32.0).abs() < 1e-12);
        assert_eq!(mcnemar_two_sided(5, 0), mcnemar_two_sided(0, 5));
        assert_eq!(mcnemar_two_sided(3, 3), 1.0);
    }
}
