//! `harness bench episode`: whole-episode throughput of the expert on every task, one thread,
//! rendering the cameras each step as a policy that reads images would need.

use std::time::Instant;

use serde::Serialize;

use crate::engine::{episode_start, Env, EpisodeConfig};
use crate::render::Renderer;
use crate::rollout::rollout;

#[derive(Debug, Serialize)]
pub struct TaskFigures {
    pub task: String,
    pub action_mode: String,
    pub episodes: u64,
    pub successes: u64,
    /// Mean actions per episode.
    pub actions_per_episode: f64,
    /// Episodes and actions per wall second, world building included.
    pub episodes_per_second: f64,
    pub actions_per_second: f64,
    /// Simulated seconds per wall second.
    pub real_time_factor: f64,
    /// Wall milliseconds per action in each part.
    pub sim_ms_per_action: f64,
    pub render_ms_per_action: f64,
    pub policy_ms_per_action: f64,
}

#[derive(Debug, Serialize)]
pub struct Report {
    pub what: &'static str,
    pub cameras: Vec<String>,
    pub image_size: u32,
    pub adapter: Option<String>,
    pub tasks: Vec<TaskFigures>,
    pub total_episodes: u64,
    pub total_wall_seconds: f64,
}

/// `episodes` expert episodes (seeds 0..N, variation 0) of each of `names`, rendering `cameras`
/// at `image_size` every step.
pub fn measure(
    names: &[String],
    episodes: u64,
    cameras: Vec<String>,
    image_size: u32,
) -> Result<Report, String> {
    let renderer = if cameras.is_empty() {
        None
    } else {
        let gpu = crate::render::gpu::open(None)
            .map_err(|e| format!("cannot render: {e}; try --cameras none"))?;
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
    for name in names {
        let task = tasks::lookup(name)?;
        let mode = task.default_action_mode();
        let config = EpisodeConfig {
            cameras: cameras.clone(),
            image_size,
            force_render: true,
            ..EpisodeConfig::for_task(task.as_ref(), Some(mode))
        };
        env.reconfigure(config.clone());
        let (mut successes, mut actions, mut sim_time) = (0, 0, 0.0);
        let (mut physics, mut render, mut policy_s) = (0.0, 0.0, 0.0);
        let t = Instant::now();
        for seed in 0..episodes {
            let episode = tasks::episode(task.as_ref(), 0, seed)?;
            for camera in &cameras {
                if !episode.scene.cameras.iter().any(|c| &c.name == camera) {
                    return Err(format!("{name} has no camera '{camera}'"));
                }
            }
            let start = episode_start(task.as_ref(), 0, seed, &episode, &config);
            let mut expert = policy::expert::Expert::new();
            let result = rollout(&mut env, episode, &start, &mut expert, &mut []);
            if let Some(e) = result.error {
                return Err(format!("{name} seed {seed}: {e}"));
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
            episodes,
            successes,
            actions_per_episode: actions as f64 / episodes as f64,
            episodes_per_second: episodes as f64 / wall,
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
        image_size,
        adapter,
        total_episodes: episodes * figures.len() as u64,
        tasks: figures,
        total_wall_seconds: began.elapsed().as_secs_f64(),
    };
    Ok(report)
}
