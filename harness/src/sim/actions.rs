//! Executing actions: the sanitising rule, the five action modes and the gripper (see
//! [`policy::ActionMode`] for units and bounds).

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use policy::action::{
    gripper_open, ActionMode, MAX_EE_ROTATION, MAX_EE_TRANSLATION, MAX_JOINT_DELTA,
};
use robots::ik::{self, IkOptions};
use robots::pose::pose_from_xyz_wxyz;

use super::control::{ArmCommand, PathSample};
use super::world::{SimError, World};

/// What one action did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StepReport {
    /// Control periods simulated (1 in the dense modes; many for an `ee_pose` keyframe).
    pub control_steps: usize,
    /// The stop condition (task success) held before the motion finished.
    pub stopped_early: bool,
    /// The action broke the sanitising rule and was replaced by holding still.
    pub rejected: Option<String>,
    /// The IK found no joints for the requested pose; the arm held still.
    pub unreachable: Option<String>,
}

/// Longest `ee_pose` execution before giving up on settling (s of simulated time).
const SETTLE_TIMEOUT: f64 = 0.5;
/// Joint tracking error under which a keyframe counts as reached (rad).
const SETTLED: f64 = 0.002;

impl World {
    /// Runs one action. `stop` is asked after every control period (after every physics step along
    /// an `ee_pose` path, as RLBench does) and ends the motion early when it returns true.
    pub fn act(
        &mut self,
        mode: ActionMode,
        action: &[f64],
        stop: &mut dyn FnMut(&World) -> bool,
    ) -> Result<StepReport, SimError> {
        if let Err(reason) = sanitise(mode, action) {
            self.rejected_actions += 1;
            tracing::warn!("action rejected, holding still: {reason}");
            self.controller.command = ArmCommand::Hold;
            self.step_control()?;
            return Ok(StepReport {
                control_steps: 1,
                rejected: Some(reason),
                ..StepReport::default()
            });
        }
        let gripper = gripper_open(action[action.len() - 1]);
        match mode {
            ActionMode::JointVelocity => {
                let mut v = [0.0; 7];
                for i in 0..7 {
                    let limit = self.controller.max_velocity[i];
                    v[i] = action[i].clamp(-limit, limit);
                }
                self.controller.command = ArmCommand::Velocity(v);
                self.dense_step(gripper, stop)
            }
            ActionMode::JointPosition => {
                let mut goal: [f64; 7] = std::array::from_fn(|i| action[i]);
                self.controller.clamp(&mut goal);
                self.controller.command = ArmCommand::MoveTo(goal);
                self.dense_step(gripper, stop)
            }
            ActionMode::JointPositionDelta => {
                let mut goal: [f64; 7] = std::array::from_fn(|i| {
                    self.controller.target[i] + action[i].clamp(-MAX_JOINT_DELTA, MAX_JOINT_DELTA)
                });
                self.controller.clamp(&mut goal);
                self.controller.command = ArmCommand::MoveTo(goal);
                self.dense_step(gripper, stop)
            }
            ActionMode::EeDelta => {
                let d: [f64; 6] = std::array::from_fn(|i| {
                    let bound = if i < 3 {
                        MAX_EE_TRANSLATION
                    } else {
                        MAX_EE_ROTATION
                    };
                    action[i].clamp(-bound, bound)
                });
                let current = self.commanded_tcp_pose();
                let rotation =
                    UnitQuaternion::from_euler_angles(d[3], d[4], d[5]) * current.rotation;
                let target = Isometry3::from_parts(
                    Translation3::from(current.translation.vector + Vector3::new(d[0], d[1], d[2])),
                    rotation,
                );
                match self.solve_ik(&target, 4) {
                    Ok(goal) => {
                        self.controller.command = ArmCommand::MoveTo(goal);
                        self.dense_step(gripper, stop)
                    }
                    Err(reason) => {
                        self.controller.command = ArmCommand::Hold;
                        let mut report = self.dense_step(gripper, stop)?;
                        report.unreachable = Some(reason);
                        Ok(report)
                    }
                }
            }
            ActionMode::EePose => {
                let values: [f64; 7] = std::array::from_fn(|i| action[i]);
                let target = pose_from_xyz_wxyz(values).expect("sanitised");
                self.keyframe(&target, gripper, stop)
            }
        }
    }

    /// The TCP pose the controller is commanding (FK of the joint targets), in the world frame.
    pub fn commanded_tcp_pose(&self) -> Isometry3<f64> {
        self.robot.base_pose * self.robot.kinematics.arm.forward(&self.controller.target)
    }

    /// Joints for a world-frame TCP pose, starting from the current targets.
    fn solve_ik(&self, target_world: &Isometry3<f64>, restarts: usize) -> Result<[f64; 7], String> {
        let target = self.robot.base_pose.inverse() * target_world;
        let options = IkOptions {
            restarts,
            ..IkOptions::default()
        };
        ik::solve(
            &self.robot.kinematics.arm,
            &target,
            &self.controller.target,
            &options,
        )
        .map(|s| std::array::from_fn(|i| s.joints[i]))
        .map_err(|e| e.to_string())
    }

    fn dense_step(
        &mut self,
        gripper: bool,
        stop: &mut dyn FnMut(&World) -> bool,
    ) -> Result<StepReport, SimError> {
        self.command_gripper(gripper);
        self.step_control()?;
        Ok(StepReport {
            control_steps: 1,
            stopped_early: stop(self),
            ..StepReport::default()
        })
    }

    /// RLBench's `EndEffectorPoseViaPlanning` then `Discrete` gripper: a straight-line path to the pose
    /// under joint velocity and acceleration limits, then the gripper acts.
    fn keyframe(
        &mut self,
        target: &Isometry3<f64>,
        gripper: bool,
        stop: &mut dyn FnMut(&World) -> bool,
    ) -> Result<StepReport, SimError> {
        let mut report = StepReport::default();
        let samples = match self.plan_keyframe_path(target) {
            Ok(samples) => samples,
            Err(reason) => {
                self.controller.command = ArmCommand::Hold;
                self.step_control()?;
                report.control_steps = 1;
                report.unreachable = Some(reason);
                return Ok(report);
            }
        };
        let goal = samples
            .last()
            .map(|s| s.0)
            .unwrap_or(self.controller.target);
        self.controller.command = ArmCommand::Path { samples, next: 0 };
        let settle_steps = (SETTLE_TIMEOUT * self.config.physics_hz).ceil() as usize;
        let mut settling = 0;
        // Whole control periods only, as RLBench steps its 0.05 s timestep: once the arm has
        // settled, it holds there to the end of the period (a keyframe at the current pose takes one).
        let mut arrived = false;
        while !arrived {
            for _ in 0..self.config.substeps() {
                self.step_physics()?;
                if stop(self) {
                    report.stopped_early = true;
                    self.controller.command = ArmCommand::Hold;
                    report.control_steps += 1;
                    return Ok(report);
                }
                if !arrived && self.controller.path_finished() {
                    let q = self.robot.arm_positions(&self.physics.multibody_joints);
                    let error = q
                        .iter()
                        .zip(&goal)
                        .map(|(a, b)| (a - b).abs())
                        .fold(0.0, f64::max);
                    settling += 1;
                    arrived = error < SETTLED || settling > settle_steps;
                }
            }
            report.control_steps += 1;
        }
        if gripper != self.controller.gripper_open {
            self.command_gripper(gripper);
            let finger_time = robots::panda::FINGER_OPEN / self.config.finger_speed;
            let steps = (finger_time * self.config.control_hz).ceil() as usize + 1;
            for _ in 0..steps {
                self.step_control()?;
                report.control_steps += 1;
                if stop(self) {
                    report.stopped_early = true;
                    return Ok(report);
                }
            }
        }
        Ok(report)
    }

    /// The straight line from the commanded pose (`robots::path::linear`); where that breaks, a
    /// joint-space line to a fresh solution of the goal (RLBench falls back to a planner; collisions
    /// are not checked, as there).
    fn plan_keyframe_path(&self, target_world: &Isometry3<f64>) -> Result<Vec<PathSample>, String> {
        let chain = &self.robot.kinematics.arm;
        let base_inv = self.robot.base_pose.inverse();
        let start_q = self.controller.target;
        let goal = base_inv * target_world;
        let waypoints: Vec<[f64; 7]> = match robots::path::linear(chain, &start_q, &goal) {
            Some(line) => line.iter().map(|q| std::array::from_fn(|i| q[i])).collect(),
            None => {
                let options = IkOptions {
                    restarts: 40,
                    ..IkOptions::default()
                };
                let sol = ik::solve(chain, &goal, &start_q, &options).map_err(|e| e.to_string())?;
                vec![start_q, std::array::from_fn(|i| sol.joints[i])]
            }
        };
        let max_velocity: [f64; 7] = std::array::from_fn(|i| {
            self.controller.max_velocity[i].min(self.config.path_max_velocity)
        });
        Ok(time_parameterise(
            &waypoints,
            &max_velocity,
            self.config.path_max_acceleration,
            self.config.physics_dt(),
        ))
    }

    /// RLBench's discrete gripper: nothing happens if the state already matches. Closing first
    /// attaches graspables inside the detection volume (attach mode); opening releases first.
    pub fn command_gripper(&mut self, open: bool) {
        if open == self.controller.gripper_open {
            return;
        }
        self.controller.gripper_open = open;
        if open {
            self.release_all();
            self.controller.finger_goal = robots::panda::FINGER_OPEN;
        } else {
            if self.config.grasp == super::config::GraspMode::Attach {
                self.attach_detected();
            }
            self.controller.finger_goal = 0.0;
        }
    }
}

/// The sanitising rule of [`policy::action`]: wrong length or a non-finite value rejects the action.
pub fn sanitise(mode: ActionMode, action: &[f64]) -> Result<(), String> {
    if action.len() != mode.dim() {
        return Err(format!(
            "{} takes {} values, got {}",
            mode.name(),
            mode.dim(),
            action.len()
        ));
    }
    if let Some(i) = action.iter().position(|v| !v.is_finite()) {
        return Err(format!("{} value {i} is {}", mode.name(), action[i]));
    }
    if mode == ActionMode::EePose
        && pose_from_xyz_wxyz(std::array::from_fn(|i| action[i])).is_none()
    {
        return Err("ee_pose quaternion (values 3..7) is zero".to_string());
    }
    Ok(())
}

/// A trapezoidal speed profile along a piecewise-linear joint path, sampled every `dt`: no joint
/// exceeds its velocity limit, and the path parameter's acceleration respects `max_acceleration`
/// for the joint that moves most.
pub fn time_parameterise(
    waypoints: &[[f64; 7]],
    max_velocity: &[f64; 7],
    max_acceleration: f64,
    dt: f64,
) -> Vec<PathSample> {
    let segments = waypoints.len().saturating_sub(1);
    let last = *waypoints.last().expect("a path has a start");
    if segments == 0 {
        return vec![(last, [0.0; 7])];
    }
    // Path parameter s in [0, segments]; dq/ds on segment k is waypoints[k+1] - waypoints[k].
    let (mut speed, mut accel) = (f64::INFINITY, f64::INFINITY);
    for k in 0..segments {
        for i in 0..7 {
            let slope = (waypoints[k + 1][i] - waypoints[k][i]).abs();
            if slope > 1e-12 {
                speed = speed.min(max_velocity[i] / slope);
                accel = accel.min(max_acceleration / slope);
            }
        }
    }
    if !speed.is_finite() {
        return vec![(last, [0.0; 7])];
    }
    let length = segments as f64;
    // Trapezoid (or triangle when the path is too short to reach full speed).
    let ramp = speed / accel;
    let (ramp, top) = if accel * ramp * ramp > length {
        let ramp = (length / accel).sqrt();
        (ramp, accel * ramp)
    } else {
        (ramp, speed)
    };
    let cruise = (length - accel * ramp * ramp) / top;
    let total = 2.0 * ramp + cruise;
    let steps = (total / dt).ceil() as usize;
    let mut samples = Vec::with_capacity(steps + 1);
    for n in 1..=steps {
        let t = (n as f64 * dt).min(total);
        let (s, sd) = if t < ramp {
            (0.5 * accel * t * t, accel * t)
        } else if t < ramp + cruise {
            (0.5 * accel * ramp * ramp + top * (t - ramp), top)
        } else {
            let left = total - t;
            (length - 0.5 * accel * left * left, accel * left)
        };
        let k = (s.floor() as usize).min(segments - 1);
        let frac = s - k as f64;
        let q = std::array::from_fn(|i| {
            waypoints[k][i] + frac * (waypoints[k + 1][i] - waypoints[k][i])
        });
        let qd = std::array::from_fn(|i| (waypoints[k + 1][i] - waypoints[k][i]) * sd);
        samples.push((q, qd));
    }
    samples.push((last, [0.0; 7]));
    samples
}
