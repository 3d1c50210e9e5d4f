//! `harness collect`: expert demonstrations for training, one folder per episode, written as each
//! finishes, so that a dataset trains without being loaded into memory and a killed collection keeps
//! every finished episode. The format (`harness-demos/1`) is `policy::demos`; the episodes run on
//! the engine with a `DemoSink`. SIGINT or SIGTERM stops it as it stops a run: the running
//! demonstration is abandoned and its folder removed, the manifest lists every finished one, and
//! the exit code is 128 + the signal's number.

use std::path::PathBuf;

use clap::Args;
use policy::demos::{write_manifest, DemoEpisode, Manifest, FORMAT};

use crate::engine::{episode_start, Env, EpisodeConfig};
use crate::failure::Failure;
use crate::recording::DemoSink;
use crate::rollout::rollout;
use crate::sim::SimConfig;

#[derive(Debug, Args)]
pub struct CollectArgs {
    /// Task to collect (repeatable, or a comma-separated list): a name from `harness list`, or
    /// `all`, `rlbench`, `real`.
    #[arg(long = "task", value_name = "TASK", required = true)]
    pub tasks: Vec<String>,
    /// Successful demonstrations per task (the paper uses 100); variations take turns.
    #[arg(long, default_value_t = 100)]
    pub episodes: usize,
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Base seed; demonstration seeds are drawn apart from evaluation seeds.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The action mode the expert acts in [default: the task's own: ee_pose (keyframes) for
    /// RLBench, ee_delta for the real-world tasks, as the paper trains].
    #[arg(long)]
    pub action_mode: Option<String>,
    /// Cameras saved each step, comma-separated.
    #[arg(long, default_value = "front,wrist")]
    pub cameras: String,
    #[arg(long, default_value_t = 128)]
    pub image_size: u32,
    /// rlbench (RLBench's camera rig, room, materials, shadows) or legacy (the look before them).
    #[arg(long, default_value = "rlbench")]
    pub appearance: String,
    /// Also save the robot and the cameras every N control periods (of 0.05 s) during each
    /// keyframe's motion, for keyframe augmentation in `harness train` (ARM's and PerAct's recipe);
    /// 0: keyframes only. Only for `ee_pose`, where one action is a whole motion; the dense
    /// modes save every action already.
    #[arg(long, default_value_t = 4, value_name = "N")]
    pub intermediate_every: usize,
}

pub fn collect(args: CollectArgs) -> Result<(), Failure> {
    if args.episodes == 0 {
        return Err(Failure::Input("--episodes must be at least 1".into()));
    }
    // The expert's settings, resolved and checked as a run's are (tasks, mode, cameras, size).
    let config = crate::run::config::resolve(&crate::run::args::RunArgs {
        tasks: args.tasks.clone(),
        action_mode: args.action_mode.clone(),
        cameras: Some(args.cameras.clone()),
        image_size: Some(args.image_size),
        appearance: Some(args.appearance.clone()),
        seed: Some(args.seed),
        ..Default::default()
    })?;
    let (tasks, forced_mode, cameras) = (&config.tasks, config.action_mode, &config.cameras);
    std::fs::create_dir_all(&args.out).map_err(|e| {
        Failure::Io(format!(
            "--out {}: cannot create it: {e}",
            args.out.display()
        ))
    })?;
    let sim = SimConfig::default();
    let mut manifest = Manifest {
        format: FORMAT.into(),
        cameras: cameras.clone(),
        image_size: config.image_size,
        control_dt: sim.control_dt(),
        harness_version: env!("CARGO_PKG_VERSION").into(),
        intermediate_every: args.intermediate_every,
        appearance: config.appearance.name().to_string(),
        episodes: Vec::new(),
    };
    // Demonstrations without images (`--cameras none`) need no GPU.
    let renderer = match cameras.is_empty() {
        true => None,
        false => {
            let gpu = crate::render::gpu::open(None).map_err(|e| {
                Failure::Negative(format!(
                    "cannot render the cameras ({e}); install a GPU driver or Mesa, or collect \
                     with --cameras none"
                ))
            })?;
            Some(crate::render::Renderer::with_options(
                gpu,
                crate::render::RenderOptions::for_appearance(config.appearance),
            ))
        }
    };
    let mut env = Env::new(
        EpisodeConfig::for_task(tasks::all()[0].as_ref(), None),
        renderer,
    );
    let mut expert = policy::expert::Expert::new();
    let _signals = crate::interrupt::on_signals_stop_the_run();
    let stopped = |signal: i32, manifest: &Manifest| {
        Failure::Interrupted(
            signal,
            format!(
                "{} stopped the collection: {} demonstrations are finished and listed in {}; the \
                 one running was abandoned and its folder removed",
                crate::interrupt::name(signal),
                manifest.episodes.len(),
                args.out.join("manifest.json").display()
            ),
        )
    };
    for name in tasks {
        let task = tasks::lookup(name).map_err(Failure::Input)?;
        let mode = forced_mode.unwrap_or_else(|| task.default_action_mode());
        let (mut kept, mut failed, mut attempt) = (0usize, 0usize, 0usize);
        while kept < args.episodes {
            if let Some(signal) = crate::interrupt::requested() {
                return Err(stopped(signal, &manifest));
            }
            if attempt >= 3 * args.episodes + 10 {
                return Err(Failure::Negative(format!(
                    "{name}: the expert failed {failed} of {attempt} demonstrations in {}",
                    mode.name()
                )));
            }
            let variation = attempt % task.variations();
            // Demonstration seeds come from another stream than evaluation seeds.
            let seed = crate::run::plan::demonstration_seed(args.seed, name, variation, attempt);
            attempt += 1;
            let episode = tasks::episode(task.as_ref(), variation, seed).map_err(Failure::Input)?;
            let config = EpisodeConfig {
                cameras: cameras.clone(),
                image_size: args.image_size,
                sim: sim.clone(),
                force_render: !cameras.is_empty(),
                ..EpisodeConfig::for_task(task.as_ref(), Some(mode))
            };
            let start = episode_start(task.as_ref(), variation, seed, &episode, &config);
            let suffix = if task.variations() > 1 {
                format!("-{}", task.variation_name(variation))
            } else {
                String::new()
            };
            let dir_name = format!("{name}{suffix}-e{kept:03}");
            let dir = args.out.join(&dir_name);
            let instruction = episode.instruction.clone();
            env.reconfigure(config);
            let every = match mode {
                policy::ActionMode::EePose => args.intermediate_every,
                _ => 0,
            };
            let mut demo = DemoSink::new(dir.clone()).with_intermediate_every(every);
            let result = rollout(&mut env, episode, &start, &mut expert, &mut [&mut demo]);
            if let (true, Some(signal)) = (result.interrupted, crate::interrupt::requested()) {
                let _ = std::fs::remove_dir_all(&dir);
                return Err(stopped(signal, &manifest));
            }
            if !result.success_once {
                failed += 1;
                let _ = std::fs::remove_dir_all(&dir);
                tracing::warn!(
                    "{name} seed {seed}: the expert did not succeed ({:?}); drawing another seed",
                    result.error
                );
                continue;
            }
            let record = DemoEpisode {
                dir: dir_name,
                task: name.clone(),
                variation,
                variation_name: task.variation_name(variation),
                seed,
                instruction,
                action_mode: mode,
                steps: result.steps,
                success: true,
            };
            let json = serde_json::to_string_pretty(&record).expect("serialisable");
            std::fs::write(dir.join("episode.json"), json + "\n")
                .map_err(|e| Failure::io(&dir.join("episode.json"), e))?;
            manifest.episodes.push(record);
            write_manifest(&args.out, &manifest)
                .map_err(|e| Failure::io(&args.out.join("manifest.json"), e))?;
            kept += 1;
            eprintln!(
                "[{name} {kept}/{}] seed {seed}: {} actions",
                args.episodes, result.steps
            );
        }
    }
    let steps: usize = manifest.episodes.iter().map(|e| e.steps).sum();
    println!(
        "{} demonstrations ({steps} actions, {} cameras at {}px) in {}",
        manifest.episodes.len(),
        cameras.len(),
        args.image_size,
        args.out.display()
    );
    Ok(())
}
