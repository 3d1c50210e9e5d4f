//! What a policy sees at each control step: camera images, the robot's state and the instruction.

use serde::{Deserialize, Serialize};

/// One camera's RGB image, row-major, 3 bytes per pixel (sRGB).
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    pub camera: String,
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<u8>,
}

/// The robot as a real Franka reports it. Poses are `[x, y, z, qw, qx, qy, qz]` in the world frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotState {
    /// Measured arm joints (rad) and their velocities (rad/s).
    pub joints: [f64; 7],
    pub joint_velocities: [f64; 7],
    /// The arm's joint targets (rad): where the controller is taking it.
    pub joint_command: [f64; 7],
    /// Measured TCP pose.
    pub tcp_pose: [f64; 7],
    /// The commanded TCP pose (libfranka's `O_T_EE_d`): what `ee_delta` actions add to.
    pub tcp_command: [f64; 7],
    /// Distance between the finger pads (m, 0..0.08).
    pub gripper_opening: f64,
    /// The last gripper command: true for open.
    pub gripper_open: bool,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    /// Control steps taken so far in the episode.
    pub step: usize,
    /// Simulated time since the episode started (s).
    pub time: f64,
    pub instruction: String,
    /// The requested cameras, in the order asked for (empty with `--cameras none`).
    pub images: Vec<Image>,
    pub state: RobotState,
}
