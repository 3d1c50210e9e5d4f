//! `close_laptop_lid`: push an open laptop lid shut (RLBench `close_laptop_lid.py`).
//!
//! A 12 kg holder carries the laptop base (both dynamic); the lid is a free hinge about the base's x
//! axis, open at 0 (about 77 deg up). Success: `JointCondition(joint, 1.79)`, i.e. the lid past
//! 1.79 rad (its limit is 1.8326). The expert closes the gripper and sweeps the lid down along
//! RLBench's Cartesian path.

use nalgebra::{Isometry3, Vector3};
use robots::random::ChaCha8Rng;

use crate::conditions::Condition;
use crate::placement::{pose, TaskFrame};
use crate::scene::{Body, BodyKind, ObjectJoint, ObjectJointKind};
use crate::task::{Episode, Keyframe, Task};

pub struct CloseLaptopLid;

const INSTRUCTIONS: &[&str] = &[
    "close laptop lid",
    "close the laptop",
    "shut the laptop lid",
];
const HINGE: [f64; 3] = [-0.0300, 0.0330, 0.1150];
const LIMITS: [f64; 2] = [0.0, 1.8326];
const START_QUAT: [f64; 4] = [0.0001, 0.0, -0.9974, 0.0723];
const END_QUAT: [f64; 4] = [0.0, 0.0, -0.7375, -0.6753];
/// RLBench's waypoint1 Cartesian path (x = -0.039): (y, z) control points.
const PATH: [[f64; 2]; 11] = [
    [0.0890, 0.3520],
    [0.0470, 0.3581],
    [0.0046, 0.3569],
    [-0.0370, 0.3482],
    [-0.0764, 0.3325],
    [-0.1126, 0.3102],
    [-0.1442, 0.2820],
    [-0.1706, 0.2487],
    [-0.1907, 0.2113],
    [-0.2040, 0.1710],
    [-0.2101, 0.1290],
];

impl Task for CloseLaptopLid {
    fn name(&self) -> &'static str {
        "close_laptop_lid"
    }

    fn instructions(&self, _variation: usize) -> &'static [&'static str] {
        INSTRUCTIONS
    }

    fn build(&self, rng: &mut ChaCha8Rng, _variation: usize) -> Result<Episode, String> {
        let pi = std::f64::consts::PI;
        let (frame, expert) = super::place(
            rng,
            0.0,
            [-pi, pi],
            [-0.2140, -0.2240],
            [0.1860, 0.0885],
            expert,
        );
        let holder = Body::cuboid(
            "laptop_holder",
            BodyKind::Dynamic,
            frame.place(&Isometry3::translation(-0.0140, -0.0740, 0.0490)),
            Vector3::new(0.2, 0.15, 0.05),
        )
        .with_mass(12.0)
        .with_friction(0.5)
        .with_color([0.25, 0.25, 0.28, 1.0]);
        let base = Body::cuboid(
            "laptop_base",
            BodyKind::Dynamic,
            frame.place(&Isometry3::translation(-0.0290, -0.0930, 0.1060)),
            Vector3::new(0.17365, 0.1265, 0.0077),
        )
        .with_mass(1.351)
        .with_friction(0.5)
        .with_color([0.75, 0.76, 0.78, 1.0]);
        // The lid as RLBench saves it (joint position 0): a 0.34 x 0.245 x 0.001 plate standing up.
        let lid = Body::cuboid(
            "lid",
            BodyKind::Dynamic,
            frame.place(&pose(
                [-0.0270, 0.0609, 0.2364],
                [0.0, 0.0, 0.6242, -0.7812],
            )),
            Vector3::new(0.17, 0.1225, 0.0005),
        )
        .with_mass(0.0833)
        .with_friction(0.5)
        .with_color([0.80, 0.81, 0.83, 1.0]);
        // The hinge frame in the laptop base's frame (the base is not rotated in the task frame).
        let hinge = Isometry3::translation(HINGE[0] + 0.0290, HINGE[1] + 0.0930, HINGE[2] - 0.1060);
        let joint = ObjectJoint {
            name: "joint".into(),
            kind: ObjectJointKind::Revolute,
            parent: "laptop_base".into(),
            child: "lid".into(),
            frame_in_parent: hinge,
            axis: Vector3::x(),
            limits: LIMITS,
            initial_position: 0.0,
            damping: 0.0,
            friction: 0.0,
            socket: None,
        };
        Ok(Episode {
            frame: frame.pose,
            scene: super::scene(vec![holder, base, lid], vec![joint], Vec::new()),
            instruction: super::instruction(rng, INSTRUCTIONS),
            success: vec![Condition::JointMoved {
                joint: "joint".into(),
                initial: 0.0,
                threshold: 1.79,
            }],
            expert,
        })
    }
}

/// Waypoint 0 (close the gripper above the lid's top edge), the Cartesian sweep down to waypoint 2
/// (orientation turning from the start to the end pose; RLBench opens to 10% there, which this
/// discrete gripper treats as still closed), then the retreat to waypoint 3.
fn expert(frame: &TaskFrame) -> Vec<Keyframe> {
    let at = |y: f64, z: f64, q: [f64; 4]| frame.place(&pose([-0.0390, y, z], q));
    let start = pose([0.0; 3], START_QUAT).rotation;
    let end = pose([0.0; 3], END_QUAT).rotation;
    let mut expert = vec![Keyframe {
        pose: at(PATH[0][0], PATH[0][1], START_QUAT),
        gripper_open: false,
    }];
    for (i, [y, z]) in PATH.iter().enumerate().skip(1) {
        let q = start.slerp(&end, i as f64 / (PATH.len() - 1) as f64);
        let q = q.quaternion();
        expert.push(Keyframe {
            pose: at(*y, *z, [q.w, q.i, q.j, q.k]),
            gripper_open: false,
        });
    }
    // RLBench retreats sideways (waypoint 3, y -0.2601 at the same height); here the lid comes to
    // rest on the fingers at the end of the sweep and that slide drags it and the laptop along, so
    // the expert first lifts 6 cm, then retreats.
    expert.push(Keyframe {
        pose: at(-0.2101, 0.1890, END_QUAT),
        gripper_open: false,
    });
    expert.push(Keyframe {
        pose: at(-0.2601, 0.1890, END_QUAT),
        gripper_open: false,
    });
    expert
}
