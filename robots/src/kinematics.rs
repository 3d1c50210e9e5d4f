//! Forward kinematics of any link, serial chains and their geometric Jacobian.

use nalgebra::{Isometry3, Matrix6xX, Translation3, Unit, UnitQuaternion, Vector3, Vector6};

use crate::error::KinematicsError;
use crate::model::{JointKind, LinkId, RobotModel};

/// The displacement a single-DoF joint adds at position `value` (identity for the others).
pub fn joint_motion(kind: JointKind, axis: &Unit<Vector3<f64>>, value: f64) -> Isometry3<f64> {
    match kind {
        JointKind::Revolute | JointKind::Continuous => Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(axis, value),
        ),
        JointKind::Prismatic => {
            Isometry3::translation(axis.x * value, axis.y * value, axis.z * value)
        }
        _ => Isometry3::identity(),
    }
}

/// Checks that `q` holds one finite value per DoF of `model`.
pub fn check_joint_vector(model: &RobotModel, q: &[f64]) -> Result<(), KinematicsError> {
    if q.len() != model.dofs.len() {
        return Err(KinematicsError::WrongJointCount {
            expected: model.dofs.len().to_string(),
            names: model.dof_names().join(", "),
            got: q.len(),
        });
    }
    for (index, (&value, &joint)) in q.iter().zip(&model.dofs).enumerate() {
        if !value.is_finite() {
            return Err(KinematicsError::NonFiniteJoint {
                index,
                name: model.joints[joint].name.clone(),
                value,
            });
        }
    }
    Ok(())
}

/// The pose of every link in the root link's frame for the joint vector `q`.
pub fn link_poses(model: &RobotModel, q: &[f64]) -> Result<Vec<Isometry3<f64>>, KinematicsError> {
    check_joint_vector(model, q)?;
    let positions = model.joint_positions(q);
    let mut poses = vec![Isometry3::identity(); model.links.len()];
    for &id in &model.topological_order {
        let joint = &model.joints[id];
        poses[joint.child] = poses[joint.parent]
            * joint.origin
            * joint_motion(joint.kind, &joint.axis, positions[id]);
    }
    Ok(poses)
}

/// One joint on a chain: its fixed origin, then its motion driven by chain variable `variable`.
#[derive(Debug, Clone)]
struct ChainStep {
    origin: Isometry3<f64>,
    kind: JointKind,
    axis: Unit<Vector3<f64>>,
    /// `None` for joints that do not move (fixed, or locked multi-DoF).
    variable: Option<usize>,
    multiplier: f64,
    offset: f64,
}

/// The joints from the root link down to one link, with their own compact joint vector: one variable
/// per independent DoF that moves the tip (a mimic on the path is driven by its leader's variable).
#[derive(Debug, Clone)]
pub struct SerialChain {
    pub tip: LinkId,
    /// For each chain variable, its index in the model's joint vector.
    pub model_dofs: Vec<usize>,
    pub names: Vec<String>,
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    steps: Vec<ChainStep>,
}

impl SerialChain {
    pub fn new(model: &RobotModel, tip: LinkId) -> SerialChain {
        let mut chain = SerialChain {
            tip,
            model_dofs: Vec::new(),
            names: Vec::new(),
            lower: Vec::new(),
            upper: Vec::new(),
            steps: Vec::new(),
        };
        for joint_id in model.path_to(tip) {
            let joint = &model.joints[joint_id];
            let (leader, multiplier, offset) = match joint.mimic {
                Some(m) => (m.joint, m.multiplier, m.offset),
                None => (joint_id, 1.0, 0.0),
            };
            let variable = model.dof_index(leader).map(|dof| {
                chain
                    .model_dofs
                    .iter()
                    .position(|&d| d == dof)
                    .unwrap_or_else(|| {
                        let limits = model.joints[leader].limits;
                        chain.model_dofs.push(dof);
                        chain.names.push(model.joints[leader].name.clone());
                        chain.lower.push(limits.lower);
                        chain.upper.push(limits.upper);
                        chain.model_dofs.len() - 1
                    })
            });
            chain.steps.push(ChainStep {
                origin: joint.origin,
                kind: joint.kind,
                axis: joint.axis,
                variable: if joint.kind.is_single_dof() {
                    variable
                } else {
                    None
                },
                multiplier,
                offset,
            });
        }
        chain
    }

    pub fn dof_count(&self) -> usize {
        self.model_dofs.len()
    }

    /// Clamps each variable into its position limits.
    pub fn clamp(&self, q: &mut [f64]) {
        for (i, v) in q.iter_mut().enumerate() {
            *v = v.clamp(self.lower[i], self.upper[i]);
        }
    }

    /// The chain's variables taken from a whole-robot joint vector.
    pub fn from_model_q(&self, model_q: &[f64]) -> Vec<f64> {
        self.model_dofs.iter().map(|&d| model_q[d]).collect()
    }

    /// Writes the chain's variables into a whole-robot joint vector.
    pub fn to_model_q(&self, q: &[f64], model_q: &mut [f64]) {
        for (&d, &v) in self.model_dofs.iter().zip(q) {
            model_q[d] = v;
        }
    }

    /// The tip pose in the root frame. `q` has [`SerialChain::dof_count`] values.
    pub fn forward(&self, q: &[f64]) -> Isometry3<f64> {
        let mut pose = Isometry3::identity();
        for step in &self.steps {
            pose *= step.origin;
            if let Some(var) = step.variable {
                pose *= joint_motion(
                    step.kind,
                    &step.axis,
                    step.multiplier * q[var] + step.offset,
                );
            }
        }
        pose
    }

    /// The tip pose and the geometric Jacobian in the root frame: rows are linear velocity of the tip
    /// point (x, y, z) then angular velocity, one column per chain variable.
    pub fn forward_with_jacobian(&self, q: &[f64]) -> (Isometry3<f64>, Matrix6xX<f64>) {
        let mut jacobian = Matrix6xX::zeros(self.dof_count());
        let mut pose = Isometry3::identity();
        // (variable, multiplier, kind, world axis, world point) of every moving joint.
        let mut moving = Vec::with_capacity(self.steps.len());
        for step in &self.steps {
            pose *= step.origin;
            if let Some(var) = step.variable {
                let axis = pose.rotation * step.axis.into_inner();
                moving.push((
                    var,
                    step.multiplier,
                    step.kind,
                    axis,
                    pose.translation.vector,
                ));
                pose *= joint_motion(
                    step.kind,
                    &step.axis,
                    step.multiplier * q[var] + step.offset,
                );
            }
        }
        let tip = pose.translation.vector;
        for (var, multiplier, kind, axis, point) in moving {
            let column = if kind == JointKind::Prismatic {
                Vector6::new(axis.x, axis.y, axis.z, 0.0, 0.0, 0.0)
            } else {
                let linear = axis.cross(&(tip - point));
                Vector6::new(linear.x, linear.y, linear.z, axis.x, axis.y, axis.z)
            };
            let mut target = jacobian.column_mut(var);
            target += column * multiplier;
        }
        (pose, jacobian)
    }
}

#[cfg(test)]
mod tests {
    use crate::panda;

    #[test]
    fn jacobian_matches_finite_differences() {
        let robot = panda::Panda::new();
        let q = [0.3, -0.5, 0.2, -2.0, 0.4, 1.8, -0.6];
        let (_, jacobian) = robot.arm.forward_with_jacobian(&q);
        let h = 1e-6;
        for i in 0..7 {
            let mut plus = q;
            let mut minus = q;
            plus[i] += h;
            minus[i] -= h;
            let (p, m) = (robot.arm.forward(&plus), robot.arm.forward(&minus));
            let linear = (p.translation.vector - m.translation.vector) / (2.0 * h);
            let angular = (p.rotation * m.rotation.inverse()).scaled_axis() / (2.0 * h);
            for r in 0..3 {
                assert!(
                    (jacobian[(r, i)] - linear[r]).abs() < 1e-6,
                    "linear {r},{i}"
                );
                assert!(
                    (jacobian[(r + 3, i)] - angular[r]).abs() < 1e-6,
                    "angular {r},{i}"
                );
            }
        }
    }
}
