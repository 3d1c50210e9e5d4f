//! Action modes: what one action vector means. Units are SI (m, rad, s); end-effector poses are in the
//! world frame (z up), as RLBench's `EndEffectorPoseViaPlanning` takes them. The last value of every mode is the gripper, with RLBench's discrete semantics: > 0.5 opens,
//! anything else closes.
//!
//! Sanitising rule (the same for every mode): an action of the wrong length, or with a NaN or an
//! infinity anywhere, is rejected whole and the robot holds its last command; finite values outside
//! their bounds are clamped to the bounds. Rejections are counted and reported, never fed to physics.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActionMode {
    /// `[qd1..qd7 (rad/s), gripper]`: joint velocities held for one control step, clamped to Franka's
    /// velocity limits (2.175 rad/s joints 1-4, 2.61 rad/s joints 5-7). RLBench's `JointVelocity`.
    JointVelocity,
    /// `[q1..q7 (rad), gripper]`: absolute joint targets, clamped to the joint limits; the target moves
    /// there at most at the velocity limits.
    JointPosition,
    /// `[dq1..dq7 (rad), gripper]`: joint deltas added to the current target, each clamped to
    /// +-0.1 rad per step (RLBench gym's bound), then to the joint limits.
    JointPositionDelta,
    /// `[dx, dy, dz (m), droll, dpitch, dyaw (rad), gripper]`: a TCP displacement per control step in the
    /// world frame, applied to the commanded (not the measured) TCP pose, (rotation applied extrinsically, roll about x first), solved by IK. Each translation
    /// is clamped to +-0.05 m and each rotation to +-0.25 rad per step. The paper's real-world format.
    EeDelta,
    /// `[x, y, z (m), qw, qx, qy, qz, gripper]`: an absolute TCP keyframe, reached along a straight-line
    /// IK path under joint velocity and acceleration limits over many control steps, then the gripper
    /// acts. The quaternion is normalised; a zero quaternion is rejected. RLBench's
    /// `EndEffectorPoseViaPlanning` (linear path), the paper's keyframe mode.
    EePose,
}

impl ActionMode {
    pub const ALL: [ActionMode; 5] = [
        ActionMode::JointVelocity,
        ActionMode::JointPosition,
        ActionMode::JointPositionDelta,
        ActionMode::EeDelta,
        ActionMode::EePose,
    ];

    /// Values per action, the gripper included.
    pub fn dim(self) -> usize {
        match self {
            ActionMode::JointVelocity
            | ActionMode::JointPosition
            | ActionMode::JointPositionDelta => 8,
            ActionMode::EeDelta => 7,
            ActionMode::EePose => 8,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            ActionMode::JointVelocity => "joint_velocity",
            ActionMode::JointPosition => "joint_position",
            ActionMode::JointPositionDelta => "joint_position_delta",
            ActionMode::EeDelta => "ee_delta",
            ActionMode::EePose => "ee_pose",
        }
    }
}

/// Largest joint delta per control step in [`ActionMode::JointPositionDelta`] (rad).
pub const MAX_JOINT_DELTA: f64 = 0.1;
/// Largest TCP translation per control step in [`ActionMode::EeDelta`] (m).
pub const MAX_EE_TRANSLATION: f64 = 0.05;
/// Largest TCP rotation per axis per control step in [`ActionMode::EeDelta`] (rad).
pub const MAX_EE_ROTATION: f64 = 0.25;

/// The gripper command: `true` means open.
pub fn gripper_open(value: f64) -> bool {
    value > 0.5
}
