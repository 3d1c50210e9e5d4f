//! One episode of a policy on the engine ([`crate::engine::Env`]): observe, ask the policy, act,
//! check success; timed part by part. What happens is reported to sinks ([`EpisodeSink`]: the
//! MCAP recording, the GIF, the demonstration writer), which the loop knows only through the
//! trait.

use std::time::Instant;

use policy::{ActionMode, EpisodeStart, Observation, Policy};
use tasks::{Episode, Task};

pub use results::Status;

use crate::engine::{episode_start, Env, EpisodeConfig, StepOutcome};
use crate::sim::SimConfig;

#[derive(Debug, Clone, PartialEq)]
pub struct RolloutResult {
    pub success_once: bool,
    pub success_at_end: bool,
    /// The action after which the task first succeeded (1-based).
    pub first_success_step: Option<usize>,
    /// Actions taken.
    pub steps: usize,
    /// Control periods simulated (more than `steps` in `ee_pose`, where one keyframe takes many).
    pub control_steps: usize,
    pub status: Status,
    pub error: Option<String>,
    /// The task's graded progress at the end (the removed fraction of marks), if it has one.
    pub progress: Option<f64>,
    pub rejected_actions: u64,
    /// Simulated seconds, wall seconds, and the wall seconds spent in each part.
    pub sim_time: f64,
    pub wall_time: f64,
    pub policy_seconds: f64,
    pub physics_seconds: f64,
    pub render_seconds: f64,
    /// A signal stopped the run during the episode: it is abandoned, not recorded.
    pub interrupted: bool,
}

impl RolloutResult {
    /// An episode that ended with `message` before (or instead of) running.
    pub fn failed(message: String) -> RolloutResult {
        RolloutResult {
            status: Status::Error,
            error: Some(message),
            ..RolloutResult::not_started()
        }
    }

    /// Nothing run yet: no step, no success, a timeout unless something changes it.
    fn not_started() -> RolloutResult {
        RolloutResult {
            success_once: false,
            success_at_end: false,
            first_success_step: None,
            steps: 0,
            control_steps: 0,
            status: Status::Timeout,
            error: None,
            progress: None,
            rejected_actions: 0,
            sim_time: 0.0,
            wall_time: 0.0,
            policy_seconds: 0.0,
            physics_seconds: 0.0,
            render_seconds: 0.0,
            interrupted: false,
        }
    }
}

/// Something that follows an episode as it runs (a recording, a video, a demonstration). An
/// error ends the episode with an error status naming [`EpisodeSink::part`].
pub trait EpisodeSink {
    /// The part's name in an error status (`recording`, `video`, `demonstration`).
    fn part(&self) -> &'static str;
    /// The episode has started: the world is settled and the policy reset.
    fn start(&mut self, env: &Env) -> Result<(), String>;
    /// The policy chose `action` from `observation`; the world has not moved yet.
    fn before_action(
        &mut self,
        _env: &Env,
        _observation: &Observation,
        _action: &[f64],
    ) -> Result<(), String> {
        Ok(())
    }
    /// Control periods between the mid-action observations this sink wants in
    /// [`EpisodeSink::during_action`] (0: none). With several sinks, the shortest wins.
    fn observe_every(&self) -> usize {
        0
    }
    /// The world during an action (as [`crate::engine::Env::step_observed`] sees it).
    fn during_action(&mut self, _observation: &Observation) -> Result<(), String> {
        Ok(())
    }
    /// The world after `action`.
    fn after_action(
        &mut self,
        _env: &Env,
        _observation: &Observation,
        _action: &[f64],
        _outcome: &StepOutcome,
    ) -> Result<(), String> {
        Ok(())
    }
    /// The episode is over (`result` is final but for the wall time).
    fn finish(&mut self, env: &Env, policy: &str, result: &RolloutResult) -> Result<(), String>;
}

/// Runs `episode` with `policy` on `env`, reporting to `sinks`. Never panics on a failing part:
/// the result carries the error status instead. The cameras are rendered when the policy reads
/// images, when the configuration forces it, or when a sink follows the episode.
pub fn rollout(
    env: &mut Env,
    episode: Episode,
    start: &EpisodeStart,
    policy: &mut dyn Policy,
    sinks: &mut [&mut dyn EpisodeSink],
) -> RolloutResult {
    let began = Instant::now();
    let mut result = RolloutResult::not_started();
    let fail = |mut result: RolloutResult, env: &Env, message: String| {
        let times = env.times();
        result.physics_seconds = times.physics;
        result.render_seconds = times.render;
        result.status = Status::Error;
        result.error = Some(message);
        result.wall_time = began.elapsed().as_secs_f64();
        result
    };
    let render = policy.uses_images() || env.config().force_render || !sinks.is_empty();
    if let Err(e) = env.reset_to(episode, start.clone(), render) {
        return fail(result, env, e.to_string());
    }
    if let Err(e) = policy.reset(start) {
        return fail(result, env, format!("policy: {e}"));
    }
    for sink in sinks.iter_mut() {
        if let Err(e) = sink.start(env) {
            return fail(result, env, format!("{}: {e}", sink.part()));
        }
    }
    let observe_every = sinks
        .iter()
        .map(|s| s.observe_every())
        .filter(|&n| n > 0)
        .min()
        .unwrap_or(0);
    while result.steps < env.config().max_steps {
        if let Some(signal) = crate::interrupt::requested() {
            result.interrupted = true;
            let why = format!(
                "abandoned: {} stopped the run",
                crate::interrupt::name(signal)
            );
            return fail(result, env, why);
        }
        let observation = match env.observe() {
            Ok(o) => o,
            Err(e) => return fail(result, env, e.to_string()),
        };
        let t = Instant::now();
        let action = match policy.act(&observation) {
            Ok(action) => action,
            Err(e) => return fail(result, env, format!("policy: {e}")),
        };
        result.policy_seconds += t.elapsed().as_secs_f64();
        for sink in sinks.iter_mut() {
            if let Err(e) = sink.before_action(env, &observation, &action) {
                return fail(result, env, format!("{}: {e}", sink.part()));
            }
        }
        let mut sink_error = None;
        let stepped = env.step_observed(&action, observe_every, &mut |observation| {
            for sink in sinks.iter_mut().filter(|s| s.observe_every() > 0) {
                if sink_error.is_none() {
                    if let Err(e) = sink.during_action(&observation) {
                        sink_error = Some(format!("{}: {e}", sink.part()));
                    }
                }
            }
        });
        let outcome = match (stepped, sink_error) {
            (Err(e), _) => return fail(result, env, e.to_string()),
            (_, Some(e)) => return fail(result, env, e),
            (Ok(outcome), None) => outcome,
        };
        result.steps = outcome.steps;
        result.progress = outcome.progress;
        if let Some(p) = result.progress {
            tracing::trace!("step {}: progress {p:.3}", result.steps);
        }
        for sink in sinks.iter_mut() {
            if let Err(e) = sink.after_action(env, &observation, &action, &outcome) {
                return fail(result, env, format!("{}: {e}", sink.part()));
            }
        }
        if outcome.success && !result.success_once {
            result.success_once = true;
            result.first_success_step = Some(result.steps);
        }
        if outcome.done {
            break;
        }
    }
    result.success_at_end = env.success();
    result.status = if result.success_once {
        Status::Ok
    } else {
        Status::Timeout
    };
    let world = env.world().expect("the episode is running");
    result.rejected_actions = world.rejected_actions;
    (result.sim_time, result.control_steps) = env.elapsed();
    let times = env.times();
    result.physics_seconds = times.physics;
    result.render_seconds = times.render;
    for sink in sinks.iter_mut() {
        if let Err(e) = sink.finish(env, policy.name(), &result) {
            return fail(result, env, format!("{}: {e}", sink.part()));
        }
    }
    result.wall_time = began.elapsed().as_secs_f64();
    result
}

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

/// Runs the expert in the task's own action mode ([`Task::default_action_mode`]).
pub fn run_expert(
    task: &dyn Task,
    variation: usize,
    seed: u64,
    config: SimConfig,
) -> Result<ExpertOutcome, String> {
    run_expert_in(task, variation, seed, config, task.default_action_mode())
}

/// The episode `(variation, seed)` of `task` and the start the expert is told, without cameras.
fn expert_episode(
    task: &dyn Task,
    variation: usize,
    seed: u64,
    config: SimConfig,
    mode: ActionMode,
) -> Result<(Episode, EpisodeConfig, EpisodeStart), String> {
    let episode = tasks::episode(task, variation, seed)?;
    let config = EpisodeConfig {
        sim: config,
        image_size: 0,
        ..EpisodeConfig::for_task(task, Some(mode))
    };
    let start = episode_start(task, variation, seed, &episode, &config);
    Ok((episode, config, start))
}

/// Runs the scripted expert ([`policy::expert::Expert`]) on episode `(variation, seed)` without
/// cameras, stopping at the first success: in `ee_pose` its keyframes one action each, in
/// `ee_delta` the same keyframes followed step by step, for at most the task's step limit in the
/// mode.
pub fn run_expert_in(
    task: &dyn Task,
    variation: usize,
    seed: u64,
    config: SimConfig,
    mode: ActionMode,
) -> Result<ExpertOutcome, String> {
    let (episode, config, start) = expert_episode(task, variation, seed, config, mode)?;
    let mut env = Env::new(config, None);
    let mut expert = policy::expert::Expert::new();
    let result = rollout(&mut env, episode, &start, &mut expert, &mut []);
    Ok(ExpertOutcome {
        success: result.success_once,
        actions: result.steps,
        control_steps: result.control_steps,
        progress: result.progress,
        error: result.error,
    })
}

#[cfg(test)]
mod tests {
    use super::expert_episode;
    use crate::sim::SimConfig;
    use policy::ActionMode;

    #[test]
    fn the_expert_is_told_the_episode_it_runs() {
        let task = tasks::find("close_box").unwrap();
        let (episode, _, start) = expert_episode(
            task.as_ref(),
            0,
            7,
            SimConfig::default(),
            ActionMode::EePose,
        )
        .unwrap();
        assert_eq!((start.variation, start.seed), (0, 7));
        let built = tasks::episode(task.as_ref(), 0, 7).unwrap();
        assert_eq!(episode.instruction, built.instruction);
        assert_eq!(episode.expert, built.expert);
        let task = tasks::find("pick_and_place").unwrap();
        let (_, _, start) = expert_episode(
            task.as_ref(),
            1,
            3,
            SimConfig::default(),
            ActionMode::EeDelta,
        )
        .unwrap();
        assert_eq!((start.variation, start.seed), (1, 3));
    }
}
