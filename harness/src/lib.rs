//! The engine and the CLI of the benchmark harness.
//!
//! The engine, which never exits or parses arguments and prints nothing but `run`'s progress bar on
//! a terminal (its other progress, a line per episode, goes to `tracing` at info, target
//! `harness::progress`):
//! - [`sim`]: the rapier world built from a task's scene; [`render`]: the wgpu renderer of a world;
//! - [`engine`]: one task episode stepped action by action ([`engine::Env`]), the API every client
//!   (the CLI, the Python package) drives;
//! - [`rollout`]: a policy's episode on the engine, reported to [`rollout::EpisodeSink`]s;
//!   [`recording`]: the sinks (MCAP, GIF, demonstrations);
//! - [`run`]: evaluation runs from a typed [`run::config::RunConfig`]: plans, workers, run folders,
//!   merging;
//! - [`bench`]: the measurements of `harness bench` (sim, render, episode, policy);
//! - [`serve`]: the policy server of `harness serve` (openpi's protocol).
//!
//! Its clients: [`cli`], one thin file per subcommand of the `harness` binary. [`failure`]: how a
//! command fails and its exit code; [`logging`]: `tracing` on stderr; [`interrupt`]: SIGINT and
//! SIGTERM during a run.

pub mod bench;
pub mod cli;
pub mod engine;
pub mod failure;
pub mod interrupt;
pub mod logging;
pub mod perturb;
pub mod recording;
pub mod render;
pub mod rollout;
pub mod run;
pub mod serve;
pub mod sim;
