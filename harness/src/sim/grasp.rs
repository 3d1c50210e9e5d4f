//! The `attach` grasp: RLBench's fake grasp. Closing welds each graspable body that overlaps the
//! detection volume between the fingers to the hand; opening releases them.

use nalgebra::{Isometry3, Translation3};
use rapier3d::prelude::*;

use super::convert::{pose_from_rapier, pose_to_rapier};
use super::world::World;

/// The detection volume in the TCP frame (z points out of the fingers): as wide as the pads (x), the
/// whole open gap (y), and from the pads' tips back 3 cm toward the palm (z), like RLBench's
/// `attachProxSensor` (x 0.02, y 0.10, 4.5 cm deep) fitted to this hand's geometry.
pub const GRASP_VOLUME_HALF_EXTENTS: [f32; 3] = [0.01, 0.04, 0.0195];
pub const GRASP_VOLUME_CENTRE_Z: f64 = -0.0105;

impl World {
    /// The detection volume's pose in the world.
    pub fn grasp_volume_pose(&self) -> Isometry3<f64> {
        self.robot.tcp_pose(&self.physics.bodies)
            * Translation3::new(0.0, 0.0, GRASP_VOLUME_CENTRE_Z)
    }

    pub(crate) fn attach_detected(&mut self) {
        let [x, y, z] = GRASP_VOLUME_HALF_EXTENTS;
        let volume = Cuboid::new(rapier3d::math::Vector::new(x, y, z));
        let pose = self.grasp_volume_pose();
        let candidates: Vec<usize> = (0..self.bodies.len())
            .filter(|&i| self.bodies[i].graspable && !self.attached.iter().any(|(a, _)| *a == i))
            .filter(|&i| self.overlaps(self.bodies[i].handle, &volume, &pose))
            .collect();
        let hand = self.robot.hand_body;
        for i in candidates {
            let body = self.bodies[i].handle;
            let hand_pose = pose_from_rapier(self.physics.bodies[hand].position());
            let body_pose = pose_from_rapier(self.physics.bodies[body].position());
            let joint = FixedJointBuilder::new()
                .local_frame1(pose_to_rapier(&(hand_pose.inverse() * body_pose)))
                .local_frame2(rapier3d::math::Pose::IDENTITY)
                .contacts_enabled(false);
            let handle = self.physics.impulse_joints.insert(hand, body, joint, true);
            tracing::debug!("attached '{}' to the hand", self.bodies[i].name);
            self.attached.push((i, handle));
        }
    }

    pub(crate) fn release_all(&mut self) {
        for (_, handle) in self.attached.drain(..) {
            self.physics.impulse_joints.remove(handle, true);
        }
    }
}
