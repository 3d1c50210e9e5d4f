//! Recording an episode as MCAP, as a GIF ([`VideoSink`]) or as a demonstration ([`DemoSink`]):
//! the episode loop's sinks. MCAP ([`results::mcap_log`]): the scene once, then per control step the
//! cameras, every body's and link's frame, the joints, the action and the task's progress with the
//! world's state hash (what `harness replay --verify` checks).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Vector3};
use policy::demos::DemoWriter;
use policy::{ActionMode, EpisodeStart, Observation};
use rapier3d::prelude::RigidBodyHandle;
use results::mcap_log::{Calibration, Entity, EpisodeLog, Primitive, StepLog, Transform};

use crate::engine::{Env, EpisodeConfig, StepOutcome};
use crate::rollout::{EpisodeSink, RolloutResult};
use crate::sim::convert::pose_from_rapier;
use crate::sim::World;

/// The world as the policy observed it before an action.
pub struct Observed {
    time: f64,
    /// The poses of `Recorder::frames`, in their order.
    frames: Vec<Isometry3<f64>>,
}

pub struct Recorder {
    log: EpisodeLog,
    /// The frame name of every drawn rigid body.
    frames: Vec<(RigidBodyHandle, String)>,
    cameras: Vec<String>,
    image_size: u32,
    start_time: f64,
}

fn transform(pose: &Isometry3<f64>) -> Transform {
    let t = pose.translation.vector;
    let q = pose.rotation.quaternion();
    Transform {
        translation: [t.x, t.y, t.z],
        rotation_xyzw: [q.i, q.j, q.k, q.w],
    }
}

fn nanos(seconds: f64) -> u64 {
    (seconds.max(0.0) * 1e9).round() as u64
}

/// A rapier shape as Foxglove primitives (rapier's cylinders stand along y, Foxglove's along z;
/// capsules become cylinders as long as the capsule, hulls and meshes their bounding boxes).
fn primitives(shape: &rapier3d::prelude::SharedShape, local: &Isometry3<f64>) -> Vec<Primitive> {
    let y_to_z = Isometry3::rotation(Vector3::x() * -std::f64::consts::FRAC_PI_2);
    if let Some(c) = shape.as_cuboid() {
        let h = c.half_extents;
        return vec![Primitive::Cube {
            pose: transform(local),
            size: [2.0 * h.x as f64, 2.0 * h.y as f64, 2.0 * h.z as f64],
        }];
    }
    if let Some(b) = shape.as_ball() {
        return vec![Primitive::Sphere {
            pose: transform(local),
            diameter: 2.0 * b.radius as f64,
        }];
    }
    if let Some(c) = shape.as_cylinder() {
        return vec![Primitive::Cylinder {
            pose: transform(&(local * y_to_z)),
            diameter: 2.0 * c.radius as f64,
            height: 2.0 * c.half_height as f64,
        }];
    }
    if let Some(c) = shape.as_capsule() {
        let (a, b) = (c.segment.a, c.segment.b);
        let (a, b) = (
            Vector3::new(a.x as f64, a.y as f64, a.z as f64),
            Vector3::new(b.x as f64, b.y as f64, b.z as f64),
        );
        let axis = b - a;
        let length = axis.norm();
        let rotation = nalgebra::UnitQuaternion::rotation_between(&Vector3::z(), &axis)
            .unwrap_or_else(|| {
                nalgebra::UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0)
            });
        let centre = Isometry3::from_parts(((a + b) / 2.0).into(), rotation);
        return vec![Primitive::Cylinder {
            pose: transform(&(local * centre)),
            diameter: 2.0 * c.radius as f64,
            height: length + 2.0 * c.radius as f64,
        }];
    }
    let aabb = shape.compute_local_aabb();
    let (lo, hi) = (aabb.mins, aabb.maxs);
    let centre = Isometry3::translation(
        ((lo.x + hi.x) / 2.0) as f64,
        ((lo.y + hi.y) / 2.0) as f64,
        ((lo.z + hi.z) / 2.0) as f64,
    );
    vec![Primitive::Cube {
        pose: transform(&(local * centre)),
        size: [
            (hi.x - lo.x) as f64,
            (hi.y - lo.y) as f64,
            (hi.z - lo.z) as f64,
        ],
    }]
}

impl Recorder {
    /// Opens the file and records the scene as it stands at the start of the episode.
    pub fn create(
        path: &Path,
        world: &World,
        cameras: &[String],
        image_size: u32,
        action_mode: &str,
    ) -> Result<Recorder, String> {
        let calibrations: Vec<(String, Calibration)> = cameras
            .iter()
            .filter_map(|name| {
                let view = crate::render::camera_view(world, name, image_size, image_size)?;
                let k = view.intrinsics;
                Some((
                    name.clone(),
                    Calibration {
                        width: k.width,
                        height: k.height,
                        fx: k.fx,
                        fy: k.fy,
                        cx: k.cx,
                        cy: k.cy,
                    },
                ))
            })
            .collect();
        let mut log = EpisodeLog::create(path, &calibrations, action_mode)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        let mut frames: Vec<(RigidBodyHandle, String)> = Vec::new();
        let mut entities: Vec<Entity> = Vec::new();
        for part in world.render_parts() {
            if part.mark.is_some() {
                continue;
            }
            let index = match frames.iter().position(|(h, _)| *h == part.body) {
                Some(i) => i,
                None => {
                    frames.push((part.body, part.label.clone()));
                    entities.push(Entity {
                        frame: part.label.clone(),
                        color: part.color,
                        primitives: Vec::new(),
                    });
                    frames.len() - 1
                }
            };
            entities[index]
                .primitives
                .extend(primitives(&part.shape, &part.local));
        }
        log.scene(0, &entities)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(Recorder {
            log,
            frames,
            cameras: cameras.to_vec(),
            image_size,
            start_time: world.time(),
        })
    }

    /// One control step: what the policy observed, its action, and the world after it.
    pub fn step(
        &mut self,
        observed: &Observed,
        observation: &Observation,
        action: &[f64],
        world: &World,
        outcome: (bool, Option<f64>),
    ) -> Result<(), String> {
        let (success, progress) = outcome;
        let observed_at = observed.time;
        let poses = &observed.frames;
        // `observe` took the poses in the order of `self.frames`.
        let mut transforms: Vec<(String, String, Transform)> = self
            .frames
            .iter()
            .zip(poses)
            .map(|((_, name), pose)| ("world".to_string(), name.clone(), transform(pose)))
            .collect();
        for name in &self.cameras {
            if let Some(view) =
                crate::render::camera_view(world, name, self.image_size, self.image_size)
            {
                transforms.push((
                    "world".to_string(),
                    format!("camera_{name}"),
                    transform(&view.pose),
                ));
            }
        }
        let images = observation
            .images
            .iter()
            .map(|image| {
                results::png::rgb_png(image.width, image.height, &image.rgb)
                    .map(|png| (image.camera.clone(), png))
                    .map_err(|e| format!("PNG: {e}"))
            })
            .collect::<Result<Vec<_>, String>>()?;
        let step = StepLog {
            time_ns: nanos(observed_at - self.start_time),
            step: observation.step,
            images,
            transforms,
            joint_names: robots::panda::ARM_JOINTS
                .iter()
                .map(|s| s.to_string())
                .collect(),
            joint_positions: observation.state.joints.to_vec(),
            joint_velocities: observation.state.joint_velocities.to_vec(),
            action: action.to_vec(),
            after_ns: nanos(world.time() - self.start_time),
            success,
            progress,
            state_hash: world.state_hash(),
        };
        self.log.step(&step).map_err(|e| e.to_string())
    }

    /// The time and the poses of every recorded frame now, as the policy observes the world.
    pub fn observe(&self, world: &World) -> Observed {
        Observed {
            time: world.time(),
            frames: self
                .frames
                .iter()
                .map(|(h, _)| pose_from_rapier(world.physics.bodies[*h].position()))
                .collect(),
        }
    }

    pub fn finish(self, metadata: BTreeMap<String, String>) -> Result<(), String> {
        self.log.finish(metadata).map_err(|e| e.to_string())
    }
}

/// An animated GIF of the episode: the cameras side by side, one frame per action.
pub struct VideoRecorder {
    encoder: gif::Encoder<std::io::BufWriter<std::fs::File>>,
    width: u16,
    height: u16,
    /// Frame delay in hundredths of a second.
    delay: u16,
}

impl VideoRecorder {
    /// `seconds_per_frame`: how long each action's frame shows (the control period, or longer for
    /// keyframe actions, which take many).
    pub fn create(
        path: &Path,
        cameras: usize,
        image_size: u32,
        seconds_per_frame: f64,
    ) -> Result<VideoRecorder, String> {
        let width = u16::try_from(image_size as usize * cameras.max(1))
            .map_err(|_| "the video would be wider than a GIF allows".to_string())?;
        let height = u16::try_from(image_size).map_err(|_| "image too large for a GIF")?;
        let file = std::fs::File::create(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let mut encoder = gif::Encoder::new(std::io::BufWriter::new(file), width, height, &[])
            .map_err(|e| e.to_string())?;
        encoder
            .set_repeat(gif::Repeat::Infinite)
            .map_err(|e| e.to_string())?;
        Ok(VideoRecorder {
            encoder,
            width,
            height,
            delay: ((seconds_per_frame * 100.0).round() as u16).max(2),
        })
    }

    pub fn frame(&mut self, images: &[policy::Image]) -> Result<(), String> {
        let (w, h) = (self.width as usize, self.height as usize);
        let mut rgb = vec![0u8; w * h * 3];
        let mut x0 = 0;
        for image in images {
            let iw = image.width as usize;
            for y in 0..(image.height as usize).min(h) {
                let row = &image.rgb[y * iw * 3..(y + 1) * iw * 3];
                let end = ((x0 + iw).min(w) - x0) * 3;
                rgb[(y * w + x0) * 3..(y * w + x0) * 3 + end].copy_from_slice(&row[..end]);
            }
            x0 += iw;
        }
        let mut frame = gif::Frame::from_rgb_speed(self.width, self.height, &rgb, 10);
        frame.delay = self.delay;
        self.encoder.write_frame(&frame).map_err(|e| e.to_string())
    }
}

/// [`Recorder`] as an [`EpisodeSink`]: an MCAP file at `path`, with the policy's checkpoint hash
/// in its metadata.
pub struct McapSink {
    path: PathBuf,
    checkpoint_hash: String,
    recorder: Option<Recorder>,
    observed: Option<Observed>,
}

impl McapSink {
    pub fn new(path: PathBuf, checkpoint_hash: String) -> McapSink {
        McapSink {
            path,
            checkpoint_hash,
            recorder: None,
            observed: None,
        }
    }
}

fn running(env: &Env) -> Result<&World, String> {
    env.world()
        .ok_or_else(|| "no episode is running".to_string())
}

impl EpisodeSink for McapSink {
    fn part(&self) -> &'static str {
        "recording"
    }

    fn start(&mut self, env: &Env) -> Result<(), String> {
        let config = env.config();
        self.recorder = Some(Recorder::create(
            &self.path,
            running(env)?,
            env.rendered_cameras(),
            config.image_size,
            config.action_mode.name(),
        )?);
        Ok(())
    }

    fn before_action(&mut self, env: &Env, _: &Observation, _: &[f64]) -> Result<(), String> {
        if let Some(r) = &self.recorder {
            self.observed = Some(r.observe(running(env)?));
        }
        Ok(())
    }

    fn after_action(
        &mut self,
        env: &Env,
        observation: &Observation,
        action: &[f64],
        outcome: &StepOutcome,
    ) -> Result<(), String> {
        if let (Some(r), Some(observed)) = (self.recorder.as_mut(), self.observed.take()) {
            let outcome = (outcome.success, outcome.progress);
            r.step(&observed, observation, action, running(env)?, outcome)?;
        }
        Ok(())
    }

    fn finish(&mut self, env: &Env, policy: &str, result: &RolloutResult) -> Result<(), String> {
        let Some(recorder) = self.recorder.take() else {
            return Ok(());
        };
        let start = env.start().ok_or("no episode is running")?;
        let mut metadata = recording_metadata(start, policy, env.config(), result);
        metadata.insert("checkpoint_hash".into(), self.checkpoint_hash.clone());
        recorder.finish(metadata)
    }
}

/// The MCAP metadata record: what the episode was (enough to replay it) and how it went.
fn recording_metadata(
    start: &EpisodeStart,
    policy: &str,
    config: &EpisodeConfig,
    result: &RolloutResult,
) -> BTreeMap<String, String> {
    [
        ("task", start.task.clone()),
        ("variation", start.variation.to_string()),
        ("seed", start.seed.to_string()),
        ("instruction", start.instruction.clone()),
        ("policy", policy.to_string()),
        ("action_mode", config.action_mode.name().to_string()),
        ("grasp", config.sim.grasp.name().to_string()),
        ("max_steps", config.max_steps.to_string()),
        ("perturbation", config.perturbations.to_string()),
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

/// [`VideoRecorder`] as an [`EpisodeSink`]: a GIF at `path` of the rendered cameras (nothing
/// when none are rendered).
pub struct VideoSink {
    path: PathBuf,
    video: Option<VideoRecorder>,
}

impl VideoSink {
    pub fn new(path: PathBuf) -> VideoSink {
        VideoSink { path, video: None }
    }
}

impl EpisodeSink for VideoSink {
    fn part(&self) -> &'static str {
        "video"
    }

    fn start(&mut self, env: &Env) -> Result<(), String> {
        let cameras = env.rendered_cameras();
        if cameras.is_empty() {
            return Ok(());
        }
        let config = env.config();
        // A keyframe action takes many control periods: half a second a frame reads better.
        let per_frame = if config.action_mode == ActionMode::EePose {
            0.5
        } else {
            config.sim.control_dt()
        };
        self.video = Some(VideoRecorder::create(
            &self.path,
            cameras.len(),
            config.image_size,
            per_frame,
        )?);
        Ok(())
    }

    fn before_action(
        &mut self,
        _: &Env,
        observation: &Observation,
        _: &[f64],
    ) -> Result<(), String> {
        match self.video.as_mut() {
            Some(v) => v.frame(&observation.images),
            None => Ok(()),
        }
    }

    fn finish(&mut self, _: &Env, _: &str, _: &RolloutResult) -> Result<(), String> {
        // The encoder writes the GIF's trailer when dropped.
        self.video = None;
        Ok(())
    }
}

/// [`DemoWriter`] as an [`EpisodeSink`]: a demonstration folder (`harness collect`).
pub struct DemoSink {
    dir: PathBuf,
    writer: Option<DemoWriter>,
    intermediate_every: usize,
}

impl DemoSink {
    pub fn new(dir: PathBuf) -> DemoSink {
        DemoSink {
            dir,
            writer: None,
            intermediate_every: 0,
        }
    }

    /// Also saves the moments every `every` control periods during each action (0: none).
    pub fn with_intermediate_every(mut self, every: usize) -> DemoSink {
        self.intermediate_every = every;
        self
    }
}

impl EpisodeSink for DemoSink {
    fn part(&self) -> &'static str {
        "demonstration"
    }

    fn start(&mut self, env: &Env) -> Result<(), String> {
        let config = env.config();
        self.writer = Some(DemoWriter::create(
            &self.dir,
            env.rendered_cameras(),
            config.action_mode,
            config.sim.control_dt(),
        )?);
        Ok(())
    }

    fn observe_every(&self) -> usize {
        self.intermediate_every
    }

    fn during_action(&mut self, observation: &Observation) -> Result<(), String> {
        match self.writer.as_mut() {
            Some(w) => w.intermediate(observation),
            None => Ok(()),
        }
    }

    fn after_action(
        &mut self,
        env: &Env,
        observation: &Observation,
        action: &[f64],
        outcome: &StepOutcome,
    ) -> Result<(), String> {
        let after = running(env)?.robot_state();
        match self.writer.as_mut() {
            Some(w) => w.step(
                observation,
                action,
                &after,
                outcome.control_periods,
                outcome.success,
            ),
            None => Ok(()),
        }
    }

    fn finish(&mut self, _: &Env, _: &str, _: &RolloutResult) -> Result<(), String> {
        match self.writer.take() {
            Some(w) => w.finish(),
            None => Ok(()),
        }
    }
}
