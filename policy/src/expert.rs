//! The scripted expert: the task's keyframe plan (privileged, from [`EpisodeStart::expert_plan`]).
//! In `ee_pose` it sends the keyframes one action each, as RLBench's demos do. In `ee_delta` it
//! follows them as a teleoperator with a SpaceMouse would (the paper's real-world demonstrations):
//! straight at each keyframe at a bounded speed and turn rate, a pause for the arm to settle, then
//! the gripper, with the arm still while the fingers move.

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};

use crate::action::ActionMode;
use crate::observation::Observation;
use crate::policy::{EpisodeStart, Policy, PolicyError};

/// TCP speed and turn rate in `ee_delta` (m/s, rad/s): a careful teleoperator's.
pub const EXPERT_SPEED: f64 = 0.20;
pub const EXPERT_TURN_RATE: f64 = 1.0;
/// A keyframe counts as reached by the commanded pose within these (m, rad) ...
const COMMAND_TOLERANCE: (f64, f64) = (0.0005, 0.005);
/// ... and by the measured pose within these, or after `MAX_SETTLE_STEPS` control steps.
const SETTLE_TOLERANCE: (f64, f64) = (0.003, 0.02);
const MAX_SETTLE_STEPS: usize = 10;

#[derive(Debug, Clone, Default)]
pub struct Expert {
    mode: Option<ActionMode>,
    plan: Vec<(Isometry3<f64>, bool)>,
    next: usize,
    gripper_open: bool,
    settling: usize,
    /// Control steps left holding still while the fingers move.
    gripper_wait: usize,
    gripper_steps: usize,
    control_dt: f64,
}

impl Expert {
    pub fn new() -> Expert {
        Expert::default()
    }

    /// Whether every keyframe has been sent (`ee_pose`) or reached with its gripper done (`ee_delta`).
    pub fn finished(&self) -> bool {
        self.next >= self.plan.len() && self.gripper_wait == 0
    }

    fn ee_delta(&mut self, observation: &Observation) -> Vec<f64> {
        let gripper = if self.gripper_open { 1.0 } else { 0.0 };
        let hold = vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.0, gripper];
        if self.gripper_wait > 0 {
            self.gripper_wait -= 1;
            return hold;
        }
        let Some(&(target, open)) = self.plan.get(self.next) else {
            return hold;
        };
        let commanded = pose(&observation.state.tcp_command);
        let (translation, rotation) = pose_error(&commanded, &target);
        if translation.norm() > COMMAND_TOLERANCE.0 || rotation.norm() > COMMAND_TOLERANCE.1 {
            self.settling = 0;
            let step = clamp_norm(translation, EXPERT_SPEED * self.control_dt);
            let turn = clamp_norm(rotation, EXPERT_TURN_RATE * self.control_dt);
            let (roll, pitch, yaw) = UnitQuaternion::from_scaled_axis(turn).euler_angles();
            return vec![step.x, step.y, step.z, roll, pitch, yaw, gripper];
        }
        let (t, r) = pose_error(&pose(&observation.state.tcp_pose), &target);
        let settled = t.norm() < SETTLE_TOLERANCE.0 && r.norm() < SETTLE_TOLERANCE.1;
        if !settled && self.settling < MAX_SETTLE_STEPS {
            self.settling += 1;
            return hold;
        }
        self.settling = 0;
        self.next += 1;
        if open != self.gripper_open {
            self.gripper_open = open;
            // The command goes out with this action; hold still until the fingers are there.
            self.gripper_wait = self.gripper_steps;
        }
        vec![
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            if self.gripper_open { 1.0 } else { 0.0 },
        ]
    }

    fn ee_pose(&mut self, observation: &Observation) -> Vec<f64> {
        let (pose, open) = match self.plan.get(self.next) {
            Some(&(pose, open)) => {
                self.next += 1;
                self.gripper_open = open;
                (pose, open)
            }
            // Done: stay where the arm is commanded to be.
            None => (
                self::pose(&observation.state.tcp_command),
                self.gripper_open,
            ),
        };
        let t = pose.translation.vector;
        let q = pose.rotation.quaternion();
        vec![
            t.x,
            t.y,
            t.z,
            q.w,
            q.i,
            q.j,
            q.k,
            if open { 1.0 } else { 0.0 },
        ]
    }
}

impl Policy for Expert {
    fn name(&self) -> &str {
        "expert"
    }

    fn reset(&mut self, start: &EpisodeStart) -> Result<(), PolicyError> {
        if !matches!(start.action_mode, ActionMode::EePose | ActionMode::EeDelta) {
            return Err(PolicyError::Unsupported(format!(
                "the scripted expert acts in ee_pose or ee_delta, not {}",
                start.action_mode.name()
            )));
        }
        *self = Expert {
            mode: Some(start.action_mode),
            plan: start
                .expert_plan
                .iter()
                .map(|k| {
                    (
                        pose(&[k[0], k[1], k[2], k[3], k[4], k[5], k[6]]),
                        k[7] > 0.5,
                    )
                })
                .collect(),
            next: 0,
            gripper_open: true,
            settling: 0,
            gripper_wait: 0,
            gripper_steps: (start.gripper_travel_time / start.control_dt).ceil() as usize + 1,
            control_dt: start.control_dt,
        };
        Ok(())
    }

    fn act(&mut self, observation: &Observation) -> Result<Vec<f64>, PolicyError> {
        match self.mode {
            Some(ActionMode::EePose) => Ok(self.ee_pose(observation)),
            Some(ActionMode::EeDelta) => Ok(self.ee_delta(observation)),
            _ => Err(PolicyError::Failed(
                "the expert was asked to act before an episode started".into(),
            )),
        }
    }

    fn uses_images(&self) -> bool {
        false
    }
}

/// A pose from `[x, y, z, qw, qx, qy, qz]` (the quaternion normalised).
pub fn pose(v: &[f64; 7]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(v[0], v[1], v[2]),
        UnitQuaternion::from_quaternion(Quaternion::new(v[3], v[4], v[5], v[6])),
    )
}

/// The translation and the world-frame rotation (scaled axis) from `from` to `to`.
fn pose_error(from: &Isometry3<f64>, to: &Isometry3<f64>) -> (Vector3<f64>, Vector3<f64>) {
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
