//! Running one task episode in the simulated world. Today: the scripted expert through the public
//! `ee_pose` and `ee_delta` action interfaces; the policy loop of issue #7 builds on the same pieces.

use policy::ActionMode;
use tasks::conditions::{all_hold, progress};
use tasks::{Episode, Task};

use crate::expert::KeyframeFollower;
use crate::sim::{SimConfig, SimError, World};

/// Control steps RLBench lets a freshly placed scene settle before the first action.
pub const SETTLE_STEPS: usize = 10;

#[derive(Debug, Clone, PartialEq)]
pub struct ExpertOutcome {
    pub success: bool,
    /// Actions taken (at most the task's step limit in the mode).
    pub actions: usize,
    pub control_steps: usize,
    /// The task's graded progress after the last step (the removed fraction of marks), if any.
    pub progress: Option<f64>,
    pub error: Option<String>,
}

/// Builds the world of an episode and lets it settle.
pub fn start(episode: &Episode, config: SimConfig) -> Result<World, SimError> {
    let mut world = World::new(&episode.scene, config)?;
    for _ in 0..SETTLE_STEPS {
        world.step_control()?;
    }
    Ok(world)
}

/// Runs the expert in the task's own action mode ([`Task::default_action_mode`]).
pub fn run_expert(task: &dyn Task, episode: &Episode, config: SimConfig) -> ExpertOutcome {
    run_expert_in(task, episode, config, task.default_action_mode())
}

/// Runs the expert, stopping as soon as every success condition holds: in `ee_pose` its keyframes
/// one action each, in `ee_delta` the same keyframes followed step by step ([`KeyframeFollower`]).
pub fn run_expert_in(
    task: &dyn Task,
    episode: &Episode,
    config: SimConfig,
    mode: ActionMode,
) -> ExpertOutcome {
    let mut outcome = ExpertOutcome {
        success: false,
        actions: 0,
        control_steps: 0,
        progress: None,
        error: None,
    };
    if !matches!(mode, ActionMode::EePose | ActionMode::EeDelta) {
        outcome.error = Some(format!(
            "the scripted expert acts in ee_pose or ee_delta, not {}",
            mode.name()
        ));
        return outcome;
    }
    let mut world = match start(episode, config) {
        Ok(world) => world,
        Err(e) => {
            outcome.error = Some(e.to_string());
            return outcome;
        }
    };
    let limit = task.step_limit(mode);
    let mut follower = KeyframeFollower::new(&episode.expert);
    let mut keyframes = episode.expert.iter();
    let mut succeeded = |w: &World| all_hold(&episode.success, w);
    while outcome.actions < limit {
        let action: Vec<f64> = match mode {
            ActionMode::EePose => match keyframes.next() {
                Some(k) => k.action().to_vec(),
                None => break,
            },
            _ if follower.finished() => break,
            _ => follower.action(&world).to_vec(),
        };
        match world.act(mode, &action, &mut succeeded) {
            Ok(report) => {
                outcome.actions += 1;
                outcome.control_steps += report.control_steps;
                if let Some(why) = report.unreachable {
                    tracing::debug!(
                        "{}: action {} unreachable: {why}",
                        task.name(),
                        outcome.actions
                    );
                }
            }
            Err(e) => {
                outcome.error = Some(e.to_string());
                return outcome;
            }
        }
        outcome.progress = progress(&episode.success, &world);
        if all_hold(&episode.success, &world) {
            outcome.success = true;
            return outcome;
        }
    }
    // RLBench's demos take up to 10 more steps when the last waypoint leaves the task unfinished
    // (a released object still falling into place).
    for _ in 0..EXTRA_STEPS {
        if let Err(e) = world.step_control() {
            outcome.error = Some(e.to_string());
            return outcome;
        }
        outcome.control_steps += 1;
        outcome.progress = progress(&episode.success, &world);
        if all_hold(&episode.success, &world) {
            outcome.success = true;
            break;
        }
    }
    outcome
}

/// Control steps after the expert's last keyframe, as RLBench's demo generator allows.
pub const EXTRA_STEPS: usize = 10;
