//! The seven RLBench tasks of the MinD paper, from `../shared/reference/rlbench-tasks.md` and
//! `rlbench-objects.txt` (task-frame poses, sizes, masses, friction, joints, sensors, waypoints).

pub mod close_box;
pub mod close_laptop_lid;
pub mod phone_on_base;
pub mod put_rubbish_in_bin;
pub mod sweep_to_dustpan;
pub mod take_umbrella_out_of_umbrella_stand;
pub mod toilet_seat_down;

use nalgebra::{Isometry3, Vector3};

use crate::cameras::rlbench_cameras;
use crate::placement::{TaskFrame, TABLE_TOP};
use crate::scene::{
    Body, BodyKind, CameraSpec, Light, Material, ObjectJoint, RobotPlacement, Scene, Sensor,
};

/// Where the Panda's base (`panda_link0`) stands in RLBench's world: on the table top, with x chosen
/// so that this URDF's TCP at RLBench's start configuration is where RLBench's tip starts
/// (x = 0.2781; RLBench's CoppeliaSim Panda puts its tip 2 cm higher and 8 mm to the side, which is
/// not reproduced).
pub const ROBOT_BASE: [f64; 3] = [-0.2725, 0.0, 0.75];

/// The table: top at z = 0.752 under the robot and the workspace.
pub fn table() -> Body {
    Body::cuboid(
        "table",
        BodyKind::Fixed,
        Isometry3::translation(0.2, 0.0, TABLE_TOP - 0.025),
        Vector3::new(0.75, 0.75, 0.025),
    )
    .with_friction(0.5)
    .with_color([0.62, 0.50, 0.38, 1.0])
    .with_material(Material::Wood)
    // Its shadow falls under it, on the floor and the legs, where no camera sees it; in the
    // shadow map it would only set the map's extent (1.6 m instead of about 1 m) and fill it.
    .casting_no_shadow()
}

/// An RLBench scene: the robot at its start configuration on the table, RLBench's five cameras,
/// and the task's own bodies, joints and sensors.
pub fn scene(bodies: Vec<Body>, joints: Vec<ObjectJoint>, sensors: Vec<Sensor>) -> Scene {
    let table = table();
    let decor = crate::room::room(&table);
    let mut all = vec![table];
    all.extend(bodies);
    let cameras: Vec<CameraSpec> = rlbench_cameras(TABLE_TOP);
    Scene {
        robot: RobotPlacement {
            base_pose: Isometry3::translation(ROBOT_BASE[0], ROBOT_BASE[1], ROBOT_BASE[2]),
            arm_joints: robots::panda::RLBENCH_START,
            finger_opening: robots::panda::FINGER_OPEN,
        },
        bodies: all,
        joints,
        sensors,
        cameras,
        marks: Vec::new(),
        decor,
        light: Light::default(),
    }
}

/// RLBench rejects a placement whose waypoints the arm cannot reach (collisions ignored) and draws
/// again, up to 40 times. Here a placement must let the arm follow every keyframe along the straight
/// line the engine will take, from RLBench's start configuration. `sample` draws a task frame and the
/// expert's keyframes for it.
pub fn place_reachable(
    rng: &mut robots::random::ChaCha8Rng,
    mut sample: impl FnMut(&mut robots::random::ChaCha8Rng) -> (TaskFrame, Vec<crate::Keyframe>),
) -> (TaskFrame, Vec<crate::Keyframe>) {
    const MAX_RESET_ATTEMPTS: usize = 40;
    let feasible = |keyframes: &[crate::Keyframe]| {
        crate::placement::follows(keyframes, ROBOT_BASE, robots::panda::RLBENCH_START)
    };
    let mut last = sample(rng);
    for _ in 1..MAX_RESET_ATTEMPTS {
        if feasible(&last.1) {
            break;
        }
        last = sample(rng);
    }
    last
}

/// A task frame drawn by [`TaskFrame::random`] and the expert's keyframes for it, redrawn while the
/// arm cannot follow them ([`place_reachable`]).
pub fn place(
    rng: &mut robots::random::ChaCha8Rng,
    saved_yaw: f64,
    yaw_bounds: [f64; 2],
    bbox_min: [f64; 2],
    bbox_max: [f64; 2],
    expert: impl Fn(&TaskFrame) -> Vec<crate::Keyframe>,
) -> (TaskFrame, Vec<crate::Keyframe>) {
    place_reachable(rng, |rng| {
        let frame = TaskFrame::random(rng, saved_yaw, yaw_bounds, bbox_min, bbox_max);
        let keyframes = expert(&frame);
        (frame, keyframes)
    })
}

/// Picks the episode's instruction among a variation's.
pub fn instruction(rng: &mut robots::random::ChaCha8Rng, all: &[&str]) -> String {
    all[robots::random::index(rng, all.len())].to_string()
}
