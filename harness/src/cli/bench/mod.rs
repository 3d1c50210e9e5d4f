//! `harness bench`: the benchmark commands (sim, render, episode, policy); the sim and render
//! measurements are `crate::bench`.

pub mod episode;
pub mod policy;
pub mod sweep;

use clap::{Args, Subcommand};

use crate::bench::sim::{measure as measure_sim, SimBenchResult};
use crate::bench::Spread;
use crate::failure::Failure;
use crate::sim::SimConfig;

#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// Physics steps/s and control steps/s on the anchor scene (Panda on a table, five 5 cm cubes,
    /// sinusoidal joint targets). Pin it to one core to compare with the anchors:
    /// `taskset -c 0 harness bench sim`.
    Sim(SimBenchArgs),
    /// Renders/s of the anchor scene's front camera at 128x128 RGB, of front + wrist per call, and
    /// control steps/s with one render each (the anchors' "lean" figures). Pin it to one core to
    /// compare: `taskset -c 0 harness bench render`.
    Render(RenderBenchArgs),
    /// Whole episodes of the expert on every task: episodes/s and actions/s of the full loop
    /// (simulation, rendering of the cameras, policy), split into its parts.
    Episode(episode::EpisodeBenchArgs),
    /// MinD's latency per call split into LoDiff-Visual, DiffMatcher and HiDiff-Policy, with
    /// parameter counts and the policy rates with a full re-plan every step and with chunks:
    /// `harness bench policy --config tiny|small|base`.
    Policy(policy::PolicyBenchArgs),
    /// Whole sweeps as users run them (`harness run --task all --trials 25 --workers 2`): the
    /// expert, the expert recording MCAP, and MinD, each in its own process; wall time,
    /// episodes/hour and peak RSS. `--binary OLD --binary NEW` interleaves two builds.
    Sweep(sweep::SweepBenchArgs),
}

#[derive(Debug, Args)]
pub struct RenderBenchArgs {
    #[arg(long, default_value_t = 5)]
    pub repeats: usize,
    /// Wall seconds per repeat.
    #[arg(long, default_value_t = 1.0)]
    pub seconds: f64,
    #[arg(long, default_value_t = 128)]
    pub size: u32,
    /// Render this task's scene (its episode for seed 0) instead of the anchor scene.
    #[arg(long)]
    pub task: Option<String>,
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub quality: crate::cli::render::QualityArgs,
}

#[derive(Debug, Args)]
pub struct SimBenchArgs {
    /// Timed repeats; the figures are their median (min and max shown too).
    #[arg(long, default_value_t = 5)]
    pub repeats: usize,
    /// Simulated seconds per repeat (the anchors use 5 s).
    #[arg(long, default_value_t = 5.0)]
    pub seconds: f64,
    /// Also measure the anchor setting at each of these rapier solver iteration counts (its
    /// substeps per physics step), comma-separated: what each costs and how well it tracks.
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    pub solver_iterations: Vec<usize>,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

pub fn run(command: BenchCommand) -> Result<(), Failure> {
    match command {
        BenchCommand::Render(args) => bench_render(&args),
        BenchCommand::Episode(args) => episode::bench_episode(&args),
        BenchCommand::Policy(args) => policy::bench_policy(&args),
        BenchCommand::Sweep(args) => sweep::bench_sweep(&args),
        BenchCommand::Sim(args) => {
            if args.repeats == 0 || !(args.seconds.is_finite() && args.seconds > 0.0) {
                return Err(Failure::Input(
                    "--repeats must be >= 1 and --seconds > 0".to_string(),
                ));
            }
            // The anchors' dt of 2 ms is about the default's substep (240 Hz, 2 substeps of
            // 2.1 ms): one solver substep per step keeps the fidelity the default has.
            let anchor = SimConfig {
                physics_hz: 500.0,
                solver_iterations: 1,
                ..SimConfig::default()
            };
            if args.solver_iterations.contains(&0) {
                return Err(Failure::Input(
                    "--solver-iterations: each count must be >= 1".to_string(),
                ));
            }
            let mut settings = vec![
                (
                    "anchor: dt 2 ms, 25 steps per control step (as PyBullet and MuJoCo), 1 solver substep".to_string(),
                    anchor.clone(),
                ),
                ("harness default".to_string(), SimConfig::default()),
            ];
            for &n in &args.solver_iterations {
                settings.push((
                    format!("anchor with {n} solver iterations"),
                    SimConfig {
                        solver_iterations: n,
                        ..anchor.clone()
                    },
                ));
            }
            let results = settings
                .into_iter()
                .map(|(label, config)| measure_sim(args.repeats, args.seconds, label, config))
                .collect::<Result<Vec<SimBenchResult>, String>>()
                .map_err(Failure::Negative)?;
            let peak_rss = crate::bench::peak_rss_mib();
            if args.json {
                let out = serde_json::json!({ "results": results, "peak_rss_mib": peak_rss });
                println!(
                    "{}",
                    serde_json::to_string_pretty(&out).expect("serialisable")
                );
            } else {
                print_table(&results, peak_rss);
            }
            Ok(())
        }
    }
}

fn print_table(results: &[SimBenchResult], peak_rss: Option<f64>) {
    println!("harness bench sim: anchor scene, {} repeats of {} s simulated; min / median / max, wall clock", results[0].repeats, results[0].simulated_seconds);
    for r in results {
        println!("\n{}", r.setting);
        println!(
            "  physics dt {:.4} s, {} substeps per 20 Hz control step, {} solver iterations",
            r.physics_dt_s, r.substeps_per_control_step, r.solver_iterations
        );
        let s = &r.physics_steps_per_s;
        println!(
            "  physics steps/s           {:>9.0} / {:>9.0} / {:>9.0}",
            s.min, s.median, s.max
        );
        let s = &r.control_steps_per_s;
        println!(
            "  control steps/s (no render){:>8.1} / {:>9.1} / {:>9.1}",
            s.min, s.median, s.max
        );
        println!("  real-time factor          {:>9.1}x", r.real_time_factor);
        println!("  mean active contact pairs {:>9.2}", r.mean_contact_pairs);
        println!("  cubes pushed (xy, m)      {:?}", r.cube_xy_displacement_m);
        println!(
            "  max joint tracking error  {:>9.4} rad",
            r.max_joint_tracking_error_rad
        );
    }
    if let Some(rss) = peak_rss {
        println!("\npeak RSS {rss:.0} MiB");
    }
}

fn bench_render(args: &RenderBenchArgs) -> Result<(), Failure> {
    if args.repeats == 0
        || !(args.seconds.is_finite() && args.seconds > 0.0)
        || args.size == 0
        || args.size > 4096
    {
        return Err(Failure::Input(
            "--repeats must be >= 1, --seconds > 0 and --size in 1..=4096".to_string(),
        ));
    }
    let scene = match &args.task {
        Some(name) => {
            let task = tasks::lookup(name).map_err(Failure::Input)?;
            tasks::episode(task.as_ref(), 0, 0)
                .map_err(Failure::Input)?
                .scene
        }
        None => crate::sim::scenes::anchor_scene(),
    };
    let result = crate::bench::render::measure(
        &scene,
        args.repeats,
        args.seconds,
        args.size,
        args.quality.options(),
    )
    .map_err(Failure::Negative)?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&result).expect("serialisable")
        );
    } else {
        let a = &result.adapter;
        let quality = args.quality.describe();
        let scene = match &args.task {
            Some(task) => format!("{task} (seed 0)"),
            None => "anchor scene".to_string(),
        };
        println!("harness bench render: {scene}, {}x{}, {quality}, {} on {} ({}); min / median / max of {} repeats", args.size, args.size, a.name, a.backend, a.device_type, args.repeats);
        let row = |label: &str, s: &Spread| {
            println!(
                "  {label:<44} {:>8.1} / {:>8.1} / {:>8.1}",
                s.min, s.median, s.max
            )
        };
        row("front RGB renders/s", &result.front_rgb_renders_per_s);
        row(
            "front + wrist RGB (one call) per s",
            &result.front_and_wrist_renders_per_s,
        );
        row(
            "front RGB + depth + segmentation per s",
            &result.front_rgb_depth_segmentation_renders_per_s,
        );
        row(
            "control steps/s (1 render + 25 substeps)",
            &result.control_steps_with_render_per_s,
        );
    }
    Ok(())
}
