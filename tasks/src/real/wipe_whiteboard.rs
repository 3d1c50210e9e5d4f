//! `wipe_whiteboard`: "grasp an eraser and remove red markings from a whiteboard surface" (the
//! paper's Appendix D). A 45 x 32 cm whiteboard lies on the table at a random position and yaw, an
//! eraser (12 x 5 x 3.5 cm, 0.05 kg) on its far end, two or three red marker strokes (2.2 cm wide, 8 to
//! 14 cm long, random positions and directions) on the rest.
//!
//! The strokes are 1 cm cells on the board. A cell is gone once the eraser's felt face passes over it
//! while the eraser touches the board face down; the engine reports the removed fraction every step
//! and stops drawing removed cells. Success: at least 90% of the marked area removed.

use nalgebra::{Isometry3, Point3, Vector2, Vector3};
use robots::random::{index, uniform, ChaCha8Rng};

use super::{keyframe, nearest_yaw, on_table};
use crate::conditions::Condition;
use crate::scene::{Body, BodyKind, Marks, Shape};
use crate::task::{Episode, Keyframe, Suite, Task};
use robots::ActionMode;

pub struct WipeWhiteboard;

const INSTRUCTIONS: &[&str] = &[
    "wipe the whiteboard",
    "erase the red marks from the whiteboard",
    "clean the marker off the whiteboard",
];

/// The board: 32 cm across (x), 45 cm long (y), 12 mm thick; the top is the board frame's z.
const BOARD_SIZE: [f64; 3] = [0.32, 0.45, 0.012];
const ERASER_SIZE: [f64; 3] = [0.12, 0.05, 0.035];
const CELL: f64 = 0.01;
const STROKE_HALF_WIDTH: f64 = 0.011;
/// Where strokes may lie on the board (board frame x, y): clear of the eraser's end.
const MARK_REGION: [[f64; 2]; 2] = [[-0.12, 0.12], [-0.19, 0.11]];
/// Removed at least this fraction of the marked area counts as wiped.
pub const WIPED: f64 = 0.9;

/// TCP height above the board when holding the eraser resting on it (m).
const HOLD_HEIGHT: f64 = 0.024;
/// How far the expert presses the eraser into the board while wiping (m).
const PRESS: f64 = 0.003;

impl Task for WipeWhiteboard {
    fn name(&self) -> &'static str {
        "wipe_whiteboard"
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
            _ => 400,
        }
    }

    fn build(&self, rng: &mut ChaCha8Rng, _variation: usize) -> Result<Episode, String> {
        let ((board_pose, eraser_local, strokes), expert) =
            super::place_reachable(rng, self.name(), |rng| {
                let board = on_table(
                    uniform(rng, 0.17, 0.30),
                    uniform(rng, -0.10, 0.10),
                    uniform(rng, -0.35, 0.35),
                );
                let eraser = Isometry3::new(
                    Vector3::new(uniform(rng, -0.08, 0.08), 0.185, BOARD_SIZE[2]),
                    Vector3::z() * uniform(rng, -0.2, 0.2),
                );
                let strokes = draw_strokes(rng);
                let expert = plan(&board, &eraser, &strokes);
                Some(((board, eraser, strokes), expert))
            })?;
        let cells = cells_under(&strokes);
        let [bx, by, bz] = BOARD_SIZE;
        let board = Body::compound(
            "whiteboard",
            BodyKind::Fixed,
            board_pose,
            vec![Shape::cuboid([bx, by, bz], [0.0, 0.0, bz / 2.0])],
        )
        .with_friction(0.3)
        .with_color([0.97, 0.97, 0.97, 1.0]);
        // The body frame sits on the middle of the felt; the face points down out of it.
        let [ex, ey, ez] = ERASER_SIZE;
        let eraser = Body::compound(
            "eraser",
            BodyKind::Dynamic,
            board_pose * eraser_local,
            vec![
                Shape::cuboid([ex, ey, 0.01], [0.0, 0.0, 0.005]),
                Shape::cuboid([ex, ey, ez - 0.01], [0.0, 0.0, 0.01 + (ez - 0.01) / 2.0]),
            ],
        )
        .with_mass(0.05)
        .with_friction(0.5)
        .with_color([0.20, 0.30, 0.70, 1.0])
        .graspable();
        let marks = Marks {
            name: "red_marks".into(),
            surface: "whiteboard".into(),
            wiper: "eraser".into(),
            face: Isometry3::rotation(Vector3::x() * std::f64::consts::PI),
            face_half_extents: [ex / 2.0, ey / 2.0],
            cells,
            cell_size: CELL,
            color: [0.85, 0.08, 0.08, 1.0],
        };
        Ok(Episode {
            frame: board_pose,
            scene: super::scene(vec![board, eraser], Vec::new(), Vec::new(), vec![marks]),
            instruction: crate::rlbench::instruction(rng, INSTRUCTIONS),
            success: vec![Condition::Removed {
                marks: "red_marks".into(),
                fraction: WIPED,
            }],
            expert,
        })
    }
}

/// A stroke on the board: its two ends in the board frame (x, y).
type Stroke = [Vector2<f64>; 2];

fn draw_strokes(rng: &mut ChaCha8Rng) -> Vec<Stroke> {
    let count = 2 + index(rng, 2);
    (0..count)
        .map(|_| {
            let half = uniform(rng, 0.04, 0.07);
            let angle = uniform(rng, 0.0, std::f64::consts::PI);
            let d = Vector2::new(angle.cos(), angle.sin()) * half;
            let [[x0, x1], [y0, y1]] = MARK_REGION;
            let centre = Vector2::new(
                uniform(rng, x0 + d.x.abs(), x1 - d.x.abs()),
                uniform(rng, y0 + d.y.abs(), y1 - d.y.abs()),
            );
            [centre - d, centre + d]
        })
        .collect()
}

/// The 1 cm cells of the board grid whose centres lie within a stroke's half width of its line.
fn cells_under(strokes: &[Stroke]) -> Vec<Point3<f64>> {
    let [[x0, x1], [y0, y1]] = MARK_REGION;
    let (nx, ny) = (((x1 - x0) / CELL) as i32, ((y1 - y0) / CELL) as i32);
    let mut cells = Vec::new();
    for i in 0..nx {
        for j in 0..ny {
            let c = Vector2::new(x0 + (i as f64 + 0.5) * CELL, y0 + (j as f64 + 0.5) * CELL);
            if strokes
                .iter()
                .any(|s| distance_to_segment(c, s) <= STROKE_HALF_WIDTH)
            {
                cells.push(Point3::new(c.x, c.y, BOARD_SIZE[2]));
            }
        }
    }
    cells
}

fn distance_to_segment(p: Vector2<f64>, [a, b]: &Stroke) -> f64 {
    let ab = b - a;
    let t = ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
    (p - (a + ab * t)).norm()
}

/// Take the eraser from above, lift it, then for each stroke: over its start with the eraser's long
/// side across the stroke, down onto the board, along the stroke past its end, up.
fn plan(board: &Isometry3<f64>, eraser: &Isometry3<f64>, strokes: &[Stroke]) -> Vec<Keyframe> {
    let top = BOARD_SIZE[2];
    let world = |p: Vector2<f64>, h: f64| {
        let w = board * Point3::new(p.x, p.y, top + h);
        [w.x, w.y, w.z]
    };
    let board_yaw = board.rotation.euler_angles().2;
    let eraser_yaw = board_yaw + eraser.rotation.euler_angles().2;
    let grasp_yaw = nearest_yaw(eraser_yaw, std::f64::consts::PI);
    let e = Vector2::new(eraser.translation.x, eraser.translation.y);
    let mut plan = vec![
        keyframe(world(e, 0.12), grasp_yaw, true),
        keyframe(world(e, HOLD_HEIGHT), grasp_yaw, false),
        keyframe(world(e, 0.08), grasp_yaw, false),
    ];
    for [a, b] in strokes {
        let along = (b - a).normalize();
        let (start, end) = (a - along * 0.03, b + along * 0.03);
        // The fingers (the TCP's y) along the stroke, so the eraser's length lies across it.
        let angle = board_yaw + along.y.atan2(along.x);
        let yaw = nearest_yaw(angle + std::f64::consts::FRAC_PI_2, std::f64::consts::PI);
        plan.extend([
            keyframe(world(start, 0.06), yaw, false),
            keyframe(world(start, HOLD_HEIGHT - PRESS), yaw, false),
            keyframe(world(end, HOLD_HEIGHT - PRESS), yaw, false),
            keyframe(world(end, 0.06), yaw, false),
        ]);
    }
    plan
}
