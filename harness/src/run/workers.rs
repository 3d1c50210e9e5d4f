//! Episodes in parallel. Each worker owns its world, renderer and policy instance and takes the next
//! episode from a shared queue; the calling thread writes each record to `episodes.csv` the moment
//! it arrives and keeps the progress display.

use std::collections::{BTreeMap, VecDeque};
use std::io::IsTerminal;
use std::path::Path;
use std::sync::{mpsc, Arc, Mutex};

use results::episodes_csv::EpisodeWriter;
use results::{EpisodeRecord, Status};

use super::config::{PolicySpec, RunConfig};
use super::output::Adapter;
use super::plan::PlannedEpisode;
use crate::engine::{episode_start, Env, EpisodeConfig};
use crate::failure::Failure;
use crate::recording::{McapSink, VideoSink};
use crate::render::Renderer;
use crate::rollout::{rollout, EpisodeSink, RolloutResult};
use crate::sim::SimConfig;

fn episode_config(config: &RunConfig, planned: &PlannedEpisode) -> EpisodeConfig {
    EpisodeConfig {
        action_mode: planned.action_mode,
        max_steps: planned.max_steps,
        cameras: config.cameras.clone(),
        image_size: config.image_size,
        sim: SimConfig {
            grasp: config.grasp,
            ..SimConfig::default()
        },
        continue_after_success: config.continue_after_success,
        force_render: false,
        perturbations: config.perturb.clone(),
    }
}

/// Fails before any episode runs when the policy cannot be built or cannot act in a task's
/// action mode; says whether the policy reads images (a remote one is assumed to).
pub fn preflight(config: &RunConfig, planned: &[PlannedEpisode]) -> Result<bool, Failure> {
    // A policy server is not asked anything before the episodes: its failures are theirs.
    if matches!(config.policy, PolicySpec::Remote(_)) {
        return Ok(true);
    }
    let mut policy = super::policies::make(&config.policy, config.seed)?;
    let mut checked: Vec<&str> = Vec::new();
    for p in planned {
        if checked.contains(&p.key.task.as_str()) {
            continue;
        }
        checked.push(&p.key.task);
        let task = tasks::lookup(&p.key.task).map_err(Failure::Input)?;
        let episode =
            tasks::episode(task.as_ref(), p.key.variation_index, p.seed).map_err(Failure::Input)?;
        let start = episode_start(
            task.as_ref(),
            p.key.variation_index,
            p.seed,
            &episode,
            &episode_config(config, p),
        );
        if let Err(e) = policy.reset(&start) {
            return Err(Failure::Input(format!(
                "--policy {} on {}: {e} (see --action-mode)",
                config.policy.name(),
                p.key.task
            )));
        }
    }
    Ok(policy.uses_images())
}

/// Whether episodes render: cameras are asked for and the policy reads images or the episodes
/// are recorded (the expert and the baselines read none, so their runs skip the renderer).
pub fn renders(config: &RunConfig, policy_reads_images: bool) -> bool {
    !config.cameras.is_empty() && (config.record.is_some() || policy_reads_images)
}

/// Opens a renderer once when the run renders, to fail early with the reason and record the adapter.
pub fn probe_renderer(rendering: bool) -> Result<Option<Adapter>, Failure> {
    if !rendering {
        return Ok(None);
    }
    let gpu = crate::render::gpu::open(None).map_err(|e| {
        Failure::Negative(format!(
            "cannot render the cameras ({e}); install a GPU driver or Mesa, or run with --cameras none"
        ))
    })?;
    let a = &gpu.adapter;
    Ok(Some(Adapter {
        name: a.name.clone(),
        backend: a.backend.clone(),
        device_type: a.device_type.clone(),
        driver: format!("{} {}", a.driver, a.driver_info).trim().to_string(),
        portable_across_cpus: (a.device_type == "Cpu")
            .then(crate::render::gpu::mesa_code_is_portable),
    }))
}

fn per_step(seconds: f64, steps: usize) -> f64 {
    if steps == 0 {
        f64::NAN
    } else {
        1000.0 * seconds / steps as f64
    }
}

fn record(
    config: &RunConfig,
    planned: &PlannedEpisode,
    instruction: String,
    result: &RolloutResult,
) -> EpisodeRecord {
    let loop_seconds = result.physics_seconds + result.render_seconds + result.policy_seconds;
    let rate = |seconds: f64| {
        if seconds > 0.0 && result.steps > 0 {
            result.steps as f64 / seconds
        } else {
            f64::NAN
        }
    };
    EpisodeRecord {
        task: planned.key.task.clone(),
        variation: planned.variation_name.clone(),
        variation_index: planned.key.variation_index,
        instruction,
        run: planned.key.run,
        trial: planned.key.trial,
        seed: planned.seed,
        policy: config.policy.label(),
        checkpoint_hash: config.policy.checkpoint_hash().to_string(),
        action_mode: planned.action_mode.name().to_string(),
        success_once: result.success_once,
        success_at_end: result.success_at_end,
        first_success_step: result.first_success_step,
        steps: result.steps,
        control_steps: result.control_steps,
        status: result.status,
        error: result.error.clone().unwrap_or_default(),
        progress: result.progress,
        rejected_actions: result.rejected_actions,
        recording: String::new(),
        video: String::new(),
        latents: String::new(),
        policy_notes: String::new(),
        perturbation: config.perturb.to_string(),
        sim_time_s: result.sim_time,
        wall_time_s: result.wall_time,
        // Under a microsecond per action (a scripted policy) the rate would measure the clock.
        policy_hz: Some(rate(result.policy_seconds))
            .filter(|hz| *hz <= results::summary::MEASURABLE_POLICY_HZ)
            .unwrap_or(f64::NAN),
        control_hz: rate(loop_seconds),
        sim_ms_per_step: per_step(result.physics_seconds, result.steps),
        render_ms_per_step: per_step(result.render_seconds, result.steps),
        policy_ms_per_step: per_step(result.policy_seconds, result.steps),
        policy_timing: String::new(),
    }
}

/// The record of an episode that could not run at all (no policy, no renderer): an error row
/// with nothing simulated, so that the run shows it instead of silently missing it.
pub fn not_run(config: &RunConfig, planned: &PlannedEpisode, why: &str) -> EpisodeRecord {
    record(
        config,
        planned,
        String::new(),
        &RolloutResult::failed(why.to_string()),
    )
}

/// One episode from its plan entry; a panic inside becomes an error status, not a lost run.
/// `None`: a signal stopped the run during the episode, which is abandoned (its partial
/// recordings removed) for `--resume` to run again.
fn run_one(
    config: &RunConfig,
    planned: &PlannedEpisode,
    policy: &mut dyn policy::Policy,
    env: &mut Env,
    out: &Path,
) -> Option<EpisodeRecord> {
    let task = match tasks::lookup(&planned.key.task) {
        Ok(task) => task,
        Err(e) => return Some(not_run(config, planned, &e)),
    };
    let episode = match tasks::episode(task.as_ref(), planned.key.variation_index, planned.seed) {
        Ok(e) => e,
        Err(e) => return Some(not_run(config, planned, &e)),
    };
    env.reconfigure(episode_config(config, planned));
    let start = episode_start(
        task.as_ref(),
        planned.key.variation_index,
        planned.seed,
        &episode,
        env.config(),
    );
    let instruction = episode.instruction.clone();
    let name = recording_name(planned);
    let dir = out.join("episodes");
    let partial = dir.join(format!("{name}.mcap.partial"));
    let video_partial = dir.join(format!("{name}.gif.partial"));
    let hash = config.policy.checkpoint_hash().to_string();
    let mut mcap = config
        .record
        .filter(|r| r.mcap)
        .map(|_| McapSink::new(partial.clone(), hash));
    let mut video = config
        .record
        .filter(|r| r.video)
        .map(|_| VideoSink::new(video_partial.clone()));
    let mut sinks: Vec<&mut dyn EpisodeSink> = Vec::new();
    if let Some(m) = mcap.as_mut() {
        sinks.push(m);
    }
    if let Some(v) = video.as_mut() {
        sinks.push(v);
    }
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        rollout(env, episode, &start, policy, &mut sinks)
    }));
    drop(sinks);
    drop((mcap, video));
    let result = outcome.unwrap_or_else(|panic| {
        let why = panic
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_else(|| "unknown".to_string());
        RolloutResult::failed(format!("internal error (a bug, please report it): {why}"))
    });
    let features = policy.take_features();
    if result.interrupted {
        for partial in [&partial, &video_partial] {
            let _ = std::fs::remove_file(partial);
        }
        return None;
    }
    let mut rec = record(config, planned, instruction, &result);
    rec.policy_notes = policy.notes();
    rec.policy_timing = policy.timing();
    if let Some(mode) = config.record {
        let keep = !mode.failures_only || !result.success_once;
        let outcome = if result.success_once {
            "success"
        } else {
            "failure"
        };
        for (partial, file, column) in [
            (
                &partial,
                format!("episodes/{name}.mcap"),
                &mut rec.recording,
            ),
            (
                &video_partial,
                format!("episodes/{name}-{outcome}.gif"),
                &mut rec.video,
            ),
        ] {
            if keep && partial.exists() {
                match std::fs::rename(partial, out.join(&file)) {
                    Ok(()) => *column = file,
                    Err(e) => tracing::warn!("recording {}: {e}", partial.display()),
                }
            } else {
                let _ = std::fs::remove_file(partial);
            }
        }
        if let (Some(log), true) = (features, keep && mode.latents) {
            let file = format!("episodes/{name}.latents.safetensors");
            let metadata = std::collections::BTreeMap::from([
                ("task".to_string(), rec.task.clone()),
                ("variation".to_string(), rec.variation.clone()),
                ("seed".to_string(), rec.seed.to_string()),
                ("policy".to_string(), rec.policy.clone()),
                ("checkpoint_hash".to_string(), rec.checkpoint_hash.clone()),
                ("success".to_string(), rec.success_once.to_string()),
            ]);
            match results::latents::write(&out.join(&file), &log, &metadata) {
                Ok(()) => rec.latents = file,
                Err(e) => tracing::warn!("recording latents: {e}"),
            }
        }
    }
    Some(rec)
}

/// `<task>[-<variation>]-r<run>-t<trial>`.
fn recording_name(p: &PlannedEpisode) -> String {
    let variation = if p.variation_name == p.key.variation_index.to_string() {
        String::new()
    } else {
        format!("-{}", p.variation_name)
    };
    format!("{}{variation}-r{}-t{}", p.key.task, p.key.run, p.key.trial)
}

/// Why a worker cannot run episodes at all: every episode it takes becomes an error row.
fn worker_setup(
    config: &RunConfig,
    rendering: bool,
) -> Result<(Box<dyn policy::Policy>, Env), String> {
    let renderer = if rendering {
        let gpu = crate::render::gpu::open(None)
            .map_err(|e| format!("this worker could not open a renderer: {e}"))?;
        Some(Renderer::with_options(
            gpu,
            crate::render::RenderOptions::for_appearance(config.appearance),
        ))
    } else {
        None
    };
    let mut policy = super::policies::make(&config.policy, config.seed)
        .map_err(|e| format!("this worker could not build its policy: {e}"))?;
    if let Some(record) = config.record.filter(|r| r.latents) {
        if !policy.record_features(record.latent_frames) {
            return Err(format!("the policy {} records no latents", policy.name()));
        }
    }
    let env = Env::new(
        EpisodeConfig::for_task(tasks::all()[0].as_ref(), None),
        renderer,
    );
    Ok((policy, env))
}

/// One worker: takes episodes from `queue` until it is empty, sending each record.
fn work(
    config: &RunConfig,
    setup: Result<(Box<dyn policy::Policy>, Env), String>,
    queue: &Mutex<VecDeque<PlannedEpisode>>,
    send: &mpsc::Sender<EpisodeRecord>,
    out: &Path,
) {
    let mut setup = setup;
    loop {
        if crate::interrupt::requested().is_some() {
            break;
        }
        let next = queue.lock().expect("queue").pop_front();
        let Some(planned) = next else { break };
        let rec = match &mut setup {
            Ok((policy, env)) => run_one(config, &planned, policy.as_mut(), env, out),
            Err(why) => Some(not_run(config, &planned, why)),
        };
        let Some(mut rec) = rec else { break };
        rec.error = rec.error.replace(['\n', '\r'], " ");
        if send.send(rec).is_err() {
            break;
        }
    }
    // The process ends with the run: leave the device to the OS rather than tear it down here.
    // Mesa's GL driver crashed once here ("double free") while a worker destroyed its context
    // under load; nothing is lost by not destroying it.
    if let Ok((_, env)) = setup {
        std::mem::forget(env.into_renderer());
    }
}

/// Runs `todo` on `workers` threads, appending each record to `csv` as it arrives.
pub fn run_all(
    config: &RunConfig,
    rendering: bool,
    todo: &[PlannedEpisode],
    workers: usize,
    out: &Path,
    done: &[EpisodeRecord],
) -> Result<Vec<EpisodeRecord>, Failure> {
    if config.record.is_some() {
        let dir = out.join("episodes");
        std::fs::create_dir_all(&dir).map_err(|e| Failure::io(&dir, e))?;
    }
    let csv = out.join("episodes.csv");
    let mut writer =
        EpisodeWriter::append(&csv).map_err(|e| Failure::Io(format!("cannot write {e}")))?;
    let queue = Arc::new(Mutex::new(todo.iter().cloned().collect::<VecDeque<_>>()));
    let (send, receive) = mpsc::channel::<EpisodeRecord>();
    let mut progress = Progress::new(todo.len(), done);
    let mut fresh = Vec::with_capacity(todo.len());
    std::thread::scope(|scope| -> Result<(), Failure> {
        for _ in 0..workers.min(todo.len().max(1)) {
            let (queue, send) = (queue.clone(), send.clone());
            scope.spawn(move || {
                let setup = worker_setup(config, rendering);
                if let Err(why) = &setup {
                    tracing::error!("{why}");
                }
                work(config, setup, &queue, &send, out);
            });
        }
        drop(send);
        for rec in receive {
            writer.write(&rec).map_err(|e| {
                Failure::Io(format!(
                    "cannot write {e}; the {} episodes before this one are in it: make room, then \
                     finish the run with --resume {}",
                    done.len() + fresh.len(),
                    out.display()
                ))
            })?;
            progress.finished(&rec);
            fresh.push(rec);
        }
        Ok(())
    })?;
    progress.end();
    if let Some(signal) = crate::interrupt::requested() {
        let finished = done.len() + fresh.len();
        return Err(Failure::Interrupted(
            signal,
            format!(
                "{} stopped the run: {finished} episodes are finished and written to {}, {} are \
                 not (the running ones were abandoned); finish it with --resume {}",
                crate::interrupt::name(signal),
                csv.display(),
                todo.len() - fresh.len(),
                out.display()
            ),
        ));
    }
    Ok(fresh)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run::config::{resolve, RunArgs};

    fn planned(config: &RunConfig) -> Vec<PlannedEpisode> {
        crate::run::plan::plan(config, None).unwrap()
    }

    #[test]
    fn a_worker_that_cannot_set_up_writes_an_error_row_for_every_episode_it_takes() {
        let config = resolve(&RunArgs {
            tasks: vec!["close_box".into()],
            trials: Some(3),
            ..RunArgs::default()
        })
        .unwrap();
        let queue = Mutex::new(planned(&config).into_iter().collect::<VecDeque<_>>());
        let (send, receive) = mpsc::channel();
        let out = tempfile::tempdir().unwrap();
        work(
            &config,
            Err("this worker could not open a renderer: no adapter".into()),
            &queue,
            &send,
            out.path(),
        );
        drop(send);
        let records: Vec<EpisodeRecord> = receive.into_iter().collect();
        assert_eq!(records.len(), 3, "one row per episode taken");
        for r in &records {
            assert_eq!(r.status, Status::Error);
            assert_eq!(r.steps, 0, "the episode must not have run");
            assert!(r.error.contains("could not open a renderer"), "{}", r.error);
        }
    }
}

/// A progress bar with the success so far per task on a terminal; a log line per episode otherwise.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
    total: usize,
    count: usize,
    per_task: BTreeMap<String, (usize, usize)>,
}

impl Progress {
    fn new(total: usize, done: &[EpisodeRecord]) -> Progress {
        let mut per_task = BTreeMap::new();
        for r in done {
            let e = per_task.entry(r.task.clone()).or_insert((0, 0));
            e.0 += r.success_once as usize;
            e.1 += 1;
        }
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = indicatif::ProgressBar::new(total as u64);
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "{elapsed_precise} [{bar:30}] {pos}/{len} episodes, eta {eta}  {msg}",
                )
                .expect("valid template")
                .progress_chars("=> "),
            );
            bar
        });
        Progress {
            bar,
            total,
            count: 0,
            per_task,
        }
    }

    fn finished(&mut self, r: &EpisodeRecord) {
        self.count += 1;
        let e = self.per_task.entry(r.task.clone()).or_insert((0, 0));
        e.0 += r.success_once as usize;
        e.1 += 1;
        match &self.bar {
            Some(bar) => {
                let so_far: Vec<String> = self
                    .per_task
                    .iter()
                    .map(|(t, (s, n))| format!("{t} {s}/{n}"))
                    .collect();
                bar.set_message(so_far.join(", "));
                bar.inc(1);
            }
            None => {
                let outcome = match r.status {
                    Status::Ok => "success".to_string(),
                    Status::Timeout => "no success".to_string(),
                    Status::Error => format!("error: {}", r.error),
                };
                let variation = if r.variation == r.variation_index.to_string() {
                    String::new()
                } else {
                    format!(" ({})", r.variation)
                };
                tracing::info!(
                    target: "harness::progress",
                    "[{}/{}] {}{variation} run {} trial {} (seed {}): {outcome} after {} steps, {:.1} s",
                    self.count,
                    self.total,
                    r.task,
                    r.run,
                    r.trial,
                    r.seed,
                    r.steps,
                    r.wall_time_s
                );
            }
        }
    }

    fn end(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}
