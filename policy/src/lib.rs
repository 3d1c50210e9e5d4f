//! The policy interface (observation, action) and the policies: MinD, expert, remote, baselines.
//!
//! - [`action`]: the action modes every policy and the engine agree on;
//! - [`observation`]: what a policy sees; [`policy`]: the [`Policy`] trait;
//! - [`expert`]: the scripted expert; [`baselines`]: `zero` and `random`.
//!
//! - [`mind`]: MinD (built by the harness from `--checkpoint` or `--random-init`, so not in
//!   [`built_in`]).
//!
//! Remote policies arrive with [J] (#11).

/// The ML framework MinD is written in, for the trainer in `harness`.
pub use burn;

pub mod action;
pub mod baselines;
pub mod expert;
pub mod mind;
pub mod observation;
pub mod policy;
pub mod remote;

pub use action::ActionMode;
pub use observation::{Image, Observation, RobotState};
pub use policy::{EpisodeStart, Policy, PolicyError};

/// The policies `--policy` names, built in this process.
pub const BUILT_IN: [&str; 3] = ["expert", "random", "zero"];

/// A fresh instance of a built-in policy by name.
pub fn built_in(name: &str) -> Option<Box<dyn Policy>> {
    match name {
        "expert" => Some(Box::new(expert::Expert::new())),
        "random" => Some(Box::new(baselines::Random::default())),
        "zero" => Some(Box::new(baselines::Zero::default())),
        _ => None,
    }
}
