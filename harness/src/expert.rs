//! The scripted expert in the `ee_delta` mode: the keyframes of a task's plan followed as a
//! teleoperator with a SpaceMouse would (the paper's real-world demonstrations): straight at each
//! keyframe at a bounded speed and turn rate, a pause to let the arm settle, then the gripper.

use nalgebra::{UnitQuaternion, Vector3};
use tasks::{Keyframe, WorldView};

use crate::sim::World;

/// TCP speed and turn rate of the expert (m/s, rad/s): a careful teleoperator's.
pub const EXPERT_SPEED: f64 = 0.20;
pub const EXPERT_TURN_RATE: f64 = 1.0;
/// A keyframe counts as reached by the commanded pose within these (m, rad) ...
const COMMAND_TOLERANCE: (f64, f64) = (0.0005, 0.005);
/// ... and by the measured pose within these, or after `MAX_SETTLE_STEPS` control steps.
const SETTLE_TOLERANCE: (f64, f64) = (0.003, 0.02);
const MAX_SETTLE_STEPS: usize = 10;

#[derive(Debug, Clone)]
pub struct KeyframeFollower {
    keyframes: Vec<Keyframe>,
    next: usize,
    gripper_open: bool,
    settling: usize,
    /// Control steps left holding still while the fingers move.
    gripper_wait: usize,
}

impl KeyframeFollower {
    pub fn new(keyframes: &[Keyframe]) -> KeyframeFollower {
        KeyframeFollower {
            keyframes: keyframes.to_vec(),
            next: 0,
            gripper_open: true,
            settling: 0,
            gripper_wait: 0,
        }
    }

    /// Whether every keyframe is done.
    pub fn finished(&self) -> bool {
        self.next >= self.keyframes.len() && self.gripper_wait == 0
    }

    /// The next `ee_delta` action, `[dx, dy, dz, droll, dpitch, dyaw, gripper]`; holds still once
    /// every keyframe is done.
    pub fn action(&mut self, world: &World) -> [f64; 7] {
        let gripper = if self.gripper_open { 1.0 } else { 0.0 };
        let hold = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, gripper];
        if self.gripper_wait > 0 {
            self.gripper_wait -= 1;
            return hold;
        }
        let Some(target) = self.keyframes.get(self.next) else {
            return hold;
        };
        let commanded = world.commanded_tcp_pose();
        let dt = world.config.control_dt();
        let (translation, rotation) = pose_error(&commanded, &target.pose);
        if translation.norm() > COMMAND_TOLERANCE.0 || rotation.norm() > COMMAND_TOLERANCE.1 {
            self.settling = 0;
            let step = clamp_norm(translation, EXPERT_SPEED * dt);
            let turn = clamp_norm(rotation, EXPERT_TURN_RATE * dt);
            let (roll, pitch, yaw) = UnitQuaternion::from_scaled_axis(turn).euler_angles();
            return [step.x, step.y, step.z, roll, pitch, yaw, gripper];
        }
        let (t, r) = pose_error(&world.tcp_pose(), &target.pose);
        let settled = t.norm() < SETTLE_TOLERANCE.0 && r.norm() < SETTLE_TOLERANCE.1;
        if !settled && self.settling < MAX_SETTLE_STEPS {
            self.settling += 1;
            return hold;
        }
        self.settling = 0;
        self.next += 1;
        if target.gripper_open != self.gripper_open {
            self.gripper_open = target.gripper_open;
            let finger_time = robots::panda::FINGER_OPEN / world.config.finger_speed;
            // The command goes out with this action; hold still until the fingers are there.
            self.gripper_wait = (finger_time / dt).ceil() as usize + 1;
        }
        [
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            if self.gripper_open { 1.0 } else { 0.0 },
        ]
    }
}

/// The translation and the world-frame rotation (scaled axis) from `from` to `to`.
fn pose_error(
    from: &nalgebra::Isometry3<f64>,
    to: &nalgebra::Isometry3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let translation = to.translation.vector - from.translation.vector;
    let rotation = (to.rotation * from.rotation.inverse()).scaled_axis();
    (translation, rotation)
}

fn clamp_norm(v: Vector3<f64>, max: f64) -> Vector3<f64> {
    let n = v.norm();
    if n > max {
        v * (max / n)
    } else {
        v
    }
}
