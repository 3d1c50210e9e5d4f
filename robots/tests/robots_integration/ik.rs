//! IK over seeded random reachable targets, and clean failure on unreachable ones.

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use rand_chacha::rand_core::SeedableRng;
use rand_chacha::ChaCha8Rng;
use robots::ik::{self, unit_interval, IkError, IkOptions};
use robots::panda::{Panda, READY};

/// FK of a uniformly drawn in-limit configuration.
fn random_reachable_target(robot: &Panda, rng: &mut ChaCha8Rng) -> Isometry3<f64> {
    let q: Vec<f64> = (0..7)
        .map(|i| {
            robot.arm.lower[i] + (robot.arm.upper[i] - robot.arm.lower[i]) * unit_interval(rng)
        })
        .collect();
    robot.arm.forward(&q)
}

#[test]
fn solves_1000_random_reachable_targets_from_the_ready_pose() {
    let robot = Panda::new();
    let mut rng = ChaCha8Rng::seed_from_u64(20261213);
    let options = IkOptions::default();
    let (mut solved, mut attempts_total) = (0, 0);
    let mut failures = Vec::new();
    for i in 0..1000 {
        let target = random_reachable_target(&robot, &mut rng);
        match ik::solve(&robot.arm, &target, &READY, &options) {
            Ok(solution) => {
                // Check independently of the solver's own report.
                let reached = robot.arm.forward(&solution.joints);
                let e = ik::pose_error(&reached, &target);
                let (p, r) = (e.fixed_rows::<3>(0).norm(), e.fixed_rows::<3>(3).norm());
                for (k, q) in solution.joints.iter().enumerate() {
                    assert!(
                        *q >= robot.arm.lower[k] && *q <= robot.arm.upper[k],
                        "joint {k} out of limits"
                    );
                }
                if p <= 1e-3 && r <= 0.01 {
                    solved += 1;
                } else {
                    failures.push((i, p, r));
                }
                attempts_total += solution.attempts;
            }
            Err(IkError::Unreachable { best, .. }) => {
                failures.push((i, best.position_error, best.orientation_error))
            }
            Err(other) => panic!("target {i}: {other}"),
        }
    }
    eprintln!("IK: {solved}/1000 solved to <= 1 mm and <= 0.01 rad; mean attempts {:.2}; failures {failures:?}",
        attempts_total as f64 / solved.max(1) as f64);
    assert!(
        solved >= 990,
        "only {solved}/1000 solved; failures: {failures:?}"
    );
}

#[test]
fn unreachable_target_fails_cleanly_with_the_residual() {
    let robot = Panda::new();
    // 2 m away from the base: the Panda reaches about 0.855 m.
    let target =
        Isometry3::from_parts(Translation3::new(2.0, 0.0, 0.5), UnitQuaternion::identity());
    let options = IkOptions {
        restarts: 5,
        ..IkOptions::default()
    };
    match ik::solve(&robot.arm, &target, &READY, &options) {
        Err(IkError::Unreachable { best, .. }) => {
            assert!(
                best.position_error > 1.0,
                "residual {}",
                best.position_error
            );
            assert_eq!(best.attempts, 6);
            assert_eq!(best.joints.len(), 7);
        }
        other => panic!("expected Unreachable, got {other:?}"),
    }
}

#[test]
fn rejects_wrong_start_and_non_finite_targets() {
    let robot = Panda::new();
    let target = robot.arm.forward(&READY);
    let wrong = ik::solve(&robot.arm, &target, &[0.0; 3], &IkOptions::default());
    assert!(matches!(
        wrong,
        Err(IkError::WrongStart {
            expected: 7,
            got: 3,
            ..
        })
    ));
    let nan = Isometry3::translation(f64::NAN, 0.0, 0.0);
    assert_eq!(
        ik::solve(&robot.arm, &nan, &READY, &IkOptions::default()),
        Err(IkError::NonFinite)
    );
}

#[test]
fn same_inputs_give_the_same_joints() {
    let robot = Panda::new();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let target = random_reachable_target(&robot, &mut rng);
    let a = ik::solve(&robot.arm, &target, &READY, &IkOptions::default());
    let b = ik::solve(&robot.arm, &target, &READY, &IkOptions::default());
    assert_eq!(a, b);
}

#[test]
fn null_space_pull_keeps_a_nearby_solution_near_the_rest_posture() {
    let robot = Panda::new();
    // A small move from ready: the solution should stay close to ready, not wander off.
    let target = robot.arm.forward(&READY) * Isometry3::translation(0.05, -0.03, 0.02);
    let solution = ik::solve(&robot.arm, &target, &READY, &IkOptions::default()).unwrap();
    assert_eq!(solution.attempts, 1);
    let distance: f64 = solution
        .joints
        .iter()
        .zip(READY)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(distance < 0.5, "moved {distance} rad from ready");
}
