//! Episodes in parallel. Each worker owns its world, renderer and policy instance and takes the next
//! episode from a shared queue; the calling thread writes each record to `episodes.csv` the moment
//! it arrives and keeps the progress display.

use std::collections::{BTreeMap, VecDeque};
use std::io::IsTerminal;
use std::path::Path;
use std::sync::{mpsc, Arc, Mutex};

use results::episodes_csv::EpisodeWriter;
use results::{EpisodeRecord, Status};

use super::config::RunConfig;
use super::output::Adapter;
use super::plan::PlannedEpisode;
use crate::failure::Failure;
use crate::render::Renderer;
use crate::rollout::{episode_start, rollout_recorded, RolloutConfig, RolloutResult};
use crate::sim::SimConfig;

fn rollout_config(config: &RunConfig, planned: &PlannedEpisode) -> RolloutConfig {
    RolloutConfig {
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
    }
}

/// Fails before any episode runs when the policy cannot act in a task's action mode.
pub fn preflight(config: &RunConfig, planned: &[PlannedEpisode]) -> Result<(), Failure> {
    let mut checked: Vec<&str> = Vec::new();
    let mut policy: Option<Box<dyn policy::Policy>> = None;
    // A policy server is not asked anything before the episodes: its failures are theirs.
    if config.policy == "remote" {
        return Ok(());
    }
    for p in planned {
        if checked.contains(&p.key.task.as_str()) {
            continue;
        }
        checked.push(&p.key.task);
        let task = crate::list_cmd::find_task(&p.key.task)?;
        let episode =
            tasks::episode(task.as_ref(), p.key.variation_index, p.seed).map_err(Failure::Input)?;
        let start = episode_start(
            task.as_ref(),
            p.key.variation_index,
            p.seed,
            &episode,
            &rollout_config(config, p),
        );
        let policy = match &mut policy {
            Some(p) => p,
            None => policy.insert(super::policies::make(config)?),
        };
        if let Err(e) = policy.reset(&start) {
            return Err(Failure::Input(format!(
                "--policy {} on {}: {e} (see --action-mode)",
                config.policy, p.key.task
            )));
        }
    }
    Ok(())
}

/// Whether episodes render: cameras are asked for and the policy reads images (the expert and
/// the baselines do not, so their runs skip the renderer).
pub fn renders(config: &RunConfig) -> bool {
    !config.cameras.is_empty() && (config.record.is_some() || super::policies::uses_images(config))
}

/// Opens a renderer once when the run renders, to fail early with the reason and record the adapter.
pub fn probe_renderer(config: &RunConfig) -> Result<Option<Adapter>, Failure> {
    if !renders(config) {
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
        policy: config.policy_label(),
        checkpoint_hash: config.checkpoint_hash.clone(),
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
        policy_notes: String::new(),
        sim_time_s: result.sim_time,
        wall_time_s: result.wall_time,
        policy_hz: rate(result.policy_seconds),
        control_hz: rate(loop_seconds),
        sim_ms_per_step: per_step(result.physics_seconds, result.steps),
        render_ms_per_step: per_step(result.render_seconds, result.steps),
        policy_ms_per_step: per_step(result.policy_seconds, result.steps),
        policy_timing: String::new(),
    }
}

/// One episode from its plan entry; a panic inside becomes an error status, not a lost run.
fn run_one(
    config: &RunConfig,
    planned: &PlannedEpisode,
    policy: &mut dyn policy::Policy,
    renderer: Option<&mut Renderer>,
    out: &Path,
) -> EpisodeRecord {
    let failed = |message: String| RolloutResult {
        success_once: false,
        success_at_end: false,
        first_success_step: None,
        steps: 0,
        control_steps: 0,
        status: Status::Error,
        error: Some(message),
        progress: None,
        rejected_actions: 0,
        sim_time: 0.0,
        wall_time: 0.0,
        policy_seconds: 0.0,
        physics_seconds: 0.0,
        render_seconds: 0.0,
    };
    let task = match crate::list_cmd::find_task(&planned.key.task) {
        Ok(task) => task,
        Err(e) => return record(config, planned, String::new(), &failed(e.to_string())),
    };
    let episode = match tasks::episode(task.as_ref(), planned.key.variation_index, planned.seed) {
        Ok(e) => e,
        Err(e) => return record(config, planned, String::new(), &failed(e)),
    };
    let rc = rollout_config(config, planned);
    let start = episode_start(
        task.as_ref(),
        planned.key.variation_index,
        planned.seed,
        &episode,
        &rc,
    );
    let name = recording_name(planned);
    let dir = out.join("episodes");
    let partial = dir.join(format!("{name}.mcap.partial"));
    let video_partial = dir.join(format!("{name}.gif.partial"));
    let recording = crate::rollout::Recording {
        mcap: config.record.filter(|r| r.mcap).map(|_| partial.clone()),
        video: config
            .record
            .filter(|r| r.video)
            .map(|_| video_partial.clone()),
        checkpoint_hash: config.checkpoint_hash.clone(),
        demo: None,
    };
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        rollout_recorded(&episode, &start, policy, renderer, &rc, &recording)
    }));
    let result = outcome.unwrap_or_else(|panic| {
        let why = panic
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_else(|| "unknown".to_string());
        failed(format!("internal error (a bug, please report it): {why}"))
    });
    let mut rec = record(config, planned, episode.instruction.clone(), &result);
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
    }
    rec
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

/// Runs `todo` on `workers` threads, appending each record to `csv` as it arrives.
pub fn run_all(
    config: &RunConfig,
    todo: &[PlannedEpisode],
    workers: usize,
    out: &Path,
    done: &[EpisodeRecord],
) -> Result<Vec<EpisodeRecord>, Failure> {
    if config.record.is_some() {
        let dir = out.join("episodes");
        std::fs::create_dir_all(&dir).map_err(|e| {
            Failure::Input(format!("--record: cannot create {}: {e}", dir.display()))
        })?;
    }
    let mut writer =
        EpisodeWriter::append(&out.join("episodes.csv")).map_err(crate::failure::input)?;
    let queue = Arc::new(Mutex::new(todo.iter().cloned().collect::<VecDeque<_>>()));
    let (send, receive) = mpsc::channel::<EpisodeRecord>();
    let mut progress = Progress::new(todo.len(), done);
    let mut fresh = Vec::with_capacity(todo.len());
    std::thread::scope(|scope| -> Result<(), Failure> {
        for _ in 0..workers.min(todo.len().max(1)) {
            let (queue, send) = (queue.clone(), send.clone());
            scope.spawn(move || {
                let rendering = renders(config);
                let mut renderer = if rendering {
                    crate::render::gpu::open(None).ok().map(Renderer::new)
                } else {
                    None
                };
                let Ok(mut policy) = super::policies::make(config) else {
                    return;
                };
                loop {
                    let next = queue.lock().expect("queue").pop_front();
                    let Some(planned) = next else { break };
                    let mut rec = if renderer.is_none() && rendering {
                        let mut r = run_one(config, &planned, policy.as_mut(), None, out);
                        r.status = Status::Error;
                        r.error = "this worker could not open a renderer".into();
                        r
                    } else {
                        run_one(config, &planned, policy.as_mut(), renderer.as_mut(), out)
                    };
                    rec.error = rec.error.replace(['\n', '\r'], " ");
                    if send.send(rec).is_err() {
                        break;
                    }
                }
                // The process ends with the run: leave the device to the OS rather than tear it
                // down here. Mesa's GL driver crashed once here ("double free") while a worker
                // destroyed its context under load; nothing is lost by not destroying it.
                std::mem::forget(renderer);
            });
        }
        drop(send);
        for rec in receive {
            writer.write(&rec).map_err(crate::failure::input)?;
            progress.finished(&rec);
            fresh.push(rec);
        }
        Ok(())
    })?;
    progress.end();
    Ok(fresh)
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
                eprintln!(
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
