//! `harness bench sim`: physics and control-step rates on the anchor scene.

use std::time::Instant;

use policy::ActionMode;
use serde::Serialize;
use tasks::WorldView;

use super::{q_target, Spread};
use crate::sim::{scenes, SimConfig, World};

#[derive(Debug, Serialize)]
pub struct SimBenchResult {
    pub setting: String,
    pub physics_dt_s: f64,
    pub substeps_per_control_step: usize,
    pub solver_iterations: usize,
    /// Physics steps per wall-clock second (no rendering, no policy).
    pub physics_steps_per_s: Spread,
    /// Control steps (one action plus its physics substeps) per wall-clock second, without
    /// rendering: comparable to the anchors' physics-only rate divided by their substeps.
    pub control_steps_per_s: Spread,
    /// Simulated seconds per wall-clock second (median).
    pub real_time_factor: f64,
    /// Mean active contact pairs per control step (the anchors see about 20).
    pub mean_contact_pairs: f64,
    /// How far each cube was pushed over one repeat (m): the sweep must actually hit them.
    pub cube_xy_displacement_m: Vec<f64>,
    pub max_joint_tracking_error_rad: f64,
    pub repeats: usize,
    pub simulated_seconds: f64,
}

/// `repeats` runs of `seconds` simulated on the anchor scene under `config`, labelled `setting`.
pub fn measure(
    repeats: usize,
    seconds: f64,
    setting: String,
    config: SimConfig,
) -> Result<SimBenchResult, String> {
    let substeps = config.substeps();
    let control_steps = (seconds * config.control_hz).round() as usize;
    let (mut physics_rates, mut control_rates) = (Vec::new(), Vec::new());
    let (mut contacts, mut displacement, mut tracking) = (0.0, Vec::new(), 0.0f64);
    for repeat in 0..repeats {
        let mut scene = scenes::anchor_scene();
        scene.robot.arm_joints = q_target(0.0);
        let mut world = World::new(&scene, config.clone()).map_err(|e| e.to_string())?;
        let start: Vec<_> = (0..5)
            .map(|i| {
                world
                    .body_pose(&format!("cube{i}"))
                    .unwrap()
                    .translation
                    .vector
            })
            .collect();
        let mut never = |_: &World| false;
        let mut contact_sum = 0usize;
        let began = Instant::now();
        for step in 0..control_steps {
            let q = q_target(world.time());
            let action = [q[0], q[1], q[2], q[3], q[4], q[5], q[6], 1.0];
            world
                .act(ActionMode::JointPosition, &action, &mut never)
                .map_err(|e| format!("the anchor scene failed at step {step}: {e}"))?;
            if repeat == 0 {
                contact_sum += world.active_contact_pairs();
                let error = world
                    .arm_joints()
                    .iter()
                    .zip(q_target(world.time()))
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                tracking = tracking.max(error);
            }
        }
        let wall = began.elapsed().as_secs_f64();
        physics_rates.push((control_steps * substeps) as f64 / wall);
        control_rates.push(control_steps as f64 / wall);
        if repeat == 0 {
            contacts = contact_sum as f64 / control_steps as f64;
            displacement = (0..5)
                .map(|i| {
                    let end = world
                        .body_pose(&format!("cube{i}"))
                        .unwrap()
                        .translation
                        .vector;
                    ((end - start[i]).xy().norm() * 1000.0).round() / 1000.0
                })
                .collect();
        }
    }
    let physics_steps_per_s = Spread::of(physics_rates);
    let real_time_factor = physics_steps_per_s.median * config.physics_dt();
    Ok(SimBenchResult {
        setting,
        physics_dt_s: config.physics_dt(),
        substeps_per_control_step: substeps,
        solver_iterations: config.solver_iterations,
        physics_steps_per_s,
        control_steps_per_s: Spread::of(control_rates),
        real_time_factor,
        mean_contact_pairs: (contacts * 100.0).round() / 100.0,
        cube_xy_displacement_m: displacement,
        max_joint_tracking_error_rad: (tracking * 1e4).round() / 1e4,
        repeats,
        simulated_seconds: seconds,
    })
}
