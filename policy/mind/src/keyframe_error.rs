//! How far a checkpoint's plans land from a dataset's recorded actions, with no simulator in the
//! loop: every recorded step's own front frame, state and previous action go through the same
//! inference as an episode (LoDiff, DiffMatcher, HiDiff with DDIM and guidance), and the planned
//! chunk is compared with the actions the demonstration took next.
//!
//! On the training data this separates a train/inference mismatch (large errors on samples the
//! model fitted) from too little data or training (small errors there, large on held-out demos);
//! `harness checkpoint DIR --keyframe-error DATA` prints it per task.

use std::path::Path;

use nalgebra::{Quaternion, UnitQuaternion};
use policy::demos::{read_manifest, read_steps};
use policy::observation::Image;
use policy::ActionMode;
use robots::random::{ChaCha8Rng, SeedableRng};
use serde::Serialize;

use crate::model::{Mind, MindError};
use crate::policy::to_action;

/// One planned action against the recorded one.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ActionError {
    pub task: String,
    /// The episode's folder in the dataset.
    pub episode: String,
    /// The recorded step the plan started from, and the chunk position compared (0: the action
    /// the policy takes at once).
    pub step: usize,
    pub chunk_position: usize,
    /// Distance between the planned and the recorded target positions (mm).
    pub position_mm: f64,
    /// Angle between the planned and the recorded orientations (degrees).
    pub rotation_deg: f64,
    pub gripper_agrees: bool,
    /// The recorded target's distance from where the gripper already was (mm): the error of a
    /// policy that stays put, for scale.
    pub stay_put_mm: f64,
}

/// The errors of every recorded step of the first `episodes_per_task` episodes of each task in
/// `data` (all of them with `None`), at chunk positions `0..positions` (capped at the chunk).
/// A `ee_pose` checkpoint and dataset only: other modes' actions are not poses.
pub fn keyframe_errors(
    mind: &Mind,
    data: &Path,
    episodes_per_task: Option<usize>,
    positions: usize,
) -> Result<Vec<ActionError>, MindError> {
    if mind.config.actions.mode != ActionMode::EePose {
        return Err(MindError::Input(format!(
            "the checkpoint predicts {} actions; keyframe errors compare ee_pose targets",
            mind.config.actions.mode.name()
        )));
    }
    let manifest = read_manifest(data).map_err(MindError::Input)?;
    let mut taken: std::collections::HashMap<String, usize> = Default::default();
    let mut errors = Vec::new();
    for episode in &manifest.episodes {
        if episode.action_mode != ActionMode::EePose {
            return Err(MindError::Input(format!(
                "{}: {} is in {}; keyframe errors compare ee_pose demonstrations",
                data.display(),
                episode.dir,
                episode.action_mode.name()
            )));
        }
        let count = taken.entry(episode.task.clone()).or_default();
        if episodes_per_task.is_some_and(|n| *count >= n) {
            continue;
        }
        *count += 1;
        let dir = data.join(&episode.dir);
        let steps = read_steps(&dir).map_err(MindError::Input)?;
        let text = mind.encode_instruction(&episode.instruction);
        for (t, step) in steps.iter().enumerate() {
            let frame = dir.join("front").join(format!("{:06}.png", step.step));
            let (width, height, rgb) = results::png::read_rgb(&frame)
                .map_err(|e| MindError::Input(format!("{}: {e}", frame.display())))?;
            let image = Image {
                camera: "front".into(),
                width,
                height,
                rgb,
            };
            // Each plan's noise from (episode seed, step), so the figures are reproducible.
            let mut rng = ChaCha8Rng::seed_from_u64(episode.seed ^ ((t as u64) << 48));
            let tokens = match (mind.config.video_pathway, mind.reads_images()) {
                (true, _) => {
                    let first = mind.encode_image(&image)?;
                    mind.match_latent(&mind.imagine(first, &text, &mut rng))
                }
                (false, true) => {
                    mind.match_latent(&mind.observed_latent(mind.encode_image(&image)?))
                }
                (false, false) => mind.blank_video_tokens(),
            };
            let previous = t.checked_sub(1).map(|p| steps[p].ee_pose.as_slice());
            let condition = mind.condition(&step.state, previous, &text);
            let chunk = mind.plan(condition, tokens, &mut rng);
            for (k, planned) in chunk.iter().take(positions).enumerate() {
                let Some(recorded) = steps.get(t + k) else {
                    break;
                };
                let action = to_action(&mind.config, planned);
                errors.push(compare(
                    &episode.task,
                    &episode.dir,
                    t,
                    k,
                    &action,
                    &recorded.ee_pose,
                    &step.state.tcp_pose,
                ));
            }
        }
    }
    Ok(errors)
}

fn rotation(pose: &[f64]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(pose[3], pose[4], pose[5], pose[6]))
}

fn distance_mm(a: &[f64], b: &[f64]) -> f64 {
    1e3 * (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt()
}

fn compare(
    task: &str,
    episode: &str,
    step: usize,
    chunk_position: usize,
    planned: &[f64],
    recorded: &[f64],
    tcp: &[f64],
) -> ActionError {
    ActionError {
        task: task.to_string(),
        episode: episode.to_string(),
        step,
        chunk_position,
        position_mm: distance_mm(planned, recorded),
        rotation_deg: rotation(planned).angle_to(&rotation(recorded)).to_degrees(),
        gripper_agrees: (planned[7] > 0.5) == (recorded[7] > 0.5),
        stay_put_mm: distance_mm(tcp, recorded),
    }
}

/// The median of `values` (NaN when empty).
pub fn median(mut values: Vec<f64>) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    values.sort_by(f64::total_cmp);
    let n = values.len();
    match n % 2 {
        1 => values[n / 2],
        _ => 0.5 * (values[n / 2 - 1] + values[n / 2]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plan_equal_to_the_recording_has_no_error() {
        let pose = [0.3, -0.1, 0.9, 0.0, 1.0, 0.0, 0.0, 1.0];
        let e = compare(
            "t",
            "e",
            0,
            0,
            &pose,
            &pose,
            &[0.3, -0.1, 1.0, 0.0, 1.0, 0.0, 0.0],
        );
        assert!(e.position_mm < 1e-9 && e.rotation_deg < 1e-6 && e.gripper_agrees);
        assert!((e.stay_put_mm - 100.0).abs() < 1e-9);
    }

    #[test]
    fn errors_are_in_millimetres_and_degrees_and_ignore_the_quaternion_sign() {
        let recorded = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0];
        let half = std::f64::consts::FRAC_PI_4; // a 90-degree turn about z
        let planned = [0.03, 0.04, 0.0, -half.cos(), 0.0, 0.0, -half.sin(), 1.0];
        let e = compare("t", "e", 0, 0, &planned, &recorded, &recorded[..7]);
        assert!((e.position_mm - 50.0).abs() < 1e-9);
        assert!((e.rotation_deg - 90.0).abs() < 1e-9, "{}", e.rotation_deg);
        assert!(!e.gripper_agrees);
        assert_eq!(median(vec![3.0, 1.0, 2.0, 10.0]), 2.5);
    }
}
