//! Straight-line Cartesian paths solved by IK, waypoint after waypoint. The engine executes them
//! for `ee_pose` keyframes; tasks use the same check to reject placements the arm cannot sweep
//! through (RLBench's planner feasibility check).

use nalgebra::{Isometry3, Translation3};

use crate::ik::{self, IkOptions};
use crate::kinematics::SerialChain;

/// Cartesian spacing of the IK waypoints along a line (m, rad).
pub const STEP_LINEAR: f64 = 0.01;
pub const STEP_ANGULAR: f64 = 0.05;
/// A larger change of any joint between two waypoints breaks the line (a reconfiguration).
pub const MAX_JUMP: f64 = 0.5;

/// Joint waypoints from `start` (joints) along the straight line from its tip pose to `goal` (both
/// in the chain's root frame), one every centimetre or 0.05 rad, each solved from the previous one
/// (with restarts when that descent stalls). `None` where the line cannot be followed continuously.
pub fn linear(chain: &SerialChain, start: &[f64], goal: &Isometry3<f64>) -> Option<Vec<Vec<f64>>> {
    let from = chain.forward(start);
    let distance = (goal.translation.vector - from.translation.vector).norm();
    let angle = from.rotation.angle_to(&goal.rotation);
    let n = ((distance / STEP_LINEAR).max(angle / STEP_ANGULAR).ceil() as usize).max(1);
    let local = IkOptions {
        restarts: 0,
        ..IkOptions::default()
    };
    let retry = IkOptions {
        restarts: 10,
        ..IkOptions::default()
    };
    let mut waypoints = vec![start.to_vec()];
    for k in 1..=n {
        let s = k as f64 / n as f64;
        let pose = Isometry3::from_parts(
            Translation3::from(from.translation.vector.lerp(&goal.translation.vector, s)),
            from.rotation.slerp(&goal.rotation, s),
        );
        let previous = waypoints.last().expect("starts with the start");
        let solution = ik::solve(chain, &pose, previous, &local)
            .or_else(|_| ik::solve(chain, &pose, previous, &retry))
            .ok()?;
        let jump = solution
            .joints
            .iter()
            .zip(previous)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        if jump >= MAX_JUMP {
            return None;
        }
        waypoints.push(solution.joints);
    }
    Some(waypoints)
}
