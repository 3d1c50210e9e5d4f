//! `sweep_to_dustpan`: take the broom from its holder and sweep five bits of dirt into the dustpan
//! (RLBench `sweep_to_dustpan.py`). The dustpan does not collide (RLBench's is non-respondable), so
//! the dirt slides into the sensor zone in front of it. Success: every dirt cube detected there.
//!
//! The broom is a 0.0112 m square stick 0.60 m long with a 0.2625 x 0.0375 x 0.0375 m head, leaning
//! 23.9 deg on the 5 kg holder as saved (its stick touching the holder's top front edge); the dustpan
//! is drawn as a pan and a pole.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use robots::random::ChaCha8Rng;

use crate::conditions::Condition;
use crate::placement::{pose, TaskFrame};
use crate::scene::{Body, BodyKind, Sensor, SensorVolume, Shape};
use crate::task::{Episode, Keyframe, Task};

pub struct SweepToDustpan;

const INSTRUCTIONS: &[&str] = &[
    "sweep dirt to dustpan",
    "sweep the dirt up",
    "use the broom to brush the dirt into the dustpan",
    "clean up the dirt",
    "pick up the brush and clean up the table",
    "grasping the broom by its handle, clear way the dirt from the table",
    "leave the table clean",
];
const DIRT: [[f64; 2]; 5] = [
    [0.05, -0.05],
    [0.025, 0.0],
    [0.0, -0.05],
    [0.05, 0.0],
    [0.0, -0.075],
];
/// RLBench's dirt weighs 4.9e-7 kg; a body a million times lighter than the broom that pushes it
/// makes the contact solver fling it off the table, so each bit weighs a gram here.
const DIRT_MASS: f64 = 0.001;
/// Even at a gram, the dirt squeezed between the broom's head and the table needs 4 solver substeps
/// per physics step (the world's default is fewer): with 2, 3 of 25 episodes flung a bit of dirt at
/// over 150 m/s.
const DIRT_SOLVER_ITERATIONS: usize = 4;
const TOOL_QUAT: [f64; 4] = [-0.1228, 0.6964, 0.6964, 0.1228];
const TILT: f64 = -23.9 * std::f64::consts::PI / 180.0;

impl Task for SweepToDustpan {
    fn name(&self) -> &'static str {
        "sweep_to_dustpan"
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
            [-0.3122, -0.4352],
            [0.1359, 0.4260],
            expert,
        );
        let holder = Body::cuboid(
            "broom_holder",
            BodyKind::Dynamic,
            frame.place(&Isometry3::translation(-0.1750, 0.3760, 0.2500)),
            Vector3::new(0.05, 0.05, 0.25),
        )
        .with_mass(5.0)
        .with_friction(0.5)
        .with_color([0.35, 0.48, 0.54, 1.0]);
        // Stick centre: on the line that touches the holder's top front edge (y 0.326, z 0.498).
        let tilt = UnitQuaternion::from_euler_angles(TILT, 0.0, 0.0);
        let stick_centre = Vector3::new(-0.1700, 0.2352, 0.3000);
        let broom = Body::compound(
            "broom",
            BodyKind::Dynamic,
            frame.place(&Isometry3::from_parts(
                Translation3::from(stick_centre),
                tilt,
            )),
            vec![
                Shape::cuboid([0.0112, 0.0112, 0.60], [0.0, 0.0, 0.0]),
                Shape::cuboid([0.2625, 0.0375, 0.0375], [0.0, 0.0, -0.3]),
            ],
        )
        .with_mass(0.4451)
        .with_friction(0.5)
        .with_color([0.55, 0.35, 0.20, 1.0])
        .graspable();
        let dustpan = Body::compound(
            "dustpan",
            BodyKind::Fixed,
            frame.pose,
            vec![
                Shape::cuboid([0.2739, 0.2179, 0.004], [-0.0011, -0.3263, 0.0047]),
                Shape::cuboid([0.2739, 0.004, 0.089], [-0.0011, -0.4332, 0.0472]),
                Shape::cuboid([0.03, 0.03, 0.5956], [0.0095, -0.3551, 0.3843]),
            ],
        )
        .with_color([0.20, 0.45, 0.30, 1.0])
        .without_collisions();
        let mut bodies = vec![holder, broom, dustpan];
        let mut success = Vec::new();
        for (i, [x, y]) in DIRT.iter().enumerate() {
            let name = format!("dirt{i}");
            bodies.push(
                Body::cuboid(
                    &name,
                    BodyKind::Dynamic,
                    frame.place(&Isometry3::translation(*x, *y, 0.025)),
                    Vector3::new(0.005, 0.005, 0.005),
                )
                .with_mass(DIRT_MASS)
                .with_friction(0.5)
                .with_min_solver_iterations(DIRT_SOLVER_ITERATIONS)
                .with_color([0.46, 0.31, 0.31, 1.0]),
            );
            success.push(Condition::Detected {
                body: name,
                sensor: "success".into(),
                negated: false,
            });
        }
        let sensor = Sensor {
            name: "success".into(),
            volume: SensorVolume::Box {
                half_extents: Vector3::new(0.125, 0.075, 0.025),
            },
            pose: Isometry3::translation(0.0, -0.3000, -0.0020 + 0.025),
            attached_to: Some("dustpan".into()),
        };
        Ok(Episode {
            frame: frame.pose,
            scene: super::scene(bodies, Vec::new(), vec![sensor]),
            instruction: super::instruction(rng, INSTRUCTIONS),
            success,
            expert,
        })
    }
}

/// Grasp the stick, carry the broom over the dirt, sweep 0.45 m toward the dustpan.
fn expert(frame: &TaskFrame) -> Vec<Keyframe> {
    let at = |p: [f64; 3]| frame.place(&pose(p, TOOL_QUAT));
    vec![
        Keyframe {
            pose: at([-0.1700, 0.1520, 0.3250]),
            gripper_open: true,
        },
        Keyframe {
            pose: at([-0.1700, 0.2350, 0.3250]),
            gripper_open: false,
        },
        // RLBench sweeps 3 mm above the grasp height; its head then still brushes the table. Here
        // the head would clear the 1 cm dirt by too little, so the sweep stays at the grasp height.
        Keyframe {
            pose: at([-0.0200, 0.2350, 0.3250]),
            gripper_open: false,
        },
        Keyframe {
            pose: at([-0.0200, -0.2150, 0.3250]),
            gripper_open: false,
        },
    ]
}
