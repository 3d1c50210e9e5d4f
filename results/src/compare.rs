//! Two runs compared task by task: success with an exact test (McNemar on the flipped seeds when
//! the episodes pair by seed, Fisher otherwise), Holm's correction across tasks, and speed
//! regressions beyond a tolerance. A verdict per task and overall.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::paired::{fisher_lower, holm, mcnemar_one_sided};
use crate::record::EpisodeRecord;
use crate::stats::median;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompareOptions {
    /// Family-wise significance level for success regressions (after Holm).
    pub alpha: f64,
    /// Relative drop in loop FPS (or rise in policy latency) that counts as a speed regression.
    pub fps_tolerance: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TaskComparison {
    pub task: String,
    pub variation: String,
    pub base_n: usize,
    pub base_successes: usize,
    pub current_n: usize,
    pub current_successes: usize,
    /// `mcnemar` (paired by seed) or `fisher` (unpaired).
    pub test: String,
    /// Seeds that went pass -> fail and fail -> pass (paired runs only).
    pub pass_to_fail: Vec<u64>,
    pub fail_to_pass: Vec<u64>,
    /// One-sided p-value that the current run succeeds less, and after Holm across the tasks.
    pub p_value: f64,
    pub p_holm: f64,
    pub success_regression: bool,
    /// Medians of actions per second of the whole loop, and of policy milliseconds per action.
    pub base_fps: f64,
    pub current_fps: f64,
    pub base_policy_ms: f64,
    pub current_policy_ms: f64,
    pub speed_regression: bool,
    /// `regression` or `ok`.
    pub verdict: String,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    pub alpha: f64,
    pub fps_tolerance: f64,
    pub tasks: Vec<TaskComparison>,
    pub regression: bool,
    /// What the caller knows that qualifies the verdict without changing it (`harness nightly`:
    /// the baseline was made on another CPU or adapter); printed after the table.
    pub notes: Vec<String>,
}

/// Policy milliseconds per action below which latency is not compared.
pub const MIN_TIMED_POLICY_MS: f64 = 1.0;

/// Whether a policy's milliseconds per action are worth comparing: under a millisecond per action
/// (the expert, cached chunks) relative changes are noise, and a run without the figure has NaN.
fn is_timed(policy_ms: f64) -> bool {
    policy_ms.is_finite() && policy_ms >= MIN_TIMED_POLICY_MS
}

type Group<'a> = BTreeMap<(usize, usize), &'a EpisodeRecord>;

fn groups(records: &[EpisodeRecord]) -> BTreeMap<(String, usize), (String, Group<'_>)> {
    let mut out: BTreeMap<(String, usize), (String, Group<'_>)> = BTreeMap::new();
    for r in records {
        out.entry((r.task.clone(), r.variation_index))
            .or_insert_with(|| (r.variation.clone(), BTreeMap::new()))
            .1
            .insert((r.run, r.trial), r);
    }
    out
}

fn speed(group: &Group<'_>) -> (f64, f64) {
    let fps: Vec<f64> = group.values().map(|r| r.control_hz).collect();
    let ms: Vec<f64> = group.values().map(|r| r.policy_ms_per_step).collect();
    (median(&fps), median(&ms))
}

/// Compares `current` against `base`; an error names what makes them incomparable.
pub fn compare(
    base: &[EpisodeRecord],
    current: &[EpisodeRecord],
    options: CompareOptions,
) -> Result<Comparison, String> {
    let (base_groups, current_groups) = (groups(base), groups(current));
    if base_groups.is_empty() {
        return Err("the base run has no episodes".into());
    }
    let names = |g: &BTreeMap<(String, usize), (String, Group<'_>)>| {
        g.keys()
            .map(|(t, v)| format!("{t}/{v}"))
            .collect::<Vec<_>>()
    };
    if base_groups.keys().ne(current_groups.keys()) {
        return Err(format!(
            "the runs cover different tasks: base has {:?}, current has {:?}",
            names(&base_groups),
            names(&current_groups)
        ));
    }
    let mut tasks = Vec::new();
    for (key, (variation, b)) in &base_groups {
        let task = &key.0;
        let (_, c) = &current_groups[key];
        let seeds = |g: &Group<'_>| {
            let mut s: Vec<u64> = g.values().map(|r| r.seed).collect();
            s.sort_unstable();
            s
        };
        let (bs, cs) = (seeds(b), seeds(c));
        let shared = bs.iter().filter(|s| cs.binary_search(s).is_ok()).count();
        let (base_k, current_k) = (
            b.values().filter(|r| r.success_once).count(),
            c.values().filter(|r| r.success_once).count(),
        );
        let (test, pass_to_fail, fail_to_pass, p_value) = if bs == cs {
            let by_seed: BTreeMap<u64, bool> =
                c.values().map(|r| (r.seed, r.success_once)).collect();
            let (mut down, mut up) = (Vec::new(), Vec::new());
            for r in b.values() {
                match (r.success_once, by_seed[&r.seed]) {
                    (true, false) => down.push(r.seed),
                    (false, true) => up.push(r.seed),
                    _ => {}
                }
            }
            let p = mcnemar_one_sided(down.len() as u64, up.len() as u64);
            ("mcnemar", down, up, p)
        } else if shared == 0 {
            let p = fisher_lower(
                base_k as u64,
                b.len() as u64,
                current_k as u64,
                c.len() as u64,
            );
            ("fisher", Vec::new(), Vec::new(), p)
        } else {
            return Err(format!(
                "{task}: the runs share {shared} of their seeds but not all ({} and {}); compare runs \
                 with the same --seed (paired) or wholly different ones (unpaired)",
                bs.len(),
                cs.len()
            ));
        };
        let ((base_fps, base_ms), (current_fps, current_ms)) = (speed(b), speed(c));
        let slower = base_fps.is_finite()
            && current_fps.is_finite()
            && current_fps < base_fps * (1.0 - options.fps_tolerance);
        let laggier = is_timed(base_ms)
            && current_ms.is_finite()
            && current_ms > base_ms * (1.0 + options.fps_tolerance);
        tasks.push(TaskComparison {
            task: task.clone(),
            variation: variation.clone(),
            base_n: b.len(),
            base_successes: base_k,
            current_n: c.len(),
            current_successes: current_k,
            test: test.into(),
            pass_to_fail,
            fail_to_pass,
            p_value,
            p_holm: p_value,
            success_regression: false,
            base_fps,
            current_fps,
            base_policy_ms: base_ms,
            current_policy_ms: current_ms,
            speed_regression: slower || laggier,
            verdict: String::new(),
        });
    }
    let adjusted = holm(&tasks.iter().map(|t| t.p_value).collect::<Vec<_>>());
    for (t, p) in tasks.iter_mut().zip(adjusted) {
        t.p_holm = p;
        t.success_regression = p < options.alpha;
        t.verdict = if t.success_regression || t.speed_regression {
            "regression".into()
        } else {
            "ok".into()
        };
    }
    Ok(Comparison {
        alpha: options.alpha,
        fps_tolerance: options.fps_tolerance,
        regression: tasks.iter().any(|t| t.verdict == "regression"),
        tasks,
        notes: Vec::new(),
    })
}

impl TaskComparison {
    /// The verdict with what triggered it: `regression (success, speed)`, `ok`.
    fn verdict_reason(&self) -> String {
        let causes: Vec<&str> = [
            (self.success_regression, "success"),
            (self.speed_regression, "speed"),
        ]
        .iter()
        .filter(|(flagged, _)| *flagged)
        .map(|(_, cause)| *cause)
        .collect();
        match causes.is_empty() {
            true => self.verdict.clone(),
            false => format!("{} ({})", self.verdict, causes.join(", ")),
        }
    }
}

impl Comparison {
    /// A Markdown table (for pull requests and job summaries); `plain` drops the pipes' header rule.
    pub fn to_table(&self, markdown: bool) -> String {
        let mut out = String::new();
        let header = [
            "task",
            "base",
            "current",
            "test",
            "p (Holm)",
            "flipped pass->fail",
            "loop FPS",
            "policy ms/action",
            "verdict",
        ];
        let row = |cells: Vec<String>| {
            if markdown {
                format!("| {} |\n", cells.join(" | "))
            } else {
                format!("{}\n", cells.join("  "))
            }
        };
        out.push_str(&row(header.iter().map(|s| s.to_string()).collect()));
        if markdown {
            out.push_str(&format!("|{}\n", "---|".repeat(header.len())));
        }
        for t in &self.tasks {
            let name = if t.variation.is_empty() || t.variation == "0" {
                t.task.clone()
            } else {
                format!("{} ({})", t.task, t.variation)
            };
            let flipped = if t.pass_to_fail.is_empty() {
                "-".to_string()
            } else {
                t.pass_to_fail
                    .iter()
                    .map(u64::to_string)
                    .collect::<Vec<_>>()
                    .join(" ")
            };
            out.push_str(&row(vec![
                name,
                format!("{}/{}", t.base_successes, t.base_n),
                format!("{}/{}", t.current_successes, t.current_n),
                t.test.clone(),
                format!("{:.4} ({:.4})", t.p_value, t.p_holm),
                flipped,
                format!("{:.1} -> {:.1}", t.base_fps, t.current_fps),
                // Untimed ("-") as the verdict treats it.
                match is_timed(t.base_policy_ms) {
                    true => format!("{:.1} -> {:.1}", t.base_policy_ms, t.current_policy_ms),
                    false => "-".into(),
                },
                t.verdict_reason(),
            ]));
        }
        out.push_str(&format!(
            "{}overall: {} (alpha {} after Holm across {} task(s); speed tolerance {:.0}%)\n",
            if markdown { "\n" } else { "" },
            if self.regression {
                "REGRESSION"
            } else {
                "no regression"
            },
            self.alpha,
            self.tasks.len(),
            100.0 * self.fps_tolerance
        ));
        for note in &self.notes {
            out.push_str(&format!(
                "{}note: {note}\n",
                if markdown { "\n" } else { "" }
            ));
        }
        out
    }
}
