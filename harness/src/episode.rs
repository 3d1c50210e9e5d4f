//! Running one task episode in the simulated world. Today: the scripted expert through the public
//! `ee_pose` and `ee_delta` action interfaces; the policy loop of issue #7 builds on the same pieces.

use policy::ActionMode;
use tasks::{Episode, Task};

use crate::rollout::{episode_start, rollout, RolloutConfig};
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

/// Runs the scripted expert ([`policy::expert::Expert`]) without cameras, stopping at the first
/// success: in `ee_pose` its keyframes one action each, in `ee_delta` the same keyframes followed
/// step by step, for at most the task's step limit in the mode.
pub fn run_expert_in(
    task: &dyn Task,
    episode: &Episode,
    config: SimConfig,
    mode: ActionMode,
) -> ExpertOutcome {
    let rollout_config = RolloutConfig {
        action_mode: mode,
        max_steps: task.step_limit(mode),
        cameras: Vec::new(),
        image_size: 0,
        sim: config,
        continue_after_success: false,
        force_render: false,
    };
    let start = episode_start(task, 0, 0, episode, &rollout_config);
    let mut expert = policy::expert::Expert::new();
    let result = rollout(episode, &start, &mut expert, None, &rollout_config);
    ExpertOutcome {
        success: result.success_once,
        actions: result.steps,
        control_steps: result.control_steps,
        progress: result.progress,
        error: result.error,
    }
}
