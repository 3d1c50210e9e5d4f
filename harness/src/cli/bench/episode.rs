//! `harness bench episode`: whole-episode throughput of the expert on every task (measured by
//! `crate::bench::episode`).

use clap::Args;

use crate::failure::Failure;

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
    let report = crate::bench::episode::measure(
        &config.tasks,
        args.episodes,
        config.cameras,
        args.image_size,
    )
    .map_err(Failure::Negative)?;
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
