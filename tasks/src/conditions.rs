//! RLBench's success conditions over a [`WorldView`]. A task succeeds when all of its conditions
//! hold at the same moment.

use crate::view::WorldView;

#[derive(Debug, Clone, PartialEq)]
pub enum Condition {
    /// RLBench's `JointCondition(joint, threshold)`: |q - q0| > threshold, q0 the joint's position
    /// when the episode started.
    JointMoved {
        joint: String,
        initial: f64,
        threshold: f64,
    },
    /// RLBench's `DetectedCondition(body, sensor, negated)`: any part of the body is inside the
    /// sensor volume (or, negated, no part is).
    Detected {
        body: String,
        sensor: String,
        negated: bool,
    },
    /// RLBench's `NothingGrasped`: the attach grasp holds nothing.
    NothingGrasped,
    /// RLBench's `GraspedCondition`: the attach grasp holds this body.
    Grasped { body: String },
}

impl Condition {
    pub fn holds(&self, world: &dyn WorldView) -> bool {
        match self {
            Condition::JointMoved {
                joint,
                initial,
                threshold,
            } => world
                .joint_position(joint)
                .is_some_and(|q| (q - initial).abs() > *threshold),
            Condition::Detected {
                body,
                sensor,
                negated,
            } => world.in_sensor(sensor, body) != *negated,
            Condition::NothingGrasped => world.grasped().is_empty(),
            Condition::Grasped { body } => world.grasped().iter().any(|b| b == body),
        }
    }

    /// A one-line description for logs and `harness list`.
    pub fn describe(&self) -> String {
        match self {
            Condition::JointMoved {
                joint,
                initial,
                threshold,
            } => {
                format!("|{joint} - {initial:.4}| > {threshold:.4} rad")
            }
            Condition::Detected {
                body,
                sensor,
                negated: false,
            } => format!("{body} in {sensor}"),
            Condition::Detected {
                body,
                sensor,
                negated: true,
            } => format!("{body} not in {sensor}"),
            Condition::NothingGrasped => "nothing grasped".to_string(),
            Condition::Grasped { body } => format!("{body} grasped"),
        }
    }
}

/// Whether every condition holds now (false for an empty list: a task must state its success).
pub fn all_hold(conditions: &[Condition], world: &dyn WorldView) -> bool {
    !conditions.is_empty() && conditions.iter().all(|c| c.holds(world))
}
