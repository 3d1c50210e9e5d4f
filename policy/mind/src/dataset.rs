//! The training data behind `harness train`: demonstrations read from `harness collect` folders,
//! the model's action representation and its q01/q99 bounds, image augmentation, the frozen
//! autoencoder's latent cache, and batches drawn from all of it.
//!
//! A sample is a recorded moment and the actions that follow it. In `ee_pose` datasets collected
//! with intermediate moments, those moments are samples too, labelled with the keyframe the arm
//! was moving to (ARM's and PerAct's keyframe augmentation).

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::rc::Rc;

use burn::module::Module;
use burn::tensor::{Device, Tensor};
use policy::demos::{read_intermediate, read_manifest, read_steps, DemoStep, IntermediateFrame};
use policy::ActionMode;
use rayon::prelude::*;
use robots::random::{index, uniform, ChaCha8Rng, SeedableRng};

use crate::config::{ActionSpace, MindConfig, RotationEncoding};
use crate::layers::from_vec;
use crate::model::{condition_features, Mind};
use crate::train::Batch;
use crate::training::TrainError;

pub(crate) struct Episode {
    pub dir: PathBuf,
    pub instruction: String,
    pub steps: Vec<DemoStep>,
    /// Moments during the actions, each with the index in `steps` of the action in progress.
    pub moments: Vec<(usize, IntermediateFrame)>,
}

/// One observation of the data: the frame and state before action `step` of `episode`, or
/// moment `intermediate` during it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) struct Moment {
    pub episode: usize,
    pub step: usize,
    pub intermediate: Option<usize>,
}

/// The actions as the model represents them: `ee_pose` with `rotation` instead of a quaternion.
pub(crate) fn model_action(
    step: &DemoStep,
    mode: ActionMode,
    rotation: RotationEncoding,
) -> Vec<f64> {
    ActionSpace::model_values(mode, rotation, step.action_in(mode))
}

fn quantile(values: &mut [f64], q: f64) -> f64 {
    values.sort_by(f64::total_cmp);
    values[((values.len() - 1) as f64 * q).round() as usize]
}

/// OpenVLA's bounds: q01 and q99 per dimension; the gripper keeps 0..1.
pub(crate) fn action_space(
    episodes: &[Episode],
    mode: ActionMode,
    rotation: RotationEncoding,
) -> ActionSpace {
    let rotation = if mode == ActionMode::EePose {
        rotation
    } else {
        RotationEncoding::Euler
    };
    let rows: Vec<Vec<f64>> = episodes
        .iter()
        .flat_map(|e| e.steps.iter().map(|s| model_action(s, mode, rotation)))
        .collect();
    let dim = rows[0].len();
    let (mut low, mut high) = (Vec::new(), Vec::new());
    for d in 0..dim {
        if d == dim - 1 {
            low.push(0.0);
            high.push(1.0);
            continue;
        }
        let mut column: Vec<f64> = rows.iter().map(|r| r[d]).collect();
        let (lo, hi) = (quantile(&mut column, 0.01), quantile(&mut column, 0.99));
        let pad = if hi - lo < 1e-6 { 1e-3 } else { 0.0 };
        low.push(lo - pad);
        high.push(hi + pad);
    }
    ActionSpace {
        mode,
        low,
        high,
        rotation,
    }
}

/// The episodes of `dirs` (one action mode), that mode and the frames' side. `intermediate`:
/// read the moments during actions where the data has them. Every error names the file at fault.
pub(crate) fn load_data(
    dirs: &[PathBuf],
    intermediate: bool,
) -> Result<(Vec<Episode>, ActionMode, usize), TrainError> {
    let mut episodes = Vec::new();
    let mut mode = None;
    let mut image_size = 0;
    for dir in dirs {
        let manifest = read_manifest(dir).map_err(|e| TrainError::Input(format!("--data: {e}")))?;
        image_size = manifest.image_size as usize;
        if !(1..=2048).contains(&image_size) {
            return Err(TrainError::Input(format!(
                "--data {}: manifest.json has image_size {image_size}, outside 1..=2048",
                dir.display()
            )));
        }
        if !manifest.cameras.iter().any(|c| c == "front") {
            return Err(TrainError::Input(format!(
                "--data {}: MinD trains on the front camera, which it lacks",
                dir.display()
            )));
        }
        for e in manifest.episodes {
            if *mode.get_or_insert(e.action_mode) != e.action_mode {
                return Err(TrainError::Input(format!(
                    "--data: {} is in {}, others in {}; a model predicts one action mode (train \
                     RLBench's ee_pose and the real tasks' ee_delta data apart)",
                    e.dir,
                    e.action_mode.name(),
                    mode.expect("set").name()
                )));
            }
            // An episode folder is a name inside the dataset, never a path out of it.
            let inside = Path::new(&e.dir)
                .components()
                .all(|c| matches!(c, std::path::Component::Normal(_)));
            if e.dir.is_empty() || !inside {
                return Err(TrainError::Input(format!(
                    "--data {}: manifest.json names the episode folder {:?}, which is not a \
                     folder inside the dataset",
                    dir.display(),
                    e.dir
                )));
            }
            let path = dir.join(&e.dir);
            let steps = read_steps(&path).map_err(|e| TrainError::Input(format!("--data: {e}")))?;
            // What training indexes: every step's action in the mode, with that mode's size.
            if let Some((line, step)) = steps
                .iter()
                .enumerate()
                .find(|(_, s)| s.action_in(e.action_mode).len() != e.action_mode.dim())
            {
                return Err(TrainError::Input(format!(
                    "--data: {} line {}: its {} action has {} values, the mode takes {}",
                    path.join("steps.jsonl").display(),
                    line + 1,
                    e.action_mode.name(),
                    step.action_in(e.action_mode).len(),
                    e.action_mode.dim()
                )));
            }
            let moments = if intermediate {
                read_intermediate(&path).map_err(|e| TrainError::Input(format!("--data: {e}")))?
            } else {
                Vec::new()
            };
            let moments = moments
                .into_iter()
                .filter_map(|m| Some((steps.iter().position(|s| s.step == m.step)?, m)))
                .collect();
            if !steps.is_empty() {
                episodes.push(Episode {
                    dir: path,
                    instruction: e.instruction,
                    steps,
                    moments,
                });
            }
        }
    }
    let named = || {
        dirs.iter()
            .map(|d| d.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mode = mode.ok_or_else(|| {
        TrainError::Input(format!(
            "--data {}: manifest.json lists no episodes",
            named()
        ))
    })?;
    if episodes.is_empty() {
        return Err(TrainError::Input(format!(
            "--data {}: no episode has a step",
            named()
        )));
    }
    Ok((episodes, mode, image_size))
}

/// What `harness train --data` reads of `dirs` before training: the number of episodes and of
/// steps, the action mode and the frames' side (the same checks and errors as training's own).
pub fn read_demonstrations(
    dirs: &[PathBuf],
    intermediate: bool,
) -> Result<(usize, usize, ActionMode, usize), TrainError> {
    let (episodes, mode, side) = load_data(dirs, intermediate)?;
    let steps = episodes.iter().map(|e| e.steps.len()).sum();
    Ok((episodes.len(), steps, mode, side))
}

/// Every observation of `episodes`: their steps, then (where kept) their intermediate moments.
pub(crate) fn all_moments(episodes: &[Episode]) -> Vec<Moment> {
    let mut all = Vec::new();
    for (e, episode) in episodes.iter().enumerate() {
        all.extend((0..episode.steps.len()).map(|t| Moment {
            episode: e,
            step: t,
            intermediate: None,
        }));
        all.extend(
            episode
                .moments
                .iter()
                .enumerate()
                .map(|(i, (t, _))| Moment {
                    episode: e,
                    step: *t,
                    intermediate: Some(i),
                }),
        );
    }
    all
}

/// DrQ's random shift (the image moved by up to `shift` pixels, edges repeated) and a brightness
/// and contrast jitter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Augmentation {
    pub dx: i64,
    pub dy: i64,
    pub gain: f64,
    pub bias: f64,
}

impl Augmentation {
    pub const NONE: Augmentation = Augmentation {
        dx: 0,
        dy: 0,
        gain: 1.0,
        bias: 0.0,
    };

    pub fn draw(rng: &mut ChaCha8Rng, shift: usize) -> Augmentation {
        let mut offset = || index(rng, 2 * shift + 1) as i64 - shift as i64;
        let (dx, dy) = (offset(), offset());
        Augmentation {
            dx,
            dy,
            gain: uniform(rng, 0.8, 1.2),
            bias: uniform(rng, -0.1, 0.1),
        }
    }

    /// A frame of `side` pixels as [3, S, S] values in [-1, 1].
    pub fn apply(&self, rgb: &[u8], side: usize) -> Vec<f32> {
        let mut out = vec![0f32; 3 * side * side];
        let source = |v: usize, d: i64| (v as i64 + d).clamp(0, side as i64 - 1) as usize;
        for y in 0..side {
            let sy = source(y, self.dy);
            for x in 0..side {
                let sx = source(x, self.dx);
                for c in 0..3 {
                    let v = rgb[(sy * side + sx) * 3 + c] as f64 / 255.0;
                    let v = ((v - 0.5) * self.gain + 0.5 + self.bias).clamp(0.0, 1.0);
                    out[c * side * side + y * side + x] = (2.0 * v - 1.0) as f32;
                }
            }
        }
        out
    }
}

/// What a batch's clips are made of.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum ClipSource {
    /// The frozen autoencoder's cached latents.
    Latents,
    /// Augmented frames, for an autoencoder that trains with the rest.
    Frames,
}

pub(crate) struct Sampler<'a> {
    pub episodes: &'a [Episode],
    /// The observations samples start from.
    pub samples: Vec<Moment>,
    /// The model's config: its action space, and what its condition reads.
    pub config: MindConfig,
    pub chunk: usize,
    pub frames: usize,
    pub stride: usize,
    pub side: usize,
    /// The random shift's reach (px).
    pub shift: usize,
    pub cache: HashMap<PathBuf, Rc<Vec<u8>>>,
    /// Frozen-autoencoder latents [C, h, w] of every moment's front frame, per augmented variant.
    pub latents: HashMap<(Moment, usize), Vec<f32>>,
    /// Variants per frame in the latent cache: 0 is the frame as it is, the others augmented.
    pub latent_variants: usize,
    pub latent_shape: [usize; 3],
}

impl Sampler<'_> {
    pub(crate) fn frame_path(&self, moment: Moment) -> PathBuf {
        let episode = &self.episodes[moment.episode];
        match moment.intermediate {
            Some(i) => episode.dir.join(episode.moments[i].1.frame_path("front")),
            None => episode
                .dir
                .join("front")
                .join(format!("{:06}.png", episode.steps[moment.step].step)),
        }
    }

    /// A front frame's RGB bytes, shared with the cache rather than copied.
    fn frame(&mut self, moment: Moment) -> Result<Rc<Vec<u8>>, TrainError> {
        let path = self.frame_path(moment);
        if let Some(rgb) = self.cache.get(&path) {
            return Ok(Rc::clone(rgb));
        }
        let (w, h, rgb) = results::png::read_rgb(&path)
            .map_err(|e| TrainError::Input(format!("{}: {e}", path.display())))?;
        if w as usize != self.side || h as usize != self.side {
            return Err(TrainError::Input(format!(
                "{}: {w}x{h}, expected {}px",
                path.display(),
                self.side
            )));
        }
        let rgb = Rc::new(rgb);
        // Small datasets stay in memory (20,000 frames of 128 px: about 1 GB); larger ones are
        // read as needed.
        if self.cache.len() < 20_000 {
            self.cache.insert(path, Rc::clone(&rgb));
        }
        Ok(rgb)
    }

    /// The observation `k` frames into `start`'s clip: the start itself, then the steps that
    /// follow it `stride` apart (the last repeated past the end).
    fn clip_frame(&self, start: Moment, k: usize) -> Moment {
        if k == 0 {
            return start;
        }
        let steps = self.episodes[start.episode].steps.len();
        Moment {
            episode: start.episode,
            step: (start.step + k * self.stride).min(steps - 1),
            intermediate: None,
        }
    }

    /// Augmented single frames, random `window`-pixel crops of them [N, 3, window, window] (stage
    /// one: the autoencoder is convolutional, so crops train it at a fraction of the cost).
    pub fn frames(
        &mut self,
        count: usize,
        window: usize,
        rng: &mut ChaCha8Rng,
        device: &Device,
    ) -> Result<Tensor<4>, TrainError> {
        let side = self.side;
        let window = window.min(side);
        let mut pixels = Vec::with_capacity(count * 3 * window * window);
        for _ in 0..count {
            let moment = self.samples[index(rng, self.samples.len())];
            let augmentation = Augmentation::draw(rng, self.shift);
            let rgb = self.frame(moment)?;
            let full = augmentation.apply(&rgb, side);
            let (wx, wy) = (index(rng, side - window + 1), index(rng, side - window + 1));
            for c in 0..3 {
                for y in wy..wy + window {
                    let row = c * side * side + y * side;
                    pixels.extend_from_slice(&full[row + wx..row + wx + window]);
                }
            }
        }
        Ok(from_vec(pixels, [count, 3, window, window], device))
    }

    /// Encodes every front frame once per variant with the (now frozen) autoencoder's mean.
    /// Variant v > 0 of an episode is one augmentation drawn from (seed, episode, v), the same for
    /// all its frames, so that a clip moves as one.
    pub fn cache_latents(&mut self, mind: &Mind, seed: u64) -> Result<(), TrainError> {
        let side = self.side;
        let all = self.samples.clone();
        // Inference only: off the autodiff graph.
        let autoencoder = mind.net.autoencoder.valid();
        let plain = mind.device.clone().without_autodiff();
        let keys = crate::latent_cache::cache_keys(&all, self.latent_variants);
        for wave in keys.chunks(ENCODE_GROUP * ENCODE_WAVE) {
            // Frames are read and augmented here (the frame cache is not shared across threads),
            // a wave at a time so that a large dataset's pixels are never all in memory at once.
            let mut groups = Vec::new();
            for group in wave.chunks(ENCODE_GROUP) {
                let mut pixels = Vec::with_capacity(group.len() * 3 * side * side);
                for &(moment, variant) in group {
                    let rgb = self.frame(moment)?;
                    pixels.extend(
                        variant_augmentation(seed, moment.episode, variant, self.shift)
                            .apply(&rgb, side),
                    );
                }
                groups.push((group, pixels));
            }
            // Groups are encoded as tasks on rayon's pool, flex's own: a single group's
            // convolutions alone leave part of the cores idle.
            let encoded: Vec<([usize; 4], Vec<f32>)> = groups
                .into_par_iter()
                .map(|(group, pixels)| {
                    let images = from_vec(pixels, [group.len(), 3, side, side], &plain);
                    let latents = autoencoder.encode(images);
                    (latents.dims(), crate::layers::to_vec(latents))
                })
                .collect();
            for (group, ([_, c, h, w], values)) in wave.chunks(ENCODE_GROUP).zip(encoded) {
                self.latent_shape = [c, h, w];
                let size = c * h * w;
                for (i, key) in group.iter().enumerate() {
                    self.latents
                        .insert(*key, values[i * size..(i + 1) * size].to_vec());
                }
            }
        }
        Ok(())
    }

    /// `source`: what the clips are made of; `None` leaves them out (the action-only model never
    /// sees them).
    pub fn batch(
        &mut self,
        size: usize,
        source: Option<ClipSource>,
        rng: &mut ChaCha8Rng,
        device: &Device,
    ) -> Result<Batch, TrainError> {
        let (side, frames, chunk) = (self.side, self.frames, self.chunk);
        let space = self.config.actions.clone();
        let dim = space.dim();
        let (mut pixels, mut states, mut actions, mut instructions) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut condition_dim = 0;
        for _ in 0..size {
            let start = self.samples[index(rng, self.samples.len())];
            let augmentation = Augmentation::draw(rng, self.shift);
            let variant = index(rng, self.latent_variants.max(1));
            for k in 0..frames * usize::from(source.is_some()) {
                let moment = self.clip_frame(start, k);
                if source == Some(ClipSource::Latents) {
                    pixels.extend(self.latents[&(moment, variant)].iter().copied());
                } else {
                    let rgb = self.frame(moment)?;
                    pixels.extend(augmentation.apply(&rgb, side));
                }
            }
            let episode = &self.episodes[start.episode];
            let state = match start.intermediate {
                Some(i) => &episode.moments[i].1.state,
                None => &episode.steps[start.step].state,
            };
            let (mode, rotation) = (space.mode, space.rotation);
            // The policy's last action before this moment: the previous recorded step (during a
            // motion, too, since the policy plans only when an action has finished).
            let previous = start
                .step
                .checked_sub(1)
                .map(|p| episode.steps[p].action_in(mode));
            let condition = condition_features(&self.config, state, previous);
            condition_dim = condition.len();
            states.extend(condition);
            for k in 0..chunk {
                let action = match episode.steps.get(start.step + k) {
                    Some(s) => model_action(s, mode, rotation),
                    // Past the end: hold still (zero deltas, the last pose or targets).
                    None => {
                        let last = episode.steps.last().expect("non-empty");
                        let mut last = model_action(last, mode, rotation);
                        if matches!(
                            mode,
                            ActionMode::EeDelta
                                | ActionMode::JointPositionDelta
                                | ActionMode::JointVelocity
                        ) {
                            let n = last.len() - 1;
                            last[..n].iter_mut().for_each(|v| *v = 0.0);
                        }
                        last
                    }
                };
                actions.extend(space.normalise(&action));
            }
            instructions.push(episode.instruction.clone());
        }
        let [c, h, w] = self.latent_shape;
        let (frames_tensor, latents) = match source {
            // [B, T, C, h, w] -> [B, C, T, h, w]
            Some(ClipSource::Latents) => {
                let clips: Tensor<5> = from_vec(pixels, [size, frames, c, h, w], device);
                (None, Some(clips.swap_dims(1, 2)))
            }
            Some(ClipSource::Frames) => (
                Some(from_vec(pixels, [size, frames, 3, side, side], device)),
                None,
            ),
            None => (None, None),
        };
        Ok(Batch {
            frames: frames_tensor,
            latents,
            instructions,
            states: from_vec(states, [size, condition_dim], device),
            actions: from_vec(actions, [size, chunk, dim], device),
        })
    }
}

/// Frames per call of the encoder when the latent cache is filled, and groups encoded at once
/// (measured on 2 cores, 956 frames: one group of 32 at a time 55-64 s; four of 16 30 s, two of
/// 32 31 s). Constants, not the core count, so that the cache is the same on every machine.
const ENCODE_GROUP: usize = 16;
const ENCODE_WAVE: usize = 4;

/// Variant `variant` of `episode`'s frames in the latent cache (0: unaugmented).
fn variant_augmentation(seed: u64, episode: usize, variant: usize, shift: usize) -> Augmentation {
    if variant == 0 {
        return Augmentation::NONE;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(
        seed ^ 0x5eed_1a7e_u64.wrapping_mul(episode as u64 + 1) ^ ((variant as u64) << 48),
    );
    Augmentation::draw(&mut rng, shift)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_shift_moves_the_image_and_repeats_its_edge() {
        let side = 4;
        // Red channel = x * 10 + y.
        let rgb: Vec<u8> = (0..side * side)
            .flat_map(|i| [((i % side) * 10 + i / side) as u8, 0, 0])
            .collect();
        let shifted = Augmentation {
            dx: 1,
            dy: -1,
            ..Augmentation::NONE
        }
        .apply(&rgb, side);
        let red = |x: usize, y: usize| ((shifted[y * side + x] + 1.0) / 2.0 * 255.0).round() as u8;
        assert_eq!(red(0, 1), 10); // from (1, 0)
        assert_eq!(red(3, 0), 30); // x clamped at 3, y clamped at 0
        assert_eq!(red(2, 3), 32);
        assert_eq!(Augmentation::NONE.apply(&rgb, side).len(), 3 * side * side);
    }

    #[test]
    fn shifts_stay_within_reach_and_take_every_offset() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let offsets: std::collections::BTreeSet<i64> = (0..400)
            .map(|_| Augmentation::draw(&mut rng, 4))
            .flat_map(|a| [a.dx, a.dy])
            .collect();
        assert_eq!(offsets, (-4..=4).collect());
    }

    #[test]
    fn variants_are_fixed_per_episode_and_the_first_is_the_frame_itself() {
        assert_eq!(variant_augmentation(1, 2, 0, 4), Augmentation::NONE);
        assert_eq!(
            variant_augmentation(1, 2, 3, 4),
            variant_augmentation(1, 2, 3, 4)
        );
        assert_ne!(
            variant_augmentation(1, 2, 3, 4),
            variant_augmentation(1, 5, 3, 4)
        );
    }
}
