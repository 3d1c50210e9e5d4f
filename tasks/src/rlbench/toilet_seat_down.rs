//! `toilet_seat_down`: push a raised toilet seat down (RLBench `toilet_seat_down.py`).
//!
//! The toilet is static; its seat is a free hinge about the task's x axis, up at 1.7453 rad (100 deg,
//! leaning past vertical toward the cistern). Success: `JointCondition(seat joint, 1.7)`, i.e. the
//! seat below 0.0453 rad (it rests on the bowl at 0). The task is saved turned +90 deg and placed
//! within +-45 deg of that.
//!
//! RLBench's respondable toilet is a compound of five primitives whose individual poses the
//! reference does not list, only their sizes and the compound's bounding box
//! (x[-0.1054, 0.0946] y[-0.1693, 0.1887] z[-0.0146, 0.4143]). They are laid out here as a pedestal,
//! a bowl whose rim carries the lowered seat, and a cistern behind the hinge, within that box.

use nalgebra::{Isometry3, Vector3};
use robots::random::ChaCha8Rng;

use crate::conditions::Condition;
use crate::placement::{pose, TaskFrame};
use crate::scene::{Body, BodyKind, Geometry, Material, ObjectJoint, ObjectJointKind, Shape};
use crate::task::{Episode, Keyframe, Task};

pub struct ToiletSeatDown;

const INSTRUCTIONS: &[&str] = &[
    "toilet seat down",
    "put the toilet seat down",
    "grasping the top of the lid, close the toilet seat",
    "put the toilet lid down",
    "leave the toilet seat down",
    "close the lid on the toilet",
    "leave the toilet seat down",
    "lower the toilet seat",
    "grip the edge of the toilet lid and lower it flat on the toilet seat",
];
const HINGE: [f64; 3] = [-0.0057, -0.0340, 0.2365];
const UP: f64 = 1.7453;
/// The seat plate (0.225 x 0.2554 x 0.0113) lowered (joint position 0): centre in the task frame.
const SEAT_DOWN_CENTRE: [f64; 3] = [-0.0057, 0.0910, 0.23655];

impl Task for ToiletSeatDown {
    fn name(&self) -> &'static str {
        "toilet_seat_down"
    }

    fn instructions(&self, _variation: usize) -> &'static [&'static str] {
        INSTRUCTIONS
    }

    fn build(&self, rng: &mut ChaCha8Rng, _variation: usize) -> Result<Episode, String> {
        let pi = std::f64::consts::PI;
        let (frame, expert) = super::place(
            rng,
            pi / 2.0,
            [-pi / 4.0, pi / 4.0],
            [-0.1182, -0.1761],
            [0.1068, 0.2011],
            expert,
        );
        // Pedestal (cylinder 0.20 x 0.05), column (cylinder 0.1187 x 0.10), bowl under the seat
        // with its rim just below the lowered seat, cistern behind the hinge.
        let shapes = vec![
            Shape::at(
                Geometry::Cylinder {
                    radius: 0.10,
                    half_height: 0.025,
                },
                [-0.0054, 0.02, 0.0104],
            ),
            Shape::at(
                Geometry::Cylinder {
                    radius: 0.05935,
                    half_height: 0.05,
                },
                [-0.0054, 0.04, 0.0854],
            ),
            Shape::cuboid([0.180, 0.2227, 0.0946], [-0.0054, 0.0774, 0.1827]),
            Shape::cuboid([0.200, 0.0881, 0.2810], [-0.0054, -0.1253, 0.2738]),
        ];
        let toilet = Body {
            name: "toilet".into(),
            kind: BodyKind::Fixed,
            pose: frame.pose,
            shapes,
            mass: 16.28,
            friction: 0.5,
            restitution: 0.0,
            color: [0.94, 0.94, 0.96, 1.0],
            material: Material::Paint,
            graspable: false,
            collides: true,
            min_solver_iterations: 0,
            casts_shadow: true,
        };
        let seat_pose = Isometry3::translation(
            SEAT_DOWN_CENTRE[0],
            SEAT_DOWN_CENTRE[1],
            SEAT_DOWN_CENTRE[2],
        );
        let seat = Body::cuboid(
            "toilet_seat",
            BodyKind::Dynamic,
            frame.place(&seat_pose),
            Vector3::new(0.1125, 0.1277, 0.00565),
        )
        .with_mass(0.178)
        .with_friction(0.5)
        .with_color([0.85, 0.85, 0.88, 1.0]);
        let joint = ObjectJoint {
            name: "toilet_seat_up_revolute_joint".into(),
            kind: ObjectJointKind::Revolute,
            parent: "toilet".into(),
            child: "toilet_seat".into(),
            frame_in_parent: Isometry3::translation(HINGE[0], HINGE[1], HINGE[2]),
            axis: Vector3::x(),
            limits: [0.0, UP],
            initial_position: UP,
            damping: 0.0,
            friction: 0.0,
            socket: None,
        };
        Ok(Episode {
            frame: frame.pose,
            scene: super::scene(vec![toilet, seat], vec![joint], Vec::new()),
            instruction: super::instruction(rng, INSTRUCTIONS),
            success: vec![Condition::JointMoved {
                joint: "toilet_seat_up_revolute_joint".into(),
                initial: UP,
                threshold: 1.7,
            }],
            expert,
        })
    }
}

/// RLBench's waypoints: close the gripper behind the raised seat's top edge, push it forward past
/// vertical, follow it down, release and retreat.
fn expert(frame: &TaskFrame) -> Vec<Keyframe> {
    let down = [0.0, 1.0, 0.0, 0.0];
    let tilted = [0.3007, 0.9537, 0.0, 0.0];
    let at = |p: [f64; 3], q: [f64; 4]| frame.place(&pose(p, q));
    vec![
        Keyframe {
            pose: at([-0.0057, -0.0799, 0.4700], down),
            gripper_open: false,
        },
        Keyframe {
            pose: at([-0.0057, -0.0109, 0.4660], down),
            gripper_open: false,
        },
        Keyframe {
            pose: at([-0.0057, 0.1141, 0.4130], tilted),
            gripper_open: true,
        },
        Keyframe {
            pose: at([-0.0057, 0.1981, 0.4520], tilted),
            gripper_open: true,
        },
    ]
}
