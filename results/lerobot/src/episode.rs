//! One demonstration read from a `harness-demos/1` folder, as the rows of a LeRobot dataset.

use std::path::Path;

use policy::demos::{read_steps, DemoEpisode};
use policy::{ActionMode, RobotState};

use crate::{input_error, Error};

pub struct Frames {
    pub state: Vec<Vec<f32>>,
    pub tcp: Vec<Vec<f32>>,
    pub action: Vec<Vec<f32>>,
    /// Per camera, per frame: the PNG file's bytes and its decoded RGB.
    pub images: Vec<Vec<Image>>,
}

pub struct Image {
    pub png: Vec<u8>,
    pub rgb: Vec<u8>,
}

impl Frames {
    pub fn len(&self) -> usize {
        self.state.len()
    }
}

pub fn state_values(state: &RobotState) -> Vec<f32> {
    state
        .joints
        .iter()
        .chain([&state.gripper_opening])
        .map(|&v| v as f32)
        .collect()
}

/// Reads an episode's steps and frames; `mode` picks the action column.
pub fn read(
    dataset: &Path,
    episode: &DemoEpisode,
    cameras: &[String],
    image_size: u32,
    mode: ActionMode,
) -> Result<Frames, Error> {
    let dir = dataset.join(&episode.dir);
    let steps = read_steps(&dir).map_err(Error::Input)?;
    if steps.is_empty() {
        return Err(input_error(&dir.join("steps.jsonl"), "no steps"));
    }
    let mut frames = Frames {
        state: Vec::with_capacity(steps.len()),
        tcp: Vec::with_capacity(steps.len()),
        action: Vec::with_capacity(steps.len()),
        images: cameras.iter().map(|_| Vec::new()).collect(),
    };
    for step in &steps {
        frames.state.push(state_values(&step.state));
        frames
            .tcp
            .push(step.state.tcp_pose.iter().map(|&v| v as f32).collect());
        let action = step.action_in(mode);
        if action.len() != mode.dim() {
            return Err(input_error(
                &dir.join("steps.jsonl"),
                format!(
                    "step {} has {} values in {}, expected {}",
                    step.step,
                    action.len(),
                    mode.name(),
                    mode.dim()
                ),
            ));
        }
        frames
            .action
            .push(action.iter().map(|&v| v as f32).collect());
        for (c, camera) in cameras.iter().enumerate() {
            let path = dir.join(camera).join(format!("{:06}.png", step.step));
            let png = std::fs::read(&path).map_err(|e| input_error(&path, e))?;
            let (w, h, rgb) = results::png::read_rgb(&path).map_err(|e| input_error(&path, e))?;
            if (w, h) != (image_size, image_size) {
                return Err(input_error(
                    &path,
                    format!("{w}x{h}, the manifest says {image_size}x{image_size}"),
                ));
            }
            frames.images[c].push(Image { png, rgb });
        }
    }
    Ok(frames)
}
