//! `unplug_charger`: "grasp and remove a charger from a socket with appropriate rotation and lifting"
//! (the paper's Appendix D). A power strip lies on the table at a random position and yaw with a
//! charger plugged into one of its three sockets. The charger brick is 8.5 cm long, longer than the
//! gripper opens (8 cm), so the hand has to turn to the strip's yaw to take it across its 3.8 cm
//! width, then pull it straight up.
//!
//! The plug slides on a prismatic joint along the socket's axis: 18 mm prongs with 3 N of friction
//! while engaged, and a detent that holds it in with up to 6 N over the first 4 mm (the click of a
//! real socket). Success: the charger pulled out at least 4 cm (its prongs 2 cm clear) and held by the
//! gripper; a released charger slides back into its socket.

use nalgebra::{Isometry3, Vector3};
use robots::random::{index, uniform, ChaCha8Rng};

use super::{keyframe, nearest_yaw, on_table, TABLETOP_X, TABLETOP_Y};
use crate::conditions::Condition;
use crate::scene::{Body, BodyKind, ObjectJoint, ObjectJointKind, Shape, Socket};
use crate::task::{Episode, Keyframe, Suite, Task};
use robots::ActionMode;

pub struct UnplugCharger;

const INSTRUCTIONS: &[&str] = &[
    "unplug the charger",
    "pull the charger out of the socket",
    "remove the charger from the power strip",
];

/// The strip: 30 x 6 cm, 4 cm high, three sockets along its length.
const STRIP_SIZE: [f64; 3] = [0.06, 0.30, 0.04];
const SOCKETS_Y: [f64; 3] = [-0.09, 0.0, 0.09];
/// The brick above the strip: 3.8 cm across the strip (x), 8.5 cm along it (y), 5 cm high.
const BRICK_SIZE: [f64; 3] = [0.038, 0.085, 0.05];
const PRONG_LENGTH: f64 = 0.018;
/// Pulled out at least this far (m) counts as unplugged.
pub const PULLED_OUT: f64 = 0.04;

impl Task for UnplugCharger {
    fn name(&self) -> &'static str {
        "unplug_charger"
    }

    fn suite(&self) -> Suite {
        Suite::Real
    }

    fn instructions(&self, _variation: usize) -> &'static [&'static str] {
        INSTRUCTIONS
    }

    fn step_limit(&self, mode: ActionMode) -> usize {
        match mode {
            ActionMode::EePose => 15,
            _ => 200,
        }
    }

    fn build(&self, rng: &mut ChaCha8Rng, _variation: usize) -> Result<Episode, String> {
        let pi = std::f64::consts::PI;
        let ((strip_pose, socket), expert) = super::place_reachable(rng, self.name(), |rng| {
            let reach = 0.16;
            let x = uniform(rng, TABLETOP_X[0] + reach, TABLETOP_X[1] - reach);
            let y = uniform(rng, TABLETOP_Y[0] + reach, TABLETOP_Y[1] - reach);
            // Any yaw: the hand must turn to the strip's, whichever way it lies.
            let yaw = uniform(rng, -pi / 2.0, pi / 2.0);
            let socket = SOCKETS_Y[index(rng, SOCKETS_Y.len())];
            let strip_pose = on_table(x, y, yaw);
            let expert = plan(&strip_pose, socket, yaw);
            Some(((strip_pose, socket), expert))
        })?;

        let [sx, sy, sz] = STRIP_SIZE;
        let mut strip_shapes = vec![Shape::cuboid([sx, sy, sz], [0.0, 0.0, sz / 2.0])];
        // The socket faces, a shade darker, flush on the top.
        for y in SOCKETS_Y {
            strip_shapes.push(Shape::cuboid([0.036, 0.036, 0.001], [0.0, y, sz - 0.0004]));
        }
        let strip = Body::compound("power_strip", BodyKind::Fixed, strip_pose, strip_shapes)
            .with_friction(0.5)
            .with_color([0.92, 0.92, 0.90, 1.0]);
        let [bx, by, bz] = BRICK_SIZE;
        let charger_pose = strip_pose * Isometry3::translation(0.0, socket, sz);
        let charger = Body::compound(
            "charger",
            BodyKind::Dynamic,
            charger_pose,
            vec![
                Shape::cuboid([bx, by, bz], [0.0, 0.0, bz / 2.0]),
                // The prongs inside the socket (the strip and the charger do not collide).
                Shape::cuboid(
                    [0.004, 0.012, PRONG_LENGTH],
                    [0.0, -0.006, -PRONG_LENGTH / 2.0],
                ),
                Shape::cuboid(
                    [0.004, 0.012, PRONG_LENGTH],
                    [0.0, 0.006, -PRONG_LENGTH / 2.0],
                ),
            ],
        )
        .with_mass(0.12)
        .with_friction(0.8)
        .with_color([0.12, 0.12, 0.13, 1.0])
        .graspable();
        let joint = ObjectJoint {
            name: "charger_joint".into(),
            kind: ObjectJointKind::Prismatic,
            parent: "power_strip".into(),
            child: "charger".into(),
            frame_in_parent: Isometry3::translation(0.0, socket, sz),
            axis: Vector3::z(),
            limits: [0.0, 0.20],
            initial_position: 0.0,
            damping: 1.0,
            friction: 3.0,
            socket: Some(Socket {
                engaged_travel: PRONG_LENGTH,
                detent_travel: 0.004,
                detent_force: 6.0,
            }),
        };
        Ok(Episode {
            frame: strip_pose,
            scene: super::scene(vec![strip, charger], vec![joint], Vec::new(), Vec::new()),
            instruction: crate::rlbench::instruction(rng, INSTRUCTIONS),
            success: vec![
                Condition::JointMoved {
                    joint: "charger_joint".into(),
                    initial: 0.0,
                    threshold: PULLED_OUT,
                },
                Condition::Grasped {
                    body: "charger".into(),
                },
            ],
            expert,
        })
    }
}

/// Above the charger turned to the strip, down, close, pull straight up.
fn plan(strip: &Isometry3<f64>, socket: f64, strip_yaw: f64) -> Vec<Keyframe> {
    // Fingers close along the strip's x (the brick's width): the TCP's y axis along the strip's x.
    let yaw = nearest_yaw(
        strip_yaw + std::f64::consts::FRAC_PI_2,
        std::f64::consts::PI,
    );
    let top = STRIP_SIZE[2];
    let at = |h: f64| {
        let p = strip * nalgebra::Point3::new(0.0, socket, top + h);
        [p.x, p.y, p.z]
    };
    vec![
        keyframe(at(0.15), yaw, true),
        keyframe(at(0.032), yaw, false),
        keyframe(at(0.032 + 0.09), yaw, false),
    ]
}
