//! The three real-world Franka tasks of the MinD paper (Table 2, Appendix D): pick and place, unplug
//! the charger, wipe the whiteboard. No scene definition of the paper's lab is public; these follow its
//! description on a tabletop like RLBench's (the same table and robot base, so both suites share one
//! world): a Franka starting at its ready pose, a front camera facing the robot (RealSense D435) and a
//! wrist camera (the paper's "D515", a RealSense L515), end-effector delta actions, objects scattered
//! over "varied tabletop positions" by seed.

pub mod pick_and_place;
pub mod unplug_charger;
pub mod wipe_whiteboard;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};
use robots::random::{uniform, ChaCha8Rng};

use crate::placement::TABLE_TOP;
use crate::rlbench::{table, ROBOT_BASE};
use crate::scene::{Body, CameraSpec, Light, Marks, ObjectJoint, RobotPlacement, Scene, Sensor};
use crate::Keyframe;

/// The part of the table objects are scattered over (world x, y): in front of the robot, inside
/// comfortable top-down reach.
pub const TABLETOP_X: [f64; 2] = [0.05, 0.45];
pub const TABLETOP_Y: [f64; 2] = [-0.35, 0.35];

/// The front camera: a RealSense D435 (colour vertical field of view 42 degrees) at the far end of the
/// table, looking back at the robot and the workspace.
pub fn front_camera() -> CameraSpec {
    CameraSpec::looking_at(
        "front",
        Point3::new(1.35, 0.0, TABLE_TOP + 0.75),
        Point3::new(0.10, 0.0, TABLE_TOP + 0.26),
        42f64.to_radians(),
    )
}

/// The wrist camera: a RealSense L515 (colour vertical field of view 43 degrees) on the hand, behind
/// the fingers and looking along them, where RLBench mounts its wrist camera.
pub fn wrist_camera() -> CameraSpec {
    CameraSpec {
        fov_y: 43f64.to_radians(),
        ..crate::cameras::wrist_camera()
    }
}

/// A real-world scene: the table, the robot at Franka's ready pose, the front and wrist cameras and
/// the task's own bodies, joints, sensors and marks.
pub fn scene(
    bodies: Vec<Body>,
    joints: Vec<ObjectJoint>,
    sensors: Vec<Sensor>,
    marks: Vec<Marks>,
) -> Scene {
    let table = table();
    let decor = crate::room::room(&table);
    let mut all = vec![table];
    all.extend(bodies);
    Scene {
        robot: RobotPlacement {
            base_pose: Isometry3::translation(ROBOT_BASE[0], ROBOT_BASE[1], ROBOT_BASE[2]),
            arm_joints: robots::panda::READY,
            finger_opening: robots::panda::FINGER_OPEN,
        },
        bodies: all,
        joints,
        sensors,
        cameras: vec![front_camera(), wrist_camera()],
        marks,
        decor,
        light: Light::default(),
    }
}

/// The TCP pointing straight down, turned by `yaw` about world z; yaw 0 is the ready pose's
/// orientation, whose fingers close along world y.
pub fn top_down(yaw: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(0.0, 0.0, yaw)
        * UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0)
}

/// Of the yaws `yaw + k * period`, the one closest to the ready pose's (0): a symmetric object can be
/// grasped from any of them, and the closest keeps the wrist away from its limits.
pub fn nearest_yaw(yaw: f64, period: f64) -> f64 {
    yaw - period * (yaw / period).round()
}

/// A keyframe at world position `p` with the TCP down at `yaw`.
pub fn keyframe(p: [f64; 3], yaw: f64, gripper_open: bool) -> Keyframe {
    Keyframe {
        pose: Isometry3::from_parts(Translation3::new(p[0], p[1], p[2]), top_down(yaw)),
        gripper_open,
    }
}

/// A pose on the table top at (x, y) turned by `yaw`.
pub fn on_table(x: f64, y: f64, yaw: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(x, y, TABLE_TOP),
        UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
    )
}

/// Scatters objects with circular footprints of the given radii (m) over the tabletop region, none
/// closer to another than `gap`: uniform positions by rejection. Returns (x, y) per object, in order;
/// `None` when the table is too crowded for this draw.
pub fn scatter(rng: &mut ChaCha8Rng, radii: &[f64], gap: f64) -> Option<Vec<[f64; 2]>> {
    const TRIES_PER_OBJECT: usize = 200;
    let mut placed: Vec<([f64; 2], f64)> = Vec::with_capacity(radii.len());
    for &r in radii {
        let spot = (0..TRIES_PER_OBJECT).find_map(|_| {
            let p = [
                uniform(rng, TABLETOP_X[0] + r, TABLETOP_X[1] - r),
                uniform(rng, TABLETOP_Y[0] + r, TABLETOP_Y[1] - r),
            ];
            let free = placed.iter().all(|(q, rq)| {
                let (dx, dy) = (p[0] - q[0], p[1] - q[1]);
                (dx * dx + dy * dy).sqrt() >= r + rq + gap
            });
            free.then_some(p)
        })?;
        placed.push((spot, r));
    }
    Some(placed.into_iter().map(|(p, _)| p).collect())
}

/// Draws a layout and its expert plan until the arm can follow the plan from the ready pose (as
/// RLBench redraws unreachable placements), at most 40 times. An error (naming `task`) when no
/// draw fits the objects on the table at all.
pub fn place_reachable<T>(
    rng: &mut ChaCha8Rng,
    task: &str,
    mut sample: impl FnMut(&mut ChaCha8Rng) -> Option<(T, Vec<Keyframe>)>,
) -> Result<(T, Vec<Keyframe>), String> {
    const MAX_RESET_ATTEMPTS: usize = 40;
    let mut last = None;
    for _ in 0..MAX_RESET_ATTEMPTS {
        if let Some(drawn) = sample(rng) {
            let feasible = crate::placement::follows(&drawn.1, ROBOT_BASE, robots::panda::READY);
            last = Some(drawn);
            if feasible {
                break;
            }
        }
    }
    last.ok_or_else(|| {
        format!(
            "{task}: no layout of its objects fits the tabletop region in {MAX_RESET_ATTEMPTS} draws"
        )
    })
}
