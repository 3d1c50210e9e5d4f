//! Success must mean something: over 25 seeded episodes of every task and variation, neither doing
//! nothing nor acting at random succeeds more than once (the bar of issues #5 and #6), so the initial
//! state and noise do not trigger success.

use harness::engine::start_world as start;
use harness::sim::{SimConfig, World};
use policy::ActionMode;
use robots::random::{gaussian, uniform, ChaCha8Rng, SeedableRng};
use tasks::conditions::all_hold;

/// Runs `policy` in `mode` for the task's step limit in that mode; true if all success conditions
/// ever held.
fn succeeds_in(
    task: &dyn tasks::Task,
    variation: usize,
    seed: u64,
    mode: ActionMode,
    mut policy: impl FnMut(&World) -> Vec<f64>,
) -> bool {
    let episode = tasks::episode(task, variation, seed).unwrap();
    let mut world = start(&episode, SimConfig::default()).unwrap();
    if all_hold(&episode.success, &world) {
        return true;
    }
    let mut done = |w: &World| all_hold(&episode.success, w);
    for _ in 0..task.step_limit(mode) {
        let action = policy(&world);
        match world.act(mode, &action, &mut done) {
            Ok(report) if report.stopped_early => return true,
            Ok(_) => {}
            // A diverged episode is a failure, not a success.
            Err(_) => return false,
        }
    }
    false
}

/// Every (task, variation) pair.
fn task_variations() -> Vec<(Box<dyn tasks::Task>, usize)> {
    let mut all = Vec::new();
    for task in tasks::all() {
        for variation in 0..task.variations() {
            all.push((tasks::find(task.name()).unwrap(), variation));
        }
    }
    all
}

#[test]
fn doing_nothing_never_succeeds() {
    for (task, variation) in task_variations() {
        let wins = (0..25)
            .filter(|&seed| {
                succeeds_in(
                    task.as_ref(),
                    variation,
                    seed,
                    ActionMode::JointVelocity,
                    |_| vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
                )
            })
            .count();
        assert!(
            wins <= 1,
            "{} {}: doing nothing succeeded {wins}/25",
            task.name(),
            task.variation_name(variation)
        );
    }
}

/// RLBench's own random agent (README example): joint velocities drawn from N(0, 0.1) rad/s, gripper
/// open, in the `JointVelocity` mode.
#[test]
fn rlbench_random_agent_rarely_succeeds() {
    for (task, variation) in task_variations() {
        let mut wins = 0;
        for seed in 0..25 {
            let mut rng = ChaCha8Rng::seed_from_u64(1000 + seed);
            if succeeds_in(
                task.as_ref(),
                variation,
                seed,
                ActionMode::JointVelocity,
                |_| {
                    let mut a: Vec<f64> = (0..7).map(|_| 0.1 * gaussian(&mut rng)).collect();
                    a.push(1.0);
                    a
                },
            ) {
                wins += 1;
            }
        }
        eprintln!(
            "{} {}: random policy {wins}/25",
            task.name(),
            task.variation_name(variation)
        );
        assert!(
            wins <= 1,
            "{} {}: a random policy succeeded {wins}/25",
            task.name(),
            task.variation_name(variation)
        );
    }
}

/// A random teleoperator in the real-world tasks' own `ee_delta` mode: TCP steps of N(0, 1 cm) and
/// turns of N(0, 0.05 rad) per axis, the gripper opened or closed at random every step.
#[test]
fn a_random_ee_delta_agent_rarely_succeeds() {
    for (task, variation) in task_variations()
        .into_iter()
        .filter(|(t, _)| t.suite() == tasks::Suite::Real)
    {
        let mut wins = 0;
        for seed in 0..25 {
            let mut rng = ChaCha8Rng::seed_from_u64(2000 + seed);
            if succeeds_in(task.as_ref(), variation, seed, ActionMode::EeDelta, |_| {
                let mut a: Vec<f64> = (0..3).map(|_| 0.01 * gaussian(&mut rng)).collect();
                a.extend((0..3).map(|_| 0.05 * gaussian(&mut rng)));
                a.push(if uniform(&mut rng, 0.0, 1.0) < 0.5 {
                    0.0
                } else {
                    1.0
                });
                a
            }) {
                wins += 1;
            }
        }
        eprintln!(
            "{} {}: random ee_delta policy {wins}/25",
            task.name(),
            task.variation_name(variation)
        );
        assert!(
            wins <= 1,
            "{} {}: a random ee_delta policy succeeded {wins}/25",
            task.name(),
            task.variation_name(variation)
        );
    }
}
