//! The policy interface (observation, action) and the policies that need no ML framework: the
//! scripted expert, the baselines and the remote client. MinD is the `mind` crate beneath it, so
//! nothing else compiles burn.
//!
//! - [`action`]: the action modes every policy and the engine agree on (defined in `robots`, the
//!   lowest crate, because tasks declare theirs too);
//! - [`observation`]: what a policy sees; [`policy`]: the [`Policy`] trait;
//! - [`expert`]: the scripted expert; [`baselines`]: `zero` and `random`;
//! - [`remote`]: a policy served over openpi's websocket protocol;
//! - [`demos`]: the demonstration dataset format (`harness collect` writes it, `harness train`
//!   reads it).

pub use robots::action;

pub mod baselines;
pub mod demos;
pub mod expert;
pub mod observation;
pub mod policy;
pub mod remote;

pub use action::ActionMode;
pub use observation::{Image, Observation, RobotState};
pub use policy::{EpisodeStart, Policy, PolicyError};
