//! `close_box`: push the open lid of a box shut (RLBench `close_box.py`, `close_box.ttm`).
//!
//! The box is five static cuboids; the lid is a free hinge about the box's x axis, open at 150 deg.
//! Success: `JointCondition(box_joint, 2.6)`, i.e. the lid below -0.2351 rad (its limit is -0.2531).
//! The expert closes the gripper and sweeps the lid over along RLBench's Cartesian path.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use robots::random::ChaCha8Rng;

use crate::conditions::Condition;
use crate::placement::{pose, TaskFrame};
use crate::scene::{Body, BodyKind, Material, ObjectJoint, ObjectJointKind, Shape};
use crate::task::{Episode, Keyframe, Task};

pub struct CloseBox;

const INSTRUCTIONS: &[&str] = &[
    "close box",
    "close the lid on the box",
    "shut the box",
    "shut the box lid",
];
const HINGE: [f64; 3] = [-0.0250, -0.0230, 0.1490];
const LIMITS: [f64; 2] = [-0.2531, 2.3649];
const OPEN: f64 = 2.3649;
/// Waypoint orientations (w, x, y, z) in the task frame.
const PUSH_QUAT: [f64; 4] = [-0.4743, 0.8804, 0.0, 0.0];
const RELEASE_QUAT: [f64; 4] = [-0.2026, -0.9793, 0.0, 0.0];
/// RLBench's waypoint2 Cartesian path (x = -0.0251): (y, z) control points.
const PATH: [[f64; 2]; 10] = [
    [-0.2397, 0.2730],
    [-0.2161, 0.3089],
    [-0.1866, 0.3401],
    [-0.1521, 0.3657],
    [-0.1138, 0.3849],
    [-0.0726, 0.3972],
    [-0.0300, 0.4022],
    [0.0129, 0.3996],
    [0.0546, 0.3897],
    [0.0940, 0.3727],
];

impl Task for CloseBox {
    fn name(&self) -> &'static str {
        "close_box"
    }

    fn instructions(&self, _variation: usize) -> &'static [&'static str] {
        INSTRUCTIONS
    }

    fn build(&self, rng: &mut ChaCha8Rng, _variation: usize) -> Result<Episode, String> {
        let pi = std::f64::consts::PI;
        let (frame, expert) = super::place(
            rng,
            0.0,
            [-pi / 8.0, pi / 8.0],
            [-0.2050, -0.2588],
            [0.1550, 0.2300],
            expert,
        );
        // The box: AABB x[-0.205, 0.155] y[-0.03, 0.23] z[-0.0025, 0.148]; walls 1 cm thick, 15 cm high.
        let (cx, cy) = (-0.025, 0.1);
        let shapes = vec![
            Shape::cuboid([0.35, 0.25, 0.001], [cx, cy, -0.002]),
            Shape::cuboid([0.35, 0.01, 0.15], [cx, -0.025, 0.0725]),
            Shape::cuboid([0.35, 0.01, 0.15], [cx, 0.225, 0.0725]),
            Shape::cuboid([0.01, 0.25, 0.15], [-0.200, cy, 0.0725]),
            Shape::cuboid([0.01, 0.25, 0.15], [0.150, cy, 0.0725]),
        ];
        let base = Body {
            name: "box_base".into(),
            kind: BodyKind::Fixed,
            pose: frame.pose,
            shapes,
            mass: 1.888,
            friction: 0.5,
            restitution: 0.0,
            color: [0.55, 0.36, 0.22, 1.0],
            material: Material::Matte,
            graspable: false,
            collides: true,
            min_solver_iterations: 0,
            casts_shadow: true,
        };
        // The lid, 0.35 (x) x 0.268 (y) x 0.01, declared at joint position 0, where it is raised
        // 0.2531 rad above flat (flat, i.e. closed, at the lower limit).
        let raise = UnitQuaternion::from_euler_angles(-LIMITS[0], 0.0, 0.0);
        let lid_centre = Vector3::from(HINGE) + raise * Vector3::new(0.0, 0.1316, 0.005);
        let lid_local = Isometry3::from_parts(Translation3::from(lid_centre), raise);
        let lid = Body::cuboid(
            "box_lid",
            BodyKind::Dynamic,
            frame.place(&lid_local),
            Vector3::new(0.175, 0.134, 0.005),
        )
        .with_mass(0.938)
        .with_friction(0.5)
        .with_color([0.72, 0.50, 0.30, 1.0]);
        let joint = ObjectJoint {
            name: "box_joint".into(),
            kind: ObjectJointKind::Revolute,
            parent: "box_base".into(),
            child: "box_lid".into(),
            frame_in_parent: Isometry3::translation(HINGE[0], HINGE[1], HINGE[2]),
            axis: Vector3::x(),
            limits: LIMITS,
            initial_position: OPEN,
            damping: 0.0,
            friction: 0.0,
            socket: None,
        };
        Ok(Episode {
            frame: frame.pose,
            scene: super::scene(vec![base, lid], vec![joint], Vec::new()),
            instruction: super::instruction(rng, INSTRUCTIONS),
            success: vec![Condition::JointMoved {
                joint: "box_joint".into(),
                initial: OPEN,
                threshold: 2.6,
            }],
            expert,
        })
    }
}

/// RLBench's waypoints 0..4 as keyframes: approach, close the gripper, sweep the lid over along the
/// Cartesian path (orientation turning from the push to the release pose), release and retreat.
fn expert(frame: &TaskFrame) -> Vec<Keyframe> {
    let at = |y: f64, z: f64, q: [f64; 4]| frame.place(&pose([-0.0251, y, z], q));
    let push = pose([0.0, 0.0, 0.0], PUSH_QUAT).rotation;
    let release = pose([0.0, 0.0, 0.0], RELEASE_QUAT).rotation;
    let mut expert = vec![
        Keyframe {
            pose: at(-0.3225, 0.3248, PUSH_QUAT),
            gripper_open: true,
        },
        Keyframe {
            pose: at(-0.2397, 0.2730, PUSH_QUAT),
            gripper_open: false,
        },
    ];
    for (i, [y, z]) in PATH.iter().enumerate().skip(1) {
        let r = push.slerp(&release, i as f64 / (PATH.len() - 1) as f64);
        let q = r.quaternion();
        expert.push(Keyframe {
            pose: at(*y, *z, [q.w, q.i, q.j, q.k]),
            gripper_open: false,
        });
    }
    expert.push(Keyframe {
        pose: at(0.0940, 0.3727, RELEASE_QUAT),
        gripper_open: true,
    });
    expert.push(Keyframe {
        pose: at(0.1500, 0.4247, RELEASE_QUAT),
        gripper_open: true,
    });
    expert
}
