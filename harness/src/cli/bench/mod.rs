//! `harness bench sim`: physics and control-step rates on the anchor scene of
//! `../shared/anchors/README.md`, measured the way the PyBullet and MuJoCo anchors are.

pub mod episode;
pub mod mind_policy;

use std::time::Instant;

use clap::{Args, Subcommand};
use policy::ActionMode;
use serde::Serialize;
use tasks::WorldView;

use crate::failure::Failure;
use crate::render::{self, CameraRequest, Outputs, Renderer};
use crate::sim::{scenes, SimConfig, World};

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
    /// `harness bench policy --policy mind --config tiny|small|base`.
    Policy(mind_policy::PolicyBenchArgs),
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
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// The anchors' joint-target sinusoid, q(t) = Q0 + A sin(2 pi F t + phase): it sweeps the hand
/// through the cubes.
const Q0: [f64; 7] = [0.0, 0.46, 0.0, -2.20, 0.0, 2.62, 0.785];
const QA: [f64; 7] = [0.45, 0.10, 0.10, 0.15, 0.10, 0.10, 0.40];
const QF: [f64; 7] = [0.20, 0.35, 0.30, 0.25, 0.40, 0.35, 0.50];
const QP: [f64; 7] = [
    0.0,
    -std::f64::consts::FRAC_PI_2,
    0.0,
    0.0,
    0.0,
    -std::f64::consts::FRAC_PI_2,
    0.0,
];

fn q_target(t: f64) -> [f64; 7] {
    std::array::from_fn(|i| Q0[i] + QA[i] * (2.0 * std::f64::consts::PI * QF[i] * t + QP[i]).sin())
}

#[derive(Debug, Serialize)]
pub struct Spread {
    pub min: f64,
    pub median: f64,
    pub max: f64,
}

impl Spread {
    fn of(mut values: Vec<f64>) -> Spread {
        values.sort_by(f64::total_cmp);
        Spread {
            min: values[0],
            median: values[values.len() / 2],
            max: values[values.len() - 1],
        }
    }
}

#[derive(Debug, Serialize)]
pub struct SimBenchResult {
    pub setting: &'static str,
    pub physics_dt_s: f64,
    pub substeps_per_control_step: usize,
    pub solver_iterations: usize,
    /// Physics steps per wall-clock second (no rendering, no policy).
    pub physics_steps_per_s: Spread,
    /// Control steps (one action plus its physics substeps) per wall-clock second, without
    /// rendering: comparable to the anchors' physics-only rate divided by their substeps.
    pub control_steps_per_s: Spread,
    /// Simulated seconds per wall-clock second (median).
    pub real_time_factor: f64,
    /// Mean active contact pairs per control step (the anchors see about 20).
    pub mean_contact_pairs: f64,
    /// How far each cube was pushed over one repeat (m): the sweep must actually hit them.
    pub cube_xy_displacement_m: Vec<f64>,
    pub max_joint_tracking_error_rad: f64,
    pub repeats: usize,
    pub simulated_seconds: f64,
}

pub fn run(command: BenchCommand) -> Result<(), Failure> {
    match command {
        BenchCommand::Render(args) => bench_render(&args),
        BenchCommand::Episode(args) => episode::bench_episode(&args),
        BenchCommand::Policy(args) => mind_policy::bench_policy(&args),
        BenchCommand::Sim(args) => {
            if args.repeats == 0 || !(args.seconds.is_finite() && args.seconds > 0.0) {
                return Err(Failure::Input(
                    "--repeats must be >= 1 and --seconds > 0".to_string(),
                ));
            }
            let anchor = SimConfig {
                physics_hz: 500.0,
                ..SimConfig::default()
            };
            let results = [
                bench(
                    &args,
                    "anchor: dt 2 ms, 25 substeps (as PyBullet and MuJoCo)",
                    anchor,
                )?,
                bench(&args, "harness default", SimConfig::default())?,
            ];
            let peak_rss = peak_rss_mib();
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

fn bench(
    args: &SimBenchArgs,
    setting: &'static str,
    config: SimConfig,
) -> Result<SimBenchResult, Failure> {
    let substeps = config.substeps();
    let control_steps = (args.seconds * config.control_hz).round() as usize;
    let (mut physics_rates, mut control_rates) = (Vec::new(), Vec::new());
    let (mut contacts, mut displacement, mut tracking) = (0.0, Vec::new(), 0.0f64);
    for repeat in 0..args.repeats {
        let mut scene = scenes::anchor_scene();
        scene.robot.arm_joints = q_target(0.0);
        let mut world =
            World::new(&scene, config.clone()).map_err(|e| Failure::Negative(e.to_string()))?;
        let start: Vec<_> = (0..5)
            .map(|i| {
                world
                    .body_pose(&format!("cube{i}"))
                    .unwrap()
                    .translation
                    .vector
            })
            .collect();
        let mut never = |_: &World| false;
        let mut contact_sum = 0usize;
        let began = Instant::now();
        for step in 0..control_steps {
            let q = q_target(world.time());
            let action = [q[0], q[1], q[2], q[3], q[4], q[5], q[6], 1.0];
            world
                .act(ActionMode::JointPosition, &action, &mut never)
                .map_err(|e| {
                    Failure::Negative(format!("the anchor scene failed at step {step}: {e}"))
                })?;
            if repeat == 0 {
                contact_sum += world.active_contact_pairs();
                let error = world
                    .arm_joints()
                    .iter()
                    .zip(q_target(world.time()))
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                tracking = tracking.max(error);
            }
        }
        let wall = began.elapsed().as_secs_f64();
        physics_rates.push((control_steps * substeps) as f64 / wall);
        control_rates.push(control_steps as f64 / wall);
        if repeat == 0 {
            contacts = contact_sum as f64 / control_steps as f64;
            displacement = (0..5)
                .map(|i| {
                    let end = world
                        .body_pose(&format!("cube{i}"))
                        .unwrap()
                        .translation
                        .vector;
                    ((end - start[i]).xy().norm() * 1000.0).round() / 1000.0
                })
                .collect();
        }
    }
    let physics_steps_per_s = Spread::of(physics_rates);
    let real_time_factor = physics_steps_per_s.median * config.physics_dt();
    Ok(SimBenchResult {
        setting,
        physics_dt_s: config.physics_dt(),
        substeps_per_control_step: substeps,
        solver_iterations: config.solver_iterations,
        physics_steps_per_s,
        control_steps_per_s: Spread::of(control_rates),
        real_time_factor,
        mean_contact_pairs: (contacts * 100.0).round() / 100.0,
        cube_xy_displacement_m: displacement,
        max_joint_tracking_error_rad: (tracking * 1e4).round() / 1e4,
        repeats: args.repeats,
        simulated_seconds: args.seconds,
    })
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

/// VmHWM from /proc (Linux only).
fn peak_rss_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

#[derive(Debug, Serialize)]
struct RenderBenchResult {
    adapter: render::gpu::AdapterReport,
    image_size: u32,
    msaa: bool,
    shadows: bool,
    /// Front camera, RGB only, read back to the CPU.
    front_rgb_renders_per_s: Spread,
    /// Front and wrist cameras in one call, RGB only: calls per second.
    front_and_wrist_renders_per_s: Spread,
    /// Front camera with RGB, depth and segmentation.
    front_rgb_depth_segmentation_renders_per_s: Spread,
    /// One front RGB render plus one control step of physics at the anchors' settings (dt 2 ms,
    /// 25 substeps), the anchors' "control steps / s, lean render".
    control_steps_with_render_per_s: Spread,
    repeats: usize,
}

fn timed(seconds: f64, mut work: impl FnMut() -> Result<(), Failure>) -> Result<f64, Failure> {
    let started = Instant::now();
    let mut count = 0u64;
    while started.elapsed().as_secs_f64() < seconds {
        work()?;
        count += 1;
    }
    Ok(count as f64 / started.elapsed().as_secs_f64())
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
    let fail = |e: String| Failure::Negative(e);
    let anchor = SimConfig {
        physics_hz: 500.0,
        ..SimConfig::default()
    };
    let mut world = World::new(&scenes::anchor_scene(), anchor).map_err(|e| fail(e.to_string()))?;
    let gpu = render::gpu::open(None).map_err(|e| fail(e.to_string()))?;
    let mut renderer = Renderer::with_options(gpu, args.quality.options());
    renderer.load(&world).map_err(|e| fail(e.to_string()))?;
    let camera = |name: &str| CameraRequest {
        name: name.to_string(),
        width: args.size,
        height: args.size,
    };
    let front = [camera("front")];
    let both = [camera("front"), camera("wrist")];
    // Warm up: the first frames compile shaders and allocate targets.
    for _ in 0..5 {
        renderer
            .render(&world, &both, Outputs::ALL)
            .map_err(|e| fail(e.to_string()))?;
    }
    let (mut one, mut two, mut all, mut control) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut never = |_: &World| false;
    for _ in 0..args.repeats {
        one.push(timed(args.seconds, || {
            renderer
                .render(&world, &front, Outputs::RGB)
                .map(|_| ())
                .map_err(|e| fail(e.to_string()))
        })?);
        two.push(timed(args.seconds, || {
            renderer
                .render(&world, &both, Outputs::RGB)
                .map(|_| ())
                .map_err(|e| fail(e.to_string()))
        })?);
        all.push(timed(args.seconds, || {
            renderer
                .render(&world, &front, Outputs::ALL)
                .map(|_| ())
                .map_err(|e| fail(e.to_string()))
        })?);
        control.push(timed(args.seconds, || {
            let q = q_target(world.time());
            let action = [q[0], q[1], q[2], q[3], q[4], q[5], q[6], 1.0];
            world
                .act(ActionMode::JointPosition, &action, &mut never)
                .map_err(|e| fail(e.to_string()))?;
            renderer
                .render(&world, &front, Outputs::RGB)
                .map(|_| ())
                .map_err(|e| fail(e.to_string()))
        })?);
    }
    let result = RenderBenchResult {
        adapter: renderer.adapter().clone(),
        image_size: args.size,
        msaa: args.quality.msaa,
        shadows: args.quality.shadows,
        front_rgb_renders_per_s: Spread::of(one),
        front_and_wrist_renders_per_s: Spread::of(two),
        front_rgb_depth_segmentation_renders_per_s: Spread::of(all),
        control_steps_with_render_per_s: Spread::of(control),
        repeats: args.repeats,
    };
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&result).expect("serialisable")
        );
    } else {
        let a = &result.adapter;
        let quality = match (args.quality.msaa, args.quality.shadows) {
            (false, false) => "lean (no MSAA, no shadows)",
            (true, false) => "4x MSAA",
            (false, true) => "shadows",
            (true, true) => "4x MSAA + shadows",
        };
        println!("harness bench render: anchor scene, {}x{}, {quality}, {} on {} ({}); min / median / max of {} repeats", args.size, args.size, a.name, a.backend, a.device_type, args.repeats);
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
