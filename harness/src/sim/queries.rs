//! The [`WorldView`] that success conditions and experts read.

use nalgebra::Isometry3;
use tasks::WorldView;

use super::config::GraspMode;
use super::convert::pose_from_rapier;
use super::world::World;

const LEFT_FINGER: &str = "panda_leftfinger";
const RIGHT_FINGER: &str = "panda_rightfinger";

impl WorldView for World {
    fn time(&self) -> f64 {
        World::time(self)
    }

    fn body_pose(&self, body: &str) -> Option<Isometry3<f64>> {
        self.body(body)
            .map(|b| pose_from_rapier(self.physics.bodies[b.handle].position()))
    }

    fn link_pose(&self, link: &str) -> Option<Isometry3<f64>> {
        let id = self.robot.kinematics.model.link_id(link)?;
        Some(self.robot.link_pose(&self.physics.bodies, id))
    }

    fn tcp_pose(&self) -> Isometry3<f64> {
        self.robot.tcp_pose(&self.physics.bodies)
    }

    fn arm_joints(&self) -> [f64; 7] {
        self.robot.arm_positions(&self.physics.multibody_joints)
    }

    fn gripper_opening(&self) -> f64 {
        // At least 0: closed on nothing, the contact solver can leave the pads a fraction of a
        // millimetre past each other, an opening no gripper reports (and outside the
        // observation space's [0, 0.1]).
        let travel: f64 = self
            .robot
            .finger_positions(&self.physics.multibody_joints)
            .iter()
            .sum();
        travel.max(0.0)
    }

    fn grasped(&self) -> Vec<String> {
        match self.config.grasp {
            GraspMode::Attach => self
                .attached
                .iter()
                .map(|(i, _)| self.bodies[*i].name.clone())
                .collect(),
            // Held by friction: touched by both fingers.
            GraspMode::Physical => self
                .bodies
                .iter()
                .filter(|b| b.graspable)
                .filter(|b| {
                    self.in_contact(&b.name, LEFT_FINGER) && self.in_contact(&b.name, RIGHT_FINGER)
                })
                .map(|b| b.name.clone())
                .collect(),
        }
    }

    fn joint_position(&self, joint: &str) -> Option<f64> {
        let j = self.joints.iter().find(|j| j.name == joint)?;
        let (mb, link) = self.physics.multibody_joints.get(j.handle)?;
        Some(mb.link(link)?.joint.coords()[j.coord] as f64)
    }

    fn joint_velocity(&self, joint: &str) -> Option<f64> {
        let j = self.joints.iter().find(|j| j.name == joint)?;
        let (mb, link) = self.physics.multibody_joints.get(j.handle)?;
        Some(mb.joint_velocity(mb.link(link)?)[0] as f64)
    }

    fn in_contact(&self, a: &str, b: &str) -> bool {
        let (ca, cb) = (self.colliders_of(a), self.colliders_of(b));
        ca.iter().any(|&x| {
            cb.iter().any(|&y| {
                self.physics
                    .narrow_phase
                    .contact_pair(x, y)
                    .is_some_and(|pair| pair.has_any_active_contact())
            })
        })
    }

    fn body_speed(&self, body: &str) -> Option<f64> {
        self.body(body)
            .map(|b| self.physics.bodies[b.handle].linvel().length() as f64)
    }

    fn removed_fraction(&self, marks: &str) -> Option<f64> {
        self.marks_removed(marks)
    }

    fn in_sensor(&self, sensor: &str, body: &str) -> bool {
        let Some(sensor) = self.sensors.iter().find(|s| s.name == sensor) else {
            return false;
        };
        let Some((handle, _)) = self.frame_of(body) else {
            return false;
        };
        let pose = match sensor.attached_to {
            Some(parent) => pose_from_rapier(self.physics.bodies[parent].position()) * sensor.pose,
            None => sensor.pose,
        };
        self.overlaps(handle, sensor.shape.as_ref(), &pose)
    }
}

/// `[x, y, z, qw, qx, qy, qz]`.
fn pose_vector(pose: &Isometry3<f64>) -> [f64; 7] {
    let t = pose.translation.vector;
    let q = pose.rotation.quaternion();
    [t.x, t.y, t.z, q.w, q.i, q.j, q.k]
}

impl World {
    /// The robot's state as a policy observes it.
    pub fn robot_state(&self) -> policy::RobotState {
        let joints = &self.physics.multibody_joints;
        policy::RobotState {
            joints: self.robot.arm_positions(joints),
            joint_velocities: self.robot.arm_velocities(joints),
            joint_command: self.controller.target,
            tcp_pose: pose_vector(&self.robot.tcp_pose(&self.physics.bodies)),
            tcp_command: pose_vector(&self.commanded_tcp_pose()),
            gripper_opening: self.gripper_opening(),
            gripper_open: self.controller.gripper_open,
        }
    }
}
