//! The whole MinD model: its networks ([`MindNet`]), its configuration and schedules, checkpoints
//! (`config.json` + `model.safetensors`), and the steps of the paper's inference pipeline, each
//! callable on its own so that the policy can run them at different rates and intervene between
//! them.

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use burn::module::{Module, ModuleMapper, ModuleVisitor, Param};
use burn::store::burn_pack::Tensor as PackTensor;
use burn::store::{
    FloatCastAdapter, ModuleAdapter, ModuleContext, ModuleSnapshot, SafetensorsStore,
};
use burn::tensor::{DType, Device, Tensor};
use robots::random::{gaussian, ChaCha8Rng, SeedableRng};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use super::autoencoder::Autoencoder;
use super::config::{ActionSpace, MindConfig, Readout, STATE_DIM};
use super::dit::Dit;
use super::layers::{from_vec, to_vec};
use super::matcher::DiffMatcher;
use super::schedule::{guided, Schedule};
use super::text::{TextEncoder, TextFeatures};
use super::unet::Unet;
use policy::observation::{Image, RobotState};

#[derive(Module, Debug)]
pub struct MindNet {
    pub autoencoder: Autoencoder,
    pub unet: Unet,
    pub text: TextEncoder,
    pub matcher: DiffMatcher,
    pub dit: Dit,
}

impl MindNet {
    pub fn new(config: &MindConfig, device: &Device) -> MindNet {
        let latent = config.latent_size();
        let c = config.autoencoder.latent_channels;
        MindNet {
            autoencoder: Autoencoder::new(&config.autoencoder, device),
            unet: Unet::new(&config.unet, c, config.text.context_dim, device),
            text: TextEncoder::new(&config.text, device),
            matcher: DiffMatcher::new(
                &config.matcher,
                c * latent * latent,
                config.frames,
                config.dit.hidden,
                config.lodiff.train_steps,
                device,
            ),
            dit: Dit::new(
                &config.dit,
                config.actions.dim(),
                config.condition_state_dim() + config.text.width,
                device,
            ),
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum MindError {
    #[error("{path}: {message}")]
    Checkpoint { path: PathBuf, message: String },
    #[error("MinD configuration: {0}")]
    Config(String),
    #[error("{0}")]
    Input(String),
    /// A `--device` that is not compiled in or did not start.
    #[error("{0}")]
    Device(String),
}

/// What a checkpoint's `config.json` holds.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckpointFile {
    /// `mind-checkpoint/1`.
    pub format: String,
    pub config: MindConfig,
    /// How the weights came about (a training command, or `random init (seed N)`).
    pub provenance: String,
}

/// How a checkpoint of random weights says so.
pub const RANDOM_PROVENANCE: &str = "random init";
pub const CHECKPOINT_FORMAT: &str = "mind-checkpoint/1";
pub const CONFIG_FILE: &str = "config.json";
pub const WEIGHTS_FILE: &str = "model.safetensors";

/// The trained checkpoint this repository ships (`tiny`, one model per action mode), which
/// `--policy mind` runs when no other is given. Its path is fixed at build time: the repository's
/// `policy/checkpoints/mind-tiny` (beside this crate, `policy/mind/`).
pub fn shipped_checkpoint() -> PathBuf {
    let crate_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    crate_dir
        .parent()
        .unwrap_or(crate_dir)
        .join("checkpoints/mind-tiny")
}

/// How a checkpoint stores its weights.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WeightsDtype {
    F32,
    F16,
    /// f16 but for the autoencoder, kept in f32: what a training snapshot stores, so that the
    /// latents a resumed training encodes again come from the autoencoder it learnt them from.
    F16WithF32Autoencoder,
}

/// Casts every float tensor to f16 but those under `autoencoder.`.
#[derive(Clone)]
struct HalfButAutoencoder(FloatCastAdapter);

impl ModuleAdapter for HalfButAutoencoder {
    fn adapt(&self, tensor: PackTensor, ctx: ModuleContext<'_>) -> PackTensor {
        match tensor.name.starts_with("autoencoder.") {
            true => tensor,
            false => self.0.adapt(tensor, ctx),
        }
    }

    fn clone_box(&self) -> Box<dyn ModuleAdapter> {
        Box::new(self.clone())
    }
}

/// Parameters per part.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct ParameterCounts {
    pub autoencoder: usize,
    pub unet: usize,
    pub text: usize,
    pub matcher: usize,
    pub dit: usize,
}

impl ParameterCounts {
    /// LoDiff-Visual: the autoencoder and the UNet.
    pub fn lodiff(&self) -> usize {
        self.autoencoder + self.unet
    }

    pub fn total(&self) -> usize {
        self.autoencoder + self.unet + self.text + self.matcher + self.dit
    }
}

/// The robot state as the condition token reads it: joints, TCP pose, finger opening (scaled from
/// 0..0.08 m to about the range of the others).
pub fn state_features(state: &RobotState) -> [f32; STATE_DIM] {
    let mut values = [0f32; STATE_DIM];
    for (v, q) in values
        .iter_mut()
        .zip(state.joints.iter().chain(&state.tcp_pose))
    {
        *v = *q as f32;
    }
    values[STATE_DIM - 1] = (state.gripper_opening * 12.5) as f32;
    values
}

/// What the condition token reads besides the instruction, [`MindConfig::condition_state_dim`]
/// values: the robot state and, where the config asks for it, `previous` (an action of the
/// config's mode, as the policy took it) normalised like the targets, then 1 (0 and zeros before
/// the first action).
pub fn condition_features(
    config: &MindConfig,
    state: &RobotState,
    previous: Option<&[f64]>,
) -> Vec<f32> {
    let mut values = state_features(state).to_vec();
    if config.previous_action {
        let space = &config.actions;
        match previous {
            Some(action) => {
                let model = ActionSpace::model_values(space.mode, space.rotation, action);
                values.extend(space.normalise(&model));
                values.push(1.0);
            }
            None => values.extend(std::iter::repeat_n(0.0, space.dim() + 1)),
        }
    }
    values
}

/// A LoDiff output: a latent clip [1, C, T, H, W] and the diffusion step it belongs to.
#[derive(Debug, Clone)]
pub struct Latent {
    pub clip: Tensor<5>,
    pub timestep: usize,
}

/// A loaded (or freshly initialised) MinD.
#[derive(Debug)]
pub struct Mind {
    pub net: MindNet,
    pub config: MindConfig,
    pub provenance: String,
    /// Whether the weights are random (`--random-init`): every output of such a run says so.
    pub random_init: bool,
    pub device: Device,
    pub lodiff_schedule: Schedule,
    pub hidiff_schedule: Schedule,
}

// The backend's random generator is global: building under this lock, with every parameter
// materialised inside it, makes a seed give the same weights whatever other threads do.
static INIT: Mutex<()> = Mutex::new(());

struct Materialise;

impl ModuleVisitor for Materialise {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let _ = param.val();
    }
}

struct FillZeros {
    rng: ChaCha8Rng,
}

impl ModuleMapper for FillZeros {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        param.map(|tensor| {
            let all_zero = D >= 2 && tensor.clone().abs().max().into_scalar::<f32>() == 0.0;
            if !all_zero {
                return tensor;
            }
            let shape: [usize; D] = tensor.dims();
            let n = shape.iter().product();
            let values = (0..n)
                .map(|_| 0.02 * gaussian(&mut self.rng) as f32)
                .collect();
            // A new tensor is no autodiff leaf: without this, the training never updated these
            // parameters (the output heads and the temporal convolutions stayed at their random
            // start) until a --resume loaded them from a file.
            from_vec(values, shape, &tensor.device()).set_require_grad(tensor.is_require_grad())
        })
    }
}

fn schedules(config: &MindConfig) -> (Schedule, Schedule) {
    let l = &config.lodiff;
    let mut lodiff = Schedule::scaled_linear(l.train_steps, l.beta_start, l.beta_end);
    if l.zero_terminal_snr {
        lodiff = lodiff.rescaled_to_zero_terminal_snr();
    }
    (lodiff, Schedule::cosine(config.hidiff.train_steps))
}

impl Mind {
    /// A model with random weights drawn from `seed`.
    pub fn random_init(config: MindConfig, seed: u64) -> Result<Mind, MindError> {
        Mind::random_init_on(config, seed, Device::flex())
    }

    /// [`Mind::random_init`] on `device` (`Device::flex().autodiff()` to train).
    pub fn random_init_on(
        config: MindConfig,
        seed: u64,
        device: Device,
    ) -> Result<Mind, MindError> {
        config.validate().map_err(MindError::Config)?;
        // Weights are always drawn by the CPU's generator, so that a seed gives the same model on
        // every device; a GPU model is a copy of it.
        let cpu = Device::flex();
        let on_cpu = device.clone().inner() == cpu;
        let draw_on = match (on_cpu, device.is_autodiff()) {
            (true, _) => device.clone(),
            (false, true) => cpu.autodiff(),
            (false, false) => cpu,
        };
        let net = {
            let _guard = INIT.lock().unwrap_or_else(|e| e.into_inner());
            draw_on.seed(seed);
            let net = MindNet::new(&config, &draw_on);
            net.visit(&mut Materialise);
            net
        };
        // The output heads and temporal convolutions start at zero for training; a random model
        // gets small random values there too, so that its actions depend on what it sees.
        let mut net = net.map(&mut FillZeros {
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x5a45_524f),
        });
        if !on_cpu {
            net = net.fork(&device);
        }
        let (lodiff_schedule, hidiff_schedule) = schedules(&config);
        Ok(Mind {
            net,
            provenance: format!("{RANDOM_PROVENANCE} (seed {seed})"),
            random_init: true,
            config,
            device,
            lodiff_schedule,
            hidiff_schedule,
        })
    }

    /// Loads `dir/config.json` and `dir/model.safetensors`.
    pub fn load(dir: &Path) -> Result<Mind, MindError> {
        Mind::load_on(dir, Device::flex())
    }

    /// [`Mind::load`] onto `device`.
    pub fn load_on(dir: &Path, device: Device) -> Result<Mind, MindError> {
        let config_path = dir.join(CONFIG_FILE);
        let error = |path: &Path, message: String| MindError::Checkpoint {
            path: path.to_path_buf(),
            message,
        };
        let text = std::fs::read_to_string(&config_path).map_err(|e| {
            error(
                &config_path,
                format!(
                    "{e} (a MinD checkpoint is a folder with {CONFIG_FILE} and {WEIGHTS_FILE})"
                ),
            )
        })?;
        let file: CheckpointFile = serde_json::from_str(&text)
            .map_err(|e| error(&config_path, format!("not a MinD checkpoint config: {e}")))?;
        if file.format != CHECKPOINT_FORMAT {
            return Err(error(
                &config_path,
                format!(
                    "format {:?}; this harness reads {CHECKPOINT_FORMAT:?}",
                    file.format
                ),
            ));
        }
        file.config.validate().map_err(|e| error(&config_path, e))?;
        let weights = dir.join(WEIGHTS_FILE);
        if !weights.is_file() {
            return Err(error(&weights, "missing".into()));
        }
        let mut net = {
            let _guard = INIT.lock().unwrap_or_else(|e| e.into_inner());
            MindNet::new(&file.config, &device)
        };
        // Shipped checkpoints store their weights in f16 (half the size); the model always runs
        // in f32, and an f32 file passes through unchanged.
        let mut store = SafetensorsStore::from_file(&weights)
            .with_from_adapter(FloatCastAdapter::to(DType::F32));
        let result = net
            .load_from(&mut store)
            .map_err(|e| error(&weights, format!("cannot load the weights: {e}")))?;
        if !result.missing.is_empty() || !result.errors.is_empty() {
            return Err(error(
                &weights,
                format!(
                    "does not match {CONFIG_FILE}: missing {:?}, errors {:?}",
                    result.missing.iter().take(5).collect::<Vec<_>>(),
                    result.errors.iter().take(5).collect::<Vec<_>>()
                ),
            ));
        }
        let (lodiff_schedule, hidiff_schedule) = schedules(&file.config);
        Ok(Mind {
            net,
            config: file.config,
            random_init: file.provenance.starts_with(RANDOM_PROVENANCE),
            provenance: file.provenance,
            device,
            lodiff_schedule,
            hidiff_schedule,
        })
    }

    /// Writes the checkpoint folder (created if needed), weights in f32.
    pub fn save(&self, dir: &Path) -> Result<(), MindError> {
        self.save_as(dir, WeightsDtype::F32)
    }

    /// Writes the checkpoint folder with its weights stored as `dtype` (f16 halves the size of a
    /// shipped checkpoint; loading casts back to f32).
    pub fn save_as(&self, dir: &Path, dtype: WeightsDtype) -> Result<(), MindError> {
        let error = |path: &Path, e: String| MindError::Checkpoint {
            path: path.to_path_buf(),
            message: e,
        };
        std::fs::create_dir_all(dir).map_err(|e| error(dir, e.to_string()))?;
        let file = CheckpointFile {
            format: CHECKPOINT_FORMAT.to_string(),
            config: self.config.clone(),
            provenance: self.provenance.clone(),
        };
        let config_path = dir.join(CONFIG_FILE);
        let json = serde_json::to_string_pretty(&file).expect("a config serialises");
        std::fs::write(&config_path, json + "\n")
            .map_err(|e| error(&config_path, e.to_string()))?;
        let weights = dir.join(WEIGHTS_FILE);
        let mut store = SafetensorsStore::from_file(&weights).overwrite(true);
        match dtype {
            WeightsDtype::F32 => {}
            WeightsDtype::F16 => store = store.with_to_adapter(FloatCastAdapter::to(DType::F16)),
            WeightsDtype::F16WithF32Autoencoder => {
                store = store.with_to_adapter(HalfButAutoencoder(FloatCastAdapter::to(DType::F16)))
            }
        }
        self.net
            .save_into(&mut store)
            .map_err(|e| error(&weights, e.to_string()))
    }

    pub fn parameter_counts(&self) -> ParameterCounts {
        ParameterCounts {
            autoencoder: self.net.autoencoder.num_params(),
            unet: self.net.unet.num_params(),
            text: self.net.text.num_params(),
            matcher: self.net.matcher.num_params(),
            dit: self.net.dit.num_params(),
        }
    }

    /// The instruction's features (an empty prompt when the config has `text_input` off).
    pub fn encode_instruction(&self, instruction: &str) -> TextFeatures {
        let text = if self.config.text_input {
            instruction
        } else {
            ""
        };
        self.net.text.forward(&[text], &self.device)
    }

    /// A camera image to its latent [1, C, h, w]; resized (nearest) to the model's image size.
    pub fn encode_image(&self, image: &Image) -> Result<Tensor<4>, MindError> {
        let side = self.config.image_size;
        let (w, h) = (image.width as usize, image.height as usize);
        if w == 0 || h == 0 || image.rgb.len() != w * h * 3 {
            return Err(MindError::Input(format!(
                "camera {}: a {w}x{h} image with {} bytes",
                image.camera,
                image.rgb.len()
            )));
        }
        let mut values = vec![0f32; 3 * side * side];
        for y in 0..side {
            let sy = y * h / side;
            for x in 0..side {
                let sx = x * w / side;
                for c in 0..3 {
                    let byte = image.rgb[(sy * w + sx) * 3 + c];
                    values[c * side * side + y * side + x] = byte as f32 / 127.5 - 1.0;
                }
            }
        }
        let pixels = from_vec(values, [1, 3, side, side], &self.device);
        Ok(self.net.autoencoder.encode(pixels))
    }

    /// LoDiff-Visual's single step: from pure noise at `lodiff.timestep`, with the observation's
    /// latent as frame 0 (kept clean) and as the hybrid condition, one UNet call, read out as
    /// configured.
    pub fn imagine(
        &self,
        first_frame: Tensor<4>,
        text: &TextFeatures,
        rng: &mut ChaCha8Rng,
    ) -> Latent {
        let [_, c, h, w] = first_frame.dims();
        let frames = self.config.frames;
        let t = self.config.lodiff.timestep;
        let ab = self.lodiff_schedule.alphas_cumprod[t];
        let repeated = first_frame.unsqueeze_dim::<5>(2).repeat_dim(2, frames);
        let noise = self.gaussian([1, c, frames, h, w], rng);
        let noisy = repeated.clone() * ab.sqrt() + noise * (1.0 - ab).sqrt();
        let x_t = if frames > 1 {
            Tensor::cat(
                vec![
                    repeated.clone().slice([0..1, 0..c, 0..1, 0..h, 0..w]),
                    noisy.slice([0..1, 0..c, 1..frames, 0..h, 0..w]),
                ],
                2,
            )
        } else {
            noisy
        };
        let input = Tensor::cat(vec![x_t.clone(), repeated.clone()], 1);
        let v = self
            .net
            .unet
            .forward(input, &[t as f32], text.tokens.clone());
        let (a, s) = (ab.sqrt(), (1.0 - ab).sqrt());
        // Frame 0 is the observation: DynamiCrafter's conditional mask keeps it clean after a step.
        let observed = |clip: Tensor<5>| {
            if frames == 1 {
                return clip;
            }
            Tensor::cat(
                vec![
                    repeated.clone().slice([0..1, 0..c, 0..1, 0..h, 0..w]),
                    clip.slice([0..1, 0..c, 1..frames, 0..h, 0..w]),
                ],
                2,
            )
        };
        match self.config.lodiff.readout {
            Readout::RawV => Latent {
                clip: v,
                timestep: t,
            },
            Readout::Denoised => Latent {
                clip: observed(x_t * a - v * s),
                timestep: 0,
            },
            Readout::Step => {
                let previous = t.saturating_sub(1);
                let ab_prev = self.lodiff_schedule.alphas_cumprod[previous];
                let x0 = x_t.clone() * a - v.clone() * s;
                let eps = x_t * s + v * a;
                Latent {
                    clip: observed(x0 * ab_prev.sqrt() + eps * (1.0 - ab_prev).sqrt()),
                    timestep: previous,
                }
            }
        }
    }

    /// DiffMatcher: a latent to the tokens z_t [1, tokens, hidden].
    pub fn match_latent(&self, latent: &Latent) -> Tensor<3> {
        self.net
            .matcher
            .forward(latent.clip.clone(), &[latent.timestep])
    }

    /// The condition features: the robot state, the previous action where the config reads it
    /// (see [`condition_features`]) and the pooled instruction, [1, condition_state_dim + width].
    pub fn condition(
        &self,
        state: &RobotState,
        previous: Option<&[f64]>,
        text: &TextFeatures,
    ) -> Tensor<2> {
        let features = condition_features(&self.config, state, previous);
        let dim = features.len();
        let state = from_vec(features, [1, dim], &self.device);
        Tensor::cat(vec![state, text.pooled.clone()], 1)
    }

    /// HiDiff-Policy: DDIM over the cosine schedule with classifier-free guidance, from Gaussian
    /// noise drawn from `rng`. Returns the chunk in the model's normalised units ([-1, 1] per
    /// dimension).
    pub fn plan(
        &self,
        condition: Tensor<2>,
        video: Tensor<3>,
        rng: &mut ChaCha8Rng,
    ) -> Vec<Vec<f64>> {
        let (chunk, dim) = (self.config.dit.chunk, self.config.actions.dim());
        let mut x: Vec<f64> = (0..chunk * dim).map(|_| gaussian(rng)).collect();
        let timesteps = self
            .hidiff_schedule
            .sampling_timesteps(self.config.hidiff.ddim_steps);
        for (i, &t) in timesteps.iter().enumerate() {
            let output =
                self.guided_prediction(&x, t, &condition, &video, self.config.hidiff.cfg_scale);
            let previous = timesteps.get(i + 1).copied();
            let (schedule, prediction) = (&self.hidiff_schedule, self.config.hidiff.prediction);
            let clip = self.config.hidiff.clip_sample.then_some(1.0);
            x = schedule.ddim_step(prediction, &output, &x, t, previous, clip);
        }
        x.chunks(dim).map(|a| a.to_vec()).collect()
    }

    /// The DiT's output for the chunk `x` at step `t` (the noise or v, as `hidiff.prediction`
    /// says), on the conditional path alone.
    pub fn conditional_prediction(
        &self,
        x: &[f64],
        t: usize,
        condition: &Tensor<2>,
        video: &Tensor<3>,
    ) -> Vec<f64> {
        self.prediction_batch(x, t, condition.clone(), video.clone(), 1)
    }

    /// The guided prediction: with `scale` != 1 the batch holds the conditional path and the
    /// unconditional one (the learned null condition and zeroed video tokens), combined as
    /// u + scale (c - u); scale 1 runs the conditional path only.
    pub fn guided_prediction(
        &self,
        x: &[f64],
        t: usize,
        condition: &Tensor<2>,
        video: &Tensor<3>,
        scale: f64,
    ) -> Vec<f64> {
        if scale == 1.0 {
            return self.conditional_prediction(x, t, condition, video);
        }
        let conditions = Tensor::cat(vec![condition.clone(), self.net.dit.null_condition(1)], 0);
        let videos = Tensor::cat(vec![video.clone(), video.zeros_like()], 0);
        let out = self.prediction_batch(x, t, conditions, videos, 2);
        let (c, u) = out.split_at(x.len());
        guided(c, u, scale)
    }

    fn prediction_batch(
        &self,
        x: &[f64],
        t: usize,
        condition: Tensor<2>,
        video: Tensor<3>,
        batch: usize,
    ) -> Vec<f64> {
        let (chunk, dim) = (self.config.dit.chunk, self.config.actions.dim());
        let values: Vec<f32> = x.iter().map(|&v| v as f32).collect();
        let input = from_vec(values, [1, chunk, dim], &self.device).repeat_dim(0, batch);
        let steps = vec![t as f32; batch];
        to_vec(self.net.dit.forward(input, &steps, condition, video))
            .into_iter()
            .map(f64::from)
            .collect()
    }

    /// The current frame's latent as a clip of `frames` copies, clean (timestep 0): what
    /// DiffMatcher reads in a model without the video pathway that has `observation_tokens`.
    pub fn observed_latent(&self, first_frame: Tensor<4>) -> Latent {
        Latent {
            clip: first_frame
                .unsqueeze_dim::<5>(2)
                .repeat_dim(2, self.config.frames),
            timestep: 0,
        }
    }

    /// A latent clip [1, C, T, h, w] decoded to RGB frames, `[T, H, W, 3]` bytes (what the
    /// paper's Figure 1 shows of a single-step latent).
    pub fn decode_clip(&self, clip: Tensor<5>) -> (Vec<u8>, [usize; 3]) {
        let [_, c, t, h, w] = clip.dims();
        let frames = clip.reshape([c, t, h, w]).swap_dims(0, 1);
        let images = self.net.autoencoder.decode(frames);
        let [_, _, height, width] = images.dims();
        let values = to_vec(images.swap_dims(1, 2).swap_dims(2, 3));
        let bytes = values
            .iter()
            .map(|v| ((v.clamp(-1.0, 1.0) + 1.0) * 127.5).round() as u8)
            .collect();
        (bytes, [t, height, width])
    }

    /// Whether the model reads a camera at all.
    pub fn reads_images(&self) -> bool {
        self.config.video_pathway || self.config.observation_tokens
    }

    /// The video tokens of a model that reads no image (the action-only checkpoints without
    /// `observation_tokens`): zeros, as in their training.
    pub fn blank_video_tokens(&self) -> Tensor<3> {
        let count = if self.config.matcher.query_tokens {
            self.config.matcher.tokens
        } else {
            self.config.frames
        };
        Tensor::zeros([1, count, self.config.dit.hidden], &self.device)
    }

    /// Standard-normal noise of `shape` from `rng` (not the backend's generator, so a seed gives
    /// the same noise on every backend and thread).
    pub fn gaussian<const D: usize>(&self, shape: [usize; D], rng: &mut ChaCha8Rng) -> Tensor<D> {
        let n: usize = shape.iter().product();
        let values = (0..n).map(|_| gaussian(rng) as f32).collect();
        from_vec(values, shape, &self.device)
    }

    /// The checkpoint folders `dir` holds: itself when it has a `config.json`, otherwise its
    /// subfolders that do (one model per action mode, e.g. `ee_pose/` and `ee_delta/`), sorted.
    pub fn checkpoint_dirs(dir: &Path) -> Result<Vec<PathBuf>, MindError> {
        if dir.join(CONFIG_FILE).is_file() {
            return Ok(vec![dir.to_path_buf()]);
        }
        let entries = std::fs::read_dir(dir).map_err(|e| MindError::Checkpoint {
            path: dir.join(CONFIG_FILE),
            message: format!(
                "{e} (a MinD checkpoint is a folder with {CONFIG_FILE} and {WEIGHTS_FILE}, or a \
                 folder of such folders, one per action mode)"
            ),
        })?;
        let mut dirs: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.join(CONFIG_FILE).is_file())
            .collect();
        dirs.sort();
        if dirs.is_empty() {
            return Err(MindError::Checkpoint {
                path: dir.join(CONFIG_FILE),
                message: format!(
                    "missing, and no subfolder has one (a MinD checkpoint is a folder with \
                     {CONFIG_FILE} and {WEIGHTS_FILE}, or a folder of such folders)"
                ),
            });
        }
        Ok(dirs)
    }

    /// Every model of a checkpoint (see [`Mind::checkpoint_dirs`]); two for one action mode is an
    /// error.
    pub fn load_all(dir: &Path) -> Result<Vec<Mind>, MindError> {
        Mind::load_all_on(dir, &Device::flex())
    }

    /// [`Mind::load_all`] onto `device`.
    pub fn load_all_on(dir: &Path, device: &Device) -> Result<Vec<Mind>, MindError> {
        let mut models: Vec<Mind> = Vec::new();
        for d in Mind::checkpoint_dirs(dir)? {
            let mind = Mind::load_on(&d, device.clone())?;
            if models
                .iter()
                .any(|m| m.config.actions.mode == mind.config.actions.mode)
            {
                return Err(MindError::Checkpoint {
                    path: d,
                    message: format!(
                        "a second model for {} in the same checkpoint",
                        mind.config.actions.mode.name()
                    ),
                });
            }
            models.push(mind);
        }
        Ok(models)
    }

    /// SHA-256 over the checkpoint's files (every model's, in folder order), as results record
    /// it (hex).
    pub fn checkpoint_hash(dir: &Path) -> Result<String, MindError> {
        let mut hasher = Sha256::new();
        for d in Mind::checkpoint_dirs(dir)? {
            Mind::hash_into(&d, &mut hasher)?;
        }
        Ok(hasher
            .finalize()
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect())
    }

    fn hash_into(dir: &Path, hasher: &mut Sha256) -> Result<(), MindError> {
        for name in [CONFIG_FILE, WEIGHTS_FILE] {
            let path = dir.join(name);
            let bytes = std::fs::read(&path).map_err(|e| MindError::Checkpoint {
                path: path.clone(),
                message: e.to_string(),
            })?;
            hasher.update(name.as_bytes());
            hasher.update((bytes.len() as u64).to_le_bytes());
            hasher.update(&bytes);
        }
        Ok(())
    }
}
