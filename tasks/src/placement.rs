//! RLBench's placement randomisation: the task's root turned by a yaw drawn from its bounds and put
//! at a uniform position inside the workspace, shrunk by the model's rotated footprint.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use robots::random::{uniform, ChaCha8Rng};

/// The RLBench table top (world z) and the robot on it.
pub const TABLE_TOP: f64 = 0.752;
/// The workspace's centre, where RLBench saves every task root.
pub const WORKSPACE_CENTRE: [f64; 2] = [0.25, 0.0];
/// Half extents of the workspace box in x, y. RLBench's own box (in `task_design.ttt`) is not
/// public; this size reproduces the spread RoboVerse recorded for close_box (root x 0.19..0.40,
/// y -0.06..0.20 at yaw within +-pi/8) and keeps every waypoint reachable.
pub const WORKSPACE_HALF: [f64; 2] = [0.30, 0.45];

/// A task root's world pose for one episode.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskFrame {
    pub pose: Isometry3<f64>,
}

impl TaskFrame {
    /// Draws the root pose: `saved_yaw` plus a yaw in `yaw_bounds`, then x, y inside the workspace
    /// shrunk by the footprint of the model's bounding box (`bbox_min`/`bbox_max` in the task frame).
    pub fn random(
        rng: &mut ChaCha8Rng,
        saved_yaw: f64,
        yaw_bounds: [f64; 2],
        bbox_min: [f64; 2],
        bbox_max: [f64; 2],
    ) -> TaskFrame {
        let yaw = saved_yaw + uniform(rng, yaw_bounds[0], yaw_bounds[1]);
        let rotation = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw);
        let corners = [
            [bbox_min[0], bbox_min[1]],
            [bbox_min[0], bbox_max[1]],
            [bbox_max[0], bbox_min[1]],
            [bbox_max[0], bbox_max[1]],
        ];
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for [x, y] in corners {
            let p = rotation * Vector3::new(x, y, 0.0);
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let mut xy = [0.0; 2];
        for k in 0..2 {
            let (low, high) = (
                WORKSPACE_CENTRE[k] - WORKSPACE_HALF[k] - lo[k],
                WORKSPACE_CENTRE[k] + WORKSPACE_HALF[k] - hi[k],
            );
            xy[k] = if low < high {
                uniform(rng, low, high)
            } else {
                WORKSPACE_CENTRE[k]
            };
        }
        TaskFrame {
            pose: Isometry3::from_parts(Translation3::new(xy[0], xy[1], TABLE_TOP), rotation),
        }
    }

    /// A pose given in the task frame, in the world.
    pub fn place(&self, local: &Isometry3<f64>) -> Isometry3<f64> {
        self.pose * local
    }

    pub fn point(&self, x: f64, y: f64, z: f64) -> Point3<f64> {
        self.pose * Point3::new(x, y, z)
    }
}

/// A pose from a position and a quaternion (w, x, y, z), as the reference tables list them.
pub fn pose(position: [f64; 3], quaternion_wxyz: [f64; 4]) -> Isometry3<f64> {
    let [x, y, z] = position;
    let [qw, qx, qy, qz] = quaternion_wxyz;
    robots::pose::pose_from_xyz_wxyz([x, y, z, qw, qx, qy, qz])
        .expect("reference poses are finite with unit quaternions")
}

/// Whether the arm, its base at `base` (world), can follow every keyframe along the straight line the
/// engine takes, starting from `start` (collisions ignored, as RLBench's check does).
pub fn follows(keyframes: &[crate::Keyframe], base: [f64; 3], start: [f64; 7]) -> bool {
    let panda = robots::Panda::shared();
    let base = Isometry3::translation(base[0], base[1], base[2]);
    let mut q = start.to_vec();
    for k in keyframes {
        match robots::path::linear(&panda.arm, &q, &(base.inverse() * k.pose)) {
            Some(line) => q = line.last().expect("a path ends somewhere").clone(),
            None => return false,
        }
    }
    true
}
