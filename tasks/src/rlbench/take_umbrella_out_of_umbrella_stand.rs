//! `take_umbrella_out_of_umbrella_stand`: lift the umbrella out of its stand (RLBench
//! `take_umbrella_out_of_umbrella_stand.py`). Success: `DetectedCondition(umbrella, success,
//! negated=True)`: the umbrella no longer in the sensor at the stand's bottom.
//!
//! The stand is a 0.105 m square tube 0.203 m tall on a floor (12 convex pieces in RLBench); the
//! umbrella a 0.035 m square shaft 0.247 m long standing in it (its bounding height), 2.8 g as saved.

use nalgebra::{Isometry3, Vector3};
use robots::random::ChaCha8Rng;

use crate::conditions::Condition;
use crate::placement::{pose, TaskFrame};
use crate::scene::{Body, BodyKind, Sensor, SensorVolume, Shape};
use crate::task::{Episode, Keyframe, Task};

pub struct TakeUmbrellaOutOfUmbrellaStand;

const INSTRUCTIONS: &[&str] = &[
    "take umbrella out of umbrella stand",
    "grasping the umbrella by its handle, lift it up and out of the stand",
    "remove the umbrella from the stand",
    "retrieve the umbrella from the stand",
    "get the umbrella",
    "lift the umbrella out of the stand",
];
const AXIS: [f64; 2] = [0.0510, -0.0986];
const DOWN: [f64; 4] = [0.0, 0.0, 1.0, 0.0];

impl Task for TakeUmbrellaOutOfUmbrellaStand {
    fn name(&self) -> &'static str {
        "take_umbrella_out_of_umbrella_stand"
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
            [-0.0014, -0.1509],
            [0.1034, -0.0462],
            expert,
        );
        let (cx, cy) = (AXIS[0], AXIS[1]);
        let (half, wall, height) = (0.0524, 0.006, 0.2032);
        let stand = Body::compound(
            "stand",
            BodyKind::Fixed,
            frame.pose,
            vec![
                Shape::cuboid(
                    [2.0 * half, 2.0 * half, wall],
                    [cx, cy, wall / 2.0 - 0.0021],
                ),
                Shape::cuboid(
                    [2.0 * half, wall, height],
                    [cx, cy - half + wall / 2.0, height / 2.0 - 0.0021],
                ),
                Shape::cuboid(
                    [2.0 * half, wall, height],
                    [cx, cy + half - wall / 2.0, height / 2.0 - 0.0021],
                ),
                Shape::cuboid(
                    [wall, 2.0 * half, height],
                    [cx - half + wall / 2.0, cy, height / 2.0 - 0.0021],
                ),
                Shape::cuboid(
                    [wall, 2.0 * half, height],
                    [cx + half - wall / 2.0, cy, height / 2.0 - 0.0021],
                ),
            ],
        )
        .with_friction(1.0)
        .with_color([0.30, 0.20, 0.12, 1.0]);
        // The shaft stands on the stand's floor (z 0.0045 to 0.2515), under the grasp point.
        let umbrella = Body::cuboid(
            "umbrella",
            BodyKind::Dynamic,
            frame.place(&Isometry3::translation(0.0456, -0.1075, 0.128)),
            Vector3::new(0.0175, 0.0175, 0.1235),
        )
        .with_mass(0.002827)
        .with_friction(1.0)
        .with_color([0.12, 0.20, 0.55, 1.0])
        .graspable();
        let sensor = Sensor {
            name: "success".into(),
            volume: SensorVolume::Box {
                half_extents: Vector3::new(0.04, 0.04, 0.05),
            },
            pose: Isometry3::translation(cx, cy, 0.0175 + 0.05),
            attached_to: Some("stand".into()),
        };
        Ok(Episode {
            frame: frame.pose,
            scene: super::scene(vec![stand, umbrella], Vec::new(), vec![sensor]),
            instruction: super::instruction(rng, INSTRUCTIONS),
            success: vec![Condition::Detected {
                body: "umbrella".into(),
                sensor: "success".into(),
                negated: true,
            }],
            expert,
        })
    }
}

/// Above the handle, down, close, lift 0.225 m.
fn expert(frame: &TaskFrame) -> Vec<Keyframe> {
    let at = |z: f64| frame.place(&pose([0.0456, -0.1191, z], DOWN));
    vec![
        Keyframe {
            pose: at(0.3125),
            gripper_open: true,
        },
        Keyframe {
            pose: at(0.2565),
            gripper_open: false,
        },
        Keyframe {
            pose: at(0.4815),
            gripper_open: false,
        },
    ]
}
