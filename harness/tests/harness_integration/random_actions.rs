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

/// Episodes of the first million uniform random actions (`harness --task all --policy uniform
/// --action-mode M --trials 100`) that ended in an error row: (task, variation, seed, mode, the
/// actions taken before the error).
type Case = (&'static str, usize, u64, ActionMode, usize);

/// 11 with a light body (block, dirt, umbrella) spinning past the old 150 rad/s check: none
/// moves a point at 25 m/s.
const SPUN: [Case; 11] = [
    (
        "pick_and_place",
        1,
        7483672299102598611,
        ActionMode::JointVelocity,
        84,
    ),
    (
        "take_umbrella_out_of_umbrella_stand",
        0,
        3884234047728266056,
        ActionMode::JointPosition,
        140,
    ),
    (
        "sweep_to_dustpan",
        0,
        13029870146531293801,
        ActionMode::JointPositionDelta,
        141,
    ),
    (
        "sweep_to_dustpan",
        0,
        18361946844397800439,
        ActionMode::EePose,
        5,
    ),
    (
        "sweep_to_dustpan",
        0,
        14650563216629508771,
        ActionMode::EePose,
        13,
    ),
    (
        "sweep_to_dustpan",
        0,
        7276077507420221167,
        ActionMode::EePose,
        1,
    ),
    (
        "take_umbrella_out_of_umbrella_stand",
        0,
        17683561094294973885,
        ActionMode::EePose,
        14,
    ),
    (
        "take_umbrella_out_of_umbrella_stand",
        0,
        8116418116876366692,
        ActionMode::EePose,
        0,
    ),
    (
        "take_umbrella_out_of_umbrella_stand",
        0,
        13195383544878075902,
        ActionMode::EePose,
        12,
    ),
    (
        "take_umbrella_out_of_umbrella_stand",
        0,
        4788184004418529839,
        ActionMode::EePose,
        6,
    ),
    (
        "take_umbrella_out_of_umbrella_stand",
        0,
        9127707255325169937,
        ActionMode::EePose,
        9,
    ),
];

/// 6 with a finger thrown at about 28 m/s after the fingers, pressed between an obstacle and the
/// arm, broke their limits and their coupling. Not fixed: `SimConfig::finger_armature` 0.1
/// passes them, but changes the expert's baseline trajectories.
const FINGERS: [Case; 6] = [
    (
        "close_box",
        0,
        6118911485885082328,
        ActionMode::JointPosition,
        162,
    ),
    (
        "toilet_seat_down",
        0,
        12167800468731376435,
        ActionMode::JointPosition,
        44,
    ),
    (
        "take_umbrella_out_of_umbrella_stand",
        0,
        1122036006498760268,
        ActionMode::JointPosition,
        62,
    ),
    (
        "unplug_charger",
        0,
        1137188992750158130,
        ActionMode::JointPosition,
        14,
    ),
    (
        "toilet_seat_down",
        0,
        4016939914523311744,
        ActionMode::EePose,
        3,
    ),
    (
        "toilet_seat_down",
        0,
        1693384841730656942,
        ActionMode::EePose,
        3,
    ),
];

/// 1 in the second million (with 0.1 kg of finger armature): the broom, welded to the hand by
/// the `attach` grasp, driven into the table by the arm's full torque and thrown at 73 m/s.
const WELDED: [Case; 1] = [(
    "sweep_to_dustpan",
    0,
    1404448347972097226,
    ActionMode::EePose,
    9,
)];

/// The second million's physics: 0.1 kg of armature on each finger's slide.
fn second_million() -> harness::sim::SimConfig {
    harness::sim::SimConfig {
        finger_armature: 0.1,
        ..Default::default()
    }
}

fn replay(cases: &[Case], config: harness::sim::SimConfig) {
    for &(name, variation, seed, mode, failed_after) in cases {
        let task = tasks::find(name).unwrap();
        let config = EpisodeConfig {
            sim: config.clone(),
            ..EpisodeConfig::for_task(task.as_ref(), Some(mode))
        };
        let mut env = Env::new(config.clone(), None);
        let episode = tasks::episode(task.as_ref(), variation, seed).unwrap();
        let start = episode_start(task.as_ref(), variation, seed, &episode, &config);
        env.reset_to(episode, start.clone(), false).unwrap();
        let mut policy = Uniform::new(harness::engine::action_bounds);
        policy.reset(&start).unwrap();
        for step in 0..=failed_after.min(config.max_steps - 1) {
            let observation = env.observe().unwrap();
            let action = policy.act(&observation).unwrap();
            let outcome = env.step(&action).unwrap_or_else(|e| {
                panic!("{name} seed {seed} in {}, action {step}: {e}", mode.name())
            });
            if outcome.done {
                break;
            }
        }
    }
}

#[test]
fn the_bodies_that_once_spun_past_the_check_run_through() {
    replay(&SPUN, harness::sim::SimConfig::default());
}

/// The known finger defect: passes with 0.1 kg of finger armature, fails without.
/// `cargo test -p harness --test harness_integration fingers -- --ignored`.
#[test]
#[ignore]
fn the_fingers_that_once_exploded_run_through_with_armature() {
    replay(&FINGERS, second_million());
}

#[test]
fn a_welded_body_pressed_into_the_table_slips_out_of_the_grasp() {
    replay(&WELDED, second_million());
}
