//! The `attach` grasp: RLBench's fake grasp. Closing welds each graspable body that overlaps the
//! detection volume between the fingers to the hand; opening releases them, and so does a weld
//! carrying more than `SimConfig::weld_force_limit`.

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

    /// The force (N) a weld carried in the last physics step: rapier keeps the last substep's
    /// impulse on the joint, over that substep's length.
    fn weld_force(&self, weld: ImpulseJointHandle) -> f64 {
        let Some(joint) = self.physics.impulse_joints.get(weld) else {
            return 0.0;
        };
        let [x, y, z, ..] = joint.impulses;
        let substep = self.config.physics_dt() / self.config.solver_iterations.max(1) as f64;
        ((x * x + y * y + z * z) as f64).sqrt() / substep
    }

    /// Releases each body whose weld carried more than `SimConfig::weld_force_limit`: a body the
    /// arm drives into the scene that hard slips out of the hand instead of being thrown.
    pub(crate) fn release_overloaded_welds(&mut self) {
        let limit = self.config.weld_force_limit;
        let mut k = 0;
        while k < self.attached.len() {
            let (body, weld) = self.attached[k];
            if self.weld_force(weld) > limit {
                self.attached.remove(k);
                self.physics.impulse_joints.remove(weld, true);
                tracing::debug!(
                    "'{}' slipped out of the grasp: its weld carried over {limit} N",
                    self.bodies[body].name
                );
            } else {
                k += 1;
            }
        }
    }

    pub(crate) fn release_all(&mut self) {
        for (_, handle) in self.attached.drain(..) {
            self.physics.impulse_joints.remove(handle, true);
        }
    }
}
