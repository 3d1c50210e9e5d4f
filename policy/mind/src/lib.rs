//! MinD (Manipulate in Dream): a slow video-diffusion "imagination" (LoDiff-Visual), a matcher
//! (DiffMatcher) and a fast action-diffusion policy (HiDiff-Policy), on burn's CPU backend
//! (`flex`) or a GPU (wgpu, CUDA).
//!
//! - [`device`]: where the tensors live (`--device cpu | wgpu | cuda | libtorch`);
//! - [`config`]: the presets (`tiny`, `small` = MinD-S, `base` = MinD-B) and every option;
//! - [`schedule`]: both diffusion schedules, DDIM and classifier-free guidance on plain numbers;
//! - [`layers`]: attention, transformer layers, timestep embeddings, residual blocks;
//! - [`autoencoder`], [`unet`]: LoDiff-Visual; [`text`]: the instruction encoder;
//! - [`matcher`]: DiffMatcher; [`dit`]: HiDiff-Policy's DiT;
//! - [`model`]: the whole model, checkpoints and the inference steps;
//! - [`train`]: the co-training losses; [`training`]: the training loop (`harness train`), with
//!   its data, augmentation and latent cache in `dataset` (kept for `--resume` by
//!   `latent_cache`; what a resumed run must keep in `recipe`) and its micro-batches on parallel
//!   threads in [`micro_batch`]; [`train_plot`]: its loss curves;
//! - [`policy`]: MinD as a [`policy::Policy`] with dual-rate execution and interventions;
//! - [`keyframe_error`]: how far a checkpoint's plans land from a dataset's recorded actions.

/// The ML framework MinD is written in.
pub use burn;

mod adamw_state;
pub mod autoencoder;
pub mod config;
mod dataset;
mod ema;
pub use dataset::read_demonstrations;
pub mod device;
pub mod dit;
pub mod keyframe_error;
mod latent_cache;
pub mod layers;
pub mod matcher;
pub mod micro_batch;
pub mod model;
pub mod policy;
mod recipe;
pub mod schedule;
pub mod text;
pub mod train;
mod train_args;
pub mod train_plot;
pub mod training;
pub mod unet;
