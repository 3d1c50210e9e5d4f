//! What success conditions and scripted experts may ask of a running world. The engine implements it;
//! tasks never see physics types. Poses are in the world frame; names are those of the [`crate::Scene`]
//! and of the robot's URDF links.

use nalgebra::Isometry3;

pub trait WorldView {
    /// Simulated time since the episode started (s).
    fn time(&self) -> f64;
    fn body_pose(&self, body: &str) -> Option<Isometry3<f64>>;
    /// A robot link by its URDF name, e.g. `panda_hand`.
    fn link_pose(&self, link: &str) -> Option<Isometry3<f64>>;
    /// The tool centre point (hand + 0.1034 m).
    fn tcp_pose(&self) -> Isometry3<f64>;
    /// The seven arm joint positions (rad).
    fn arm_joints(&self) -> [f64; 7];
    /// Distance between the finger pads (m): 0 closed, 0.08 fully open.
    fn gripper_opening(&self) -> f64;
    /// Bodies held: welded by the `attach` grasp, or, in the `physical` grasp mode, graspable
    /// bodies touched by both fingers.
    fn grasped(&self) -> Vec<String>;
    /// An object joint's position (rad or m).
    fn joint_position(&self, joint: &str) -> Option<f64>;
    fn joint_velocity(&self, joint: &str) -> Option<f64>;
    /// Whether two bodies (scene bodies or robot links) touch now.
    fn in_contact(&self, a: &str, b: &str) -> bool;
    /// Whether any part of `body` is inside the sensor's volume.
    fn in_sensor(&self, sensor: &str, body: &str) -> bool;
    /// Linear speed of a body's centre of mass (m/s).
    fn body_speed(&self, body: &str) -> Option<f64>;
    /// Fraction (0..=1) of a [`crate::Marks`] set's area removed so far.
    fn removed_fraction(&self, marks: &str) -> Option<f64>;
}
