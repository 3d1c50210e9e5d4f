//! The demonstration dataset format (`harness-demos/1`): `harness collect` writes it, `harness
//! train` reads it, an exporter converts it. One folder per episode, written as each finishes, so
//! that a dataset trains without being loaded into memory and a killed collection keeps every
//! finished episode.
//!
//! ```text
//! DIR/manifest.json                 format "harness-demos/1": settings and the finished episodes
//! DIR/<task>[-<variation>]-e<NNN>/
//!     episode.json                  task, variation, seed, instruction, action mode, steps, success
//!     steps.jsonl                   one JSON object per action: the robot state before it, the action
//!                                   as executed, its equivalent in every action mode, a keyframe flag
//!     <camera>/<step:06>.png        each camera's RGB frame before the action (128x128 by default)
//!     intermediate.jsonl            optional (`collect --intermediate-every N`): the robot state
//!                                   every N control periods during each action
//!     <camera>/<step:06>_<k:03>.png the frames of those moments (k counts within the action)
//! ```
//!
//! The intermediate moments are the dense part of RLBench's demonstrations that a keyframe
//! (`ee_pose`) dataset otherwise drops: ARM's and PerAct's keyframe augmentation trains on them,
//! labelled with the keyframe the arm was moving to.
//!
//! Actions in every mode are derived from the commanded joint and TCP targets before and after
//! each action: `joint_position` = the joint targets after, `joint_position_delta` = their change,
//! `joint_velocity` = the change over the action's duration, `ee_pose` = the commanded TCP pose
//! after, `ee_delta` = its translation and extrinsic roll/pitch/yaw change; all with the action's
//! gripper value. A step is a keyframe when the gripper command changes, the arm comes to rest
//! (every joint slower than 0.1 rad/s), or the episode ends (PerAct's heuristic); in `ee_pose`
//! every action is a keyframe.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use nalgebra::{Quaternion, UnitQuaternion};
use serde::{Deserialize, Serialize};

use crate::{ActionMode, Observation, RobotState};

pub const FORMAT: &str = "harness-demos/1";

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct DemoEpisode {
    /// The episode's folder, relative to the dataset.
    pub dir: String,
    pub task: String,
    pub variation: usize,
    pub variation_name: String,
    pub seed: u64,
    pub instruction: String,
    pub action_mode: ActionMode,
    pub steps: usize,
    pub success: bool,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Manifest {
    pub format: String,
    pub cameras: Vec<String>,
    pub image_size: u32,
    pub control_dt: f64,
    pub harness_version: String,
    /// Control periods between the intermediate moments saved during each `ee_pose` action (0:
    /// none).
    #[serde(default)]
    pub intermediate_every: usize,
    /// The renderer's appearance (`rlbench` or `legacy`); datasets from before it was recorded
    /// were rendered with the legacy look.
    #[serde(default = "legacy_appearance")]
    pub appearance: String,
    pub episodes: Vec<DemoEpisode>,
}

fn legacy_appearance() -> String {
    "legacy".to_string()
}

/// One line of `steps.jsonl`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct DemoStep {
    pub step: usize,
    pub time: f64,
    pub state: RobotState,
    /// The action as executed, in the episode's mode.
    pub action: Vec<f64>,
    pub joint_velocity: Vec<f64>,
    pub joint_position: Vec<f64>,
    pub joint_position_delta: Vec<f64>,
    pub ee_delta: Vec<f64>,
    pub ee_pose: Vec<f64>,
    pub keyframe: bool,
    /// The task's success conditions held after the action.
    pub success: bool,
}

impl DemoStep {
    /// The action in `mode`'s units.
    pub fn action_in(&self, mode: ActionMode) -> &[f64] {
        match mode {
            ActionMode::JointVelocity => &self.joint_velocity,
            ActionMode::JointPosition => &self.joint_position,
            ActionMode::JointPositionDelta => &self.joint_position_delta,
            ActionMode::EeDelta => &self.ee_delta,
            ActionMode::EePose => &self.ee_pose,
        }
    }
}

/// One line of `intermediate.jsonl`: a moment during action `step`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct IntermediateFrame {
    /// The action in progress.
    pub step: usize,
    /// The moment's number within the action (0, 1, ...), naming its frames.
    pub index: usize,
    pub time: f64,
    pub state: RobotState,
}

impl IntermediateFrame {
    /// The file of `camera`'s frame, relative to the episode's folder.
    pub fn frame_path(&self, camera: &str) -> PathBuf {
        Path::new(camera).join(format!("{:06}_{:03}.png", self.step, self.index))
    }
}

/// Writes one episode's folder while it runs (used by the rollout loop).
pub struct DemoWriter {
    dir: PathBuf,
    steps: BufWriter<File>,
    intermediate: Option<BufWriter<File>>,
    /// (action, moments written during it).
    intermediate_count: (usize, usize),
    mode: ActionMode,
    control_dt: f64,
    last_gripper: Option<bool>,
}

fn io(path: &Path, e: std::io::Error) -> String {
    format!("{}: {e}", path.display())
}

fn quaternion(pose: &[f64; 7]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(pose[3], pose[4], pose[5], pose[6]))
}

impl DemoWriter {
    pub fn create(
        dir: &Path,
        cameras: &[String],
        mode: ActionMode,
        control_dt: f64,
    ) -> Result<DemoWriter, String> {
        // The folder itself too: a demonstration without cameras has no image folders.
        std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
        for camera in cameras {
            let d = dir.join(camera);
            std::fs::create_dir_all(&d).map_err(|e| io(&d, e))?;
        }
        let path = dir.join("steps.jsonl");
        let file = File::create(&path).map_err(|e| io(&path, e))?;
        Ok(DemoWriter {
            dir: dir.to_path_buf(),
            steps: BufWriter::new(file),
            intermediate: None,
            intermediate_count: (0, 0),
            mode,
            control_dt,
            last_gripper: None,
        })
    }

    /// The observation before `action`, the robot after it, how many control periods it took.
    pub fn step(
        &mut self,
        observation: &Observation,
        action: &[f64],
        after: &RobotState,
        control_periods: usize,
        success: bool,
    ) -> Result<(), String> {
        for image in &observation.images {
            let path = self
                .dir
                .join(&image.camera)
                .join(format!("{:06}.png", observation.step));
            let png = results::png::rgb_png(image.width, image.height, &image.rgb)
                .map_err(|e| io(&path, e))?;
            std::fs::write(&path, png).map_err(|e| io(&path, e))?;
        }
        let before = &observation.state;
        let gripper = *action.last().unwrap_or(&1.0);
        let open = crate::action::gripper_open(gripper);
        let duration = (control_periods.max(1)) as f64 * self.control_dt;
        let delta: Vec<f64> = (0..7)
            .map(|i| after.joint_command[i] - before.joint_command[i])
            .collect();
        let with_gripper = |mut v: Vec<f64>| {
            v.push(gripper);
            v
        };
        let (b, a) = (&before.tcp_command, &after.tcp_command);
        let rotation = quaternion(a) * quaternion(b).inverse();
        let (roll, pitch, yaw) = rotation.euler_angles();
        let at_rest = after.joint_velocities.iter().all(|v| v.abs() < 0.1);
        let keyframe = self.mode == ActionMode::EePose
            || self.last_gripper.is_some_and(|g| g != open)
            || at_rest
            || success;
        self.last_gripper = Some(open);
        let step = DemoStep {
            step: observation.step,
            time: observation.time,
            state: before.clone(),
            action: action.to_vec(),
            joint_velocity: with_gripper(delta.iter().map(|d| d / duration).collect()),
            joint_position: with_gripper(after.joint_command.to_vec()),
            joint_position_delta: with_gripper(delta.clone()),
            ee_delta: with_gripper(vec![
                a[0] - b[0],
                a[1] - b[1],
                a[2] - b[2],
                roll,
                pitch,
                yaw,
            ]),
            ee_pose: with_gripper(a.to_vec()),
            keyframe,
            success,
        };
        let line = serde_json::to_string(&step).expect("a step serialises");
        writeln!(self.steps, "{line}").map_err(|e| io(&self.dir, e))
    }

    /// A moment during the action of `observation.step`: its frames and `intermediate.jsonl`.
    pub fn intermediate(&mut self, observation: &Observation) -> Result<(), String> {
        let (step, count) = &mut self.intermediate_count;
        if *step != observation.step {
            (*step, *count) = (observation.step, 0);
        }
        let frame = IntermediateFrame {
            step: observation.step,
            index: *count,
            time: observation.time,
            state: observation.state.clone(),
        };
        *count += 1;
        for image in &observation.images {
            let path = self.dir.join(frame.frame_path(&image.camera));
            let png = results::png::rgb_png(image.width, image.height, &image.rgb)
                .map_err(|e| io(&path, e))?;
            std::fs::write(&path, png).map_err(|e| io(&path, e))?;
        }
        if self.intermediate.is_none() {
            let path = self.dir.join(INTERMEDIATE_FILE);
            let file = File::create(&path).map_err(|e| io(&path, e))?;
            self.intermediate = Some(BufWriter::new(file));
        }
        let line = serde_json::to_string(&frame).expect("a moment serialises");
        let out = self.intermediate.as_mut().expect("opened above");
        writeln!(out, "{line}").map_err(|e| io(&self.dir, e))
    }

    pub fn finish(mut self) -> Result<(), String> {
        if let Some(out) = self.intermediate.as_mut() {
            out.flush().map_err(|e| io(&self.dir, e))?;
        }
        self.steps.flush().map_err(|e| io(&self.dir, e))
    }
}

/// Reads a dataset's manifest.
pub fn read_manifest(dir: &Path) -> Result<Manifest, String> {
    let path = dir.join("manifest.json");
    let text = std::fs::read_to_string(&path).map_err(|e| {
        format!(
            "{}: {e} (a dataset is a folder `harness collect` wrote)",
            path.display()
        )
    })?;
    let manifest: Manifest =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    if manifest.format != FORMAT {
        return Err(format!(
            "{}: format {:?}, expected {FORMAT:?}",
            path.display(),
            manifest.format
        ));
    }
    Ok(manifest)
}

/// Reads an episode's steps.
pub fn read_steps(dir: &Path) -> Result<Vec<DemoStep>, String> {
    let path = dir.join("steps.jsonl");
    let text = std::fs::read_to_string(&path).map_err(|e| io(&path, e))?;
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .enumerate()
        .map(|(i, l)| {
            serde_json::from_str(l).map_err(|e| format!("{} line {}: {e}", path.display(), i + 1))
        })
        .collect()
}

pub const INTERMEDIATE_FILE: &str = "intermediate.jsonl";

/// Reads an episode's intermediate moments (none when it was collected without them).
pub fn read_intermediate(dir: &Path) -> Result<Vec<IntermediateFrame>, String> {
    let path = dir.join(INTERMEDIATE_FILE);
    let text = match std::fs::read_to_string(&path) {
        Ok(text) => text,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(io(&path, e)),
    };
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .enumerate()
        .map(|(i, l)| {
            serde_json::from_str(l).map_err(|e| format!("{} line {}: {e}", path.display(), i + 1))
        })
        .collect()
}

/// Writes a dataset's manifest atomically (a kill leaves the previous one whole).
pub fn write_manifest(dir: &Path, manifest: &Manifest) -> Result<(), std::io::Error> {
    let path = dir.join("manifest.json");
    let partial = dir.join("manifest.json.partial");
    let json = serde_json::to_string_pretty(manifest).expect("a manifest serialises");
    std::fs::write(&partial, json + "\n").and_then(|_| std::fs::rename(&partial, &path))
}
