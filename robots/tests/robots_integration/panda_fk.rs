//! The built-in Panda against Franka's published kinematics.

use robots::kinematics::link_poses;
use robots::panda::{self, Panda, READY};
use robots::pose::PlainPose;

fn assert_close(got: [f64; 3], want: [f64; 3], tol: f64, what: &str) {
    for i in 0..3 {
        assert!(
            (got[i] - want[i]).abs() <= tol,
            "{what}: got {got:?}, want {want:?} (tolerance {tol})"
        );
    }
}

fn frame(robot: &Panda, arm: [f64; 7], link: &str) -> PlainPose {
    let mut q = vec![0.0; robot.model.dofs.len()];
    robot.arm.to_model_q(&arm, &mut q);
    let poses = link_poses(&robot.model, &q).unwrap();
    PlainPose::from(&poses[robot.model.link_id(link).unwrap()])
}

#[test]
fn ready_pose_tcp_and_flange_match_published_values() {
    let robot = Panda::new();
    let tcp = frame(&robot, READY, panda::TCP_LINK);
    let flange = frame(&robot, READY, panda::FLANGE_LINK);
    assert_close(tcp.position, [0.30689, 0.0, 0.48688], 1e-5, "TCP at ready");
    assert_close(
        flange.position,
        [0.30689, 0.0, 0.59028],
        1e-5,
        "flange at ready",
    );
    // The gripper points straight down with the hand's x along the base x: R = diag(1, -1, -1).
    let q = tcp.quaternion_wxyz;
    assert!(
        q[0].abs() < 1e-9 && (q[1] - 1.0).abs() < 1e-9,
        "TCP orientation {q:?}"
    );
    // The chain FK and the whole-tree FK agree.
    let chain = PlainPose::from(&robot.arm.forward(&READY));
    assert_close(chain.position, tcp.position, 1e-12, "chain vs tree");
}

#[test]
fn zero_pose_flange_matches_published_value() {
    let robot = Panda::new();
    let flange = frame(&robot, [0.0; 7], panda::FLANGE_LINK);
    assert_close(
        flange.position,
        [0.088, 0.0, 0.926],
        1e-5,
        "flange at q = 0",
    );
    let tcp = frame(&robot, [0.0; 7], panda::TCP_LINK);
    assert_close(tcp.position, [0.088, 0.0, 0.8226], 1e-5, "TCP at q = 0");
}

/// Values from ../shared/anchors/results.md: PyBullet, MuJoCo and Franka's modified-DH table agree.
#[test]
fn misc_pose_matches_pybullet_mujoco_and_dh() {
    let robot = Panda::new();
    let q = [0.5, -0.3, 0.2, -1.8, 0.1, 1.2, -0.4];
    let flange = frame(&robot, q, panda::FLANGE_LINK);
    assert_close(
        flange.position,
        [0.301278, 0.289639, 0.637509],
        1e-6,
        "flange at q_misc",
    );
    let want = [0.002525, 0.841347, 0.518221, -0.153545];
    for (got, want) in flange.quaternion_wxyz.iter().zip(want) {
        assert!((got - want).abs() < 1e-6, "{:?}", flange.quaternion_wxyz);
    }
    let hand = frame(&robot, q, panda::HAND_LINK);
    let want = [0.056427, -0.578989, -0.800743, 0.142824];
    for (got, want) in hand.quaternion_wxyz.iter().zip(want) {
        assert!((got - want).abs() < 1e-6, "{:?}", hand.quaternion_wxyz);
    }
}

#[test]
fn fingers_mirror_each_other_and_pads_meet_at_the_tcp() {
    let robot = Panda::new();
    let model = &robot.model;
    assert_eq!(
        model.dofs.len(),
        8,
        "7 arm joints + 1 finger (the second finger is a mimic)"
    );
    let finger = model
        .dof_index(model.joint_id(panda::FINGER_JOINT).unwrap())
        .unwrap();
    let mut q = vec![0.0; 8];
    robot.arm.to_model_q(&READY, &mut q);
    q[finger] = 0.04;
    let poses = link_poses(model, &q).unwrap();
    let hand = poses[model.link_id(panda::HAND_LINK).unwrap()];
    let tcp = poses[robot.tcp];
    for (name, sign) in [("panda_leftfinger", 1.0), ("panda_rightfinger", -1.0)] {
        let link = model.link_id(name).unwrap();
        let pad = model.links[link]
            .collisions
            .iter()
            .find(|c| c.name.as_deref() == Some("rubber_tip"))
            .unwrap();
        let centre = hand.inverse() * poses[link] * pad.origin;
        let t = centre.translation.vector;
        // Pad centre: y = ±(q + 0.00758), z = 0.0584 + 0.04525 = TCP height in the hand frame.
        assert!(
            (t.y - sign * (0.04 + 0.00758)).abs() < 1e-9,
            "{name} pad y {}",
            t.y
        );
        assert!((t.z - 0.10365).abs() < 1e-9, "{name} pad z {}", t.z);
        assert!(t.x.abs() < 1e-9);
        let tcp_in_hand = hand.inverse() * tcp;
        assert!((tcp_in_hand.translation.z - 0.1034).abs() < 1e-12);
    }
}

#[test]
fn model_carries_franka_limits_and_inertials() {
    let robot = Panda::new();
    let model = &robot.model;
    let j4 = &model.joints[model.joint_id("panda_joint4").unwrap()];
    assert_eq!((j4.limits.lower, j4.limits.upper), (-3.0718, -0.0698));
    assert_eq!((j4.limits.velocity, j4.limits.effort), (2.175, 87.0));
    let j7 = &model.joints[model.joint_id("panda_joint7").unwrap()];
    assert_eq!(j7.limits.effort, 12.0);
    let arm_mass: f64 = (0..=7)
        .map(|i| {
            model.links[model.link_id(&format!("panda_link{i}")).unwrap()]
                .inertial
                .as_ref()
                .unwrap()
                .mass
        })
        .sum();
    assert!((arm_mass - 16.18).abs() < 0.01, "link0..7 mass {arm_mass}");
    let mimic = model.joints[model.joint_id("panda_finger_joint2").unwrap()]
        .mimic
        .unwrap();
    assert_eq!(mimic.joint, model.joint_id(panda::FINGER_JOINT).unwrap());
    // Every arm link and the hand collide through capsules; each finger through four boxes.
    for i in 0..=7 {
        let link = &model.links[model.link_id(&format!("panda_link{i}")).unwrap()];
        assert!(
            !link.collisions.is_empty()
                && link
                    .collisions
                    .iter()
                    .all(|c| c.geometry.kind() == "capsule")
        );
    }
    for finger in ["panda_leftfinger", "panda_rightfinger"] {
        let link = &model.links[model.link_id(finger).unwrap()];
        assert_eq!(link.collisions.len(), 4);
        assert!(link.collisions.iter().all(|c| c.geometry.kind() == "box"));
        assert!(link.visuals.iter().all(|v| v.rgba.is_some()));
    }
}
