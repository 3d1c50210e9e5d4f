//! The command line, one thin file per subcommand (parse, call the engine, print):
//! `harness [run] --task T ...` (the default subcommand), `harness robot ...`, and the rest.

pub mod bench;
pub mod checkpoint;
pub mod collect;
pub mod compare;
pub mod export;
pub mod list;
pub mod merge;
pub mod nightly;
pub mod render;
pub mod replay;
pub mod report;
pub mod risk;
pub mod robot;
pub mod robustness;
pub mod run;
pub mod serve;
pub mod snapshot;
pub mod train;

use clap::{Parser, Subcommand};

use crate::failure::Failure;
use robot::RobotCommand;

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
    Bench(bench::BenchCommand),
    /// Check that rendering works here: adapter, backend, driver and a test render's time.
    Doctor(render::DoctorArgs),
    /// Render a scene's cameras to PNG files (RGB, depth in millimetres, segmentation).
    Render(render::RenderArgs),
    /// The tasks: variations, instructions, success conditions and step limits.
    List(list::ListArgs),
    /// Expert demonstrations for training: per-step frames, robot state, actions in every action
    /// mode and keyframe flags, one folder per episode.
    Collect(collect::CollectArgs),
    /// A collected dataset in LeRobot's format (v3.0 or v2.1; AV1 video or PNG frames), for
    /// training other policies on the harness's tasks.
    Export(export::ExportArgs),
    /// Co-train MinD on collected demonstrations (video, action and alignment losses), with a
    /// loss log, a plot, checkpoints and --resume.
    Train(mind::training::TrainArgs),
    /// What a MinD checkpoint holds (models, action modes, sizes, provenance, hash); --export
    /// writes a copy for shipping with f16 weights.
    Checkpoint(checkpoint::CheckpointArgs),
    /// Serve this project's policies (mind, expert) over openpi's websocket protocol, for Python
    /// clients such as openpi-client's WebsocketClientPolicy.
    Serve(serve::ServeArgs),
    /// Compare two runs per task: exact McNemar on flipped seeds (or Fisher), Holm across tasks,
    /// speed regressions; exit 1 on a regression.
    Compare(compare::CompareArgs),
    /// The nightly regression job: re-run a committed baseline's experiment, compare, write the
    /// comparison and a Bencher (BMF) file; exit 1 on a regression. --update writes a baseline.
    Nightly(nightly::NightlyArgs),
    /// One policy under every perturbation factor at stated levels, on the same seeds as an
    /// unperturbed run: success per factor with exact paired McNemar and Holm across factors, a
    /// table and a plot.
    // The campaign sets its runs' perturbations and folders itself: those run options are hidden
    // here (and refused if given).
    #[command(
        mut_arg("perturb", |a| a.hide(true)),
        mut_arg("resume", |a| a.hide(true)),
        mut_arg("shard", |a| a.hide(true)),
        mut_arg("shard_count", |a| a.hide(true)),
        mut_arg("out", |a| a.help(
            "The campaign's folder: one run folder per condition (none/, FACTOR=LEVEL/) and \
             robustness.{md,csv,json,svg}; the same --out again finishes a killed campaign \
             [default: runs/robustness-<utc>]"
        )),
    )]
    Robustness(Box<robustness::RobustnessArgs>),
    /// Join the shards (or resumed parts) of one run into one run folder.
    Merge(merge::MergeArgs),
    /// What an MCAP recording holds; with --verify, re-run it and check every step's state hash.
    Replay(replay::ReplayArgs),
    /// A self-contained HTML page for a run folder: success per task with intervals, speed, and
    /// every episode with its recording and video.
    Report(report::ReportArgs),
    /// MinD's implicit risk analysis on a run recorded with --record latents: PCA of the latents
    /// by outcome and a cross-validated failure predictor (AUROC, TPR, TNR with intervals)
    /// beside predictors without latents.
    Risk(risk::RiskArgs),
}

pub use crate::run::args::RunArgs;

/// The whole command for `args` (the program name first): parse, log, run, report. The exit code
/// is returned, not taken: the binary and the Python package's `harness` script both end with it.
pub fn main<I, T>(args: I) -> u8
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            // clap's own rendering: usage errors on stderr (exit 2), --help and --version on stdout.
            let _ = e.print();
            return if e.use_stderr() { 2 } else { 0 };
        }
    };
    crate::logging::init(cli.verbose);
    crate::interrupt::file_size_limit_is_an_error();
    match run(cli) {
        Ok(()) => 0,
        Err(failure) => {
            eprintln!("error: {failure}");
            failure.exit_code()
        }
    }
}

pub fn run(cli: Cli) -> Result<(), Failure> {
    match cli.command {
        Some(Command::Robot(command)) => robot::run(command),
        Some(Command::Bench(command)) => bench::run(command),
        Some(Command::Doctor(args)) => render::doctor(args),
        Some(Command::Render(args)) => render::render(args),
        Some(Command::List(args)) => list::list(args),
        Some(Command::Run(args)) => run::run(*args),
        Some(Command::Merge(args)) => merge::merge(args),
        Some(Command::Collect(args)) => collect::collect(args),
        Some(Command::Export(args)) => export::export(args),
        Some(Command::Train(args)) => train::train(args),
        Some(Command::Serve(args)) => serve::serve(args),
        Some(Command::Checkpoint(args)) => checkpoint::checkpoint(args),
        Some(Command::Nightly(args)) => match nightly::nightly(args)? {
            true => Err(Failure::Negative(
                "regression against the baseline (see the comparison above)".into(),
            )),
            false => Ok(()),
        },
        Some(Command::Compare(args)) => match compare::compare_runs(&args)? {
            true => Err(Failure::Negative(
                "regression: the current run is worse than the base (see above)".into(),
            )),
            false => Ok(()),
        },
        Some(Command::Robustness(args)) => robustness::robustness(*args),
        Some(Command::Replay(args)) => replay::replay(args),
        Some(Command::Report(args)) => report::report(args),
        Some(Command::Risk(args)) => risk::risk(args),
        None => run::run(cli.run),
    }
}
