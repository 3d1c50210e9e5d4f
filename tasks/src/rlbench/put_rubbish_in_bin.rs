//! `put_rubbish_in_bin`: pick up the crumpled paper and drop it into the bin (RLBench
//! `put_rubbish_in_bin.py`). Two tomatoes are distractors that nothing collides with; per episode
//! the rubbish may swap places with one of them. Success: `DetectedCondition(rubbish, success)`, a
//! cylinder sensor on the bin floor.
//!
//! Meshes become primitives of the same bounding size: the bin is a 0.20 m open box of 5 mm walls,
//! the rubbish a cuboid of its own size (0.0344 x 0.0503 x 0.0874 m) in its saved orientation, the
//! tomatoes spheres.

use nalgebra::{Isometry3, Translation3, Vector3};
use robots::random::{index, ChaCha8Rng};

use crate::conditions::Condition;
use crate::placement::{pose, TaskFrame};
use crate::scene::{Body, BodyKind, Geometry, Sensor, SensorVolume, Shape};
use crate::task::{Episode, Keyframe, Task};

pub struct PutRubbishInBin;

const INSTRUCTIONS: &[&str] = &[
    "put rubbish in bin",
    "drop the rubbish into the bin",
    "pick up the rubbish and leave it in the trash can",
    "throw away the trash, leaving any other objects alone",
    "chuck way any rubbish on the table rubbish",
];
const BIN_AXIS: [f64; 2] = [0.0867, -0.2804];
const RUBBISH: [f64; 3] = [0.0862, 0.1035, 0.0172];
const RUBBISH_QUAT: [f64; 4] = [0.7011, 0.2119, -0.6589, 0.1712];
const TOMATOES: [[f64; 3]; 2] = [[0.1208, 0.2520, 0.0294], [0.0978, -0.0390, 0.0313]];
const DOWN: [f64; 4] = [0.0, 0.0, -1.0, 0.0];

impl Task for PutRubbishInBin {
    fn name(&self) -> &'static str {
        "put_rubbish_in_bin"
    }

    fn instructions(&self, _variation: usize) -> &'static [&'static str] {
        INSTRUCTIONS
    }

    fn build(&self, rng: &mut ChaCha8Rng, _variation: usize) -> Result<Episode, String> {
        let pi = std::f64::consts::PI;
        // RLBench: pos = randint(3); 0 swaps the rubbish's x, y with tomato2's, 2 with tomato1's.
        let swap = index(rng, 3);
        let (mut rubbish, mut tomatoes) = (RUBBISH, TOMATOES);
        let other = match swap {
            0 => Some(1),
            2 => Some(0),
            _ => None,
        };
        if let Some(t) = other {
            let (rx, ry) = (rubbish[0], rubbish[1]);
            rubbish[0] = tomatoes[t][0];
            rubbish[1] = tomatoes[t][1];
            tomatoes[t][0] = rx;
            tomatoes[t][1] = ry;
        }
        let (frame, expert) = super::place(
            rng,
            0.0,
            [-pi, pi],
            [-0.0149, -0.3820],
            [0.1883, 0.2854],
            |frame| expert(frame, rubbish),
        );
        let (cx, cy) = (BIN_AXIS[0], BIN_AXIS[1]);
        let (half, wall, height) = (0.1016, 0.005, 0.1905);
        let bin = Body::compound(
            "bin",
            BodyKind::Fixed,
            frame.pose,
            vec![
                Shape::cuboid(
                    [2.0 * half, 2.0 * half, wall],
                    [cx, cy, wall / 2.0 - 0.0015],
                ),
                Shape::cuboid(
                    [2.0 * half, wall, height],
                    [cx, cy - half + wall / 2.0, height / 2.0],
                ),
                Shape::cuboid(
                    [2.0 * half, wall, height],
                    [cx, cy + half - wall / 2.0, height / 2.0],
                ),
                Shape::cuboid(
                    [wall, 2.0 * half, height],
                    [cx - half + wall / 2.0, cy, height / 2.0],
                ),
                Shape::cuboid(
                    [wall, 2.0 * half, height],
                    [cx + half - wall / 2.0, cy, height / 2.0],
                ),
            ],
        )
        .with_friction(0.71)
        .with_color([0.35, 0.38, 0.42, 1.0]);
        // Lifted 1.5 mm: the saved mesh dips 1 mm into the table.
        let rubbish_pose = pose([rubbish[0], rubbish[1], rubbish[2] + 0.0015], RUBBISH_QUAT);
        let paper = Body::cuboid(
            "rubbish",
            BodyKind::Dynamic,
            frame.place(&rubbish_pose),
            Vector3::new(0.0172, 0.02515, 0.0437),
        )
        .with_mass(0.4219)
        .with_friction(0.71)
        .with_color([0.92, 0.92, 0.86, 1.0])
        .graspable();
        let tomato = |name: &str, p: [f64; 3]| {
            Body {
                shapes: vec![Shape::at(Geometry::Sphere { radius: 0.033 }, [0.0; 3])],
                ..Body::cuboid(
                    name,
                    BodyKind::Fixed,
                    frame.place(&Isometry3::translation(p[0], p[1], p[2] + 0.004)),
                    Vector3::new(0.03, 0.03, 0.03),
                )
            }
            .with_color([0.80, 0.12, 0.08, 1.0])
            .without_collisions()
        };
        let sensor = Sensor {
            name: "success".into(),
            volume: SensorVolume::Cylinder {
                radius: 0.07,
                half_height: 0.03,
            },
            pose: Isometry3::translation(cx, cy, 0.0028 + 0.03),
            attached_to: Some("bin".into()),
        };
        Ok(Episode {
            frame: frame.pose,
            scene: super::scene(
                vec![
                    bin,
                    paper,
                    tomato("tomato1", tomatoes[0]),
                    tomato("tomato2", tomatoes[1]),
                ],
                Vec::new(),
                vec![sensor],
            ),
            instruction: super::instruction(rng, INSTRUCTIONS),
            success: vec![Condition::Detected {
                body: "rubbish".into(),
                sensor: "success".into(),
                negated: false,
            }],
            expert,
        })
    }
}

/// Above the rubbish, down, close, lift, over the bin, open (waypoints 0-2 follow the rubbish).
fn expert(frame: &TaskFrame, rubbish: [f64; 3]) -> Vec<Keyframe> {
    let shift = Translation3::new(rubbish[0] - RUBBISH[0], rubbish[1] - RUBBISH[1], 0.0);
    let at = |p: [f64; 3]| frame.place(&(shift * pose(p, DOWN)));
    vec![
        Keyframe {
            pose: at([0.0862, 0.1035, 0.0972]),
            gripper_open: true,
        },
        Keyframe {
            pose: at([0.0862, 0.1035, 0.0202]),
            gripper_open: false,
        },
        Keyframe {
            pose: at([0.0862, 0.1035, 0.2512]),
            gripper_open: false,
        },
        Keyframe {
            pose: frame.place(&pose([0.0862, -0.2785, 0.2532], DOWN)),
            gripper_open: true,
        },
    ]
}
