//! One episode of a policy in the simulated world: observe (render the cameras, read the robot),
//! ask the policy, act, check success; timed part by part.

use std::time::Instant;

use policy::{ActionMode, EpisodeStart, Image, Observation, Policy};
use tasks::conditions::{all_hold, progress};
use tasks::{Episode, Task};

pub use results::Status;

use crate::render::{CameraRequest, Outputs, Renderer};
use crate::sim::{SimConfig, World};

/// How episodes are run (the same for every episode of an evaluation).
#[derive(Debug, Clone, PartialEq)]
pub struct RolloutConfig {
    pub action_mode: ActionMode,
    /// Most actions per episode.
    pub max_steps: usize,
    /// Cameras rendered into each observation (none: no rendering).
    pub cameras: Vec<String>,
    pub image_size: u32,
    pub sim: SimConfig,
    /// Keep acting after the first success until the step limit (RLBench ends the episode there).
    pub continue_after_success: bool,
    /// Render the cameras even for a policy that reads no images (to time the whole loop).
    pub force_render: bool,
}

#[derive(Debug, Clone, PartialEq)]
pub struct RolloutResult {
    pub success_once: bool,
    pub success_at_end: bool,
    /// The action after which the task first succeeded (1-based).
    pub first_success_step: Option<usize>,
    /// Actions taken.
    pub steps: usize,
    /// Control periods simulated (more than `steps` in `ee_pose`, where one keyframe takes many).
    pub control_steps: usize,
    pub status: Status,
    pub error: Option<String>,
    /// The task's graded progress at the end (the removed fraction of marks), if it has one.
    pub progress: Option<f64>,
    pub rejected_actions: u64,
    /// Simulated seconds, wall seconds, and the wall seconds spent in each part.
    pub sim_time: f64,
    pub wall_time: f64,
    pub policy_seconds: f64,
    pub physics_seconds: f64,
    pub render_seconds: f64,
}

/// What the policy is told at the start of `episode`.
pub fn episode_start(
    task: &dyn Task,
    variation: usize,
    seed: u64,
    episode: &Episode,
    config: &RolloutConfig,
) -> EpisodeStart {
    EpisodeStart {
        task: task.name().to_string(),
        variation,
        seed,
        instruction: episode.instruction.clone(),
        action_mode: config.action_mode,
        control_dt: config.sim.control_dt(),
        gripper_travel_time: robots::panda::FINGER_OPEN / config.sim.finger_speed,
        expert_plan: episode.expert.iter().map(|k| k.action()).collect(),
    }
}

/// Runs one episode. Never panics on a failing part: the result carries the error status instead.
pub fn rollout(
    episode: &Episode,
    start: &EpisodeStart,
    policy: &mut dyn Policy,
    renderer: Option<&mut Renderer>,
    config: &RolloutConfig,
) -> RolloutResult {
    rollout_recorded(
        episode,
        start,
        policy,
        renderer,
        config,
        &Recording::default(),
    )
}

/// Where an episode is recorded to.
#[derive(Debug, Clone, Default)]
pub struct Recording {
    /// An MCAP file for Foxglove.
    pub mcap: Option<std::path::PathBuf>,
    /// An animated GIF of the cameras.
    pub video: Option<std::path::PathBuf>,
    /// The policy's checkpoint hash, for the MCAP metadata (empty for policies without one).
    pub checkpoint_hash: String,
    /// A demonstration folder (`harness collect`): frames, states and actions of every step.
    pub demo: Option<std::path::PathBuf>,
}

/// [`rollout`], recording the episode as asked (the cameras are then rendered whatever the policy
/// reads).
pub fn rollout_recorded(
    episode: &Episode,
    start: &EpisodeStart,
    policy: &mut dyn Policy,
    mut renderer: Option<&mut Renderer>,
    config: &RolloutConfig,
    recording: &Recording,
) -> RolloutResult {
    let record = recording.mcap.as_deref();
    let recording_any =
        recording.mcap.is_some() || recording.video.is_some() || recording.demo.is_some();
    let began = Instant::now();
    let mut result = RolloutResult {
        success_once: false,
        success_at_end: false,
        first_success_step: None,
        steps: 0,
        control_steps: 0,
        status: Status::Timeout,
        error: None,
        progress: None,
        rejected_actions: 0,
        sim_time: 0.0,
        wall_time: 0.0,
        policy_seconds: 0.0,
        physics_seconds: 0.0,
        render_seconds: 0.0,
    };
    let fail = |mut result: RolloutResult, message: String| {
        result.status = Status::Error;
        result.error = Some(message);
        result.wall_time = began.elapsed().as_secs_f64();
        result
    };
    let t = Instant::now();
    let mut world = match crate::episode::start(episode, config.sim.clone()) {
        Ok(world) => world,
        Err(e) => return fail(result, format!("simulation: {e}")),
    };
    result.physics_seconds += t.elapsed().as_secs_f64();
    let settled_time = world.time();
    let settled_steps = world.physics_steps();
    let cameras: Vec<CameraRequest> = config
        .cameras
        .iter()
        .map(|name| CameraRequest {
            name: name.clone(),
            width: config.image_size,
            height: config.image_size,
        })
        .collect();
    // A policy that does not read images gets none: nothing is rendered for it.
    if cameras.is_empty() || !(policy.uses_images() || config.force_render || recording_any) {
        renderer = None;
    }
    if let Some(r) = renderer.as_deref_mut() {
        let t = Instant::now();
        if let Err(e) = r.load(&world) {
            return fail(result, format!("renderer: {e}"));
        }
        result.render_seconds += t.elapsed().as_secs_f64();
    }
    if let Err(e) = policy.reset(start) {
        return fail(result, format!("policy: {e}"));
    }
    let recorded_cameras: Vec<String> = if renderer.is_some() {
        config.cameras.clone()
    } else {
        Vec::new()
    };
    let mut recorder = match record {
        Some(path) => match crate::recording::Recorder::create(
            path,
            &world,
            &recorded_cameras,
            config.image_size,
            config.action_mode.name(),
        ) {
            Ok(r) => Some(r),
            Err(e) => return fail(result, format!("recording: {e}")),
        },
        None => None,
    };
    let mut video = match &recording.video {
        Some(path) if !recorded_cameras.is_empty() => {
            let per_frame = if config.action_mode == ActionMode::EePose {
                0.5
            } else {
                config.sim.control_dt()
            };
            match crate::recording::VideoRecorder::create(
                path,
                recorded_cameras.len(),
                config.image_size,
                per_frame,
            ) {
                Ok(v) => Some(v),
                Err(e) => return fail(result, format!("video: {e}")),
            }
        }
        _ => None,
    };
    let mut demo = match &recording.demo {
        Some(dir) => match crate::collect::DemoWriter::create(
            dir,
            &recorded_cameras,
            config.action_mode,
            config.sim.control_dt(),
        ) {
            Ok(d) => Some(d),
            Err(e) => return fail(result, format!("demonstration: {e}")),
        },
        None => None,
    };
    let mut succeeded = |w: &World| all_hold(&episode.success, w);
    while result.steps < config.max_steps {
        let mut images = Vec::with_capacity(cameras.len());
        if let Some(r) = renderer.as_deref_mut() {
            let t = Instant::now();
            match r.render(&world, &cameras, Outputs::RGB) {
                Ok(frames) => images.extend(frames.into_iter().map(|f| Image {
                    camera: f.camera.name,
                    width: config.image_size,
                    height: config.image_size,
                    rgb: f.rgb.unwrap_or_default(),
                })),
                Err(e) => return fail(result, format!("renderer: {e}")),
            }
            result.render_seconds += t.elapsed().as_secs_f64();
        }
        let observation = Observation {
            step: result.steps,
            time: world.time() - settled_time,
            instruction: start.instruction.clone(),
            images,
            state: world.robot_state(),
        };
        let t = Instant::now();
        let action = match policy.act(&observation) {
            Ok(action) => action,
            Err(e) => return fail(result, format!("policy: {e}")),
        };
        result.policy_seconds += t.elapsed().as_secs_f64();
        let observed = recorder.as_ref().map(|r| r.observe(&world));
        if let Some(v) = video.as_mut() {
            if let Err(e) = v.frame(&observation.images) {
                return fail(result, format!("video: {e}"));
            }
        }
        let t = Instant::now();
        let physics_before = world.physics_steps();
        let report = world.act(config.action_mode, &action, &mut succeeded);
        result.physics_seconds += t.elapsed().as_secs_f64();
        if let Err(e) = report {
            return fail(result, format!("simulation: {e}"));
        }
        result.steps += 1;
        result.progress = progress(&episode.success, &world);
        if let Some(p) = result.progress {
            tracing::trace!("step {}: progress {p:.3}", result.steps);
        }
        let success = all_hold(&episode.success, &world);
        if let Some(d) = demo.as_mut() {
            let periods =
                ((world.physics_steps() - physics_before) as usize) / world.config.substeps();
            if let Err(e) = d.step(
                &observation,
                &action,
                &world.robot_state(),
                periods,
                success,
            ) {
                return fail(result, format!("demonstration: {e}"));
            }
        }
        if let (Some(r), Some(observed)) = (recorder.as_mut(), observed) {
            if let Err(e) = r.step(
                &observed,
                &observation,
                &action,
                &world,
                (success, result.progress),
            ) {
                return fail(result, format!("recording: {e}"));
            }
        }
        if success && !result.success_once {
            result.success_once = true;
            result.first_success_step = Some(result.steps);
        }
        if success && !config.continue_after_success {
            break;
        }
    }
    result.success_at_end = all_hold(&episode.success, &world);
    result.status = if result.success_once {
        Status::Ok
    } else {
        Status::Timeout
    };
    result.rejected_actions = world.rejected_actions;
    result.sim_time = world.time() - settled_time;
    result.control_steps =
        ((world.physics_steps() - settled_steps) as usize) / world.config.substeps();
    if let Some(d) = demo {
        if let Err(e) = d.finish() {
            return fail(result, format!("demonstration: {e}"));
        }
    }
    if let Some(r) = recorder {
        let mut metadata = recording_metadata(start, policy.name(), config, &result);
        metadata.insert("checkpoint_hash".into(), recording.checkpoint_hash.clone());
        if let Err(e) = r.finish(metadata) {
            return fail(result, format!("recording: {e}"));
        }
    }
    result.wall_time = began.elapsed().as_secs_f64();
    result
}

/// The MCAP metadata record: what the episode was (enough to replay it) and how it went.
fn recording_metadata(
    start: &EpisodeStart,
    policy: &str,
    config: &RolloutConfig,
    result: &RolloutResult,
) -> std::collections::BTreeMap<String, String> {
    let grasp = match config.sim.grasp {
        crate::sim::GraspMode::Attach => "attach",
        crate::sim::GraspMode::Physical => "physical",
    };
    [
        ("task", start.task.clone()),
        ("variation", start.variation.to_string()),
        ("seed", start.seed.to_string()),
        ("instruction", start.instruction.clone()),
        ("policy", policy.to_string()),
        ("action_mode", config.action_mode.name().to_string()),
        ("grasp", grasp.to_string()),
        ("max_steps", config.max_steps.to_string()),
        ("success_once", result.success_once.to_string()),
        ("success_at_end", result.success_at_end.to_string()),
        ("status", result.status.name().to_string()),
        ("steps", result.steps.to_string()),
        ("harness_version", env!("CARGO_PKG_VERSION").to_string()),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect()
}
