//! `harness bench episode`: whole-episode throughput of the expert on every task, one thread,
//! rendering the cameras each step as a policy that reads images would need.

use std::time::Instant;

use clap::Args;
use serde::Serialize;

use crate::engine::{episode_start, Env, EpisodeConfig};
use crate::failure::Failure;
use crate::render::Renderer;
use crate::rollout::rollout;

#[derive(Debug, Args)]
pub struct EpisodeBenchArgs {
    /// Episodes per task (seeds 0..N, variation 0).
    #[arg(long, default_value_t = 5)]
    pub episodes: u64,
    /// Cameras rendered each step, comma-separated, or `none`.
    #[arg(long, default_value = "front,wrist")]
    pub cameras: String,
    #[arg(long, default_value_t = 128)]
    pub image_size: u32,
    /// Only these tasks (repeatable) [default: all].
    #[arg(long = "task")]
    pub tasks: Vec<String>,
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Serialize)]
struct TaskFigures {
    task: String,
    action_mode: String,
    episodes: u64,
    successes: u64,
    /// Mean actions per episode.
    actions_per_episode: f64,
    /// Episodes and actions per wall second, world building included.
    episodes_per_second: f64,
    actions_per_second: f64,
    /// Simulated seconds per wall second.
    real_time_factor: f64,
    /// Wall milliseconds per action in each part.
    sim_ms_per_action: f64,
    render_ms_per_action: f64,
    policy_ms_per_action: f64,
}

#[derive(Debug, Serialize)]
struct Report {
    what: &'static str,
    cameras: Vec<String>,
    image_size: u32,
    adapter: Option<String>,
    tasks: Vec<TaskFigures>,
    total_episodes: u64,
    total_wall_seconds: f64,
}

pub fn bench_episode(args: &EpisodeBenchArgs) -> Result<(), Failure> {
    if args.episodes == 0 {
        return Err(Failure::Input("--episodes must be at least 1".into()));
    }
    let names = if args.tasks.is_empty() {
        vec!["all".to_string()]
    } else {
        args.tasks.clone()
    };
    // The settings resolved and checked as a run's are (tasks, cameras, image size).
    let config = crate::run::config::resolve(&crate::run::args::RunArgs {
        tasks: names,
        cameras: Some(args.cameras.clone()),
        image_size: Some(args.image_size),
        ..Default::default()
    })?;
    let (names, cameras) = (config.tasks, config.cameras);
    let renderer = if cameras.is_empty() {
        None
    } else {
        let gpu = crate::render::gpu::open(None)
            .map_err(|e| Failure::Negative(format!("cannot render: {e}; try --cameras none")))?;
        Some(Renderer::new(gpu))
    };
    let adapter = renderer
        .as_ref()
        .map(|r| format!("{} ({})", r.adapter().name, r.adapter().backend));
    let began = Instant::now();
    let mut figures = Vec::new();
    let mut env = Env::new(
        EpisodeConfig::for_task(tasks::all()[0].as_ref(), None),
        renderer,
    );
    for name in &names {
        let task = tasks::lookup(name).map_err(Failure::Input)?;
        let mode = task.default_action_mode();
        let config = EpisodeConfig {
            cameras: cameras.clone(),
            image_size: args.image_size,
            force_render: true,
            ..EpisodeConfig::for_task(task.as_ref(), Some(mode))
        };
        env.reconfigure(config.clone());
        let (mut successes, mut actions, mut sim_time) = (0, 0, 0.0);
        let (mut physics, mut render, mut policy_s) = (0.0, 0.0, 0.0);
        let t = Instant::now();
        for seed in 0..args.episodes {
            let episode = tasks::episode(task.as_ref(), 0, seed).map_err(Failure::Input)?;
            for camera in &cameras {
                if !episode.scene.cameras.iter().any(|c| &c.name == camera) {
                    return Err(Failure::Input(format!("{name} has no camera '{camera}'")));
                }
            }
            let start = episode_start(task.as_ref(), 0, seed, &episode, &config);
            let mut expert = policy::expert::Expert::new();
            let result = rollout(&mut env, episode, &start, &mut expert, &mut []);
            if let Some(e) = result.error {
                return Err(Failure::Negative(format!("{name} seed {seed}: {e}")));
            }
            successes += result.success_once as u64;
            actions += result.steps;
            sim_time += result.sim_time;
            physics += result.physics_seconds;
            render += result.render_seconds;
            policy_s += result.policy_seconds;
        }
        let wall = t.elapsed().as_secs_f64();
        let per_action = |s: f64| 1000.0 * s / actions.max(1) as f64;
        figures.push(TaskFigures {
            task: name.clone(),
            action_mode: mode.name().to_string(),
            episodes: args.episodes,
            successes,
            actions_per_episode: actions as f64 / args.episodes as f64,
            episodes_per_second: args.episodes as f64 / wall,
            actions_per_second: actions as f64 / wall,
            real_time_factor: sim_time / wall,
            sim_ms_per_action: per_action(physics),
            render_ms_per_action: per_action(render),
            policy_ms_per_action: per_action(policy_s),
        });
    }
    let report = Report {
        what: "expert episodes on one thread: wall time includes building each world",
        cameras,
        image_size: args.image_size,
        adapter,
        total_episodes: args.episodes * figures.len() as u64,
        tasks: figures,
        total_wall_seconds: began.elapsed().as_secs_f64(),
    };
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&report).expect("serialisable")
        );
        return Ok(());
    }
    println!(
        "Expert episodes, one thread, cameras: {} at {} px{}",
        if report.cameras.is_empty() {
            "none".to_string()
        } else {
            report.cameras.join(", ")
        },
        report.image_size,
        report
            .adapter
            .as_ref()
            .map_or(String::new(), |a| format!(", on {a}"))
    );
    println!(
        "{:<36} {:>8} {:>9} {:>10} {:>10} {:>8} {:>8} {:>9} {:>9}",
        "task",
        "mode",
        "success",
        "actions/ep",
        "episodes/s",
        "actions/s",
        "x real",
        "sim ms",
        "render ms"
    );
    for f in &report.tasks {
        println!(
            "{:<36} {:>8} {:>9} {:>10.1} {:>10.2} {:>8.1} {:>8.1} {:>9.2} {:>9.2}",
            f.task,
            f.action_mode,
            format!("{}/{}", f.successes, f.episodes),
            f.actions_per_episode,
            f.episodes_per_second,
            f.actions_per_second,
            f.real_time_factor,
            f.sim_ms_per_action,
            f.render_ms_per_action
        );
    }
    println!(
        "{} episodes in {:.1} s (sim ms and render ms: wall milliseconds per action; x real: \
         simulated seconds per wall second)",
        report.total_episodes, report.total_wall_seconds
    );
    Ok(())
}
