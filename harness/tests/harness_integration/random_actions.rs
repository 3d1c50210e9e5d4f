//! Any action inside a mode's bounds is safe: uniform random actions (gymnasium's
//! `action_space.sample()`) in every mode on every task, with the world finite after every step.
//! Short here; `harness --task all --policy uniform --action-mode M` is the long version.

use harness::engine::{episode_start, Env, EpisodeConfig};
use policy::baselines::Uniform;
use policy::{ActionMode, Observation, Policy};

/// Actions per episode: whole episodes in the joint modes, a few keyframe motions in `ee_pose`
/// (each a planned motion of up to seconds).
fn actions(mode: ActionMode) -> usize {
    match mode {
        ActionMode::EePose => 4,
        _ => 60,
    }
}

#[test]
fn uniform_random_actions_in_every_mode_on_every_task_keep_the_world_finite() {
    for task in tasks::all() {
        for mode in ActionMode::ALL {
            for variation in 0..task.variations() {
                let seed = 7 + variation as u64;
                let config = EpisodeConfig::for_task(task.as_ref(), Some(mode));
                let mut env = Env::new(config.clone(), None);
                let episode = tasks::episode(task.as_ref(), variation, seed).unwrap();
                let start = episode_start(task.as_ref(), variation, seed, &episode, &config);
                env.reset_to(episode, start.clone(), false).unwrap();
                let mut policy = Uniform::new(harness::engine::action_bounds);
                policy.reset(&start).unwrap();
                let (low, high) = harness::engine::action_bounds(mode);
                let name = format!("{} variation {variation} in {}", task.name(), mode.name());
                for step in 0..actions(mode).min(config.max_steps) {
                    let observation: Observation = env.observe().unwrap();
                    let action = policy.act(&observation).unwrap();
                    assert!(
                        action
                            .iter()
                            .zip(&low)
                            .zip(&high)
                            .all(|((a, l), h)| l <= a && a <= h),
                        "{name}: {action:?} is outside the bounds"
                    );
                    let outcome = env
                        .step(&action)
                        .unwrap_or_else(|e| panic!("{name}, action {step} {action:?}: {e}"));
                    let state = env.observe().unwrap().state;
                    assert!(
                        state
                            .joints
                            .iter()
                            .chain(&state.joint_velocities)
                            .all(|q| q.is_finite())
                            && state.tcp_pose.iter().all(|v| v.is_finite()),
                        "{name}, action {step}: the robot's state is not finite: {state:?}"
                    );
                    if outcome.done {
                        break;
                    }
                }
            }
        }
    }
}
