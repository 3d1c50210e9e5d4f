//! Each task's expert over 25 seeded episodes per variation, in the task's own action mode
//! (`ee_pose` keyframes on RLBench, `ee_delta` steps on the real-world tasks). The bar is at least
//! 24 successes (issues #5 and #6), and 20 for pick_and_place in the `physical` grasp mode.

use harness::rollout::{run_expert, run_expert_in};
use harness::sim::{GraspMode, SimConfig};
use policy::ActionMode;

const TRIALS: u64 = 25;

/// Successes of the expert over the seeds, printing the failures.
fn solved(task: &dyn tasks::Task, variation: usize, config: &SimConfig, mode: ActionMode) -> usize {
    let mut failures = Vec::new();
    for seed in 0..TRIALS {
        let outcome = run_expert_in(task, variation, seed, config.clone(), mode).unwrap();
        if !outcome.success {
            failures.push((seed, outcome));
        }
    }
    let successes = TRIALS as usize - failures.len();
    eprintln!(
        "{} {} ({}, {:?} grasp): expert {successes}/{TRIALS}; failures {failures:?}",
        task.name(),
        task.variation_name(variation),
        mode.name(),
        config.grasp
    );
    successes
}

#[test]
fn experts_solve_their_tasks() {
    let mut report = Vec::new();
    for task in tasks::all() {
        for variation in 0..task.variations() {
            let successes = solved(
                task.as_ref(),
                variation,
                &SimConfig::default(),
                task.default_action_mode(),
            );
            report.push((task.name(), task.variation_name(variation), successes));
        }
    }
    for (name, variation, successes) in &report {
        assert!(
            *successes >= 24,
            "{name} {variation}: expert solved {successes}/{TRIALS} (must be >= 24)"
        );
    }
}

#[test]
fn real_world_experts_also_solve_their_tasks_by_keyframes() {
    for task in tasks::all()
        .into_iter()
        .filter(|t| t.suite() == tasks::Suite::Real)
    {
        for variation in 0..task.variations() {
            let successes = solved(
                task.as_ref(),
                variation,
                &SimConfig::default(),
                ActionMode::EePose,
            );
            assert!(
                successes >= 24,
                "{} {}: keyframe expert solved {successes}/{TRIALS}",
                task.name(),
                task.variation_name(variation)
            );
        }
    }
}

#[test]
fn pick_and_place_is_solved_with_a_physical_grasp() {
    let task = tasks::find("pick_and_place").unwrap();
    let physical = SimConfig {
        grasp: GraspMode::Physical,
        ..SimConfig::default()
    };
    for variation in 0..task.variations() {
        let successes = solved(task.as_ref(), variation, &physical, ActionMode::EeDelta);
        assert!(
            successes >= 20,
            "pick_and_place {}: physical-grasp expert solved {successes}/{TRIALS} (must be >= 20)",
            task.variation_name(variation)
        );
    }
}

#[test]
fn the_expert_refuses_modes_it_cannot_act_in() {
    let task = tasks::find("wipe_whiteboard").unwrap();
    let outcome = run_expert_in(
        task.as_ref(),
        0,
        0,
        SimConfig::default(),
        ActionMode::JointVelocity,
    )
    .unwrap();
    assert!(!outcome.success);
    assert!(outcome.error.unwrap().contains("joint_velocity"));
    // The default mode reports the wiped fraction as progress.
    let outcome = run_expert(task.as_ref(), 0, 0, SimConfig::default()).unwrap();
    assert!(outcome.success, "{outcome:?}");
    assert!(outcome.progress.unwrap() >= 1.0 - 1e-12);
}

/// Not part of the default run (about 20 s more): the other real-world tasks in the `physical` grasp
/// mode, for the README's table. `cargo test --release -p harness --test harness_integration task_experts -- --ignored`.
#[test]
#[ignore]
fn unplug_and_wipe_are_solved_with_a_physical_grasp() {
    let physical = SimConfig {
        grasp: GraspMode::Physical,
        ..SimConfig::default()
    };
    for name in ["unplug_charger", "wipe_whiteboard"] {
        let task = tasks::find(name).unwrap();
        let successes = solved(task.as_ref(), 0, &physical, ActionMode::EeDelta);
        assert!(successes >= 20, "{name}: {successes}/{TRIALS}");
    }
}
