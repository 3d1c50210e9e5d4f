//! The engine and the CLI of the benchmark harness.
//!
//! Today: the `harness` binary with its `robot` subcommands over the `robots` crate. The rapier world,
//! the wgpu renderer, the episode loop and evaluation runs land here next (issues [B], [C], [F]).

pub mod bench;
pub mod bench_episode;
pub mod bench_policy;
pub mod checkpoint_cmd;
pub mod cli;
pub mod collect;
pub mod compare_cmd;
pub mod episode;
pub mod failure;
pub mod list_cmd;
pub mod logging;
pub mod nightly;
pub mod recording;
pub mod render;
pub mod render_cmd;
pub mod replay_cmd;
pub mod report_cmd;
pub mod robot_cmd;
pub mod rollout;
pub mod run;
pub mod serve;
pub mod sim;
pub mod train;
pub mod train_plot;
