//! The room around the table (RLBench's `task_design.ttt` scene, which is not public, has a floor,
//! walls and a wooden table on legs; these are this project's own shapes and colours, drawn with
//! procedural materials). It is drawn in the RLBench look only, but it collides in every look: an
//! object knocked off the table lands on the floor, and the physics does not depend on the look.

use nalgebra::{Isometry3, Vector3};

use crate::scene::{Body, BodyKind, Geometry, Material};

/// Floor at z = 0; walls this far from the table's centre along x (behind the robot, behind the
/// front camera) and y, and this tall. Every RLBench camera sees a wall before its far plane.
const BACK_WALL_X: f64 = -1.6;
const FRONT_WALL_X: f64 = 3.0;
const SIDE_WALL_Y: f64 = 2.2;
const WALL_HEIGHT: f64 = 3.0;
const WALL_COLOR: [f32; 4] = [0.80, 0.78, 0.74, 1.0];
const FLOOR_COLOR: [f32; 4] = [0.42, 0.40, 0.38, 1.0];
const LEG_COLOR: [f32; 4] = [0.36, 0.27, 0.19, 1.0];

/// The floor, four walls and `table`'s legs (a cuboid top standing on the floor, legs inset 5 cm
/// from its corners).
pub fn room(table: &Body) -> Vec<Body> {
    let fixed = |name: &str, centre: [f64; 3], half: [f64; 3], color, material| {
        Body::cuboid(
            name,
            BodyKind::Fixed,
            Isometry3::translation(centre[0], centre[1], centre[2]),
            Vector3::from(half),
        )
        .with_color(color)
        .with_material(material)
    };
    let (mid_x, half_x) = (
        (BACK_WALL_X + FRONT_WALL_X) / 2.0,
        (FRONT_WALL_X - BACK_WALL_X) / 2.0,
    );
    let h = WALL_HEIGHT / 2.0;
    let mut bodies = vec![
        fixed(
            "floor",
            [mid_x, 0.0, -0.01],
            [half_x, SIDE_WALL_Y, 0.01],
            FLOOR_COLOR,
            Material::Tiles,
        ),
        fixed(
            "back_wall",
            [BACK_WALL_X - 0.01, 0.0, h],
            [0.01, SIDE_WALL_Y, h],
            WALL_COLOR,
            Material::Matte,
        ),
        fixed(
            "front_wall",
            [FRONT_WALL_X + 0.01, 0.0, h],
            [0.01, SIDE_WALL_Y, h],
            WALL_COLOR,
            Material::Matte,
        ),
        fixed(
            "left_wall",
            [mid_x, SIDE_WALL_Y + 0.01, h],
            [half_x, 0.01, h],
            WALL_COLOR,
            Material::Matte,
        ),
        fixed(
            "right_wall",
            [mid_x, -SIDE_WALL_Y - 0.01, h],
            [half_x, 0.01, h],
            WALL_COLOR,
            Material::Matte,
        ),
    ];
    if let Some((centre, half)) = cuboid_top(table) {
        let bottom = centre.z - half.z;
        let leg = 0.03;
        for (i, (sx, sy)) in [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)]
            .into_iter()
            .enumerate()
        {
            bodies.push(fixed(
                &format!("table_leg{i}"),
                [
                    centre.x + sx * (half.x - 0.05),
                    centre.y + sy * (half.y - 0.05),
                    bottom / 2.0,
                ],
                [leg, leg, bottom / 2.0],
                LEG_COLOR,
                Material::Wood,
            ));
        }
    }
    bodies
}

/// A single-cuboid body's centre and half extents in the world (without rotation).
fn cuboid_top(body: &Body) -> Option<(Vector3<f64>, Vector3<f64>)> {
    let [shape] = body.shapes.as_slice() else {
        return None;
    };
    let Geometry::Cuboid { half_extents } = shape.geometry else {
        return None;
    };
    let centre = (body.pose * shape.local_pose).translation.vector;
    (centre.z - half_extents.z > 0.0).then_some((centre, half_extents))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_stands_on_four_legs_that_reach_the_floor_inside_the_walls() {
        let table = crate::rlbench::table();
        let decor = room(&table);
        let legs: Vec<&Body> = decor
            .iter()
            .filter(|b| b.name.starts_with("table_leg"))
            .collect();
        assert_eq!(legs.len(), 4);
        let top_bottom = crate::placement::TABLE_TOP - 0.05;
        for leg in legs {
            let Geometry::Cuboid { half_extents } = leg.shapes[0].geometry else {
                panic!("a leg is a cuboid");
            };
            let z = leg.pose.translation.vector.z;
            assert!(
                (z - half_extents.z).abs() < 1e-9,
                "{} does not reach the floor",
                leg.name
            );
            assert!(
                (z + half_extents.z - top_bottom).abs() < 1e-9,
                "{} misses the top",
                leg.name
            );
            assert!(leg.collides);
        }
        assert!(decor
            .iter()
            .all(|b| b.collides && b.kind == BodyKind::Fixed));
        // Every task's scene has the room.
        for task in crate::all() {
            let episode = crate::episode(task.as_ref(), 0, 0).unwrap();
            assert_eq!(episode.scene.decor.len(), 9, "{}", task.name());
        }
    }
}
