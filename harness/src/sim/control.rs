//! The arm and gripper controller between actions and motors: it moves joint targets smoothly at
//! the physics rate (velocity holds, rate-limited moves, timed paths) and the finger target at the
//! finger speed.

// Seven parallel per-joint arrays (targets, limits, velocities) read best indexed together.
#![allow(clippy::needless_range_loop)]

use tasks::RobotPlacement;

use super::config::SimConfig;
use super::robot::PandaSim;
use rapier3d::prelude::MultibodyJointSet;

/// A joint-space trajectory sample: positions (rad) and velocities (rad/s).
pub type PathSample = ([f64; 7], [f64; 7]);

/// What the arm is doing until the next action.
#[derive(Debug, Clone)]
pub(crate) enum ArmCommand {
    /// Keep the current target.
    Hold,
    /// Move the target at these velocities (rad/s) until the control step ends.
    Velocity([f64; 7]),
    /// Move the target toward a goal, each joint at most at its velocity limit.
    MoveTo([f64; 7]),
    /// Play a timed path: one (position, velocity) sample per physics step.
    Path {
        samples: Vec<PathSample>,
        next: usize,
    },
}

#[derive(Debug, Clone)]
pub(crate) struct Controller {
    pub target: [f64; 7],
    pub target_velocity: [f64; 7],
    pub command: ArmCommand,
    pub finger_target: f64,
    pub finger_goal: f64,
    pub gripper_open: bool,
    pub lower: [f64; 7],
    pub upper: [f64; 7],
    pub max_velocity: [f64; 7],
    finger_speed: f64,
}

impl Controller {
    pub fn new(placement: &RobotPlacement, config: &SimConfig, robot: &PandaSim) -> Controller {
        let model = &robot.kinematics.model;
        let limits = |i: usize| {
            model.joints[model
                .joint_id(robots::panda::ARM_JOINTS[i])
                .expect("arm joint")]
            .limits
        };
        let opening = placement
            .finger_opening
            .clamp(0.0, robots::panda::FINGER_OPEN);
        Controller {
            target: placement.arm_joints,
            target_velocity: [0.0; 7],
            command: ArmCommand::Hold,
            finger_target: opening,
            finger_goal: opening,
            gripper_open: opening > 0.9 * robots::panda::FINGER_OPEN,
            lower: std::array::from_fn(|i| limits(i).lower),
            upper: std::array::from_fn(|i| limits(i).upper),
            max_velocity: std::array::from_fn(|i| limits(i).velocity),
            finger_speed: config.finger_speed,
        }
    }

    /// Moves the targets forward by one physics step.
    pub fn advance(&mut self, dt: f64) {
        match &mut self.command {
            ArmCommand::Hold => self.target_velocity = [0.0; 7],
            ArmCommand::Velocity(v) => {
                for i in 0..7 {
                    let next = (self.target[i] + v[i] * dt).clamp(self.lower[i], self.upper[i]);
                    self.target_velocity[i] = (next - self.target[i]) / dt;
                    self.target[i] = next;
                }
            }
            ArmCommand::MoveTo(goal) => {
                let mut arrived = true;
                for i in 0..7 {
                    let max_step = self.max_velocity[i] * dt;
                    let step = (goal[i] - self.target[i]).clamp(-max_step, max_step);
                    self.target[i] += step;
                    self.target_velocity[i] = step / dt;
                    arrived &= (goal[i] - self.target[i]).abs() < 1e-12;
                }
                if arrived {
                    self.target = *goal;
                }
            }
            ArmCommand::Path { samples, next } => {
                if let Some((q, qd)) = samples.get(*next) {
                    self.target = *q;
                    self.target_velocity = *qd;
                    *next += 1;
                } else {
                    self.target_velocity = [0.0; 7];
                    self.command = ArmCommand::Hold;
                }
            }
        }
        let step = self.finger_speed * dt;
        self.finger_target += (self.finger_goal - self.finger_target).clamp(-step, step);
    }

    pub fn apply(&self, robot: &PandaSim, joints: &mut MultibodyJointSet, config: &SimConfig) {
        robot.drive(
            joints,
            config,
            &self.target,
            &self.target_velocity,
            self.finger_target,
        );
    }

    /// RLBench resets joint velocities to zero after each step.
    pub fn end_control_step(&mut self) {
        if matches!(self.command, ArmCommand::Velocity(_)) {
            self.command = ArmCommand::Hold;
            self.target_velocity = [0.0; 7];
        }
    }

    pub fn path_finished(&self) -> bool {
        match &self.command {
            ArmCommand::Path { samples, next } => *next >= samples.len(),
            ArmCommand::MoveTo(goal) => goal == &self.target,
            _ => true,
        }
    }

    pub fn clamp(&self, q: &mut [f64; 7]) {
        for i in 0..7 {
            q[i] = q[i].clamp(self.lower[i], self.upper[i]);
        }
    }
}
