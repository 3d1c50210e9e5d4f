//! One finished episode as the results record it: a row of `episodes.csv`.

use serde::{Deserialize, Serialize};

/// How an episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// It ran to its end: the task succeeded (or, continuing after success, the limit came).
    Ok,
    /// The step limit came without a success.
    Timeout,
    /// The simulation, the renderer or the policy failed; `error` says which and why.
    Error,
}

impl Status {
    pub fn name(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Timeout => "timeout",
            Status::Error => "error",
        }
    }
}

/// Identifies an episode within a run: everything else about it follows from these and the config.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct EpisodeKey {
    pub task: String,
    pub variation_index: usize,
    pub run: usize,
    pub trial: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRecord {
    pub task: String,
    /// The variation's name (`cube_to_bowl`), or its index where it has none.
    pub variation: String,
    pub variation_index: usize,
    pub instruction: String,
    /// 0-based run and trial.
    pub run: usize,
    pub trial: usize,
    pub seed: u64,
    pub policy: String,
    /// SHA-256 of the checkpoint's files, empty for policies without one.
    pub checkpoint_hash: String,
    pub action_mode: String,
    /// The task succeeded at some step; and still at the last step.
    pub success_once: bool,
    pub success_at_end: bool,
    /// The action after which it first succeeded (1-based); empty if it never did.
    pub first_success_step: Option<usize>,
    /// Actions taken, and control periods simulated (more in `ee_pose`, where a keyframe takes many).
    pub steps: usize,
    pub control_steps: usize,
    pub status: Status,
    /// Why the episode failed, for `status = error`; empty otherwise.
    pub error: String,
    /// The task's graded progress at the end (wipe_whiteboard's removed fraction); empty if none.
    pub progress: Option<f64>,
    /// Actions rejected by the sanitising rule (wrong length, NaN, infinity).
    pub rejected_actions: u64,
    /// The episode's MCAP file, relative to the run folder; empty when not recorded.
    #[serde(default)]
    pub recording: String,
    /// The episode's GIF (the outcome in its name), relative to the run folder; empty when none.
    #[serde(default)]
    pub video: String,
    /// The episode's features per planning call (`--record latents`, see [`crate::latents`]),
    /// relative to the run folder; empty when not recorded.
    #[serde(default)]
    pub latents: String,
    /// What the policy reports of the episode (`key=value` pairs): MinD's stage timings, the
    /// latent's age, random weights, the intervention. Empty for policies with nothing to say.
    #[serde(default)]
    pub policy_notes: String,
    /// The run's visual perturbations (`factor=level,...`; empty: none), drawn from `seed`.
    #[serde(default)]
    pub perturbation: String,
    /// Simulated seconds of the episode (after the scene settled).
    pub sim_time_s: f64,
    // Timing: wall-clock figures of this machine, the only columns that differ between equal runs.
    pub wall_time_s: f64,
    /// Policy calls per wall second spent in the policy; NaN where not measurable (a scripted
    /// policy's rate would measure the clock), `null` in JSON.
    #[serde(deserialize_with = "nan_if_null")]
    pub policy_hz: f64,
    /// Actions per wall second of the whole loop (simulation + rendering + policy).
    #[serde(deserialize_with = "nan_if_null")]
    pub control_hz: f64,
    /// Wall milliseconds per action in the simulation, the renderer and the policy.
    #[serde(deserialize_with = "nan_if_null")]
    pub sim_ms_per_step: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub render_ms_per_step: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub policy_ms_per_step: f64,
    /// The policy's own wall-time split (MinD: milliseconds per LoDiff, DiffMatcher and HiDiff
    /// call), `key=value` pairs; empty for policies without one.
    #[serde(default)]
    pub policy_timing: String,
}

/// A number that JSON wrote as `null` (serde_json's NaN) reads back as NaN.
fn nan_if_null<'de, D: serde::Deserializer<'de>>(deserializer: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(deserializer)?.unwrap_or(f64::NAN))
}

impl EpisodeRecord {
    pub fn key(&self) -> EpisodeKey {
        EpisodeKey {
            task: self.task.clone(),
            variation_index: self.variation_index,
            run: self.run,
            trial: self.trial,
        }
    }

    /// The record without its timing columns: equal for the same episode on any machine, worker
    /// count or order.
    pub fn without_timing(&self) -> EpisodeRecord {
        EpisodeRecord {
            wall_time_s: 0.0,
            policy_hz: 0.0,
            control_hz: 0.0,
            sim_ms_per_step: 0.0,
            render_ms_per_step: 0.0,
            policy_ms_per_step: 0.0,
            policy_timing: String::new(),
            ..self.clone()
        }
    }
}
