//! MinD as a [`Policy`]: the paper's dual system. The slow LoDiff-Visual refreshes its latent at
//! most every `lodiff.refresh_every` control steps; the fast HiDiff-Policy plans a chunk from the
//! latest latent and the current state, and its first `hidiff.execute_steps` actions run open-loop.
//! Both run in the control thread, so an episode stays a pure function of its seed; the latent's
//! age at each action is recorded. Interventions (the paper's Appendix F) act between the stages.

use std::collections::VecDeque;
use std::fmt::Write;
use std::path::Path;
use std::time::Instant;

use burn::tensor::{Device, Tensor};
use robots::random::{ChaCha8Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use super::config::{MindConfig, STATE_DIM};
use super::device::MindDevice;
use super::layers::to_vec;
use super::model::{state_features, Latent, Mind, MindError};
use super::text::TextFeatures;
use policy::action::ActionMode;
use policy::observation::{Observation, RobotState};
use policy::policy::{EpisodeStart, Policy, PolicyError};
use results::latents::FeatureLog;

/// A causal intervention (Appendix F), one per run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Intervention {
    /// Visual perturbation: LoDiff's output latent is replaced by Gaussian noise.
    LodiffNoise,
    /// Latent masking: DiffMatcher's tokens z_t are zeroed.
    MaskLatent,
    /// Random latent injection: HiDiff is conditioned on Gaussian tokens instead of z_t.
    RandomLatent,
    /// Frozen LoDiff (no imagination): the latent of the first step is kept all episode.
    FreezeLodiff,
    /// Swapped instruction: the networks read this text instead of the task's.
    SwapInstruction(String),
}

impl Intervention {
    pub const NAMES: [&str; 5] = [
        "lodiff-noise",
        "mask-latent",
        "random-latent",
        "freeze-lodiff",
        "swap-instruction=TEXT",
    ];

    /// Parses `lodiff-noise`, `mask-latent`, `random-latent`, `freeze-lodiff` or
    /// `swap-instruction=TEXT`.
    pub fn parse(text: &str) -> Result<Intervention, String> {
        match text {
            "lodiff-noise" => Ok(Intervention::LodiffNoise),
            "mask-latent" => Ok(Intervention::MaskLatent),
            "random-latent" => Ok(Intervention::RandomLatent),
            "freeze-lodiff" => Ok(Intervention::FreezeLodiff),
            _ => match text.strip_prefix("swap-instruction=") {
                Some(instruction) => Ok(Intervention::SwapInstruction(instruction.to_string())),
                None => Err(format!(
                    "unknown intervention {text:?}; expected one of {}",
                    Intervention::NAMES.join(", ")
                )),
            },
        }
    }

    pub fn label(&self) -> String {
        match self {
            Intervention::LodiffNoise => "lodiff-noise".into(),
            Intervention::MaskLatent => "mask-latent".into(),
            Intervention::RandomLatent => "random-latent".into(),
            Intervention::FreezeLodiff => "freeze-lodiff".into(),
            Intervention::SwapInstruction(text) => format!("swap-instruction={text}"),
        }
    }
}

/// Where the weights come from.
#[derive(Debug, Clone, PartialEq)]
pub enum Weights {
    Checkpoint(std::path::PathBuf),
    /// `--random-init`: a preset with weights drawn from the seed.
    RandomInit {
        preset: String,
        seed: u64,
    },
}

/// Wall time and calls per stage over an episode.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct StageTimes {
    pub lodiff_calls: usize,
    pub lodiff_s: f64,
    /// DiffMatcher's calls (each LoDiff call's, or the current frame's in an action-only model)
    /// and their time, the frame's encoding included where no LoDiff ran.
    pub matcher_calls: usize,
    pub matcher_s: f64,
    pub hidiff_calls: usize,
    pub hidiff_s: f64,
    pub actions: usize,
    pub latent_age_sum: usize,
    pub latent_age_max: usize,
}

struct Episode {
    rng: ChaCha8Rng,
    text: TextFeatures,
    /// The tokens z_t HiDiff reads and the step they were made at.
    tokens: Option<(Tensor<3>, usize)>,
    queue: VecDeque<Vec<f64>>,
    /// The last action returned, for a model conditioned on it.
    previous: Option<Vec<f64>>,
    times: StageTimes,
    /// `--record latents`: the features of each HiDiff call, and LoDiff's latent of the current
    /// tokens (its values, shape and step; none in an action-only model).
    features: Option<FeatureLog>,
    latent: Option<RecordedLatent>,
}

struct RecordedLatent {
    values: Vec<f32>,
    shape: [usize; 4],
    step: usize,
    /// Decoded `[T, H, W, 3]` frames and their shape, with `--record latents,frames`.
    frames: Option<(Vec<u8>, [usize; 3])>,
}

/// What `--record latents` keeps: nothing, the features, or the features and decoded frames.
#[derive(Debug, Clone, Copy, PartialEq)]
enum FeatureRecording {
    Off,
    Features,
    WithFrames,
}

pub struct MindPolicy {
    weights: Weights,
    device: Device,
    /// Loaded models by action mode (a checkpoint has one; random init builds one per mode).
    models: Vec<Mind>,
    intervention: Option<Intervention>,
    label: String,
    episode: Option<Episode>,
    active: usize,
    recording: FeatureRecording,
}

impl MindPolicy {
    pub fn new(
        weights: Weights,
        intervention: Option<Intervention>,
        device: MindDevice,
    ) -> Result<MindPolicy, MindError> {
        let burn_device = device.open()?;
        let models = match &weights {
            Weights::Checkpoint(dir) => Mind::load_all_on(dir, &burn_device)?,
            Weights::RandomInit { preset, .. } => {
                if MindConfig::preset(preset, ActionMode::EeDelta).is_none() {
                    return Err(MindError::Config(format!(
                        "unknown preset {preset:?}; expected one of {}",
                        super::config::PRESETS.join(", ")
                    )));
                }
                Vec::new()
            }
        };
        let mut label = match &weights {
            Weights::Checkpoint(_) => format!("mind-{}", models[0].config.name),
            Weights::RandomInit { preset, .. } => format!("mind-{preset} (random init)"),
        };
        if let Some(intervention) = &intervention {
            write!(label, " [{}]", intervention.label()).expect("string write");
        }
        Ok(MindPolicy {
            weights,
            device: burn_device,
            models,
            intervention,
            label,
            episode: None,
            active: 0,
            recording: FeatureRecording::Off,
        })
    }

    pub fn model(&self) -> Option<&Mind> {
        self.models.get(self.active)
    }

    /// The action modes of the loaded checkpoint's models (none for random weights, which are
    /// built for whatever mode an episode asks).
    pub fn checkpoint_modes(&self) -> Vec<ActionMode> {
        match self.weights {
            Weights::Checkpoint(_) => self.models.iter().map(|m| m.config.actions.mode).collect(),
            Weights::RandomInit { .. } => Vec::new(),
        }
    }

    /// The stage timings of the episode so far.
    pub fn times(&self) -> Option<&StageTimes> {
        self.episode.as_ref().map(|e| &e.times)
    }

    fn select_model(&mut self, mode: ActionMode) -> Result<(), PolicyError> {
        if let Some(i) = self
            .models
            .iter()
            .position(|m| m.config.actions.mode == mode)
        {
            self.active = i;
            return Ok(());
        }
        match &self.weights {
            Weights::Checkpoint(dir) => {
                let modes: Vec<&str> = self
                    .models
                    .iter()
                    .map(|m| m.config.actions.mode.name())
                    .collect();
                Err(PolicyError::Unsupported(format!(
                    "the MinD checkpoint {} predicts {} actions, not {}; run with --action-mode {}",
                    dir.display(),
                    modes.join(" and "),
                    mode.name(),
                    modes[0]
                )))
            }
            Weights::RandomInit { preset, seed } => {
                let config = MindConfig::preset(preset, mode).expect("checked in new");
                let mind = Mind::random_init_on(config, *seed, self.device.clone())
                    .map_err(|e| PolicyError::Failed(e.to_string()))?;
                self.models.push(mind);
                self.active = self.models.len() - 1;
                Ok(())
            }
        }
    }

    fn refresh_latent(&mut self, observation: &Observation) -> Result<(), PolicyError> {
        let mind = &self.models[self.active];
        let episode = self.episode.as_mut().expect("reset before act");
        // An action-only checkpoint from before `observation_tokens` reads no image.
        if !mind.reads_images() {
            episode.tokens = Some((mind.blank_video_tokens(), observation.step));
            return Ok(());
        }
        let camera = &mind.config.camera;
        let image = observation
            .images
            .iter()
            .find(|i| &i.camera == camera)
            .ok_or_else(|| {
                PolicyError::Failed(format!(
                    "MinD reads the {camera} camera, which this run does not render; add it to --cameras"
                ))
            })?;
        let started = Instant::now();
        let first = mind
            .encode_image(image)
            .map_err(|e| PolicyError::Failed(e.to_string()))?;
        let mut latent: Latent = match mind.config.video_pathway {
            true => mind.imagine(first, &episode.text, &mut episode.rng),
            // The action-only model (Table 3 row A): the scene as it is, no imagination.
            false => mind.observed_latent(first),
        };
        if self.intervention == Some(Intervention::LodiffNoise) {
            latent.clip = mind.gaussian(latent.clip.dims(), &mut episode.rng);
        }
        if self.recording != FeatureRecording::Off && mind.config.video_pathway {
            let [_, c, t, h, w] = latent.clip.dims();
            let frames = (self.recording == FeatureRecording::WithFrames)
                .then(|| mind.decode_clip(latent.clip.clone()));
            episode.latent = Some(RecordedLatent {
                values: to_vec(latent.clip.clone()),
                shape: [c, t, h, w],
                step: observation.step,
                frames,
            });
        }
        let matched = Instant::now();
        let mut tokens = mind.match_latent(&latent);
        match self.intervention {
            Some(Intervention::MaskLatent) => tokens = tokens.zeros_like(),
            Some(Intervention::RandomLatent) => {
                tokens = mind.gaussian(tokens.dims(), &mut episode.rng)
            }
            _ => {}
        }
        // A lazy backend would defer the work: reading the (small) tokens back closes the stage.
        let _ = tokens.clone().into_data();
        if mind.config.video_pathway {
            episode.times.lodiff_calls += 1;
            episode.times.lodiff_s += (matched - started).as_secs_f64();
            episode.times.matcher_s += matched.elapsed().as_secs_f64();
        } else {
            episode.times.matcher_s += started.elapsed().as_secs_f64();
        }
        episode.times.matcher_calls += 1;
        episode.tokens = Some((tokens, observation.step));
        Ok(())
    }

    fn plan(&mut self, state: &RobotState, step: usize) {
        let mind = &self.models[self.active];
        let episode = self.episode.as_mut().expect("reset before act");
        let started = Instant::now();
        let tokens = episode
            .tokens
            .as_ref()
            .expect("a latent before a plan")
            .0
            .clone();
        if let Some(log) = episode.features.as_mut() {
            record_call(log, step, &tokens, state, episode.latent.as_ref());
        }
        let condition = mind.condition(state, episode.previous.as_deref(), &episode.text);
        let chunk = mind.plan(condition, tokens, &mut episode.rng);
        episode.times.hidiff_calls += 1;
        episode.times.hidiff_s += started.elapsed().as_secs_f64();
        episode.queue = chunk
            .into_iter()
            .take(mind.config.hidiff.execute_steps)
            .collect();
    }
}

impl Policy for MindPolicy {
    fn name(&self) -> &str {
        &self.label
    }

    /// Only a model with the video pathway or observation tokens reads a camera (random weights
    /// are built at reset with the video pathway).
    fn uses_images(&self) -> bool {
        self.models.is_empty() || self.models.iter().any(Mind::reads_images)
    }

    fn reset(&mut self, start: &EpisodeStart) -> Result<(), PolicyError> {
        self.select_model(start.action_mode)?;
        let mind = &self.models[self.active];
        let instruction = match &self.intervention {
            Some(Intervention::SwapInstruction(text)) => text.as_str(),
            _ => start.instruction.as_str(),
        };
        self.episode = Some(Episode {
            rng: ChaCha8Rng::seed_from_u64(start.seed ^ 0x4d49_6e44_4d49_6e44),
            text: mind.encode_instruction(instruction),
            tokens: None,
            queue: VecDeque::new(),
            previous: None,
            times: StageTimes::default(),
            features: (self.recording != FeatureRecording::Off).then(FeatureLog::default),
            latent: None,
        });
        Ok(())
    }

    fn act(&mut self, observation: &Observation) -> Result<Vec<f64>, PolicyError> {
        if self.episode.is_none() {
            return Err(PolicyError::Failed("MinD was not reset".into()));
        }
        let (refresh_every, frozen) = {
            let mind = &self.models[self.active];
            (
                mind.config.lodiff.refresh_every,
                self.intervention == Some(Intervention::FreezeLodiff),
            )
        };
        let episode = self.episode.as_ref().expect("checked");
        if episode.queue.is_empty() {
            let stale = match &episode.tokens {
                None => true,
                Some((_, made)) => !frozen && observation.step - made >= refresh_every,
            };
            if stale {
                self.refresh_latent(observation)?;
            }
            self.plan(&observation.state, observation.step);
        }
        let mind = &self.models[self.active];
        let episode = self.episode.as_mut().expect("checked");
        let normalised = episode.queue.pop_front().expect("a planned chunk");
        let age = observation.step - episode.tokens.as_ref().map_or(0, |t| t.1);
        episode.times.actions += 1;
        episode.times.latent_age_sum += age;
        episode.times.latent_age_max = episode.times.latent_age_max.max(age);
        let action = to_action(&mind.config, &normalised);
        episode.previous = Some(action.clone());
        Ok(action)
    }

    fn notes(&self) -> String {
        let Some(episode) = &self.episode else {
            return String::new();
        };
        let t = &episode.times;
        let age_mean = if t.actions == 0 {
            0.0
        } else {
            t.latent_age_sum as f64 / t.actions as f64
        };
        let mut notes = format!(
            "lodiff_calls={} hidiff_calls={} latent_age_mean={age_mean:.2} latent_age_max={}",
            t.lodiff_calls, t.hidiff_calls, t.latent_age_max,
        );
        if self.models.get(self.active).is_some_and(|m| m.random_init) {
            notes.push_str(" random_init=true");
        }
        if let Some(intervention) = &self.intervention {
            write!(notes, " intervention={}", intervention.label()).expect("string write");
        }
        notes
    }

    fn record_features(&mut self, frames: bool) -> bool {
        self.recording = match frames {
            true => FeatureRecording::WithFrames,
            false => FeatureRecording::Features,
        };
        true
    }

    fn take_features(&mut self) -> Option<FeatureLog> {
        self.episode.as_mut().and_then(|e| e.features.take())
    }

    fn timing(&self) -> String {
        let Some(episode) = &self.episode else {
            return String::new();
        };
        let t = &episode.times;
        let per = |s: f64, n: usize| if n == 0 { 0.0 } else { 1e3 * s / n as f64 };
        format!(
            "lodiff_ms={:.2} matcher_ms={:.2} hidiff_ms={:.2}",
            per(t.lodiff_s, t.lodiff_calls),
            per(t.matcher_s, t.matcher_calls),
            per(t.hidiff_s, t.hidiff_calls),
        )
    }
}

/// One HiDiff call's features: the tokens z_t it reads, the robot state, and the LoDiff latent
/// the tokens came from (where the model has one).
fn record_call(
    log: &mut FeatureLog,
    step: usize,
    tokens: &Tensor<3>,
    state: &RobotState,
    latent: Option<&RecordedLatent>,
) {
    let [_, count, hidden] = tokens.dims();
    log.begin_call(step);
    log.push_f32("z_t", &[count, hidden], &to_vec(tokens.clone()));
    log.push_f32("state", &[STATE_DIM], &state_features(state));
    if let Some(latent) = latent {
        log.push_f32("lodiff_latent", &latent.shape, &latent.values);
        log.push_u32("latent_step", &[], &[latent.step as u32]);
        if let Some((frames, shape)) = &latent.frames {
            log.push_u8("frames", &[shape[0], shape[1], shape[2], 3], frames);
        }
    }
}

/// A normalised model output to an action of the config's mode: [-1, 1] mapped onto the bounds,
/// the gripper made binary (open above the middle), `ee_pose`'s orientation made a quaternion.
pub fn to_action(config: &MindConfig, normalised: &[f64]) -> Vec<f64> {
    let space = &config.actions;
    let values: Vec<f64> = normalised
        .iter()
        .zip(space.low.iter().zip(&space.high))
        .map(|(v, (lo, hi))| lo + 0.5 * (v.clamp(-1.0, 1.0) + 1.0) * (hi - lo))
        .collect();
    let (arm, gripper) = values.split_at(values.len() - 1);
    let middle = 0.5 * (space.low[values.len() - 1] + space.high[values.len() - 1]);
    let gripper = if gripper[0] > middle { 1.0 } else { 0.0 };
    let mut action = match space.mode {
        ActionMode::EePose => {
            let q = space.rotation.decode(&arm[3..]);
            vec![arm[0], arm[1], arm[2], q.w, q.i, q.j, q.k]
        }
        _ => arm.to_vec(),
    };
    action.push(gripper);
    action
}

/// Loads a checkpoint folder for `--checkpoint`, with its hash.
pub fn checkpoint_hash(dir: &Path) -> Result<String, MindError> {
    Mind::checkpoint_hash(dir)
}
