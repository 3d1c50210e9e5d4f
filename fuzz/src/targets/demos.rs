//! Demonstration datasets as `harness train --data` reads them: `manifest.json`, then each
//! episode's `steps.jsonl`.

use std::path::PathBuf;

use policy::demos::{DemoEpisode, DemoStep, Manifest, FORMAT};
use policy::{ActionMode, RobotState};

use super::{mentions, Scratch, Target};

fn manifest(episodes: usize) -> Vec<u8> {
    manifest_of(episodes, &["front", "wrist"], 128)
}

/// A dataset's manifest: `episodes` close_box episodes `close_box-eNNN` in ee_pose.
pub(super) fn manifest_of(episodes: usize, cameras: &[&str], image_size: u32) -> Vec<u8> {
    let manifest = Manifest {
        format: FORMAT.into(),
        cameras: cameras.iter().map(|c| c.to_string()).collect(),
        image_size,
        control_dt: 0.05,
        harness_version: "0.1.0".into(),
        intermediate_every: 0,
        appearance: "rlbench".into(),
        episodes: (0..episodes)
            .map(|i| DemoEpisode {
                dir: format!("close_box-e{i:03}"),
                task: "close_box".into(),
                variation: 0,
                variation_name: "0".into(),
                seed: i as u64,
                instruction: "close box".into(),
                action_mode: ActionMode::EePose,
                steps: 3,
                success: true,
            })
            .collect(),
    };
    serde_json::to_vec_pretty(&manifest).expect("a manifest serialises")
}

pub(super) fn steps(count: usize) -> Vec<u8> {
    let pose = [0.3, 0.0, 0.5, 0.0, 1.0, 0.0, 0.0];
    let mut out = Vec::new();
    for step in 0..count {
        let state = RobotState {
            joints: [0.0, -0.78, 0.0, -2.35, 0.0, 1.57, 0.78],
            joint_velocities: [0.0; 7],
            joint_command: [0.0, -0.78, 0.0, -2.35, 0.0, 1.57, 0.78],
            tcp_pose: pose,
            tcp_command: pose,
            gripper_opening: 0.08,
            gripper_open: true,
        };
        let mut ee_pose = pose.to_vec();
        ee_pose[2] -= 0.02 * step as f64;
        ee_pose.push(1.0);
        let line = DemoStep {
            step,
            time: 0.05 * step as f64,
            state,
            action: ee_pose.clone(),
            joint_velocity: vec![0.01; 8],
            joint_position: vec![0.1; 8],
            joint_position_delta: vec![0.001; 8],
            ee_delta: vec![0.0, 0.0, -0.02, 0.0, 0.0, 0.0, 1.0],
            ee_pose,
            keyframe: step + 1 == count,
            success: step + 1 == count,
        };
        out.extend(serde_json::to_vec(&line).expect("a step serialises"));
        out.push(b'\n');
    }
    out
}

/// A dataset in `scratch/data` with two episodes, `manifest` and the first episode's `steps`
/// as given; the read is training's own (`mind::read_demonstrations`).
fn read(scratch: &Scratch, manifest: &[u8], first_steps: &[u8]) -> Result<(), String> {
    scratch.write("data/manifest.json", manifest);
    scratch.write("data/close_box-e000/steps.jsonl", first_steps);
    mind::read_demonstrations(&[scratch.path("data")], true)
        .map(|_| ())
        .map_err(|e| e.to_string())
}

fn prepared() -> (Scratch, PathBuf) {
    let scratch = Scratch::new();
    scratch.write("data/close_box-e001/steps.jsonl", &steps(3));
    let dir = scratch.path("data");
    (scratch, dir)
}

fn manifest_target() -> Target {
    let (scratch, dir) = prepared();
    let first = steps(3);
    Target {
        name: &"demo_manifest",
        reads: "a dataset's `manifest.json` (`harness train --data`)",
        seeds: vec![manifest(2), manifest(1)],
        decode: Box::new(move |bytes| read(&scratch, bytes, &first)),
        names_input: Box::new(move |m| mentions(m, &dir)),
    }
}

fn steps_target() -> Target {
    let (scratch, dir) = prepared();
    let fixed = manifest(2);
    Target {
        name: &"demo_steps",
        reads: "an episode's `steps.jsonl` (`harness train --data`)",
        seeds: vec![steps(3), steps(1)],
        decode: Box::new(move |bytes| read(&scratch, &fixed, bytes)),
        names_input: Box::new(move |m| mentions(m, &dir)),
    }
}

pub(super) fn targets() -> Vec<Target> {
    vec![manifest_target(), steps_target()]
}
