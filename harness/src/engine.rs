//! The engine API: one task episode at a time, stepped action by action. The episode loop
//! ([`crate::rollout`]), the CLI and the Python environments are its clients. It never prints,
//! exits or parses arguments; every failure is an [`EnvError`] naming the part that failed.
//!
//! ```no_run
//! # use harness::engine::{Env, EpisodeConfig};
//! # fn main() -> Result<(), harness::engine::EnvError> {
//! let task = tasks::find("close_box").unwrap();
//! let config = EpisodeConfig::for_task(task.as_ref(), None);
//! let mut env = Env::new(config, None);
//! env.reset(task.as_ref(), 0, 7)?;
//! loop {
//!     let observation = env.observe()?;
//!     let action = vec![0.0; env.config().action_mode.dim()]; // a policy's answer
//!     # let _ = observation;
//!     if env.step(&action)?.done {
//!         break;
//!     }
//! }
//! # Ok(()) }
//! ```

use std::time::Instant;

use policy::{ActionMode, EpisodeStart, Image, Observation};
use tasks::conditions::{all_hold, progress};
use tasks::{Episode, Task};

use crate::render::{CameraRequest, Frame, Outputs, Renderer};
use crate::sim::{SimConfig, SimError, World};

/// Control steps RLBench lets a freshly placed scene settle before the first action.
pub const SETTLE_STEPS: usize = 10;

/// How episodes are run (the same for every episode of an evaluation).
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeConfig {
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
    /// Visual perturbations of every episode's scene, drawn from the episode's seed.
    pub perturbations: crate::perturb::Perturbations,
}

impl EpisodeConfig {
    /// A task's own settings: its action mode (or `mode`), its step limit in that mode, no
    /// cameras, the default simulation.
    pub fn for_task(task: &dyn Task, mode: Option<ActionMode>) -> EpisodeConfig {
        let action_mode = mode.unwrap_or_else(|| task.default_action_mode());
        EpisodeConfig {
            action_mode,
            max_steps: task.step_limit(action_mode),
            cameras: Vec::new(),
            image_size: 128,
            sim: SimConfig::default(),
            continue_after_success: false,
            force_render: false,
            perturbations: Default::default(),
        }
    }
}

/// What went wrong, by part; the message names the input or the body concerned.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EnvError {
    /// The task's episode cannot be built (an unknown variation, an unbuildable scene).
    #[error("task: {0}")]
    Task(String),
    #[error("simulation: {0}")]
    Simulation(String),
    #[error("renderer: {0}")]
    Render(String),
    /// `step` or `observe` before `reset`.
    #[error("no episode: call reset first")]
    NoEpisode,
}

/// What one action did.
#[derive(Debug, Clone, PartialEq)]
pub struct StepOutcome {
    /// Actions taken so far in the episode (1 after the first).
    pub steps: usize,
    /// The task's success conditions hold now.
    pub success: bool,
    /// The task's graded progress (the removed fraction of marks), if it has one.
    pub progress: Option<f64>,
    /// The episode is over: success (unless continuing after it) or the step limit.
    pub done: bool,
    /// Control periods this action took (many for one `ee_pose` keyframe).
    pub control_periods: usize,
}

/// Wall time spent in each part of the episode so far (s).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PartTimes {
    pub physics: f64,
    pub render: f64,
}

struct Active {
    episode: Episode,
    start: EpisodeStart,
    world: World,
    settled_time: f64,
    settled_steps: u64,
    steps: usize,
    renders: bool,
    /// The configured cameras at the configured size (built once per episode, not per step).
    requests: Vec<CameraRequest>,
}

/// One task episode's world, its cameras and its step counter; reused across episodes (the
/// renderer is kept).
pub struct Env {
    config: EpisodeConfig,
    renderer: Option<Renderer>,
    active: Option<Active>,
    times: PartTimes,
}

/// The world of an episode, settled as RLBench lets it settle.
pub fn start_world(episode: &Episode, config: SimConfig) -> Result<World, SimError> {
    let mut world = World::new(&episode.scene, config)?;
    for _ in 0..SETTLE_STEPS {
        world.step_control()?;
    }
    Ok(world)
}

/// What the policy is told at the start of `episode`.
pub fn episode_start(
    task: &dyn Task,
    variation: usize,
    seed: u64,
    episode: &Episode,
    config: &EpisodeConfig,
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

impl Env {
    /// An engine for `config`; without a renderer, observations carry no images.
    pub fn new(config: EpisodeConfig, renderer: Option<Renderer>) -> Env {
        Env {
            config,
            renderer,
            active: None,
            times: PartTimes::default(),
        }
    }

    pub fn config(&self) -> &EpisodeConfig {
        &self.config
    }

    /// New settings for the next episode (ends the current one).
    pub fn reconfigure(&mut self, config: EpisodeConfig) {
        self.active = None;
        self.config = config;
    }

    /// Starts the episode (task, variation, seed): builds its world, lets it settle and loads it
    /// into the renderer.
    pub fn reset(&mut self, task: &dyn Task, variation: usize, seed: u64) -> Result<(), EnvError> {
        let episode = tasks::episode(task, variation, seed).map_err(EnvError::Task)?;
        let start = episode_start(task, variation, seed, &episode, &self.config);
        self.reset_to(episode, start, true)
    }

    /// Starts an episode already built; `render` false skips the cameras (a policy that reads
    /// no images).
    pub fn reset_to(
        &mut self,
        episode: Episode,
        start: EpisodeStart,
        render: bool,
    ) -> Result<(), EnvError> {
        self.active = None;
        self.times = PartTimes::default();
        let mut episode = episode;
        // The appearance's rig first, so that camera jitter moves the cameras this look renders.
        if let Some(renderer) = &self.renderer {
            let appearance = renderer.options().appearance;
            episode.scene.cameras = appearance.cameras(&episode.scene.cameras);
        }
        self.config
            .perturbations
            .apply(&mut episode.scene, start.seed);
        let t = Instant::now();
        let world = start_world(&episode, self.config.sim.clone())
            .map_err(|e| EnvError::Simulation(e.to_string()))?;
        self.times.physics += t.elapsed().as_secs_f64();
        let renders = render && self.renderer.is_some() && !self.config.cameras.is_empty();
        if renders {
            let t = Instant::now();
            let renderer = self.renderer.as_mut().expect("checked above");
            renderer
                .load(&world)
                .map_err(|e| EnvError::Render(e.to_string()))?;
            self.times.render += t.elapsed().as_secs_f64();
        }
        let size = self.config.image_size;
        let requests = self
            .config
            .cameras
            .iter()
            .map(|name| CameraRequest {
                name: name.clone(),
                width: size,
                height: size,
            })
            .collect();
        self.active = Some(Active {
            requests,
            settled_time: world.time(),
            settled_steps: world.physics_steps(),
            episode,
            start,
            world,
            steps: 0,
            renders,
        });
        Ok(())
    }

    fn active(&self) -> Result<&Active, EnvError> {
        self.active.as_ref().ok_or(EnvError::NoEpisode)
    }

    /// Whether observations carry the configured cameras' images.
    pub fn renders(&self) -> bool {
        self.active.as_ref().is_some_and(|a| a.renders)
    }

    /// The cameras observations carry (none when not rendering).
    pub fn rendered_cameras(&self) -> &[String] {
        if self.renders() {
            &self.config.cameras
        } else {
            &[]
        }
    }

    /// The robot state and the rendered cameras now.
    pub fn observe(&mut self) -> Result<Observation, EnvError> {
        let images = self.render_cameras()?;
        let a = self.active()?;
        Ok(Observation {
            step: a.steps,
            time: a.world.time() - a.settled_time,
            instruction: a.start.instruction.clone(),
            images,
            state: a.world.robot_state(),
        })
    }

    /// The configured cameras' RGB images now (empty when not rendering).
    pub fn render_cameras(&mut self) -> Result<Vec<Image>, EnvError> {
        let size = self.config.image_size;
        Ok(images_of(self.render_frames(Outputs::RGB)?, size))
    }

    /// The configured cameras' images now, with depth and segmentation when `outputs` asks (empty
    /// when not rendering), in the order of [`EpisodeConfig::cameras`].
    pub fn render_frames(&mut self, outputs: Outputs) -> Result<Vec<Frame>, EnvError> {
        let a = self.active.as_ref().ok_or(EnvError::NoEpisode)?;
        let Some(renderer) = self.renderer.as_mut().filter(|_| a.renders) else {
            return Ok(Vec::new());
        };
        let t = Instant::now();
        let frames = renderer
            .render(&a.world, &a.requests, outputs)
            .map_err(|e| EnvError::Render(e.to_string()))?;
        self.times.render += t.elapsed().as_secs_f64();
        Ok(frames)
    }

    /// Executes one action in the configured mode (sanitised as [`policy::action`] says).
    pub fn step(&mut self, action: &[f64]) -> Result<StepOutcome, EnvError> {
        self.step_observed(action, 0, &mut |_| {})
    }

    /// As [`Env::step`], and every `every` control periods within the action (0: never),
    /// `observer` gets the world mid-action as [`Env::observe`] would give it, its `step` the
    /// action in progress: an `ee_pose` keyframe's motion, seen as RLBench's dense demonstrations
    /// see it. Watching changes nothing in the world.
    pub fn step_observed(
        &mut self,
        action: &[f64],
        every: usize,
        observer: &mut dyn FnMut(Observation),
    ) -> Result<StepOutcome, EnvError> {
        let mode = self.config.action_mode;
        let (max_steps, continue_after) =
            (self.config.max_steps, self.config.continue_after_success);
        let Env {
            renderer,
            active,
            times,
            config,
        } = self;
        let a = active.as_mut().ok_or(EnvError::NoEpisode)?;
        let t = Instant::now();
        let before = a.world.physics_steps();
        let period = every as u64 * a.world.config.substeps() as u64;
        let Active {
            episode,
            world,
            requests,
            renders,
            start,
            settled_time,
            steps,
            ..
        } = a;
        let conditions = &episode.success;
        let mut render_seconds = 0.0;
        let mut render_error = None;
        let report = world.act(mode, action, &mut |w: &World| {
            let elapsed = w.physics_steps() - before;
            if period > 0 && elapsed % period == 0 {
                let began = Instant::now();
                let images = match renderer.as_mut().filter(|_| *renders) {
                    Some(r) => match r.render(w, requests, Outputs::RGB) {
                        Ok(frames) => images_of(frames, config.image_size),
                        Err(e) => {
                            render_error.get_or_insert(EnvError::Render(e.to_string()));
                            Vec::new()
                        }
                    },
                    None => Vec::new(),
                };
                render_seconds += began.elapsed().as_secs_f64();
                observer(Observation {
                    step: *steps,
                    time: w.time() - *settled_time,
                    instruction: start.instruction.clone(),
                    images,
                    state: w.robot_state(),
                });
            }
            all_hold(conditions, w)
        });
        times.render += render_seconds;
        times.physics += t.elapsed().as_secs_f64() - render_seconds;
        report.map_err(|e| EnvError::Simulation(e.to_string()))?;
        if let Some(e) = render_error {
            return Err(e);
        }
        a.steps += 1;
        let success = all_hold(&a.episode.success, &a.world);
        let control_periods =
            ((a.world.physics_steps() - before) as usize) / a.world.config.substeps();
        Ok(StepOutcome {
            steps: a.steps,
            success,
            progress: progress(&a.episode.success, &a.world),
            done: (success && !continue_after) || a.steps >= max_steps,
            control_periods,
        })
    }

    /// The running world (for success queries, recordings and state hashes).
    pub fn world(&self) -> Option<&World> {
        self.active.as_ref().map(|a| &a.world)
    }

    pub fn episode(&self) -> Option<&Episode> {
        self.active.as_ref().map(|a| &a.episode)
    }

    /// What the policy was told at the start.
    pub fn start(&self) -> Option<&EpisodeStart> {
        self.active.as_ref().map(|a| &a.start)
    }

    /// Whether the task's success conditions hold now.
    pub fn success(&self) -> bool {
        self.active
            .as_ref()
            .is_some_and(|a| all_hold(&a.episode.success, &a.world))
    }

    /// Simulated seconds and control periods since the episode settled.
    pub fn elapsed(&self) -> (f64, usize) {
        match &self.active {
            Some(a) => {
                // From the step count, not a difference of two times: the figure then depends
                // only on the episode's own steps (a Python env and the CLI write equal rows).
                let steps = a.world.physics_steps() - a.settled_steps;
                (
                    steps as f64 * a.world.config.physics_dt(),
                    steps as usize / a.world.config.substeps(),
                )
            }
            None => (0.0, 0),
        }
    }

    /// Wall time in physics and rendering since the last reset (the reset included).
    pub fn times(&self) -> PartTimes {
        self.times
    }

    /// The renderer back, for the next engine.
    pub fn into_renderer(self) -> Option<Renderer> {
        self.renderer
    }
}

/// The box every action of `mode` lies in, gripper last (`[0, 1]`, open above 0.5): Franka's
/// joint velocity limits and joint limits, the per-step bounds the controller clamps deltas to, and
/// for `ee_pose` RLBench's scene bounds above the table (PerAct's, x -0.3..0.7, y -0.5..0.5 m) with
/// a quaternion in `[-1, 1]`. Values outside are clamped by the controller, not rejected.
pub fn action_bounds(mode: ActionMode) -> (Vec<f64>, Vec<f64>) {
    use robots::action::{MAX_EE_ROTATION, MAX_EE_TRANSLATION, MAX_JOINT_DELTA};
    let model = &robots::panda::Panda::shared().model;
    let limits: Vec<robots::model::JointLimits> = robots::panda::ARM_JOINTS
        .iter()
        .map(|name| {
            let id = model
                .joint_id(name)
                .expect("the built-in Panda has its arm joints");
            model.joints[id].limits
        })
        .collect();
    let (mut low, mut high): (Vec<f64>, Vec<f64>) = match mode {
        ActionMode::JointVelocity => limits.iter().map(|l| (-l.velocity, l.velocity)).unzip(),
        ActionMode::JointPosition => limits.iter().map(|l| (l.lower, l.upper)).unzip(),
        ActionMode::JointPositionDelta => (vec![-MAX_JOINT_DELTA; 7], vec![MAX_JOINT_DELTA; 7]),
        ActionMode::EeDelta => {
            let high = [[MAX_EE_TRANSLATION; 3], [MAX_EE_ROTATION; 3]].concat();
            (high.iter().map(|v| -v).collect(), high)
        }
        ActionMode::EePose => {
            let top = tasks::placement::TABLE_TOP;
            (
                vec![-0.3, -0.5, top, -1.0, -1.0, -1.0, -1.0],
                vec![0.7, 0.5, 1.6, 1.0, 1.0, 1.0, 1.0],
            )
        }
    };
    low.push(0.0);
    high.push(1.0);
    (low, high)
}

fn images_of(frames: Vec<Frame>, size: u32) -> Vec<Image> {
    frames
        .into_iter()
        .map(|f| Image {
            camera: f.camera.name,
            width: size,
            height: size,
            rgb: f.rgb.unwrap_or_default(),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn action_bounds_cover_every_mode_and_every_expert_keyframe() {
        for mode in ActionMode::ALL {
            let (low, high) = action_bounds(mode);
            assert_eq!(
                (low.len(), high.len()),
                (mode.dim(), mode.dim()),
                "{mode:?}"
            );
            assert!(low.iter().zip(&high).all(|(l, h)| l < h), "{mode:?}");
        }
        let (low, high) = action_bounds(ActionMode::EePose);
        for task in tasks::all() {
            for seed in 0..5 {
                let episode = tasks::episode(task.as_ref(), 0, seed).unwrap();
                for keyframe in &episode.expert {
                    let action = keyframe.action();
                    let inside = (0..8).all(|i| low[i] <= action[i] && action[i] <= high[i]);
                    assert!(inside, "{} seed {seed}: {action:?}", task.name());
                }
            }
        }
        let (low, high) = action_bounds(ActionMode::JointPosition);
        let start = robots::panda::RLBENCH_START;
        assert!((0..7).all(|i| low[i] < start[i] && start[i] < high[i]));
    }

    #[test]
    fn watching_an_action_sees_it_move_and_changes_nothing() {
        let task = tasks::find("close_box").unwrap();
        let config = EpisodeConfig::for_task(task.as_ref(), Some(ActionMode::EePose));
        let (mut plain, mut watched) = (Env::new(config.clone(), None), Env::new(config, None));
        plain.reset(task.as_ref(), 0, 3).unwrap();
        watched.reset(task.as_ref(), 0, 3).unwrap();
        let first = plain.start().unwrap().expert_plan[0].to_vec();
        let plain_outcome = plain.step(&first).unwrap();
        let mut seen = Vec::new();
        let watched_outcome = watched
            .step_observed(&first, 2, &mut |o| seen.push(o))
            .unwrap();
        assert_eq!(plain_outcome, watched_outcome);
        let (plain_world, watched_world) = (plain.world().unwrap(), watched.world().unwrap());
        assert_eq!(plain_world.state_hash(), watched_world.state_hash());
        assert_eq!(seen.len(), watched_outcome.control_periods / 2);
        assert!(seen.iter().all(|o| o.step == 0 && o.images.is_empty()));
        assert!(seen.windows(2).all(|w| w[1].time > w[0].time));
        let moved = |o: &Observation| o.state.tcp_pose[..3] != seen[0].state.tcp_pose[..3];
        assert!(seen.iter().any(moved), "the arm moves during a keyframe");
    }
}
