//! The policy interface: a policy is reset at the start of each episode, then asked for one action
//! per control step.

use crate::action::ActionMode;
use crate::observation::Observation;

/// What a policy is told when an episode starts.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeStart {
    pub task: String,
    pub variation: usize,
    /// The episode's seed: the only source of randomness a policy may use, so that an episode is a
    /// pure function of (task, variation, seed, policy, config).
    pub seed: u64,
    pub instruction: String,
    pub action_mode: ActionMode,
    /// Control period (s).
    pub control_dt: f64,
    /// Time the fingers take from fully closed to fully open (s).
    pub gripper_travel_time: f64,
    /// The task's scripted plan: TCP keyframes `[x, y, z, qw, qx, qy, qz, gripper]`. Privileged
    /// information that only the expert reads.
    pub expert_plan: Vec<[f64; 8]>,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PolicyError {
    /// The policy cannot act in this setting (an action mode it does not support).
    #[error("{0}")]
    Unsupported(String),
    /// The policy failed during the episode; the episode ends with this as its error status.
    #[error("{0}")]
    Failed(String),
}

pub trait Policy: Send {
    /// The name results record, e.g. `expert`.
    fn name(&self) -> &str;
    fn reset(&mut self, start: &EpisodeStart) -> Result<(), PolicyError>;
    /// The next action in the episode's action mode (its length is `action_mode.dim()`).
    fn act(&mut self, observation: &Observation) -> Result<Vec<f64>, PolicyError>;
    /// Whether the policy reads camera images; the engine skips rendering for one that does not
    /// unless images are asked for.
    fn uses_images(&self) -> bool {
        true
    }
    /// What the policy reports about the episode so far (`key=value` pairs separated by spaces),
    /// recorded in episodes.csv's `policy_notes` column: a pure function of the episode, like the
    /// actions (MinD gives its calls per stage and the latent's age there).
    fn notes(&self) -> String {
        String::new()
    }
    /// Wall-time figures of the episode so far (`key=value` pairs), recorded in episodes.csv's
    /// `policy_timing` column: the only policy output that differs between equal runs.
    fn timing(&self) -> String {
        String::new()
    }
    /// `--record latents`: from the next reset on, keep the policy's internal features at each of
    /// its planning calls ([`results::latents`]), with the decoded frames where `frames` is set
    /// and the policy has them. False for a policy with no features to record.
    fn record_features(&mut self, _frames: bool) -> bool {
        false
    }
    /// The features recorded over the episode so far, taken (the next episode starts empty).
    fn take_features(&mut self) -> Option<results::latents::FeatureLog> {
        None
    }
}
