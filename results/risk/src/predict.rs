//! The failure predictor: from what a policy computed during its first k actions, does the
//! episode fail? Each episode is one sample (so the folds are grouped by episode): the mean of its
//! planning calls' features made before action k, for the episodes still running at k.

use serde::Serialize;

use crate::episodes::{Episode, LATENT_FEATURES};
use crate::linalg::{Logistic, Pca};
use crate::metrics::{self, Estimate};

/// What a predictor reads besides the task (every set has the task as a one-hot).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FeatureSet {
    /// The task alone: its failure rate.
    Task,
    /// The robot state (the mean over the calls and the last call's): no latents.
    State,
    /// One latent feature (an index into [`LATENT_FEATURES`]) by its principal components.
    Latent(usize),
    /// The state and every latent.
    All,
}

impl FeatureSet {
    pub fn label(&self) -> String {
        match self {
            FeatureSet::Task => "task".into(),
            FeatureSet::State => "task + robot state (no latents)".into(),
            FeatureSet::Latent(i) => format!("task + {}", LATENT_FEATURES[*i]),
            FeatureSet::All => "task + robot state + all latents".into(),
        }
    }

    fn latents(&self) -> Vec<usize> {
        match self {
            FeatureSet::Latent(i) => vec![*i],
            FeatureSet::All => (0..LATENT_FEATURES.len()).collect(),
            _ => Vec::new(),
        }
    }

    fn state(&self) -> bool {
        matches!(self, FeatureSet::State | FeatureSet::All)
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct Options {
    /// The predictions are made before these actions.
    pub first_steps: Vec<usize>,
    /// Principal components kept of each latent (fitted on the training folds only).
    pub components: usize,
    pub folds: usize,
    /// L2 penalty on the standardised weights.
    pub lambda: f64,
    /// Failure probability at or above which an episode is predicted to fail.
    pub threshold: f64,
    pub resamples: usize,
}

impl Default for Options {
    fn default() -> Options {
        Options {
            first_steps: vec![1, 9],
            components: 8,
            folds: 5,
            lambda: 1.0,
            threshold: 0.5,
            resamples: 2000,
        }
    }
}

/// One predictor's cross-validated scores. Positive = failure: `tpr` is the share of failures
/// predicted (the paper's 74%), `tnr` of successes predicted (its 76%).
#[derive(Debug, Clone, Serialize)]
pub struct Scores {
    pub first_steps: usize,
    pub features: FeatureSet,
    pub label: String,
    pub auroc: Estimate,
    pub tpr: Estimate,
    pub tnr: Estimate,
}

/// The episodes one prediction horizon covers.
#[derive(Debug, Clone, Serialize)]
pub struct Horizon {
    pub first_steps: usize,
    pub successes: usize,
    pub failures: usize,
    /// Episodes that had ended by then, left out.
    pub ended_before: usize,
    pub folds: usize,
    /// Actions the failed episodes still took after the prediction: the median and its interval.
    pub lead_actions: Estimate,
    pub scores: Vec<Scores>,
    /// Why nothing was predicted (too few episodes of a class); empty when it was.
    pub not_evaluated: String,
}

fn mean_of(rows: impl Iterator<Item = Vec<f64>>) -> Vec<f64> {
    let mut sum: Vec<f64> = Vec::new();
    let mut n = 0.0f64;
    for row in rows {
        if sum.is_empty() {
            sum = vec![0.0; row.len()];
        }
        for (s, v) in sum.iter_mut().zip(&row) {
            *s += v;
        }
        n += 1.0;
    }
    sum.iter().map(|s| s / n.max(1.0)).collect()
}

/// One episode's inputs before action `k`: the mean of each latent, the mean and last state.
struct Sample {
    task: usize,
    latents: Vec<Vec<f64>>,
    state: Vec<f64>,
    failure: bool,
    lead: f64,
}

fn sample(e: &Episode, k: usize, tasks: &[String]) -> Sample {
    let calls: Vec<_> = e.calls.iter().filter(|c| c.step < k).collect();
    let latents = (0..LATENT_FEATURES.len())
        .map(|i| mean_of(calls.iter().map(|c| c.latents[i].clone())))
        .collect();
    let mut state = mean_of(calls.iter().map(|c| c.state.clone()));
    state.extend(calls.last().map_or_else(Vec::new, |c| c.state.clone()));
    Sample {
        task: tasks.iter().position(|t| t == &e.task).unwrap_or(0),
        latents,
        state,
        failure: !e.success,
        lead: e.steps.saturating_sub(k) as f64,
    }
}

fn inputs(s: &Sample, set: FeatureSet, tasks: usize, pcas: &[Option<Pca>]) -> Vec<f64> {
    let mut row = vec![0.0; tasks.saturating_sub(1)];
    // One-hot without the first task (the intercept carries it).
    if s.task > 0 {
        row[s.task - 1] = 1.0;
    }
    if set.state() {
        row.extend(&s.state);
    }
    for i in set.latents() {
        if let Some(pca) = &pcas[i] {
            row.extend(pca.project(&s.latents[i]));
        }
    }
    row
}

/// The feature sets the run's latents allow.
pub fn feature_sets(episodes: &[Episode]) -> Vec<FeatureSet> {
    let mut sets = vec![FeatureSet::Task, FeatureSet::State];
    let has = |i: usize| {
        episodes
            .iter()
            .all(|e| e.calls.iter().all(|c| !c.latents[i].is_empty()))
    };
    let present: Vec<usize> = (0..LATENT_FEATURES.len()).filter(|&i| has(i)).collect();
    sets.extend(present.iter().map(|&i| FeatureSet::Latent(i)));
    if !present.is_empty() {
        sets.push(FeatureSet::All);
    }
    sets
}

/// Out-of-fold failure probabilities of one feature set.
fn cross_validate(
    samples: &[Sample],
    fold: &[usize],
    folds: usize,
    set: FeatureSet,
    tasks: usize,
    options: &Options,
) -> Result<Vec<f64>, String> {
    let mut out = vec![f64::NAN; samples.len()];
    for f in 0..folds {
        let train: Vec<usize> = (0..samples.len()).filter(|&i| fold[i] != f).collect();
        let pcas: Vec<Option<Pca>> = (0..LATENT_FEATURES.len())
            .map(|i| {
                // A latent the model lacks (an action-only model has no LoDiff) adds nothing.
                if !set.latents().contains(&i) || samples[train[0]].latents[i].is_empty() {
                    return Ok(None);
                }
                let rows: Vec<Vec<f64>> = train
                    .iter()
                    .map(|&j| samples[j].latents[i].clone())
                    .collect();
                Pca::fit(&rows, options.components).map(Some)
            })
            .collect::<Result<_, String>>()?;
        let rows: Vec<Vec<f64>> = train
            .iter()
            .map(|&j| inputs(&samples[j], set, tasks, &pcas))
            .collect();
        let y: Vec<bool> = train.iter().map(|&j| samples[j].failure).collect();
        let model = Logistic::fit(&rows, &y, options.lambda)?;
        for i in (0..samples.len()).filter(|&i| fold[i] == f) {
            out[i] = model.probability(&inputs(&samples[i], set, tasks, &pcas));
        }
    }
    Ok(out)
}

pub fn evaluate(
    episodes: &[Episode],
    tasks: &[String],
    options: &Options,
) -> Result<Vec<Horizon>, String> {
    let sets = feature_sets(episodes);
    let mut horizons = Vec::new();
    for &k in &options.first_steps {
        let running: Vec<&Episode> = episodes
            .iter()
            .filter(|e| e.steps > k.saturating_sub(1) && e.calls.iter().any(|c| c.step < k))
            .collect();
        let samples: Vec<Sample> = running.iter().map(|e| sample(e, k, tasks)).collect();
        let failures = samples.iter().filter(|s| s.failure).count();
        let successes = samples.len() - failures;
        let folds = options.folds.min(failures).min(successes);
        let leads: Vec<f64> = samples
            .iter()
            .filter(|s| s.failure)
            .map(|s| s.lead)
            .collect();
        let lead_actions = metrics::bootstrap(leads.len(), options.resamples, k as u64, |idx| {
            let mut v: Vec<f64> = idx.iter().map(|&i| leads[i]).collect();
            metrics::median(&mut v)
        });
        let mut horizon = Horizon {
            first_steps: k,
            successes,
            failures,
            ended_before: episodes.len() - running.len(),
            folds,
            lead_actions,
            scores: Vec::new(),
            not_evaluated: String::new(),
        };
        if folds < 2 {
            horizon.not_evaluated = format!(
                "{successes} successes and {failures} failures: a cross-validated predictor needs \
                 at least 2 of each"
            );
            horizons.push(horizon);
            continue;
        }
        let labels: Vec<bool> = samples.iter().map(|s| s.failure).collect();
        let fold = metrics::stratified_folds(&labels, folds, 0x5249_534b ^ k as u64);
        for &set in &sets {
            let p = cross_validate(&samples, &fold, folds, set, tasks.len(), options)?;
            let seed = 0x424f_4f54 ^ k as u64;
            let pick = |idx: &[usize]| -> (Vec<f64>, Vec<bool>) {
                (
                    idx.iter().map(|&i| p[i]).collect(),
                    idx.iter().map(|&i| labels[i]).collect(),
                )
            };
            let auroc = metrics::bootstrap(samples.len(), options.resamples, seed, |idx| {
                let (s, l) = pick(idx);
                metrics::auroc(&s, &l)
            });
            let tpr = metrics::bootstrap(samples.len(), options.resamples, seed, |idx| {
                let (s, l) = pick(idx);
                metrics::rates(&s, &l, options.threshold).0
            });
            let tnr = metrics::bootstrap(samples.len(), options.resamples, seed, |idx| {
                let (s, l) = pick(idx);
                metrics::rates(&s, &l, options.threshold).1
            });
            horizon.scores.push(Scores {
                first_steps: k,
                features: set,
                label: set.label(),
                auroc,
                tpr,
                tnr,
            });
        }
        horizons.push(horizon);
    }
    Ok(horizons)
}
