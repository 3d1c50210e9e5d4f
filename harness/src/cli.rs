//! The command line: `harness [run] --task T ...` (the default subcommand) and `harness robot ...`.

use clap::{Parser, Subcommand};

use crate::failure::Failure;
use crate::robot_cmd::{self, RobotCommand};

#[derive(Debug, Parser)]
#[command(
    name = "harness",
    version,
    about = "Simulation-in-the-loop benchmark harness for robot manipulation policies (MinD first).",
    long_about = "Simulation-in-the-loop benchmark harness for robot manipulation policies (MinD first).\n\n\
        A rapier world with a Franka Panda recreates RLBench tasks and real-world Franka tasks, renders \
        off-screen with wgpu, runs a policy over seeded episodes and records success and speed.\n\n\
        Without a subcommand, the arguments are those of `harness run`.",
    args_conflicts_with_subcommands = true,
    subcommand_negates_reqs = true
)]
pub struct Cli {
    /// More log output on stderr (-v info, -vv debug); RUST_LOG overrides it.
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    pub verbose: u8,

    #[command(subcommand)]
    pub command: Option<Command>,

    #[command(flatten)]
    pub run: RunArgs,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Evaluate a policy on tasks over seeded episodes (the default subcommand).
    Run(Box<RunArgs>),
    /// Inspect a robot description: the built-in Franka Panda or your own URDF.
    #[command(subcommand)]
    Robot(RobotCommand),
    /// Benchmarks: `bench sim` times the physics, `bench render` the renderer, `bench episode` whole
    /// expert episodes.
    #[command(subcommand)]
    Bench(crate::bench::BenchCommand),
    /// Check that rendering works here: adapter, backend, driver and a test render's time.
    Doctor(crate::render_cmd::DoctorArgs),
    /// Render a scene's cameras to PNG files (RGB, depth in millimetres, segmentation).
    Render(crate::render_cmd::RenderArgs),
    /// The tasks: variations, instructions, success conditions and step limits.
    List(crate::list_cmd::ListArgs),
    /// Expert demonstrations for training: per-step frames, robot state, actions in every action
    /// mode and keyframe flags, one folder per episode.
    Collect(crate::collect::CollectArgs),
    /// Co-train MinD on collected demonstrations (video, action and alignment losses), with a
    /// loss log, a plot, checkpoints and --resume.
    Train(crate::train::TrainArgs),
    /// What a MinD checkpoint holds (models, action modes, sizes, provenance, hash); --export
    /// writes a copy for shipping with f16 weights.
    Checkpoint(crate::checkpoint_cmd::CheckpointArgs),
    /// Serve this project's policies (mind, expert) over openpi's websocket protocol, for Python
    /// clients such as openpi-client's WebsocketClientPolicy.
    Serve(crate::serve::ServeArgs),
    /// Compare two runs per task: exact McNemar on flipped seeds (or Fisher), Holm across tasks,
    /// speed regressions; exit 1 on a regression.
    Compare(crate::compare_cmd::CompareArgs),
    /// The nightly regression job: re-run a committed baseline's experiment, compare, write the
    /// comparison and a Bencher (BMF) file; exit 1 on a regression. --update writes a baseline.
    Nightly(crate::nightly::NightlyArgs),
    /// Join the shards (or resumed parts) of one run into one run folder.
    Merge(crate::run::merge::MergeArgs),
    /// What an MCAP recording holds; with --verify, re-run it and check every step's state hash.
    Replay(crate::replay_cmd::ReplayArgs),
    /// A self-contained HTML page for a run folder: success per task with intervals, speed, and
    /// every episode with its recording and video.
    Report(crate::report_cmd::ReportArgs),
}

pub use crate::run::config::RunArgs;

pub fn run(cli: Cli) -> Result<(), Failure> {
    match cli.command {
        Some(Command::Robot(command)) => robot_cmd::run(command),
        Some(Command::Bench(command)) => crate::bench::run(command),
        Some(Command::Doctor(args)) => crate::render_cmd::doctor(args),
        Some(Command::Render(args)) => crate::render_cmd::render(args),
        Some(Command::List(args)) => crate::list_cmd::list(args),
        Some(Command::Run(args)) => crate::run::evaluate(*args),
        Some(Command::Merge(args)) => crate::run::merge::merge(args),
        Some(Command::Collect(args)) => crate::collect::collect(args),
        Some(Command::Train(args)) => crate::train::train(args),
        Some(Command::Serve(args)) => crate::serve::serve(args),
        Some(Command::Checkpoint(args)) => crate::checkpoint_cmd::checkpoint(args),
        Some(Command::Nightly(args)) => match crate::nightly::nightly(args)? {
            true => Err(Failure::Negative(
                "regression against the baseline (see the comparison above)".into(),
            )),
            false => Ok(()),
        },
        Some(Command::Compare(args)) => match crate::compare_cmd::compare_runs(&args)? {
            true => Err(Failure::Negative(
                "regression: the current run is worse than the base (see above)".into(),
            )),
            false => Ok(()),
        },
        Some(Command::Replay(args)) => crate::replay_cmd::replay(args),
        Some(Command::Report(args)) => crate::report_cmd::report(args),
        None => crate::run::evaluate(cli.run),
    }
}
