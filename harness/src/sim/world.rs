//! The simulated world: a rapier world built from a [`tasks::Scene`], stepped at a fixed physics rate,
//! with the Panda's controller, grasping, health checks and the queries tasks ask ([`WorldView`]).

use std::collections::HashMap;

use nalgebra::Isometry3;
use rapier3d::parry::query::intersection_test;
use rapier3d::prelude::*;
use tasks::Scene;

use super::config::SimConfig;
use super::control::Controller;
use super::convert::{pose_from_rapier, pose_to_rapier, vec_to_rapier};
use super::robot::PandaSim;

/// Why a simulation cannot go on. The episode ends with this as its error status.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    #[error("the scene is invalid: {0}")]
    InvalidScene(String),
    #[error("simulation diverged at t = {time:.3} s: {body} has a non-finite pose or velocity")]
    NonFinite { time: f64, body: String },
    #[error("at t = {time:.3} s {body} left the workspace ({distance:.2} m from the origin)")]
    LeftWorkspace {
        time: f64,
        body: String,
        distance: f64,
    },
    #[error("at t = {time:.3} s {body} moves implausibly fast (a point of it at {speed:.1} m/s): exploding contact")]
    Exploding { time: f64, body: String, speed: f64 },
}

#[derive(Debug, Clone)]
pub(crate) struct SceneBody {
    pub name: String,
    pub handle: RigidBodyHandle,
    pub graspable: bool,
    pub color: [f32; 4],
    pub material: tasks::Material,
    pub casts_shadow: bool,
}

#[derive(Debug, Clone)]
pub(crate) struct SceneJoint {
    pub(crate) name: String,
    pub(crate) handle: MultibodyJointHandle,
    pub(crate) coord: usize,
}

#[derive(Debug, Clone)]
pub(crate) struct SceneSensor {
    pub(crate) name: String,
    pub(crate) shape: SharedShape,
    pub(crate) pose: Isometry3<f64>,
    pub(crate) attached_to: Option<RigidBodyHandle>,
}

pub struct World {
    pub config: SimConfig,
    pub(crate) physics: PhysicsWorld,
    pub robot: PandaSim,
    pub(crate) bodies: Vec<SceneBody>,
    pub(crate) body_index: HashMap<String, usize>,
    pub(crate) joints: Vec<SceneJoint>,
    pub(crate) sensors: Vec<SceneSensor>,
    pub(crate) controller: Controller,
    /// Bodies welded to the hand by the `attach` grasp, with their joints.
    pub(crate) attached: Vec<(usize, ImpulseJointHandle)>,
    /// The corners of each dynamic body's box (around all its colliders, in the body's frame),
    /// for the speed check: computed once, since a shape's box costs a pass over its mesh, and 8
    /// points a body keep the check a small part of a physics step.
    corners: HashMap<RigidBodyHandle, ([Vector; 8], f32)>,
    physics_steps: u64,
    /// Actions rejected by the sanitising rule (wrong length, NaN or infinity).
    pub rejected_actions: u64,
    /// The scene's cameras.
    pub cameras: Vec<tasks::CameraSpec>,
    pub(crate) marks: Vec<super::marks::MarksState>,
    pub(crate) sockets: Vec<super::sockets::SocketState>,
    /// The scene's decor as world-placed shapes, for the renderer (what of it collides is in
    /// `physics` as colliders without a body).
    pub(crate) decor: Vec<DecorPart>,
    /// The scene's main light, for the renderer.
    pub light: tasks::Light,
}

/// A shape of the scene's decor, placed in the world.
#[derive(Debug, Clone)]
pub struct DecorPart {
    pub shape: SharedShape,
    pub pose: Isometry3<f64>,
    pub color: [f32; 4],
    pub material: tasks::Material,
    pub label: String,
}

/// One shape to draw: its body, its pose in the body frame, colour and segmentation id.
#[derive(Clone)]
pub struct RenderPart {
    pub body: RigidBodyHandle,
    pub shape: SharedShape,
    pub local: Isometry3<f64>,
    pub color: [f32; 4],
    pub material: tasks::Material,
    pub segment: u32,
    pub label: String,
    /// A mark cell (set, cell), drawn only while it is not removed.
    pub mark: Option<(usize, usize)>,
    /// Drawn into the main light's shadow map.
    pub casts_shadow: bool,
}

/// Segmentation ids: robot link `i` is `1 + i`; scene body `j` is `SCENE_SEGMENT_BASE + j`.
pub const SCENE_SEGMENT_BASE: u32 = 64;

/// The scene's bodies in `physics`, and their index by name (a name given twice is an error).
fn insert_bodies(
    physics: &mut PhysicsWorld,
    scene_bodies: &[tasks::Body],
    solver_iterations: usize,
) -> Result<(Vec<SceneBody>, HashMap<String, usize>), SimError> {
    let mut bodies = Vec::with_capacity(scene_bodies.len());
    let mut body_index = HashMap::new();
    for body in scene_bodies {
        if body_index.insert(body.name.clone(), bodies.len()).is_some() {
            return Err(SimError::InvalidScene(format!(
                "two bodies are named '{}'",
                body.name
            )));
        }
        let handle = super::build::insert_body(physics, body, solver_iterations)?;
        bodies.push(SceneBody {
            name: body.name.clone(),
            handle,
            graspable: body.graspable,
            casts_shadow: body.casts_shadow,
            color: body.color,
            material: body.material,
        });
    }
    Ok((bodies, body_index))
}

impl World {
    pub fn new(scene: &Scene, config: SimConfig) -> Result<World, SimError> {
        config.validate().map_err(SimError::InvalidScene)?;
        let mut physics = super::build::physics_world(&config);
        let robot = PandaSim::build(
            &mut physics.bodies,
            &mut physics.colliders,
            &mut physics.multibody_joints,
            &scene.robot,
            &config,
        )
        .map_err(SimError::InvalidScene)?;

        let (bodies, body_index) =
            insert_bodies(&mut physics, &scene.bodies, config.solver_iterations)?;

        let mut joints = Vec::new();
        let mut sockets = Vec::new();
        for joint in &scene.joints {
            let find = |name: &str| {
                body_index
                    .get(name)
                    .map(|&i| bodies[i].handle)
                    .ok_or_else(|| {
                        SimError::InvalidScene(format!(
                            "joint '{}' names a body '{name}' that does not exist",
                            joint.name
                        ))
                    })
            };
            let (parent, child) = (find(&joint.parent)?, find(&joint.child)?);
            if !physics.bodies[child].is_dynamic() {
                return Err(SimError::InvalidScene(format!(
                    "joint '{}': child '{}' must be dynamic",
                    joint.name, joint.child
                )));
            }
            let (handle, coord) = super::build::insert_joint(&mut physics, joint, parent, child)?;
            if let Some(socket) = joint.socket {
                super::sockets::validate(joint, &socket)?;
                sockets.push(super::sockets::SocketState {
                    joint: joints.len(),
                    seat: joint.limits[0],
                    friction: joint.friction,
                    socket,
                });
            }
            joints.push(SceneJoint {
                name: joint.name.clone(),
                handle,
                coord,
            });
        }

        let mut sensors = Vec::new();
        for sensor in &scene.sensors {
            let attached_to = match &sensor.attached_to {
                None => None,
                Some(name) => Some(body_index.get(name).map(|&i| bodies[i].handle).ok_or_else(
                    || {
                        SimError::InvalidScene(format!(
                            "sensor '{}' is attached to a body '{name}' that does not exist",
                            sensor.name
                        ))
                    },
                )?),
            };
            let (shape, pose) = super::build::sensor_shape(sensor);
            sensors.push(SceneSensor {
                name: sensor.name.clone(),
                shape,
                pose,
                attached_to,
            });
        }

        super::build::insert_decor_colliders(&mut physics, &scene.decor)?;
        let marks = World::build_marks(&scene.marks, |name| {
            body_index.get(name).map(|&i| bodies[i].handle)
        })?;
        let controller = Controller::new(&scene.robot, &config, &robot);
        let mut world = World {
            config,
            physics,
            robot,
            bodies,
            body_index,
            joints,
            sensors,
            controller,
            attached: Vec::new(),
            corners: HashMap::new(),
            physics_steps: 0,
            rejected_actions: 0,
            cameras: scene.cameras.clone(),
            marks,
            sockets,
            decor: super::build::decor_parts(&scene.decor)?,
            light: scene.light,
        };
        world.controller.apply(
            &world.robot,
            &mut world.physics.multibody_joints,
            &world.config,
        );
        world.corners = world.body_corners();
        Ok(world)
    }

    /// Each dynamic body's box corners and their largest distance from its centre of mass.
    fn body_corners(&self) -> HashMap<RigidBodyHandle, ([Vector; 8], f32)> {
        let mut corners = HashMap::new();
        for (handle, body) in self.physics.bodies.iter() {
            if !body.is_dynamic() || body.colliders().is_empty() {
                continue;
            }
            let to_body = body.position().inverse();
            let mut bounds: Option<Aabb> = None;
            for &collider in body.colliders() {
                let collider = &self.physics.colliders[collider];
                let aabb = collider
                    .shape()
                    .compute_aabb(&(to_body * collider.position()));
                bounds = Some(match bounds {
                    Some(b) => b.merged(&aabb),
                    None => aabb,
                });
            }
            if let Some(bounds) = bounds {
                let points = bounds.vertices();
                let com = body.mass_properties().local_mprops.local_com;
                let reach = points
                    .iter()
                    .map(|p| (*p - com).length())
                    .fold(0.0, f32::max);
                corners.insert(handle, (points, reach));
            }
        }
        corners
    }

    /// A constant force (N, world frame) on a scene body's centre of mass from now on, replacing any
    /// earlier one: a hand pulling on an object in tests and perturbation studies. False if there is
    /// no such dynamic body.
    pub fn set_external_force(&mut self, body: &str, force: nalgebra::Vector3<f64>) -> bool {
        let Some(handle) = self.body(body).map(|b| b.handle) else {
            return false;
        };
        let rb = &mut self.physics.bodies[handle];
        if !rb.is_dynamic() {
            return false;
        }
        rb.reset_forces(true);
        rb.add_force(vec_to_rapier(&force), true);
        true
    }

    /// Simulated seconds since the world was built.
    pub fn time(&self) -> f64 {
        self.physics_steps as f64 * self.config.physics_dt()
    }

    pub fn physics_steps(&self) -> u64 {
        self.physics_steps
    }

    /// One physics step: the controller sets the motors, rapier steps, the state is checked.
    pub fn step_physics(&mut self) -> Result<(), SimError> {
        self.controller.advance(self.config.physics_dt());
        self.controller.apply(
            &self.robot,
            &mut self.physics.multibody_joints,
            &self.config,
        );
        self.update_sockets();
        self.physics.step();
        self.physics_steps += 1;
        self.release_overloaded_welds();
        self.update_marks();
        self.check_health()
    }

    /// Physics steps for one control period, with the controller holding its current command.
    pub fn step_control(&mut self) -> Result<(), SimError> {
        for _ in 0..self.config.substeps() {
            self.step_physics()?;
        }
        self.controller.end_control_step();
        Ok(())
    }

    fn check_health(&self) -> Result<(), SimError> {
        let time = self.time();
        // rapier disables bodies that went non-finite during the step and restores their last
        // valid pose; for an episode that is a divergence all the same.
        let quarantine = self.physics.quarantine();
        if let Some(&body) = quarantine.bodies().first() {
            return Err(SimError::NonFinite {
                time,
                body: self.body_name(body),
            });
        }
        if let Some(&collider) = quarantine.colliders().first() {
            let body = self.physics.colliders[collider].parent();
            let name = body.map_or_else(|| "a collider".to_string(), |b| self.body_name(b));
            return Err(SimError::NonFinite { time, body: name });
        }
        let radius = self.config.workspace_radius as f32;
        for (handle, body) in self.physics.bodies.iter() {
            if !body.is_dynamic() {
                continue;
            }
            let name = || self.body_name(handle);
            let p = body.translation();
            let (v, w) = (body.linvel(), body.angvel());
            if !(p.is_finite() && v.is_finite() && w.is_finite() && body.rotation().is_finite()) {
                return Err(SimError::NonFinite { time, body: name() });
            }
            if p.length() > radius {
                return Err(SimError::LeftWorkspace {
                    time,
                    body: name(),
                    distance: p.length() as f64,
                });
            }
            let limit = self.config.max_linear_speed as f32;
            let speed = self.fastest_point_speed(handle, body, limit) as f64;
            if speed > self.config.max_linear_speed {
                return Err(SimError::Exploding {
                    time,
                    body: name(),
                    speed,
                });
            }
        }
        Ok(())
    }

    /// The speed of a body's fastest point (its colliders' box corners). A spin alone is no
    /// explosion: a 1 cm particle at 200 rad/s moves its surface at 1 m/s, an umbrella spun about
    /// its shaft little more, while the same spin about a long body's width throws its ends.
    ///
    /// Only a body that could be too fast (its speed plus its spin times its reach over the
    /// limit) has its corners checked one by one, so the check costs a physics step next to
    /// nothing in the common case.
    fn fastest_point_speed(&self, handle: RigidBodyHandle, body: &RigidBody, limit: f32) -> f32 {
        let linear = body.linvel().length();
        let Some((corners, reach)) = self.corners.get(&handle) else {
            return linear;
        };
        let bound = linear + body.angvel().length() * reach;
        if bound <= limit {
            return bound;
        }
        let pose = body.position();
        corners
            .iter()
            .map(|&corner| {
                body.velocity_at_point(pose.transform_point(corner))
                    .length()
            })
            .fold(linear, f32::max)
    }

    fn body_name(&self, handle: RigidBodyHandle) -> String {
        if let Some(b) = self.bodies.iter().find(|b| b.handle == handle) {
            return format!("body '{}'", b.name);
        }
        let model = &self.robot.kinematics.model;
        for (link, (body, _)) in self.robot.link_bodies.iter().enumerate() {
            if *body == handle {
                return format!("robot link '{}'", model.links[link].name);
            }
        }
        "an unnamed body".to_string()
    }

    /// FNV-1a over the bits of every body's pose and velocity, in insertion order: equal hashes mean
    /// bit-identical states.
    pub fn state_hash(&self) -> u64 {
        let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
        let mut feed = |v: f32| {
            for byte in v.to_bits().to_le_bytes() {
                hash ^= byte as u64;
                hash = hash.wrapping_mul(0x0100_0000_01b3);
            }
        };
        for (_, body) in self.physics.bodies.iter() {
            let (p, r, v, w) = (
                body.translation(),
                body.rotation(),
                body.linvel(),
                body.angvel(),
            );
            for c in [
                p.x, p.y, p.z, r.x, r.y, r.z, r.w, v.x, v.y, v.z, w.x, w.y, w.z,
            ] {
                feed(c);
            }
        }
        hash
    }

    pub(crate) fn body(&self, name: &str) -> Option<&SceneBody> {
        self.body_index.get(name).map(|&i| &self.bodies[i])
    }

    /// The rigid body and the offset of a scene body or robot link.
    pub(crate) fn frame_of(&self, name: &str) -> Option<(RigidBodyHandle, Isometry3<f64>)> {
        if let Some(b) = self.body(name) {
            return Some((b.handle, Isometry3::identity()));
        }
        let link = self.robot.kinematics.model.link_id(name)?;
        Some(self.robot.link_bodies[link])
    }

    /// The colliders of a scene body, or of the robot link's body.
    pub(crate) fn colliders_of(&self, name: &str) -> Vec<ColliderHandle> {
        match self.frame_of(name) {
            Some((body, _)) => self.physics.bodies[body].colliders().to_vec(),
            None => Vec::new(),
        }
    }

    /// Whether any part of `body` overlaps the volume (a box in `volume_pose`'s frame).
    pub(crate) fn overlaps(
        &self,
        body: RigidBodyHandle,
        shape: &dyn Shape,
        volume_pose: &Isometry3<f64>,
    ) -> bool {
        let volume_pose = pose_to_rapier(volume_pose);
        self.physics.bodies[body].colliders().iter().any(|&c| {
            let collider = &self.physics.colliders[c];
            intersection_test(collider.position(), collider.shape(), &volume_pose, shape)
                .map(|hit| hit.intersecting)
                .unwrap_or(false)
        })
    }

    /// Every visual shape: the robot's URDF visuals, then each scene body's collision shapes.
    pub fn render_parts(&self) -> Vec<RenderPart> {
        let mut parts = Vec::new();
        let model = &self.robot.kinematics.model;
        for (link_id, link) in model.links.iter().enumerate() {
            let (body, offset) = self.robot.link_bodies[link_id];
            for visual in &link.visuals {
                match super::robot::robot_shape(&visual.geometry) {
                    Ok((shape, fix)) => parts.push(RenderPart {
                        body,
                        shape,
                        local: offset * visual.origin * fix,
                        color: visual
                            .rgba
                            .map_or([0.7, 0.7, 0.7, 1.0], |c| c.map(|v| v as f32)),
                        material: tasks::Material::Paint,
                        segment: 1 + link_id as u32,
                        label: link.name.clone(),
                        mark: None,
                        casts_shadow: true,
                    }),
                    Err(e) => tracing::warn!("link '{}' visual not rendered: {e}", link.name),
                }
            }
        }
        for (j, body) in self.bodies.iter().enumerate() {
            for &c in self.physics.bodies[body.handle].colliders() {
                let collider = &self.physics.colliders[c];
                let local = collider
                    .position_wrt_parent()
                    .copied()
                    .unwrap_or(rapier3d::math::Pose::IDENTITY);
                parts.push(RenderPart {
                    body: body.handle,
                    shape: collider.shared_shape().clone(),
                    local: pose_from_rapier(&local),
                    color: body.color,
                    material: body.material,
                    segment: SCENE_SEGMENT_BASE + j as u32,
                    label: body.name.clone(),
                    mark: None,
                    casts_shadow: body.casts_shadow,
                });
            }
        }
        parts.extend(self.mark_render_parts());
        parts
    }

    /// The room and other decor, for the renderer (segmentation id 0, as the background).
    pub fn decor_parts(&self) -> &[DecorPart] {
        &self.decor
    }

    /// Collider pairs touching now.
    pub fn active_contact_pairs(&self) -> usize {
        self.physics
            .narrow_phase
            .contact_pairs()
            .filter(|p| p.has_any_active_contact())
            .count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::scenes;

    fn world_with_cube() -> World {
        let mut scene = scenes::robot_on_table(robots::panda::READY);
        scene.bodies.push(tasks::Body::cuboid(
            "cube",
            tasks::BodyKind::Dynamic,
            Isometry3::translation(0.5, 0.3, 0.03),
            nalgebra::Vector3::new(0.025, 0.025, 0.025),
        ));
        World::new(&scene, SimConfig::default()).unwrap()
    }

    fn cube(world: &mut World) -> &mut RigidBody {
        let handle = world.body("cube").unwrap().handle;
        &mut world.physics.bodies[handle]
    }

    #[test]
    fn a_non_finite_state_is_an_error_naming_the_body() {
        let mut world = world_with_cube();
        world.step_control().unwrap();
        cube(&mut world).set_linvel(rapier3d::math::Vector::new(f32::NAN, 0.0, 0.0), true);
        match world.step_physics() {
            Err(SimError::NonFinite { body, .. }) => assert!(body.contains("cube"), "{body}"),
            other => panic!("expected NonFinite, got {other:?}"),
        }
    }

    #[test]
    fn an_exploding_velocity_is_an_error() {
        // The 5 cm cube's corners are 3.5 cm from its centre about z: 500 rad/s moves them at
        // 17.7 m/s, under the 25 m/s limit; 1,000 rad/s at 35 m/s, over it.
        let mut world = world_with_cube();
        cube(&mut world).set_angvel(rapier3d::math::Vector::new(0.0, 0.0, 500.0), true);
        assert!(world.check_health().is_ok());
        // At 650 rad/s the quick bound (the spin times the 4.3 cm reach to a corner, 28 m/s) is
        // over the limit, and the corners' own speed (23 m/s) is under it.
        cube(&mut world).set_angvel(rapier3d::math::Vector::new(0.0, 0.0, 650.0), true);
        assert!(world.check_health().is_ok());
        cube(&mut world).set_angvel(rapier3d::math::Vector::new(0.0, 0.0, 1000.0), true);
        assert!(matches!(
            world.check_health(),
            Err(SimError::Exploding { .. })
        ));
        let mut world = world_with_cube();
        cube(&mut world).set_linvel(rapier3d::math::Vector::new(40.0, 0.0, 0.0), true);
        assert!(matches!(
            world.check_health(),
            Err(SimError::Exploding { .. })
        ));
    }

    #[test]
    fn a_healthy_world_passes() {
        let mut world = world_with_cube();
        for _ in 0..20 {
            world.step_control().unwrap();
        }
    }
}
