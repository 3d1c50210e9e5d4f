//! Plugs in sockets ([`tasks::Socket`]): before every physics step the plug's joint gets its
//! friction while the prongs are engaged and a force-capped detent spring near the seat.

use rapier3d::prelude::*;

use super::world::{SimError, World};
use tasks::ObjectJointKind;

/// Damping of the detent spring (N*s/m): enough to stop the plug ringing in its seat.
const DETENT_DAMPING: f32 = 2.0;

#[derive(Debug, Clone)]
pub(crate) struct SocketState {
    /// Index into the world's joints.
    pub(crate) joint: usize,
    /// The seat: the joint's lower limit (m).
    pub(crate) seat: f64,
    pub(crate) friction: f64,
    pub(crate) socket: tasks::Socket,
}

impl World {
    pub(crate) fn update_sockets(&mut self) {
        for s in &self.sockets {
            let joint = &self.joints[s.joint];
            let Some((mb, link_id)) = self.physics.multibody_joints.get_mut(joint.handle) else {
                continue;
            };
            let Some(link) = mb.link_mut(link_id) else {
                continue;
            };
            let out = link.joint.coords()[joint.coord] as f64 - s.seat;
            let assembly = link.assembly_id();
            let detent = &s.socket;
            // Force rises to the cap over the first half of the detent's travel, holds to its end.
            let (stiffness, max_force) = if out < detent.detent_travel {
                (
                    (2.0 * detent.detent_force / detent.detent_travel) as f32,
                    detent.detent_force as f32,
                )
            } else {
                (0.0, 0.0)
            };
            link.joint
                .data
                .set_motor_model(JointAxis::LinX, MotorModel::ForceBased);
            link.joint.data.set_motor_position(
                JointAxis::LinX,
                s.seat as f32,
                stiffness,
                if stiffness > 0.0 { DETENT_DAMPING } else { 0.0 },
            );
            link.joint
                .data
                .set_motor_max_force(JointAxis::LinX, max_force);
            mb.frictions_mut()[assembly] = if out < detent.engaged_travel {
                s.friction as f32
            } else {
                0.0
            };
        }
    }
}

/// A socket only on a prismatic joint, with positive travels and force.
pub(crate) fn validate(joint: &tasks::ObjectJoint, socket: &tasks::Socket) -> Result<(), SimError> {
    let invalid = |m: String| SimError::InvalidScene(format!("joint '{}': {m}", joint.name));
    if joint.kind != ObjectJointKind::Prismatic {
        return Err(invalid(
            "only a prismatic joint can be a plug in a socket".into(),
        ));
    }
    for (what, v) in [
        ("engaged travel", socket.engaged_travel),
        ("detent travel", socket.detent_travel),
        ("detent force", socket.detent_force),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(invalid(format!("socket {what} must be > 0, got {v}")));
        }
    }
    Ok(())
}
