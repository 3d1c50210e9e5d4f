//! The simulation world against issue #3's bars: holding, tracking in every action mode, determinism,
//! grasping, bad actions, failure detection and world queries.

use harness::sim::{scenes, GraspMode, SimConfig, SimError, World};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use policy::ActionMode;
use robots::panda::{READY, RLBENCH_START};
use tasks::{Body, BodyKind, ObjectJoint, ObjectJointKind, Sensor, SensorVolume, WorldView};

fn never(_: &World) -> bool {
    false
}

fn act(world: &mut World, mode: ActionMode, action: &[f64]) -> harness::sim::StepReport {
    world
        .act(mode, action, &mut never)
        .expect("simulation healthy")
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// A 5 cm, 0.2 kg cube centred between the open fingers at the ready pose, on a thin pedestal.
fn cube_between_fingers() -> tasks::Scene {
    let mut scene = scenes::robot_on_table(READY);
    let tcp = robots::Panda::new().arm.forward(&READY).translation.vector;
    let half = (tcp.z - 0.025) / 2.0;
    scene.bodies.push(Body::cuboid(
        "pedestal",
        BodyKind::Fixed,
        Isometry3::translation(tcp.x, 0.0, half),
        Vector3::new(0.03, 0.03, half),
    ));
    scene.bodies.push(
        Body::cuboid(
            "cube",
            BodyKind::Dynamic,
            Isometry3::translation(tcp.x, tcp.y, tcp.z + 0.0005),
            Vector3::new(0.025, 0.025, 0.025),
        )
        .with_mass(0.2)
        .with_friction(1.0)
        .graspable(),
    );
    scene
}

#[test]
fn zero_actions_hold_the_tcp_within_a_millimetre_for_ten_seconds() {
    let holds: [(ActionMode, Vec<f64>); 3] = [
        (
            ActionMode::JointVelocity,
            vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        ),
        (
            ActionMode::JointPositionDelta,
            vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        ),
        (ActionMode::EeDelta, vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]),
    ];
    for start in [READY, RLBENCH_START] {
        for (mode, action) in &holds {
            let mut world =
                World::new(&scenes::robot_on_table(start), SimConfig::default()).unwrap();
            let origin = world.tcp_pose().translation.vector;
            let mut worst: f64 = 0.0;
            while world.time() < 10.0 {
                act(&mut world, *mode, action);
                worst = worst.max((world.tcp_pose().translation.vector - origin).norm());
            }
            assert!(
                worst < 1e-3,
                "{mode:?} from {start:?}: TCP drifted {:.4} mm",
                worst * 1e3
            );
        }
    }
}

#[test]
fn joint_velocity_integrates_the_commanded_velocities() {
    let mut world = World::new(&scenes::robot_on_table(READY), SimConfig::default()).unwrap();
    let v = [0.2, -0.1, 0.1, 0.15, -0.2, 0.1, 0.3];
    let action: Vec<f64> = v.iter().copied().chain([1.0]).collect();
    for _ in 0..10 {
        act(&mut world, ActionMode::JointVelocity, &action);
    }
    let hold = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0];
    for _ in 0..10 {
        act(&mut world, ActionMode::JointVelocity, &hold);
    }
    let want: Vec<f64> = READY.iter().zip(v).map(|(q, v)| q + v * 0.5).collect();
    let error = max_abs_diff(&world.arm_joints(), &want);
    assert!(error < 0.01, "joint error {error} rad");
}

#[test]
fn joint_position_modes_reach_their_targets() {
    let mut world = World::new(&scenes::robot_on_table(READY), SimConfig::default()).unwrap();
    let goal = [0.3, -0.5, 0.2, -2.0, 0.3, 1.8, 0.5];
    let action: Vec<f64> = goal.iter().copied().chain([1.0]).collect();
    for _ in 0..30 {
        act(&mut world, ActionMode::JointPosition, &action);
    }
    let error = max_abs_diff(&world.arm_joints(), &goal);
    assert!(error < 0.01, "absolute: joint error {error} rad");

    let delta = [0.05, 0.05, -0.05, 0.05, -0.05, 0.05, 0.05, 1.0];
    for _ in 0..6 {
        act(&mut world, ActionMode::JointPositionDelta, &delta);
    }
    for _ in 0..10 {
        act(
            &mut world,
            ActionMode::JointPositionDelta,
            &[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        );
    }
    let want: Vec<f64> = goal.iter().zip(&delta).map(|(g, d)| g + 6.0 * d).collect();
    let error = max_abs_diff(&world.arm_joints(), &want);
    assert!(error < 0.01, "delta: joint error {error} rad");
}

#[test]
fn ee_delta_moves_the_tcp_by_the_commanded_displacement() {
    let mut world = World::new(&scenes::robot_on_table(READY), SimConfig::default()).unwrap();
    let start = world.tcp_pose();
    for _ in 0..10 {
        act(
            &mut world,
            ActionMode::EeDelta,
            &[0.01, -0.005, 0.008, 0.0, 0.0, 0.02, 1.0],
        );
    }
    for _ in 0..10 {
        act(
            &mut world,
            ActionMode::EeDelta,
            &[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        );
    }
    let pose = world.tcp_pose();
    let moved = pose.translation.vector - start.translation.vector;
    assert!(
        (moved - Vector3::new(0.1, -0.05, 0.08)).norm() < 5e-3,
        "moved {moved:?}"
    );
    let want = UnitQuaternion::from_euler_angles(0.0, 0.0, 0.2) * start.rotation;
    assert!(
        pose.rotation.angle_to(&want) < 0.05,
        "rotation off by {}",
        pose.rotation.angle_to(&want)
    );
}

#[test]
fn ee_pose_keyframes_reach_their_poses() {
    let mut world = World::new(&scenes::robot_on_table(READY), SimConfig::default()).unwrap();
    let down = UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0);
    let targets = [
        Isometry3::from_parts(Translation3::new(0.5, 0.2, 0.3), down),
        Isometry3::from_parts(
            Translation3::new(0.4, -0.25, 0.15),
            down * UnitQuaternion::from_euler_angles(0.0, 0.0, 0.6),
        ),
        Isometry3::from_parts(
            Translation3::new(0.35, 0.0, 0.55),
            UnitQuaternion::from_euler_angles(2.6, 0.3, 0.2),
        ),
    ];
    for target in targets {
        let q = target.rotation.quaternion();
        let t = target.translation.vector;
        let report = act(
            &mut world,
            ActionMode::EePose,
            &[t.x, t.y, t.z, q.w, q.i, q.j, q.k, 1.0],
        );
        assert!(
            report.unreachable.is_none() && report.rejected.is_none(),
            "{report:?}"
        );
        assert!(
            report.control_steps > 1,
            "a keyframe takes many control steps: {report:?}"
        );
        let pose = world.tcp_pose();
        let position = (pose.translation.vector - t).norm();
        let angle = pose.rotation.angle_to(&target.rotation);
        assert!(
            position < 5e-3 && angle < 0.05,
            "missed {target:?} by {position} m, {angle} rad"
        );
    }
    // Stopping early: the motion ends as soon as the stop condition holds.
    let t = Vector3::new(0.5, 0.0, 0.1);
    let mut low = |w: &World| w.tcp_pose().translation.z < 0.3;
    let report = world
        .act(
            ActionMode::EePose,
            &[t.x, t.y, t.z, 0.0, 1.0, 0.0, 0.0, 1.0],
            &mut low,
        )
        .unwrap();
    assert!(report.stopped_early);
    assert!(
        world.tcp_pose().translation.z > 0.25,
        "kept moving after the stop"
    );
    // Out of reach: reported, not executed.
    let report = act(
        &mut world,
        ActionMode::EePose,
        &[2.0, 0.0, 0.3, 0.0, 1.0, 0.0, 0.0, 1.0],
    );
    assert!(report.unreachable.is_some());
}

/// A scripted episode through the cubes of the anchor scene; the state hash after every control step.
fn hash_trajectory() -> Vec<u64> {
    let mut world = World::new(&scenes::anchor_scene(), SimConfig::default()).unwrap();
    let mut hashes = Vec::new();
    for step in 0..60 {
        let t = step as f64 * 0.05;
        let action = [
            0.6 * (2.0 * t).sin(),
            0.4,
            0.0,
            -0.3,
            0.0,
            -0.3,
            0.0,
            if step < 30 { 1.0 } else { 0.0 },
        ];
        act(&mut world, ActionMode::JointVelocity, &action);
        hashes.push(world.state_hash());
    }
    hashes
}

#[test]
fn the_same_actions_give_bit_identical_trajectories() {
    let first = hash_trajectory();
    assert_eq!(first, hash_trajectory(), "second run in the same thread");
    let threaded = std::thread::spawn(hash_trajectory).join().unwrap();
    assert_eq!(first, threaded, "run on another thread");
    // After other, different episodes in the same process.
    let mut other = World::new(&cube_between_fingers(), SimConfig::default()).unwrap();
    for _ in 0..20 {
        act(
            &mut other,
            ActionMode::EeDelta,
            &[0.01, 0.0, 0.01, 0.0, 0.0, 0.0, 0.0],
        );
    }
    assert_eq!(first, hash_trajectory(), "run after another episode");
    assert!(
        first.windows(2).any(|w| w[0] != w[1]),
        "the state must actually change"
    );
}

fn close_and_lift(grasp: GraspMode) -> (World, f64) {
    let config = SimConfig {
        grasp,
        ..SimConfig::default()
    };
    let mut world = World::new(&cube_between_fingers(), config).unwrap();
    for _ in 0..5 {
        act(
            &mut world,
            ActionMode::JointVelocity,
            &[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        );
    }
    for _ in 0..10 {
        act(&mut world, ActionMode::JointVelocity, &[0.0; 8]);
    }
    for _ in 0..20 {
        act(
            &mut world,
            ActionMode::EeDelta,
            &[0.0, 0.0, 0.01, 0.0, 0.0, 0.0, 0.0],
        );
    }
    for _ in 0..10 {
        act(&mut world, ActionMode::EeDelta, &[0.0; 7]);
    }
    let offset = (world.body_pose("cube").unwrap().translation.vector
        - world.tcp_pose().translation.vector)
        .norm();
    (world, offset)
}

#[test]
fn attach_grasp_lifts_a_cube_between_the_fingers() {
    let (world, offset) = close_and_lift(GraspMode::Attach);
    assert_eq!(world.grasped(), vec!["cube".to_string()]);
    assert!(
        world.body_pose("cube").unwrap().translation.z > 0.65,
        "the cube was not lifted"
    );
    assert!(offset < 0.01, "cube {offset} m from the TCP");
}

#[test]
fn physical_grasp_holds_a_5cm_cube_within_a_centimetre_over_a_20cm_lift() {
    let (mut world, offset) = close_and_lift(GraspMode::Physical);
    // Held by friction: both fingers touch it (physical mode never welds).
    assert_eq!(world.grasped(), vec!["cube".to_string()]);
    assert!(
        world.body_pose("cube").unwrap().translation.z > 0.65,
        "the cube was not lifted"
    );
    assert!(offset < 0.01, "cube {:.2} mm from the TCP", offset * 1e3);
    // The pads squeeze but do not sink into the cube.
    assert!(
        world.gripper_opening() > 0.048,
        "fingers sank to {:.4} m",
        world.gripper_opening()
    );
    for _ in 0..10 {
        act(
            &mut world,
            ActionMode::EeDelta,
            &[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        );
    }
    assert!(world.grasped().is_empty(), "opened, it holds nothing");
}

#[test]
fn opening_releases_an_attached_cube() {
    let (mut world, _) = close_and_lift(GraspMode::Attach);
    for _ in 0..20 {
        act(
            &mut world,
            ActionMode::JointVelocity,
            &[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        );
    }
    assert!(world.grasped().is_empty());
    assert!(
        world.body_pose("cube").unwrap().translation.z < 0.6,
        "released cube should fall"
    );
}

#[test]
fn bad_actions_are_rejected_or_clamped_by_the_documented_rule() {
    let mut world = World::new(&scenes::robot_on_table(READY), SimConfig::default()).unwrap();
    let before = world.arm_joints();
    let bad: [(ActionMode, Vec<f64>); 6] = [
        (
            ActionMode::JointVelocity,
            vec![f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        ),
        (
            ActionMode::JointPosition,
            vec![0.0, f64::INFINITY, 0.0, -2.0, 0.0, 1.5, 0.0, 1.0],
        ),
        (ActionMode::EeDelta, vec![0.0, 0.0, 0.01]),
        (ActionMode::JointPositionDelta, vec![0.0; 9]),
        (
            ActionMode::EePose,
            vec![0.4, 0.0, 0.4, 0.0, 0.0, 0.0, 0.0, 1.0],
        ),
        (
            ActionMode::EePose,
            vec![0.4, 0.0, 0.4, f64::NEG_INFINITY, 1.0, 0.0, 0.0, 1.0],
        ),
    ];
    for (i, (mode, action)) in bad.iter().enumerate() {
        let report = act(&mut world, *mode, action);
        assert!(
            report.rejected.is_some(),
            "{mode:?} {action:?} was not rejected"
        );
        assert_eq!(world.rejected_actions, i as u64 + 1);
    }
    assert!(
        max_abs_diff(&world.arm_joints(), &before) < 1e-6,
        "rejected actions moved the arm"
    );
    // Finite values beyond the bounds are clamped: 100 rad/s on joint 1 moves it at 2.175 rad/s.
    act(
        &mut world,
        ActionMode::JointVelocity,
        &[100.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
    );
    for _ in 0..5 {
        act(
            &mut world,
            ActionMode::JointVelocity,
            &[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        );
    }
    let moved = world.arm_joints()[0] - before[0];
    assert!(
        (moved - 2.175 * 0.05).abs() < 0.01,
        "joint 1 moved {moved} rad"
    );
    // A joint target beyond the limits stops at the limit.
    act(
        &mut world,
        ActionMode::JointPosition,
        &[0.0, 0.0, 0.0, 5.0, 0.0, 1.5, 0.0, 1.0],
    );
    for _ in 0..40 {
        act(
            &mut world,
            ActionMode::JointPosition,
            &[0.0, 0.0, 0.0, 5.0, 0.0, 1.5, 0.0, 1.0],
        );
    }
    assert!(
        (world.arm_joints()[3] - -0.0698).abs() < 0.01,
        "joint 4 at {}",
        world.arm_joints()[3]
    );
}

#[test]
fn bodies_leaving_the_workspace_end_the_episode_with_an_error() {
    let mut scene = scenes::robot_on_table(READY);
    // Nothing under it: it falls until it leaves the 5 m workspace.
    scene.bodies.push(Body::cuboid(
        "stray",
        BodyKind::Dynamic,
        Isometry3::translation(3.0, 3.0, 0.5),
        Vector3::new(0.05, 0.05, 0.05),
    ));
    let mut world = World::new(&scene, SimConfig::default()).unwrap();
    let mut outcome = Ok(());
    for _ in 0..200 {
        outcome = world.step_control();
        if outcome.is_err() {
            break;
        }
    }
    match outcome {
        Err(SimError::LeftWorkspace { body, .. }) => assert!(body.contains("stray")),
        other => panic!("expected LeftWorkspace, got {other:?}"),
    }
}

#[test]
fn invalid_scenes_are_errors_not_panics() {
    let mut scene = scenes::robot_on_table(READY);
    scene.bodies.push(scene.bodies[0].clone());
    assert!(
        matches!(World::new(&scene, SimConfig::default()), Err(SimError::InvalidScene(m)) if m.contains("two bodies"))
    );
    let mut scene = scenes::robot_on_table(READY);
    scene.bodies.push(
        Body::cuboid(
            "massless",
            BodyKind::Dynamic,
            Isometry3::identity(),
            Vector3::new(0.1, 0.1, 0.1),
        )
        .with_mass(0.0),
    );
    assert!(World::new(&scene, SimConfig::default()).is_err());
    let config = SimConfig {
        physics_hz: f64::NAN,
        ..SimConfig::default()
    };
    assert!(World::new(&scenes::robot_on_table(READY), config).is_err());
}

#[test]
fn world_queries_answer_what_tasks_ask() {
    let mut scene = scenes::robot_on_table(READY);
    scene.bodies.push(Body::cuboid(
        "box_base",
        BodyKind::Fixed,
        Isometry3::translation(0.5, 0.3, 0.05),
        Vector3::new(0.1, 0.1, 0.05),
    ));
    // A lid hinged along y at the base's back edge, starting open at 1 rad; gravity closes it.
    scene.bodies.push(
        Body::cuboid(
            "lid",
            BodyKind::Dynamic,
            Isometry3::translation(0.5, 0.3, 0.105),
            Vector3::new(0.1, 0.1, 0.005),
        )
        .with_mass(0.3),
    );
    scene.joints.push(ObjectJoint {
        name: "hinge".into(),
        kind: ObjectJointKind::Revolute,
        parent: "box_base".into(),
        child: "lid".into(),
        frame_in_parent: Isometry3::translation(-0.1, 0.0, 0.055),
        axis: Vector3::y(),
        limits: [-1.6, 0.0],
        initial_position: -1.0,
        damping: 0.01,
        friction: 0.0,
        socket: None,
    });
    scene.bodies.push(Body::cuboid(
        "puck",
        BodyKind::Dynamic,
        Isometry3::translation(0.3, -0.3, 0.03),
        Vector3::new(0.03, 0.03, 0.03),
    ));
    scene.sensors.push(Sensor {
        name: "zone".into(),
        volume: SensorVolume::Cylinder {
            radius: 0.05,
            half_height: 0.05,
        },
        pose: Isometry3::translation(0.3, -0.3, 0.05),
        attached_to: None,
    });
    // A drawer on a slide along x with damping and dry friction: pulled by nothing, it stays put.
    scene.bodies.push(Body::cuboid(
        "cabinet",
        BodyKind::Fixed,
        Isometry3::translation(0.6, -0.3, 0.2),
        Vector3::new(0.05, 0.1, 0.05),
    ));
    scene.bodies.push(
        Body::cuboid(
            "drawer",
            BodyKind::Dynamic,
            Isometry3::translation(0.6, -0.3, 0.3),
            Vector3::new(0.05, 0.05, 0.02),
        )
        .with_mass(0.5),
    );
    scene.joints.push(ObjectJoint {
        name: "slide".into(),
        kind: ObjectJointKind::Prismatic,
        parent: "cabinet".into(),
        child: "drawer".into(),
        frame_in_parent: Isometry3::translation(0.0, 0.0, 0.1),
        axis: Vector3::x(),
        limits: [0.0, 0.2],
        initial_position: 0.05,
        damping: 1.0,
        friction: 0.5,
        socket: None,
    });
    let mut world = World::new(&scene, SimConfig::default()).unwrap();
    assert!(
        (world.joint_position("slide").unwrap() - 0.05).abs() < 1e-5,
        "initial slide position"
    );
    let drawer = world.body_pose("drawer").unwrap().translation.vector;
    assert!(
        (drawer - Vector3::new(0.65, -0.3, 0.3)).norm() < 1e-4,
        "the drawer moved with its joint: {drawer:?}"
    );
    assert!(
        (world.joint_position("hinge").unwrap() + 1.0).abs() < 1e-4,
        "initial hinge angle"
    );
    for _ in 0..40 {
        world.step_control().unwrap();
    }
    let angle = world.joint_position("hinge").unwrap();
    assert!(
        angle > -0.05 && angle <= 0.01,
        "the lid should fall shut onto its limit, at {angle}"
    );
    assert!(world.joint_velocity("hinge").unwrap().abs() < 0.5);
    assert!(
        (world.joint_position("slide").unwrap() - 0.05).abs() < 1e-3,
        "the drawer slid on its own"
    );
    assert!(world.in_sensor("zone", "puck"));
    assert!(!world.in_sensor("zone", "lid"));
    assert!(world.in_contact("puck", "table"));
    assert!(!world.in_contact("puck", "panda_hand"));
    assert!(world.in_contact("panda_link0", "table") || !world.in_contact("panda_link0", "puck"));
    let hand = world.link_pose("panda_hand").unwrap();
    let fk = robots::Panda::new();
    let want = robots::link_poses(&fk.model, &{
        let mut q = vec![0.0; 8];
        fk.arm.to_model_q(&READY, &mut q);
        q[7] = 0.04;
        q
    })
    .unwrap()[fk.model.link_id("panda_hand").unwrap()];
    assert!((hand.translation.vector - want.translation.vector).norm() < 1e-4);
    assert!((world.gripper_opening() - 0.08).abs() < 1e-3);
    assert!(world.body_pose("nonexistent").is_none());
    assert!(world.joint_position("nonexistent").is_none());
}
