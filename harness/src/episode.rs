//! Running one task episode in the simulated world. Today: the scripted expert through the public
//! `ee_pose` action interface; the policy loop of issue #7 builds on the same pieces.

use policy::ActionMode;
use tasks::conditions::all_hold;
use tasks::{Episode, Task};

use crate::sim::{SimConfig, SimError, World};

/// Control steps RLBench lets a freshly placed scene settle before the first action.
pub const SETTLE_STEPS: usize = 10;

#[derive(Debug, Clone, PartialEq)]
pub struct ExpertOutcome {
    pub success: bool,
    /// Keyframe actions taken (at most the task's `ee_pose` step limit).
    pub actions: usize,
    pub control_steps: usize,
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

/// Runs the expert's keyframes, stopping as soon as every success condition holds.
pub fn run_expert(task: &dyn Task, episode: &Episode, config: SimConfig) -> ExpertOutcome {
    let mut outcome = ExpertOutcome {
        success: false,
        actions: 0,
        control_steps: 0,
        error: None,
    };
    let mut world = match start(episode, config) {
        Ok(world) => world,
        Err(e) => {
            outcome.error = Some(e.to_string());
            return outcome;
        }
    };
    let limit = task.step_limit(ActionMode::EePose);
    let mut succeeded = |w: &World| all_hold(&episode.success, w);
    for keyframe in episode.expert.iter().take(limit) {
        match world.act(ActionMode::EePose, &keyframe.action(), &mut succeeded) {
            Ok(report) => {
                outcome.actions += 1;
                outcome.control_steps += report.control_steps;
                if let Some(why) = report.unreachable {
                    tracing::debug!(
                        "{}: keyframe {} unreachable: {why}",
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
        if all_hold(&episode.success, &world) {
            outcome.success = true;
            break;
        }
    }
    outcome
}

/// Control steps after the expert's last keyframe, as RLBench's demo generator allows.
pub const EXTRA_STEPS: usize = 10;
