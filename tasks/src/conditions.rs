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
    /// RLBench's `GraspedCondition`: the gripper holds this body.
    Grasped { body: String },
    /// At least `fraction` of the marks' area is removed (wipe_whiteboard).
    Removed { marks: String, fraction: f64 },
    /// The body's centre moves slower than `max_speed` (m/s): it rests, it is not falling through.
    AtRest { body: String, max_speed: f64 },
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
            Condition::Removed { marks, fraction } => world
                .removed_fraction(marks)
                .is_some_and(|f| f >= *fraction),
            Condition::AtRest { body, max_speed } => {
                world.body_speed(body).is_some_and(|v| v < *max_speed)
            }
        }
    }

    /// How far along a graded condition is (0..=1): the removed fraction of marks over the target
    /// fraction. `None` for all-or-nothing conditions.
    pub fn progress(&self, world: &dyn WorldView) -> Option<f64> {
        match self {
            Condition::Removed { marks, fraction } => world
                .removed_fraction(marks)
                .map(|f| (f / fraction).min(1.0)),
            _ => None,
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
                format!("|{joint} - {initial:.4}| > {threshold:.4}")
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
            Condition::Removed { marks, fraction } => {
                format!("at least {:.0}% of {marks} removed", fraction * 100.0)
            }
            Condition::AtRest { body, max_speed } => {
                format!("{body} at rest (< {max_speed} m/s)")
            }
        }
    }
}

/// Whether every condition holds now (false for an empty list: a task must state its success).
pub fn all_hold(conditions: &[Condition], world: &dyn WorldView) -> bool {
    !conditions.is_empty() && conditions.iter().all(|c| c.holds(world))
}

/// The task's progress (0..=1) where a condition is graded (the least of them), reported every
/// step; `None` when success is all or nothing.
pub fn progress(conditions: &[Condition], world: &dyn WorldView) -> Option<f64> {
    conditions
        .iter()
        .filter_map(|c| c.progress(world))
        .reduce(f64::min)
}
