//! `phone_on_base`: put the handset into its cradle and let go (RLBench `phone_on_base.py`).
//! Success: `DetectedCondition(phone, success)` and `NothingGrasped`.
//!
//! The cradle is a slab with a groove the handset lies in (the five RLBench cuboids within the same
//! bounding box x[-0.1409, 0.1409] y[-0.1017, 0.1017] z[0.012, 0.062]); the handset is a cuboid of
//! its size (0.269 x 0.060 x 0.066 m).

use nalgebra::{Isometry3, Vector3};
use robots::random::ChaCha8Rng;

use crate::conditions::Condition;
use crate::placement::{pose, TaskFrame};
use crate::scene::{Body, BodyKind, Sensor, SensorVolume, Shape};
use crate::task::{Episode, Keyframe, Task};

pub struct PhoneOnBase;

const INSTRUCTIONS: &[&str] = &[
    "put the phone on the base",
    "put the phone on the stand",
    "put the hone on the hub",
    "grasp the phone and put it on the base",
    "place the phone on the base",
    "put the phone back on the base",
];
const GRASP_QUAT: [f64; 4] = [0.0270, -0.0005, -0.9996, 0.0010];
const DOWN: [f64; 4] = [0.0, 0.0, -1.0, 0.0];

impl Task for PhoneOnBase {
    fn name(&self) -> &'static str {
        "phone_on_base"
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
            [-0.1409, -0.1087],
            [0.1488, 0.2685],
            expert,
        );
        // Slab z[0.012, 0.037]; groove y[0.034, 0.098] between a raised front block and a back lip.
        let case = Body::compound(
            "phone_case",
            BodyKind::Fixed,
            frame.pose,
            vec![
                Shape::cuboid([0.2818, 0.2034, 0.025], [0.0, 0.0, 0.0245]),
                Shape::cuboid([0.2818, 0.1357, 0.025], [0.0, -0.03385, 0.0495]),
                Shape::cuboid([0.2818, 0.0037, 0.025], [0.0, 0.09985, 0.0495]),
            ],
        )
        .with_friction(0.5)
        .with_color([0.15, 0.15, 0.17, 1.0]);
        let phone = Body::cuboid(
            "phone",
            BodyKind::Dynamic,
            frame.place(&Isometry3::translation(0.0016, 0.2368, 0.0340)),
            Vector3::new(0.1345, 0.030, 0.033),
        )
        .with_mass(0.2708)
        .with_friction(0.71)
        .with_color([0.85, 0.86, 0.88, 1.0])
        .graspable();
        let sensor = Sensor {
            name: "success".into(),
            volume: SensorVolume::Box {
                half_extents: Vector3::new(0.075, 0.025, 0.025),
            },
            pose: Isometry3::translation(0.0010, 0.0660, 0.0390 + 0.025),
            attached_to: Some("phone_case".into()),
        };
        Ok(Episode {
            frame: frame.pose,
            scene: super::scene(vec![case, phone], Vec::new(), vec![sensor]),
            instruction: super::instruction(rng, INSTRUCTIONS),
            success: vec![
                Condition::Detected {
                    body: "phone".into(),
                    sensor: "success".into(),
                    negated: false,
                },
                Condition::NothingGrasped,
            ],
            expert,
        })
    }
}

/// Above the handset, down, close, up, over the cradle, down and open.
fn expert(frame: &TaskFrame) -> Vec<Keyframe> {
    let at = |p: [f64; 3], q: [f64; 4]| frame.place(&pose(p, q));
    vec![
        Keyframe {
            pose: at([0.0287, 0.2400, 0.1254], GRASP_QUAT),
            gripper_open: true,
        },
        Keyframe {
            pose: at([0.0287, 0.2400, 0.0504], GRASP_QUAT),
            gripper_open: false,
        },
        Keyframe {
            pose: at([0.0287, 0.2400, 0.1254], GRASP_QUAT),
            gripper_open: false,
        },
        Keyframe {
            pose: at([0.0279, 0.0650, 0.1579], DOWN),
            gripper_open: false,
        },
        Keyframe {
            pose: at([0.0279, 0.0650, 0.1109], DOWN),
            gripper_open: true,
        },
    ]
}
