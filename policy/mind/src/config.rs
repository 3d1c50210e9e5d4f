//! MinD's configuration: the shapes of its networks, its inference settings and its action space,
//! as the `config.json` of a checkpoint. Three presets: `tiny` (sized for a 2-core CPU), `small`
//! (the paper's MinD-S: DiT-S) and `base` (MinD-B: DiT-B).
//!
//! Where the paper and the released code differ (`../shared/reference/mind-policy.md` §1.1.6) the
//! defaults follow the paper and the code's choice is an option: `matcher.query_tokens` (the code
//! projects each frame instead), `dit.separate_gripper_head` (the code has one head),
//! `text_input` (the code feeds an empty prompt), `lodiff.readout` and `lodiff.timestep` (the code
//! reads the raw v-prediction at t = 900).

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::schedule::Prediction;

use policy::action::{ActionMode, MAX_EE_ROTATION, MAX_EE_TRANSLATION};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MindConfig {
    /// The preset this started from (`tiny`, `small`, `base`), for the record.
    pub name: String,
    /// Square camera image side the model takes (px).
    pub image_size: usize,
    /// Frames LoDiff imagines (T in the paper; frame 0 is the observation).
    pub frames: usize,
    /// The camera whose frames LoDiff sees.
    pub camera: String,
    /// Whether the instruction reaches the networks (the paper: yes; MinD's code: an empty prompt).
    pub text_input: bool,
    /// Whether HiDiff sees LoDiff's imagined latent. Off in the action-only baseline (the paper's
    /// Table 3), which never runs LoDiff.
    #[serde(default = "enabled")]
    pub video_pathway: bool,
    /// Without the video pathway: whether DiffMatcher reads the current frame's latent (the
    /// paper's Table 3 row A, which trains DiffMatcher and HiDiff on the scene) instead of HiDiff
    /// seeing zero tokens (action-only checkpoints without the field, which saw no image at all).
    #[serde(default, skip_serializing_if = "is_false")]
    pub observation_tokens: bool,
    /// Whether the condition token also reads the action the policy took last (in the model's
    /// units, with a flag for the first step, which has none). Off in checkpoints without it:
    /// conditioning on past actions can teach a model to copy them (de Haan et al., 2019).
    #[serde(default, skip_serializing_if = "is_false")]
    pub previous_action: bool,
    pub autoencoder: AutoencoderConfig,
    pub unet: UnetConfig,
    pub text: TextConfig,
    pub matcher: MatcherConfig,
    pub dit: DitConfig,
    pub lodiff: LodiffConfig,
    pub hidiff: HidiffConfig,
    pub actions: ActionSpace,
}

/// The per-frame convolutional autoencoder (128x128x3 -> 16x16x4 latents).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AutoencoderConfig {
    pub base_channels: usize,
    /// One entry per level; each level but the last halves the resolution.
    pub channel_mult: Vec<usize>,
    pub res_blocks: usize,
    pub latent_channels: usize,
    /// Latents are multiplied by this before diffusion (Stable Diffusion's 0.18215).
    pub scale_factor: f64,
}

/// LoDiff-Visual's 3-D UNet over [C, T, H, W] latents.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UnetConfig {
    pub model_channels: usize,
    pub channel_mult: Vec<usize>,
    pub res_blocks: usize,
    /// Downsampling factors (1 = the 16x16 latent) that get spatial attention, as DynamiCrafter's
    /// `attention_resolutions`.
    pub attention_resolutions: Vec<usize>,
    pub head_channels: usize,
    /// Attention over the frames at every level.
    pub temporal_attention: bool,
    /// A (3, 1, 1) convolution over the frames after every residual block.
    pub temporal_conv: bool,
}

/// The instruction encoder: CLIP's BPE tokens into a small learned transformer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TextConfig {
    /// Token positions, start and end of text included (CLIP: 77).
    pub context_length: usize,
    pub width: usize,
    pub layers: usize,
    pub heads: usize,
    /// Width of the tokens the UNet cross-attends to.
    pub context_dim: usize,
}

/// DiffMatcher: a noisy latent clip and its diffusion step to the tokens z_t.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MatcherConfig {
    /// d_e: the frame MLP's hidden width.
    pub embed_dim: usize,
    /// d_h: the temporal transformer's width.
    pub hidden_dim: usize,
    pub layers: usize,
    pub heads: usize,
    /// Learnable projection tokens with cross-attention (the paper); `false`: one linear projection
    /// per frame (MinD's code, `TemporalTransformerCondition`).
    pub query_tokens: bool,
    /// Output tokens (with query tokens; otherwise one per frame).
    pub tokens: usize,
}

/// HiDiff-Policy's DiT (CogACT's action model with gated cross-attention).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DitConfig {
    pub depth: usize,
    pub hidden: usize,
    pub heads: usize,
    pub mlp_ratio: usize,
    /// Actions per chunk (CogACT: 16).
    pub chunk: usize,
    /// A second output head for the gripper (the paper); `false`: one head (MinD's code).
    pub separate_gripper_head: bool,
}

/// What is read out of LoDiff's single step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Readout {
    /// The latent after one deterministic step from `timestep` (the paper's v_{T'-1}).
    Step,
    /// The UNet's raw v-prediction (MinD's code).
    RawV,
    /// The clean latent the step predicts.
    Denoised,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LodiffConfig {
    pub train_steps: usize,
    pub beta_start: f64,
    pub beta_end: f64,
    pub zero_terminal_snr: bool,
    /// The step the single prediction is made at, from pure noise (the paper: T' - 1; the code: 900).
    pub timestep: usize,
    pub readout: Readout,
    /// Control steps between LoDiff refreshes (the slow system); HiDiff reuses the latest latent
    /// in between, and its age is recorded.
    pub refresh_every: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HidiffConfig {
    pub train_steps: usize,
    pub ddim_steps: usize,
    pub cfg_scale: f64,
    /// Actions of each chunk executed before HiDiff plans again (1: a full re-plan every step).
    pub execute_steps: usize,
    /// Whether each DDIM step clamps its predicted clean chunk to the normalised range [-1, 1]
    /// (Diffusion Policy's `clip_sample`). Without it, the last step of the cosine schedule
    /// (alpha-bar 2.4e-7) multiplies an error in the predicted noise by about 2,000, and the
    /// actions land on the bounds. Off in checkpoints without the field, which were trained and
    /// measured without it.
    #[serde(default, skip_serializing_if = "is_false")]
    pub clip_sample: bool,
    /// What the DiT predicts. CogACT's epsilon (checkpoints without the field) cannot define the
    /// chunk where the cosine schedule has no signal left, and a network's small error in the
    /// noise there becomes a large one in the actions; v (Salimans & Ho 2022, as LoDiff) gives
    /// the chunk directly at that end and the noise at the other.
    #[serde(default, skip_serializing_if = "Prediction::is_epsilon")]
    pub prediction: Prediction,
}

/// The actions the model predicts, in [-1, 1] per dimension, and the bounds (OpenVLA's q01 and
/// q99) that map them to the action mode's units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActionSpace {
    pub mode: ActionMode,
    pub low: Vec<f64>,
    pub high: Vec<f64>,
    /// How `ee_pose`'s orientation is predicted (checkpoints without the field: roll/pitch/yaw).
    #[serde(default, skip_serializing_if = "RotationEncoding::is_euler")]
    pub rotation: RotationEncoding,
}

/// An `ee_pose` orientation as the model predicts it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum RotationEncoding {
    /// Roll, pitch, yaw (3 values): jumps by 2 pi where yaw crosses +-180 degrees.
    #[default]
    Euler,
    /// The first two columns of the rotation matrix (6 values, Zhou et al. 2019): continuous
    /// everywhere; the quaternion is formed by Gram-Schmidt at the output.
    SixD,
}

impl RotationEncoding {
    fn is_euler(&self) -> bool {
        *self == RotationEncoding::Euler
    }

    /// Values per orientation.
    pub fn dim(self) -> usize {
        match self {
            RotationEncoding::Euler => 3,
            RotationEncoding::SixD => 6,
        }
    }

    pub fn encode(self, q: &UnitQuaternion<f64>) -> Vec<f64> {
        match self {
            RotationEncoding::Euler => {
                let (r, p, y) = q.euler_angles();
                vec![r, p, y]
            }
            RotationEncoding::SixD => {
                let m = q.to_rotation_matrix();
                let m = m.matrix();
                vec![
                    m[(0, 0)],
                    m[(1, 0)],
                    m[(2, 0)],
                    m[(0, 1)],
                    m[(1, 1)],
                    m[(2, 1)],
                ]
            }
        }
    }

    /// The orientation of `values` (`dim()` of them); degenerate 6-D values give the identity.
    pub fn decode(self, values: &[f64]) -> UnitQuaternion<f64> {
        match self {
            RotationEncoding::Euler => {
                UnitQuaternion::from_euler_angles(values[0], values[1], values[2])
            }
            RotationEncoding::SixD => {
                let a = Vector3::new(values[0], values[1], values[2]);
                let b = Vector3::new(values[3], values[4], values[5]);
                let Some(x) = a.try_normalize(1e-9) else {
                    return UnitQuaternion::identity();
                };
                let Some(y) = (b - x * x.dot(&b)).try_normalize(1e-9) else {
                    return UnitQuaternion::identity();
                };
                let z = x.cross(&y);
                let m = Matrix3::from_columns(&[x, y, z]);
                UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m))
            }
        }
    }
}

impl ActionSpace {
    /// Dimensions the model predicts: `ee_pose` as position + orientation + gripper (7 with
    /// roll/pitch/yaw, 10 with 6-D rotations), the others as the mode's own vector.
    pub fn dim(&self) -> usize {
        self.low.len()
    }

    /// An action of the mode as the model represents it: `ee_pose` with `rotation` instead of a
    /// quaternion, the others unchanged.
    pub fn model_values(mode: ActionMode, rotation: RotationEncoding, action: &[f64]) -> Vec<f64> {
        match mode {
            ActionMode::EePose => {
                let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                    action[3], action[4], action[5], action[6],
                ));
                let mut values = vec![action[0], action[1], action[2]];
                values.extend(rotation.encode(&q));
                values.push(action[7]);
                values
            }
            _ => action.to_vec(),
        }
    }

    /// Model values mapped onto [-1, 1] by the bounds (clamped outside them).
    pub fn normalise(&self, values: &[f64]) -> Vec<f32> {
        values
            .iter()
            .zip(self.low.iter().zip(&self.high))
            .map(|(v, (lo, hi))| (2.0 * (v - lo) / (hi - lo) - 1.0).clamp(-1.0, 1.0) as f32)
            .collect()
    }

    /// Bounds from the mode's own limits, for a model no data has normalised yet.
    pub fn default_for(mode: ActionMode) -> ActionSpace {
        use std::f64::consts::PI;
        let (low, high): (Vec<f64>, Vec<f64>) = match mode {
            ActionMode::EeDelta => {
                let (t, r) = (MAX_EE_TRANSLATION, MAX_EE_ROTATION);
                (
                    vec![-t, -t, -t, -r, -r, -r, 0.0],
                    vec![t, t, t, r, r, r, 1.0],
                )
            }
            // RLBench's workspace over the table (top at z = 0.752).
            ActionMode::EePose => (
                vec![-0.25, -0.55, 0.75, -PI, -PI, -PI, 0.0],
                vec![0.75, 0.55, 1.6, PI, PI, PI, 1.0],
            ),
            ActionMode::JointVelocity => {
                let l = [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61];
                (
                    l.iter().map(|v| -v).chain([0.0]).collect(),
                    l.iter().copied().chain([1.0]).collect(),
                )
            }
            ActionMode::JointPosition => (
                vec![
                    -2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973, 0.0,
                ],
                vec![2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973, 1.0],
            ),
            ActionMode::JointPositionDelta => (
                [-0.1; 7].into_iter().chain([0.0]).collect(),
                [0.1; 7].into_iter().chain([1.0]).collect(),
            ),
        };
        ActionSpace {
            mode,
            low,
            high,
            rotation: RotationEncoding::Euler,
        }
    }
}

/// Robot state features the condition token sees: joints (7), TCP position (3) and quaternion (4),
/// finger opening (1).
pub const STATE_DIM: usize = 15;

impl MindConfig {
    /// Features the condition token reads besides the instruction: the robot state, and with
    /// `previous_action` the last action and a flag that there was one.
    pub fn condition_state_dim(&self) -> usize {
        STATE_DIM + usize::from(self.previous_action) * (self.actions.dim() + 1)
    }
}

pub const PRESETS: [&str; 3] = ["tiny", "small", "base"];

impl MindConfig {
    /// A preset by name, for `action_mode`.
    pub fn preset(name: &str, action_mode: ActionMode) -> Option<MindConfig> {
        let (autoencoder, unet, text, matcher, dit) = match name {
            "tiny" => (
                AutoencoderConfig {
                    base_channels: 16,
                    channel_mult: vec![1, 2, 2, 4],
                    res_blocks: 1,
                    latent_channels: 4,
                    scale_factor: 0.18215,
                },
                UnetConfig {
                    model_channels: 32,
                    channel_mult: vec![1, 2, 2],
                    res_blocks: 1,
                    attention_resolutions: vec![2, 4],
                    head_channels: 32,
                    temporal_attention: true,
                    temporal_conv: true,
                },
                TextConfig {
                    context_length: 24,
                    width: 64,
                    layers: 1,
                    heads: 2,
                    context_dim: 64,
                },
                MatcherConfig {
                    embed_dim: 256,
                    hidden_dim: 128,
                    layers: 1,
                    heads: 4,
                    query_tokens: true,
                    tokens: 4,
                },
                DitConfig {
                    depth: 4,
                    hidden: 128,
                    heads: 4,
                    mlp_ratio: 4,
                    chunk: 16,
                    separate_gripper_head: true,
                },
            ),
            "small" | "base" => {
                let (dit_depth, dit_hidden, dit_heads) = if name == "small" {
                    (6, 384, 4)
                } else {
                    (12, 768, 12)
                };
                (
                    AutoencoderConfig {
                        base_channels: 64,
                        channel_mult: vec![1, 2, 4, 4],
                        res_blocks: 2,
                        latent_channels: 4,
                        scale_factor: 0.18215,
                    },
                    // The paper's layout (levels {1, 2, 4, 4}, attention at {4, 2, 1}, 64-channel
                    // heads, two blocks per level) at a base width of 64 instead of 320: the
                    // 1.4 B-parameter original does not fit a CPU's time.
                    UnetConfig {
                        model_channels: 64,
                        channel_mult: vec![1, 2, 4, 4],
                        res_blocks: 2,
                        attention_resolutions: vec![4, 2, 1],
                        head_channels: 64,
                        temporal_attention: true,
                        temporal_conv: true,
                    },
                    TextConfig {
                        context_length: 32,
                        width: 256,
                        layers: 2,
                        heads: 4,
                        context_dim: 256,
                    },
                    MatcherConfig {
                        embed_dim: 512,
                        hidden_dim: 512,
                        layers: 3,
                        heads: 8,
                        query_tokens: true,
                        tokens: 4,
                    },
                    DitConfig {
                        depth: dit_depth,
                        hidden: dit_hidden,
                        heads: dit_heads,
                        mlp_ratio: 4,
                        chunk: 16,
                        separate_gripper_head: true,
                    },
                )
            }
            _ => return None,
        };
        Some(MindConfig {
            name: name.to_string(),
            image_size: 128,
            frames: 4,
            camera: "front".to_string(),
            text_input: true,
            video_pathway: true,
            observation_tokens: false,
            previous_action: false,
            autoencoder,
            unet,
            text,
            matcher,
            dit,
            lodiff: LodiffConfig {
                train_steps: 1000,
                beta_start: 0.00085,
                beta_end: 0.012,
                zero_terminal_snr: true,
                timestep: 999,
                readout: Readout::Step,
                refresh_every: 4,
            },
            hidiff: HidiffConfig {
                train_steps: 100,
                ddim_steps: 10,
                cfg_scale: 1.5,
                execute_steps: 8,
                clip_sample: true,
                prediction: Prediction::V,
            },
            actions: ActionSpace::default_for(action_mode),
        })
    }

    /// The latent grid side: the image side over the autoencoder's downsampling.
    pub fn latent_size(&self) -> usize {
        self.image_size >> (self.autoencoder.channel_mult.len() - 1)
    }

    /// Every size within what a network on this harness can be (far above the `base` preset),
    /// so that a corrupt or hand-edited `config.json` is refused by name instead of building a
    /// network whose sizes overflow or exhaust memory.
    fn check_sizes(&self) -> Result<(), String> {
        let (a, u, t, m, d) = (
            &self.autoencoder,
            &self.unet,
            &self.text,
            &self.matcher,
            &self.dit,
        );
        let sizes: [(&str, usize, usize, usize); 27] = [
            ("image_size", self.image_size, 1, 2048),
            ("frames", self.frames, 1, 64),
            ("autoencoder.base_channels", a.base_channels, 1, 1024),
            (
                "autoencoder.channel_mult (levels)",
                a.channel_mult.len(),
                1,
                8,
            ),
            ("autoencoder.res_blocks", a.res_blocks, 0, 16),
            ("autoencoder.latent_channels", a.latent_channels, 1, 64),
            ("unet.model_channels", u.model_channels, 1, 2048),
            ("unet.channel_mult (levels)", u.channel_mult.len(), 1, 8),
            ("unet.res_blocks", u.res_blocks, 0, 16),
            (
                "unet.attention_resolutions (count)",
                u.attention_resolutions.len(),
                0,
                8,
            ),
            ("unet.head_channels", u.head_channels, 1, 1024),
            ("text.context_length", t.context_length, 1, 512),
            ("text.width", t.width, 1, 4096),
            ("text.layers", t.layers, 0, 64),
            ("text.heads", t.heads, 1, 64),
            ("text.context_dim", t.context_dim, 1, 4096),
            ("matcher.embed_dim", m.embed_dim, 1, 4096),
            ("matcher.hidden_dim", m.hidden_dim, 1, 4096),
            ("matcher.layers", m.layers, 0, 64),
            ("matcher.heads", m.heads, 1, 64),
            ("matcher.tokens", m.tokens, 1, 256),
            ("dit.depth", d.depth, 0, 64),
            ("dit.hidden", d.hidden, 1, 4096),
            ("dit.heads", d.heads, 1, 64),
            ("dit.mlp_ratio", d.mlp_ratio, 1, 16),
            ("dit.chunk", d.chunk, 1, 1024),
            ("hidiff.train_steps", self.hidiff.train_steps, 1, 100_000),
        ];
        for (name, value, low, high) in sizes {
            if !(low..=high).contains(&value) {
                return Err(format!("{name} {value} is outside {low}..={high}"));
            }
        }
        if !(1..=100_000).contains(&self.lodiff.train_steps) {
            return Err(format!(
                "lodiff.train_steps {} is outside 1..=100000",
                self.lodiff.train_steps
            ));
        }
        for (name, mults) in [
            ("autoencoder.channel_mult", &a.channel_mult),
            ("unet.channel_mult", &u.channel_mult),
            ("unet.attention_resolutions", &u.attention_resolutions),
        ] {
            if let Some(bad) = mults.iter().find(|&&k| !(1..=64).contains(&k)) {
                return Err(format!("{name} holds {bad}, outside 1..=64"));
            }
        }
        Ok(())
    }

    /// Checks the shapes fit together; the message names the offending field.
    pub fn validate(&self) -> Result<(), String> {
        self.check_sizes()?;
        let check = |ok: bool, message: String| if ok { Ok(()) } else { Err(message) };
        check(self.frames >= 1, "frames must be at least 1".into())?;
        check(
            self.image_size
                .is_multiple_of(1 << (self.autoencoder.channel_mult.len() - 1)),
            format!(
                "image_size {} is not divisible by the autoencoder's downsampling",
                self.image_size
            ),
        )?;
        let latent = self.latent_size();
        check(
            latent.is_multiple_of(1 << (self.unet.channel_mult.len() - 1)),
            format!("the {latent}px latent is not divisible by the UNet's downsampling"),
        )?;
        for (name, width, heads) in [
            ("text.width", self.text.width, self.text.heads),
            (
                "matcher.hidden_dim",
                self.matcher.hidden_dim,
                self.matcher.heads,
            ),
            ("dit.hidden", self.dit.hidden, self.dit.heads),
        ] {
            check(
                heads > 0 && width % heads == 0,
                format!("{name} {width} is not divisible by its {heads} heads"),
            )?;
        }
        for mult in &self.unet.channel_mult {
            let channels = self.unet.model_channels * mult;
            check(
                channels.is_multiple_of(self.unet.head_channels),
                format!(
                    "unet level width {channels} is not divisible by head_channels {}",
                    self.unet.head_channels
                ),
            )?;
        }
        check(
            self.lodiff.timestep < self.lodiff.train_steps,
            format!(
                "lodiff.timestep {} must be below lodiff.train_steps {}",
                self.lodiff.timestep, self.lodiff.train_steps
            ),
        )?;
        check(
            self.hidiff.ddim_steps >= 1 && self.hidiff.ddim_steps <= self.hidiff.train_steps,
            format!(
                "hidiff.ddim_steps {} must be in 1..={}",
                self.hidiff.ddim_steps, self.hidiff.train_steps
            ),
        )?;
        check(
            self.hidiff.execute_steps >= 1 && self.hidiff.execute_steps <= self.dit.chunk,
            format!(
                "hidiff.execute_steps {} must be in 1..={} (the chunk)",
                self.hidiff.execute_steps, self.dit.chunk
            ),
        )?;
        check(
            self.lodiff.refresh_every >= 1,
            "lodiff.refresh_every must be at least 1".into(),
        )?;
        check(
            self.text.context_length >= 2,
            "text.context_length must hold the start and end tokens".into(),
        )?;
        let expected = match self.actions.mode {
            ActionMode::EePose => 4 + self.actions.rotation.dim(),
            ActionMode::EeDelta => 7,
            _ => 8,
        };
        check(
            self.actions.mode == ActionMode::EePose
                || self.actions.rotation == RotationEncoding::Euler,
            format!(
                "actions.rotation {:?} is for ee_pose, not {}",
                self.actions.rotation,
                self.actions.mode.name()
            ),
        )?;
        check(
            self.actions.low.len() == expected && self.actions.high.len() == expected,
            format!(
                "actions.low and actions.high need {expected} values for {}",
                self.actions.mode.name()
            ),
        )?;
        Ok(())
    }
}

fn enabled() -> bool {
    true
}

fn is_false(value: &bool) -> bool {
    !value
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn six_d_rotations_round_trip_through_yaw_180_where_euler_jumps() {
        let six = RotationEncoding::SixD;
        for yaw in [-3.13, -1.0, 0.0, 2.0, 3.13] {
            let q = UnitQuaternion::from_euler_angles(0.1, -0.2, yaw);
            assert!(six.decode(&six.encode(&q)).angle_to(&q) < 1e-9);
        }
        let (a, b) = (
            UnitQuaternion::from_euler_angles(3.1, 0.0, 3.13),
            UnitQuaternion::from_euler_angles(3.1, 0.0, -3.13),
        );
        let gap = |e: RotationEncoding| {
            e.encode(&a)
                .iter()
                .zip(e.encode(&b))
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max)
        };
        assert!(gap(RotationEncoding::SixD) < 0.05, "0.023 rad apart");
        assert!(gap(RotationEncoding::Euler) > 6.0);
        // A perturbed prediction still decodes to a rotation near the original.
        let noisy: Vec<f64> = six.encode(&a).iter().map(|v| v * 1.3 + 0.01).collect();
        assert!(six.decode(&noisy).angle_to(&a) < 0.05);
        assert_eq!(six.decode(&[0.0; 6]), UnitQuaternion::identity());
    }

    #[test]
    fn checkpoints_without_a_rotation_field_read_as_euler() {
        let space = ActionSpace::default_for(ActionMode::EePose);
        let json = serde_json::to_string(&space).unwrap();
        assert!(!json.contains("rotation"));
        let back: ActionSpace = serde_json::from_str(&json).unwrap();
        assert_eq!(back.rotation, RotationEncoding::Euler);
        let six = ActionSpace {
            rotation: RotationEncoding::SixD,
            ..space
        };
        let back: ActionSpace =
            serde_json::from_str(&serde_json::to_string(&six).unwrap()).unwrap();
        assert_eq!(back.rotation, RotationEncoding::SixD);
    }
}
