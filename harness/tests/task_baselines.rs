//! Success must mean something: over 25 seeded episodes, neither doing nothing nor acting at random
//! succeeds more than once (issue #5's bar), so the initial state and noise do not trigger success.

use harness::episode::start;
use harness::sim::{SimConfig, World};
use policy::ActionMode;
use robots::random::{uniform, ChaCha8Rng, SeedableRng};
use tasks::conditions::all_hold;

/// Runs `policy` for the task's dense step limit; true if all success conditions ever held.
fn succeeds(task: &dyn tasks::Task, seed: u64, mut policy: impl FnMut(&World) -> Vec<f64>) -> bool {
    let episode = tasks::episode(task, 0, seed).unwrap();
    let mut world = start(&episode, SimConfig::default()).unwrap();
    if all_hold(&episode.success, &world) {
        return true;
    }
    let mut done = |w: &World| all_hold(&episode.success, w);
    for _ in 0..task.step_limit(ActionMode::JointVelocity) {
        let action = policy(&world);
        match world.act(ActionMode::JointVelocity, &action, &mut done) {
            Ok(report) if report.stopped_early => return true,
            Ok(_) => {}
            // A diverged episode is a failure, not a success.
            Err(_) => return false,
        }
    }
    false
}

#[test]
fn doing_nothing_never_succeeds() {
    for task in tasks::all() {
        let wins = (0..25)
            .filter(|&seed| {
                succeeds(task.as_ref(), seed, |_| {
                    vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]
                })
            })
            .count();
        assert!(
            wins <= 1,
            "{}: doing nothing succeeded {wins}/25",
            task.name()
        );
    }
}

/// RLBench's own random agent (README example): joint velocities drawn from N(0, 0.1) rad/s, gripper
/// open, in the `JointVelocity` mode.
fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    // Box-Muller from two platform-independent uniforms.
    let (u1, u2) = (uniform(rng, f64::EPSILON, 1.0), uniform(rng, 0.0, 1.0));
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

#[test]
fn rlbench_random_agent_rarely_succeeds() {
    for task in tasks::all() {
        let mut wins = 0;
        for seed in 0..25 {
            let mut rng = ChaCha8Rng::seed_from_u64(1000 + seed);
            if succeeds(task.as_ref(), seed, |_| {
                let mut a: Vec<f64> = (0..7).map(|_| 0.1 * gaussian(&mut rng)).collect();
                a.push(1.0);
                a
            }) {
                wins += 1;
            }
        }
        eprintln!("{}: random policy {wins}/25", task.name());
        assert!(
            wins <= 1,
            "{}: a random policy succeeded {wins}/25",
            task.name()
        );
    }
}
