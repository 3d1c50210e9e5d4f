//! Small scenes the engine itself needs: the performance anchor and test benches. Task scenes live in
//! the `tasks` crate.

use nalgebra::Point3;
use nalgebra::{Isometry3, Vector3};
use tasks::{wrist_camera, Body, BodyKind, CameraSpec, RobotPlacement, Scene};

/// `../shared/anchors/README.md`: the Panda on a table top at z = 0.40, five free 5 cm cubes of
/// 0.1 kg in front of it. The same scene PyBullet and MuJoCo are timed on.
pub fn anchor_scene() -> Scene {
    let table = Body::cuboid(
        "table",
        BodyKind::Fixed,
        Isometry3::translation(0.35, 0.0, 0.20),
        Vector3::new(0.65, 0.60, 0.20),
    )
    .with_color([0.55, 0.42, 0.3, 1.0]);
    let mut bodies = vec![table];
    for (i, (x, y)) in [
        (0.50, -0.20),
        (0.50, 0.0),
        (0.50, 0.20),
        (0.62, -0.10),
        (0.62, 0.10),
    ]
    .into_iter()
    .enumerate()
    {
        bodies.push(
            Body::cuboid(
                &format!("cube{i}"),
                BodyKind::Dynamic,
                Isometry3::translation(x, y, 0.425),
                Vector3::new(0.025, 0.025, 0.025),
            )
            .with_mass(0.1)
            .with_color([0.8, 0.2, 0.2, 1.0]),
        );
    }
    Scene {
        robot: RobotPlacement {
            base_pose: Isometry3::translation(0.0, 0.0, 0.40),
            arm_joints: robots::panda::READY,
            finger_opening: robots::panda::FINGER_OPEN,
        },
        bodies,
        joints: Vec::new(),
        sensors: Vec::new(),
        // The anchors' front camera: (1.50, 0, 1.05) looking at (0.30, 0, 0.55), 45 degrees.
        cameras: vec![
            CameraSpec::looking_at(
                "front",
                Point3::new(1.50, 0.0, 1.05),
                Point3::new(0.30, 0.0, 0.55),
                45f64.to_radians(),
            ),
            wrist_camera(),
        ],
        marks: Vec::new(),
        decor: Vec::new(),
        light: tasks::Light::default(),
    }
}

/// The Panda at `arm_joints` with its base on a table top at z = 0, fingers open, nothing else.
pub fn robot_on_table(arm_joints: [f64; 7]) -> Scene {
    Scene {
        robot: RobotPlacement {
            base_pose: Isometry3::identity(),
            arm_joints,
            finger_opening: robots::panda::FINGER_OPEN,
        },
        bodies: vec![Body::cuboid(
            "table",
            BodyKind::Fixed,
            Isometry3::translation(0.4, 0.0, -0.2),
            Vector3::new(0.8, 0.8, 0.2),
        )],
        joints: Vec::new(),
        sensors: Vec::new(),
        cameras: vec![
            CameraSpec::looking_at(
                "front",
                Point3::new(1.5, 0.0, 0.9),
                Point3::new(0.3, 0.0, 0.2),
                45f64.to_radians(),
            ),
            wrist_camera(),
        ],
        marks: Vec::new(),
        decor: Vec::new(),
        light: tasks::Light::default(),
    }
}
