//! MinD's integration tests: the model (`model`) and its agreement across devices (`device`),
//! in one test binary.

mod device;
mod model;

use policy::RobotState;

/// A robot state near the Panda's ready pose, which both modules feed the networks.
fn state() -> RobotState {
    RobotState {
        joints: [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8],
        joint_velocities: [0.0; 7],
        joint_command: [0.0; 7],
        tcp_pose: [0.3, 0.0, 1.2, 0.0, 1.0, 0.0, 0.0],
        tcp_command: [0.3, 0.0, 1.2, 0.0, 1.0, 0.0, 0.0],
        gripper_opening: 0.08,
        gripper_open: true,
    }
}
