//! `pick_and_place`: "pick a specifically described object and place it into a matching container"
//! (the paper's Appendix D): a cube into a bowl, or a croissant into a basket, among distractors.
//! Every episode has all four of them plus a can and a block, scattered at random positions and
//! yaws; the variation says which pair the instruction names.
//!
//! Success: the object inside its container (a volume over the container's floor), at rest, and the
//! gripper holding nothing.
//!
//! Sizes and masses are those of the everyday objects: a 5 cm wooden toy cube (0.09 kg), a 16 cm
//! bowl, a 24 x 17 cm bread basket, a 13 cm croissant (three capsules on an arc, 0.06 kg), a soda
//! can, a wooden block.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use robots::random::{uniform, ChaCha8Rng};

use super::{keyframe, nearest_yaw, on_table};
use crate::conditions::Condition;
use crate::placement::TABLE_TOP;
use crate::scene::{Body, BodyKind, Geometry, Sensor, SensorVolume, Shape};
use crate::task::{Episode, Keyframe, Suite, Task};
use robots::ActionMode;

pub struct PickAndPlace;

pub const VARIATIONS: [&str; 2] = ["cube_to_bowl", "croissant_to_basket"];

const CUBE_INSTRUCTIONS: &[&str] = &[
    "put the cube in the bowl",
    "place the cube into the bowl",
    "pick up the cube and put it in the bowl",
];
const CROISSANT_INSTRUCTIONS: &[&str] = &[
    "put the croissant in the basket",
    "place the croissant into the basket",
    "pick up the croissant and put it in the basket",
];

const CUBE_EDGE: f64 = 0.05;
const BOWL_RADIUS: f64 = 0.08;
const BOWL_HEIGHT: f64 = 0.05;
const BASKET_SIZE: [f64; 3] = [0.24, 0.17, 0.08];
const WALL: f64 = 0.006;
/// The objects' order in the layout.
const BASKET: usize = 0;
const BOWL: usize = 1;
const CROISSANT: usize = 2;
const BLOCK: usize = 3;
const CUBE: usize = 4;
const CAN: usize = 5;

impl Task for PickAndPlace {
    fn name(&self) -> &'static str {
        "pick_and_place"
    }

    fn suite(&self) -> Suite {
        Suite::Real
    }

    fn variations(&self) -> usize {
        VARIATIONS.len()
    }

    fn variation_name(&self, variation: usize) -> String {
        VARIATIONS
            .get(variation)
            .map_or_else(|| variation.to_string(), |s| s.to_string())
    }

    fn instructions(&self, variation: usize) -> &'static [&'static str] {
        match variation {
            0 => CUBE_INSTRUCTIONS,
            _ => CROISSANT_INSTRUCTIONS,
        }
    }

    fn step_limit(&self, mode: ActionMode) -> usize {
        match mode {
            ActionMode::EePose => 15,
            _ => 300,
        }
    }

    fn build(&self, rng: &mut ChaCha8Rng, variation: usize) -> Result<Episode, String> {
        let pi = std::f64::consts::PI;
        let cube_target = variation == 0;
        // Footprint radii, largest first so that the scatter rarely runs out of room.
        let mut radii = [0.0; 6];
        radii[BASKET] = 0.148;
        radii[BOWL] = BOWL_RADIUS + 0.005;
        radii[CROISSANT] = 0.07;
        radii[BLOCK] = 0.04;
        radii[CUBE] = 0.036;
        radii[CAN] = 0.034;
        let (layout, expert) = super::place_reachable(rng, self.name(), |rng| {
            let spots = super::scatter(rng, &radii, 0.03)?;
            let yaws: Vec<f64> = (0..radii.len()).map(|_| uniform(rng, -pi, pi)).collect();
            let (object, container, grasp_height, release_height, period) = if cube_target {
                (CUBE, BOWL, 0.030, BOWL_HEIGHT + 0.04, pi / 2.0)
            } else {
                (CROISSANT, BASKET, 0.028, BASKET_SIZE[2] + 0.045, pi)
            };
            let expert = plan(
                spots[object],
                nearest_yaw(yaws[object], period),
                spots[container],
                grasp_height,
                release_height,
            );
            Some(((spots, yaws), expert))
        })?;
        let (spots, yaws) = layout;
        let at = |i: usize| on_table(spots[i][0], spots[i][1], yaws[i]);

        let bowl = Body::compound("bowl", BodyKind::Dynamic, at(BOWL), bowl_shapes())
            .with_mass(0.30)
            .with_friction(0.6)
            .with_color([0.93, 0.93, 0.90, 1.0]);
        let basket = Body::compound("basket", BodyKind::Dynamic, at(BASKET), basket_shapes())
            .with_mass(0.35)
            .with_friction(0.7)
            .with_color([0.66, 0.47, 0.26, 1.0]);
        let cube = Body::compound(
            "cube",
            BodyKind::Dynamic,
            at(CUBE),
            vec![Shape::cuboid([CUBE_EDGE; 3], [0.0, 0.0, CUBE_EDGE / 2.0])],
        )
        .with_mass(0.09)
        .with_friction(0.7)
        .with_color([0.80, 0.12, 0.10, 1.0])
        .graspable();
        let croissant = Body::compound(
            "croissant",
            BodyKind::Dynamic,
            at(CROISSANT),
            croissant_shapes(),
        )
        .with_mass(0.06)
        .with_friction(0.8)
        .with_color([0.85, 0.60, 0.25, 1.0])
        .graspable();
        let can = Body::compound(
            "can",
            BodyKind::Dynamic,
            at(CAN),
            vec![Shape::at(
                Geometry::Cylinder {
                    radius: 0.033,
                    half_height: 0.061,
                },
                [0.0, 0.0, 0.061],
            )],
        )
        .with_mass(0.20)
        .with_friction(0.5)
        .with_color([0.15, 0.55, 0.25, 1.0])
        .graspable();
        let block = Body::compound(
            "block",
            BodyKind::Dynamic,
            at(BLOCK),
            vec![Shape::cuboid([0.07, 0.035, 0.035], [0.0, 0.0, 0.0175])],
        )
        .with_mass(0.05)
        .with_friction(0.7)
        .with_color([0.90, 0.80, 0.15, 1.0])
        .graspable();

        let bowl_inside = Sensor {
            name: "bowl_inside".into(),
            volume: SensorVolume::Cylinder {
                radius: BOWL_RADIUS - WALL - 0.002,
                half_height: 0.02,
            },
            pose: Isometry3::translation(0.0, 0.0, WALL + 0.02),
            attached_to: Some("bowl".into()),
        };
        let basket_inside = Sensor {
            name: "basket_inside".into(),
            volume: SensorVolume::Box {
                half_extents: Vector3::new(
                    BASKET_SIZE[0] / 2.0 - WALL - 0.002,
                    BASKET_SIZE[1] / 2.0 - WALL - 0.002,
                    0.025,
                ),
            },
            pose: Isometry3::translation(0.0, 0.0, WALL + 0.025),
            attached_to: Some("basket".into()),
        };
        let (object, sensor) = if cube_target {
            ("cube", "bowl_inside")
        } else {
            ("croissant", "basket_inside")
        };
        Ok(Episode {
            frame: at(if cube_target { BOWL } else { BASKET }),
            scene: super::scene(
                vec![bowl, basket, cube, croissant, can, block],
                Vec::new(),
                vec![bowl_inside, basket_inside],
                Vec::new(),
            ),
            instruction: crate::rlbench::instruction(rng, self.instructions(variation)),
            success: vec![
                Condition::Detected {
                    body: object.into(),
                    sensor: sensor.into(),
                    negated: false,
                },
                Condition::AtRest {
                    body: object.into(),
                    max_speed: 0.05,
                },
                Condition::NothingGrasped,
            ],
            expert,
        })
    }
}

/// Above the object, down, close, up, over the container, down a little, open, up.
fn plan(
    object: [f64; 2],
    yaw: f64,
    container: [f64; 2],
    grasp_height: f64,
    release_height: f64,
) -> Vec<Keyframe> {
    let z = |h: f64| TABLE_TOP + h;
    let (x, y) = (object[0], object[1]);
    let (cx, cy) = (container[0], container[1]);
    vec![
        keyframe([x, y, z(0.15)], yaw, true),
        keyframe([x, y, z(grasp_height)], yaw, false),
        keyframe([x, y, z(0.20)], yaw, false),
        keyframe([cx, cy, z(release_height + 0.06)], yaw, false),
        keyframe([cx, cy, z(release_height)], yaw, true),
        keyframe([cx, cy, z(release_height + 0.10)], yaw, true),
    ]
}

/// A round bowl: a floor disc and a ring of 16 wall slabs.
fn bowl_shapes() -> Vec<Shape> {
    let mut shapes = vec![Shape::at(
        Geometry::Cylinder {
            radius: BOWL_RADIUS,
            half_height: WALL / 2.0,
        },
        [0.0, 0.0, WALL / 2.0],
    )];
    let n = 16;
    let r = BOWL_RADIUS - WALL / 2.0;
    // Each slab spans its 1/16 of the circumference, a little more so the ring has no gaps.
    let width = 2.0 * BOWL_RADIUS * (std::f64::consts::PI / n as f64).tan() + 0.002;
    for k in 0..n {
        let angle = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
        shapes.push(Shape {
            geometry: Geometry::Cuboid {
                half_extents: Vector3::new(WALL / 2.0, width / 2.0, BOWL_HEIGHT / 2.0),
            },
            local_pose: Isometry3::from_parts(
                Translation3::new(r * angle.cos(), r * angle.sin(), BOWL_HEIGHT / 2.0),
                UnitQuaternion::from_euler_angles(0.0, 0.0, angle),
            ),
        });
    }
    shapes
}

/// An open box: floor and four walls.
fn basket_shapes() -> Vec<Shape> {
    let [sx, sy, sz] = BASKET_SIZE;
    vec![
        Shape::cuboid([sx, sy, WALL], [0.0, 0.0, WALL / 2.0]),
        Shape::cuboid([WALL, sy, sz], [(sx - WALL) / 2.0, 0.0, sz / 2.0]),
        Shape::cuboid([WALL, sy, sz], [-(sx - WALL) / 2.0, 0.0, sz / 2.0]),
        Shape::cuboid([sx, WALL, sz], [0.0, (sy - WALL) / 2.0, sz / 2.0]),
        Shape::cuboid([sx, WALL, sz], [0.0, -(sy - WALL) / 2.0, sz / 2.0]),
    ]
}

/// A croissant lying along its x axis: a thick middle and two thinner horns curving toward +y. The
/// gripper takes it by the middle, closing along y.
fn croissant_shapes() -> Vec<Shape> {
    let along_x = |yaw: f64| {
        UnitQuaternion::from_euler_angles(0.0, 0.0, yaw)
            * UnitQuaternion::from_euler_angles(0.0, std::f64::consts::FRAC_PI_2, 0.0)
    };
    let capsule = |radius: f64, half_height: f64, centre: [f64; 3], yaw: f64| Shape {
        geometry: Geometry::Capsule {
            radius,
            half_height,
        },
        local_pose: Isometry3::from_parts(
            Translation3::new(centre[0], centre[1], centre[2]),
            along_x(yaw),
        ),
    };
    let horn = 50f64.to_radians();
    vec![
        capsule(0.022, 0.018, [0.0, 0.0, 0.022], 0.0),
        capsule(0.015, 0.018, [0.040, 0.016, 0.015], horn),
        capsule(0.015, 0.018, [-0.040, 0.016, 0.015], -horn),
    ]
}
