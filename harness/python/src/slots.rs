//! What the Python environments run, free of Python: checked environment settings ([`Spec`]) and
//! a batch of engine episodes ([`Slots`]) stepped on threads, each writing its observation into
//! caller-owned buffers (the numpy arrays of the vector env). A single env is a batch of one, so
//! `gym.make` and `gym.make_vec` share every line of the stepping code.

use harness::engine::{Env, EnvError, EpisodeConfig};
use harness::render::{Appearance, Outputs, Renderer};
use harness::sim::{GraspMode, SimConfig};
use robots::ActionMode;
use tasks::Task;

/// Values in `agent_pos`: the seven arm joints (rad) and the gripper opening (m).
pub const AGENT_POS_DIM: usize = 8;

/// An environment's settings, every value checked; an error names the argument.
#[derive(Debug, Clone, PartialEq)]
pub struct Spec {
    pub task: &'static str,
    pub variation: usize,
    pub action_mode: ActionMode,
    pub cameras: Vec<String>,
    pub image_size: u32,
    pub grasp: GraspMode,
    pub appearance: Appearance,
    pub perturbations: harness::perturb::Perturbations,
    pub depth: bool,
    pub segmentation: bool,
    pub max_steps: usize,
}

/// What a user passes; `None` takes the task's default.
#[derive(Debug, Clone, Default)]
pub struct SpecRequest {
    pub task: String,
    pub variation: usize,
    pub action_mode: Option<String>,
    pub cameras: Option<Vec<String>>,
    pub image_size: Option<u32>,
    pub grasp: Option<String>,
    pub appearance: Option<String>,
    pub perturb: Option<String>,
    pub depth: bool,
    pub segmentation: bool,
    pub max_steps: Option<usize>,
}

/// A settings error: the argument it concerns and what is wrong with it.
#[derive(Debug, Clone, PartialEq)]
pub struct SpecError {
    pub argument: &'static str,
    pub message: String,
}

impl std::fmt::Display for SpecError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.argument, self.message)
    }
}

fn bad(argument: &'static str, message: String) -> SpecError {
    SpecError { argument, message }
}

pub fn find_task(name: &str) -> Result<Box<dyn Task>, SpecError> {
    tasks::lookup(name).map_err(|e| bad("task", e))
}

pub fn parse_action_mode(name: &str) -> Result<ActionMode, SpecError> {
    harness::run::config::parse_action_mode(name).map_err(|e| bad("action_mode", e.to_string()))
}

/// The cameras a task's scene has (RLBench's five, or front and wrist for the real tasks).
pub fn task_cameras(task: &dyn Task) -> Result<Vec<String>, String> {
    let episode = tasks::episode(task, 0, 0)?;
    Ok(episode
        .scene
        .cameras
        .iter()
        .map(|c| c.name.clone())
        .collect())
}

impl SpecRequest {
    pub fn resolve(&self) -> Result<Spec, SpecError> {
        let task = find_task(&self.task)?;
        if self.variation >= task.variations() {
            return Err(bad(
                "variation",
                format!(
                    "{} has {} variation(s) (0..{}), got {}",
                    task.name(),
                    task.variations(),
                    task.variations(),
                    self.variation
                ),
            ));
        }
        let action_mode = match &self.action_mode {
            Some(name) => parse_action_mode(name)?,
            None => task.default_action_mode(),
        };
        let available = task_cameras(task.as_ref()).map_err(|e| bad("task", e))?;
        let cameras = match &self.cameras {
            Some(list) => list.clone(),
            None => vec!["front".to_string(), "wrist".to_string()],
        };
        for (i, camera) in cameras.iter().enumerate() {
            if !available.contains(camera) {
                return Err(bad(
                    "cameras",
                    format!(
                        "{} has no camera '{camera}'; its cameras are {}",
                        task.name(),
                        available.join(", ")
                    ),
                ));
            }
            if cameras[..i].contains(camera) {
                return Err(bad("cameras", format!("'{camera}' is listed twice")));
            }
        }
        if cameras.len() > harness::render::pipelines::MAX_CAMERAS {
            return Err(bad(
                "cameras",
                format!(
                    "at most {} cameras, got {}",
                    harness::render::pipelines::MAX_CAMERAS,
                    cameras.len()
                ),
            ));
        }
        let image_size = self.image_size.unwrap_or(128);
        if image_size == 0 || image_size > 2048 {
            return Err(bad(
                "image_size",
                format!("must be in 1..=2048, got {image_size}"),
            ));
        }
        let grasp = GraspMode::parse(self.grasp.as_deref().unwrap_or("attach"))
            .map_err(|e| bad("grasp", e))?;
        let appearance =
            harness::run::config::parse_appearance(self.appearance.as_deref().unwrap_or("rlbench"))
                .map_err(|e| bad("appearance", e.to_string()))?;
        let perturbations =
            harness::perturb::Perturbations::parse(self.perturb.as_deref().unwrap_or(""))
                .map_err(|e| bad("perturb", e))?;
        if (self.depth || self.segmentation) && cameras.is_empty() {
            let what = if self.depth { "depth" } else { "segmentation" };
            return Err(bad(what, "needs at least one camera".to_string()));
        }
        let max_steps = match self.max_steps {
            Some(0) => return Err(bad("max_steps", "must be at least 1".to_string())),
            Some(n) => n,
            None => task.step_limit(action_mode),
        };
        Ok(Spec {
            task: task.name(),
            variation: self.variation,
            action_mode,
            cameras,
            image_size,
            grasp,
            appearance,
            perturbations,
            depth: self.depth,
            segmentation: self.segmentation,
            max_steps,
        })
    }
}

impl Spec {
    /// The engine's settings: the episode never ends by itself (the Python side decides when an
    /// episode terminates or is truncated, at the task's success or `max_steps`).
    pub fn episode_config(&self) -> EpisodeConfig {
        EpisodeConfig {
            action_mode: self.action_mode,
            max_steps: self.max_steps,
            cameras: self.cameras.clone(),
            image_size: self.image_size,
            sim: SimConfig {
                grasp: self.grasp,
                ..SimConfig::default()
            },
            continue_after_success: true,
            force_render: false,
            perturbations: self.perturbations.clone(),
        }
    }

    pub fn outputs(&self) -> Outputs {
        Outputs {
            rgb: true,
            depth: self.depth,
            segmentation: self.segmentation,
        }
    }

    /// Pixels per camera image.
    pub fn pixels(&self) -> usize {
        (self.image_size as usize).pow(2)
    }
}

/// Where one episode's observation goes: `agent_pos`, then per camera (in [`Spec::cameras`]
/// order) RGB as HxWx3 bytes, depth as HxW metres and segmentation as HxW body ids.
pub struct ObservationOut<'a> {
    pub agent_pos: &'a mut [f64],
    pub rgb: Vec<&'a mut [u8]>,
    pub depth: Vec<&'a mut [f32]>,
    pub segmentation: Vec<&'a mut [i32]>,
}

/// What resetting or stepping one episode did.
#[derive(Debug, Clone, PartialEq)]
pub struct SlotReport {
    /// The episode's seed (the one `harness run` plays for this seed and (task, variation)).
    pub seed: u64,
    /// Actions taken in the episode (0 after a reset).
    pub steps: usize,
    pub success: bool,
    /// The task's graded progress, if it has one.
    pub progress: Option<f64>,
    pub instruction: String,
    /// The episode cannot go on: the simulation diverged or the renderer failed.
    pub error: Option<String>,
    /// Simulated seconds and control periods since the scene settled.
    pub sim_time: f64,
    pub control_steps: usize,
    /// Wall seconds in physics and in rendering since the reset (the reset included).
    pub physics_seconds: f64,
    pub render_seconds: f64,
}

/// What to do with one episode of a batch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command<'a> {
    Reset(u64),
    Step(&'a [f64]),
}

/// One episode's engine, reused across episodes (its renderer is kept).
pub struct Slot {
    task: Box<dyn Task>,
    spec: Spec,
    env: Env,
    seed: u64,
    steps: usize,
    /// Why the episode cannot go on (a panic inside it), until the next reset.
    failed: Option<String>,
}

impl Slot {
    /// Opens a renderer when the spec has cameras.
    pub fn new(spec: &Spec) -> Result<Slot, String> {
        let renderer = if spec.cameras.is_empty() {
            None
        } else {
            let gpu = harness::render::gpu::open(None).map_err(|e| e.to_string())?;
            Some(Renderer::with_options(
                gpu,
                harness::render::RenderOptions::for_appearance(spec.appearance),
            ))
        };
        Ok(Slot {
            task: find_task(spec.task).map_err(|e| e.to_string())?,
            spec: spec.clone(),
            env: Env::new(spec.episode_config(), renderer),
            seed: 0,
            steps: 0,
            failed: None,
        })
    }

    /// The scripted expert's keyframes for this episode (`ee_pose` actions; privileged).
    pub fn expert_plan(&self) -> Vec<Vec<f64>> {
        self.env
            .start()
            .map(|s| s.expert_plan.iter().map(|k| k.to_vec()).collect())
            .unwrap_or_default()
    }

    /// The running world's state hash (positions and velocities of every body).
    pub fn state_hash(&self) -> Option<u64> {
        self.env.world().map(|w| w.state_hash())
    }

    fn report(&self, error: Option<String>) -> SlotReport {
        let (sim_time, control_steps) = self.env.elapsed();
        let times = self.env.times();
        SlotReport {
            sim_time,
            control_steps,
            physics_seconds: times.physics,
            render_seconds: times.render,
            seed: self.seed,
            steps: self.steps,
            success: self.env.success(),
            progress: self
                .env
                .episode()
                .zip(self.env.world())
                .and_then(|(e, w)| tasks::conditions::progress(&e.success, w)),
            instruction: self
                .env
                .start()
                .map(|s| s.instruction.clone())
                .unwrap_or_default(),
            error,
        }
    }

    /// Resets or steps, then writes the observation. A task or simulation failure is reported,
    /// not raised: the episode ends there and the others of the batch go on. That includes a
    /// panic inside the physics engine (rapier's solver panics on some non-finite states instead
    /// of quarantining them): the episode is then over until the next reset.
    pub fn run(&mut self, command: Command<'_>, out: &mut ObservationOut<'_>) -> SlotReport {
        if let (Command::Step(_), Some(why)) = (command, &self.failed) {
            let why = format!("the episode ended with an error ({why}); reset it");
            return self.report(Some(why));
        }
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            self.run_unguarded(command, out)
        }));
        let error = match outcome {
            Ok(result) => result.err().map(|e| e.to_string()),
            Err(panic) => {
                let message = panic
                    .downcast_ref::<String>()
                    .map(String::as_str)
                    .or_else(|| panic.downcast_ref::<&str>().copied())
                    .unwrap_or("no message");
                let why = format!("simulation: the physics engine panicked ({message})");
                self.failed = Some(why.clone());
                Some(why)
            }
        };
        if matches!(command, Command::Reset(_)) && error.is_none() {
            self.failed = None;
        }
        self.report(error)
    }

    fn run_unguarded(
        &mut self,
        command: Command<'_>,
        out: &mut ObservationOut<'_>,
    ) -> Result<(), EnvError> {
        match command {
            Command::Reset(seed) => {
                self.seed = seed;
                self.steps = 0;
                self.env
                    .reset(self.task.as_ref(), self.spec.variation, seed)?;
            }
            Command::Step(action) => {
                check_action(self.spec.action_mode, action).map_err(EnvError::Simulation)?;
                self.steps = self.env.step(action)?.steps;
            }
        }
        self.write(out)
    }

    fn write(&mut self, out: &mut ObservationOut<'_>) -> Result<(), EnvError> {
        let world = self.env.world().ok_or(EnvError::NoEpisode)?;
        let state = world.robot_state();
        out.agent_pos[..7].copy_from_slice(&state.joints);
        out.agent_pos[7] = state.gripper_opening;
        if self.spec.cameras.is_empty() {
            return Ok(());
        }
        let frames = self.env.render_frames(self.spec.outputs())?;
        for (i, frame) in frames.into_iter().enumerate() {
            if let (Some(rgb), Some(dst)) = (frame.rgb, out.rgb.get_mut(i)) {
                dst.copy_from_slice(&rgb);
            }
            if let (Some(depth), Some(dst)) = (frame.depth, out.depth.get_mut(i)) {
                dst.copy_from_slice(&depth);
            }
            if let (Some(ids), Some(dst)) = (frame.segmentation, out.segmentation.get_mut(i)) {
                for (d, s) in dst.iter_mut().zip(ids) {
                    *d = i32::try_from(s).unwrap_or(i32::MAX);
                }
            }
        }
        Ok(())
    }
}

/// An action's shape and values, as the Python side must refuse them (length, finite values, a
/// non-zero `ee_pose` quaternion).
pub fn check_action(mode: ActionMode, action: &[f64]) -> Result<(), String> {
    harness::sim::actions::sanitise(mode, action)
}

/// A batch of episodes of one spec.
pub struct Slots {
    pub spec: Spec,
    slots: Vec<Slot>,
    threads: usize,
}

impl Slots {
    pub fn new(spec: Spec, count: usize, threads: usize) -> Result<Slots, String> {
        let slots = (0..count)
            .map(|_| Slot::new(&spec))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Slots {
            spec,
            slots,
            threads: threads.clamp(1, count.max(1)),
        })
    }

    pub fn slot(&self, i: usize) -> &Slot {
        &self.slots[i]
    }

    pub fn len(&self) -> usize {
        self.slots.len()
    }

    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    /// Runs `commands[i]` on episode i, writing into `outs[i]`, on up to `threads` threads; an
    /// episode's result does not depend on the thread count (each world is its own).
    pub fn run(
        &mut self,
        commands: &[Command<'_>],
        outs: Vec<ObservationOut<'_>>,
    ) -> Vec<SlotReport> {
        assert_eq!(commands.len(), self.slots.len(), "one command per episode");
        assert_eq!(outs.len(), self.slots.len(), "one output per episode");
        let mut work: Vec<(&mut Slot, Command<'_>, ObservationOut<'_>)> = self
            .slots
            .iter_mut()
            .zip(commands.iter().copied())
            .zip(outs)
            .map(|((s, c), o)| (s, c, o))
            .collect();
        if self.threads <= 1 {
            return work.iter_mut().map(|(s, c, o)| s.run(*c, o)).collect();
        }
        let per_thread = work.len().div_ceil(self.threads);
        std::thread::scope(|scope| {
            let handles: Vec<_> = work
                .chunks_mut(per_thread)
                .map(|chunk| {
                    scope.spawn(move || {
                        chunk
                            .iter_mut()
                            .map(|(s, c, o)| s.run(*c, o))
                            .collect::<Vec<_>>()
                    })
                })
                .collect();
            handles
                .into_iter()
                .flat_map(|h| h.join().expect("an episode thread panicked"))
                .collect()
        })
    }
}

/// Splits batch-major buffers (episode first) into one [`ObservationOut`] per episode.
pub fn split_outputs<'a>(
    spec: &Spec,
    count: usize,
    agent_pos: &'a mut [f64],
    rgb: Vec<&'a mut [u8]>,
    depth: Vec<&'a mut [f32]>,
    segmentation: Vec<&'a mut [i32]>,
) -> Vec<ObservationOut<'a>> {
    let pixels = spec.pixels();
    let mut outs: Vec<ObservationOut<'a>> = agent_pos
        .chunks_mut(AGENT_POS_DIM)
        .take(count)
        .map(|agent_pos| ObservationOut {
            agent_pos,
            rgb: Vec::new(),
            depth: Vec::new(),
            segmentation: Vec::new(),
        })
        .collect();
    for buffer in rgb {
        for (out, chunk) in outs.iter_mut().zip(buffer.chunks_mut(3 * pixels)) {
            out.rgb.push(chunk);
        }
    }
    for buffer in depth {
        for (out, chunk) in outs.iter_mut().zip(buffer.chunks_mut(pixels)) {
            out.depth.push(chunk);
        }
    }
    for buffer in segmentation {
        for (out, chunk) in outs.iter_mut().zip(buffer.chunks_mut(pixels)) {
            out.segmentation.push(chunk);
        }
    }
    outs
}

#[cfg(test)]
mod tests;
