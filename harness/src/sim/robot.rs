//! The Franka Panda as one rapier multibody, built from the `robots` model (not rapier3d-urdf: it
//! ignores mimics, efforts and damping and drops meshes silently).
//!
//! Links joined by fixed joints (flange, hand, TCP) are merged into one rigid body. Every arm joint
//! has a torque-limited PD motor; the second finger is a DoF coupling of the first (the URDF mimic);
//! arm links ignore gravity, as Franka's controller compensates it.

use nalgebra::{Isometry3, Matrix3};
use rapier3d::math::Vector;
use rapier3d::prelude::*;
use robots::kinematics::link_poses;
use robots::panda::{self, Panda};
use robots::{Geometry as RobotGeometry, JointKind, LinkId};
use tasks::RobotPlacement;

use super::config::SimConfig;
use super::convert::{pose_from_rapier, pose_to_rapier, vec_to_rapier};

/// One simulated single-DoF joint of the robot.
#[derive(Debug, Clone, Copy)]
pub struct JointSlot {
    pub handle: MultibodyJointHandle,
    /// The joint's link in the arm multibody (fixed once the robot is built).
    pub link: usize,
    pub axis: JointAxis,
    /// Index of the coordinate in the joint's 6-vector of coords (3 = AngX, 0 = LinX).
    pub coord: usize,
}

#[derive(Debug, Clone)]
pub struct PandaSim {
    pub kinematics: Panda,
    pub base_pose: Isometry3<f64>,
    /// For every URDF link: the rigid body it belongs to and its pose in that body's frame.
    pub link_bodies: Vec<(RigidBodyHandle, Isometry3<f64>)>,
    pub arm: [JointSlot; 7],
    pub fingers: [JointSlot; 2],
    pub hand_body: RigidBodyHandle,
    /// The TCP in the hand body's frame.
    pub tcp_in_hand_body: Isometry3<f64>,
    /// Every rigid body of the robot.
    pub bodies: Vec<RigidBodyHandle>,
}

/// Arm joints farther than this from both of their limits have the limit constraint switched off
/// (rad). rapier builds one for every limited joint every substep, each with a solve against the
/// arm's mass matrix, and away from the limit it does nothing: its impulse bounds are zero until
/// the joint is past the limit, and it clips the motor's velocity only within one substep's travel
/// of it. Leaving it out there changes no outcome and saves a tenth of a physics step; 0.1 rad in
/// one 4 ms physics step is 25 rad/s, ten times the Panda's fastest joint.
const LIMIT_MARGIN: f32 = 0.1;

/// Friction of the finger pads and of the other links.
const PAD_FRICTION: f32 = 1.0;
const LINK_FRICTION: f32 = 0.5;
/// Finger position motor (N/m, N*s/m); the force is capped at `SimConfig::finger_force`.
const FINGER_STIFFNESS: f32 = 2000.0;
const FINGER_DAMPING: f32 = 100.0;

/// The mass properties of the links merged into `link`'s body (those behind fixed joints), in its
/// frame.
fn merged_mass(
    model: &robots::RobotModel,
    owner: &[LinkId],
    offset: &[Isometry3<f64>],
    link: LinkId,
) -> MassProperties {
    let mut mass = MassProperties::default();
    for other in (0..model.links.len()).filter(|&l| owner[l] == link) {
        if let Some(inertial) = &model.links[other].inertial {
            let r = inertial.origin.rotation.to_rotation_matrix();
            let inertia: Matrix3<f64> = r.matrix() * inertial.inertia * r.matrix().transpose();
            let t = inertial.origin.translation.vector;
            let m = rapier3d::math::Matrix::from_cols_array(&[
                inertia[(0, 0)] as f32,
                inertia[(1, 0)] as f32,
                inertia[(2, 0)] as f32,
                inertia[(0, 1)] as f32,
                inertia[(1, 1)] as f32,
                inertia[(2, 1)] as f32,
                inertia[(0, 2)] as f32,
                inertia[(1, 2)] as f32,
                inertia[(2, 2)] as f32,
            ]);
            let local = MassProperties::with_inertia_matrix(
                Vector::new(t.x as f32, t.y as f32, t.z as f32),
                inertial.mass as f32,
                m,
            );
            mass += local.transform_by(&pose_to_rapier(&offset[other]));
        }
    }
    mass
}

/// A movable URDF joint as a force-based motorised rapier joint, its frame's x along the URDF axis:
/// the joint, its motor axis and the coordinate that moves.
fn joint_data(
    joint: &robots::Joint,
    offset: &[Isometry3<f64>],
) -> Result<(GenericJoint, JointAxis, usize), String> {
    let axis = vec_to_rapier(&joint.axis.into_inner());
    let align = GenericJoint::complete_ang_frame(axis);
    let frame1 = pose_to_rapier(&(offset[joint.parent] * joint.origin)) * align;
    let frame2 = rapier3d::math::Pose::from_rotation(align);
    let (data, joint_axis, coord): (GenericJoint, JointAxis, usize) = match joint.kind {
        JointKind::Revolute => {
            let data = RevoluteJointBuilder::new(Vector::X)
                .limits([joint.limits.lower as f32, joint.limits.upper as f32])
                .build();
            (data.into(), JointAxis::AngX, 3)
        }
        JointKind::Prismatic => {
            let data = PrismaticJointBuilder::new(Vector::X)
                .limits([joint.limits.lower as f32, joint.limits.upper as f32])
                .build();
            (data.into(), JointAxis::LinX, 0)
        }
        other => {
            return Err(format!(
                "joint '{}' of type {} is not simulated",
                joint.name,
                other.as_str()
            ))
        }
    };
    let mut data = data;
    data.set_local_frame1(frame1).set_local_frame2(frame2);
    data.set_motor_model(joint_axis, MotorModel::ForceBased);
    Ok((data, joint_axis, coord))
}

/// How the robot's colliders meet others ([`super::build::ROBOT_GROUP`]): not each other (the
/// arm's self-contacts are off, its links overlap at the joints; the group drops those pairs before
/// the narrow phase); and the link the first joint turns (`turns_above_base`), which only spins
/// about the vertical axis through the fixed base, not the fixed scene bodies. Its collision
/// capsule reaches 6 cm into the table under the base in every scene: the contact could never push
/// (the link cannot move vertically) but cost a multibody contact constraint every substep.
fn collision_filter(collider: ColliderBuilder, turns_above_base: bool) -> ColliderBuilder {
    use super::build::{FIXED_SCENE_GROUP, ROBOT_GROUP};
    let filter = if turns_above_base {
        Group::ALL ^ ROBOT_GROUP ^ FIXED_SCENE_GROUP
    } else {
        Group::ALL ^ ROBOT_GROUP
    };
    collider.collision_groups(InteractionGroups::new(
        ROBOT_GROUP,
        filter,
        InteractionTestMode::And,
    ))
}

/// The collision shapes of the links merged into `link`'s body, attached to `handle` (massless:
/// the body's mass is the links' inertials), finger pads with their own friction.
fn add_colliders(
    model: &robots::RobotModel,
    owner: &[LinkId],
    offset: &[Isometry3<f64>],
    link: LinkId,
    handle: RigidBodyHandle,
    bodies: &mut RigidBodySet,
    colliders: &mut ColliderSet,
) -> Result<(), String> {
    let first_joint = model
        .joint_id(panda::ARM_JOINTS[0])
        .ok_or("the model has no first arm joint")?;
    let turns_above_base = model.joints[first_joint].child == link;
    for other in (0..model.links.len()).filter(|&l| owner[l] == link) {
        let is_finger = model.links[other].name.contains("finger");
        for collision in &model.links[other].collisions {
            let shape = robot_shape(&collision.geometry)
                .map_err(|e| format!("link '{}': {e}", model.links[other].name))?;
            let local = offset[other] * collision.origin * shape.1;
            let collider = ColliderBuilder::new(shape.0)
                .position(pose_to_rapier(&local))
                .density(0.0)
                .friction(if is_finger {
                    PAD_FRICTION
                } else {
                    LINK_FRICTION
                });
            let collider = collision_filter(collider, turns_above_base);
            colliders.insert_with_parent(collider, handle, bodies);
        }
    }
    Ok(())
}

impl PandaSim {
    pub fn build(
        bodies: &mut RigidBodySet,
        colliders: &mut ColliderSet,
        multibody_joints: &mut MultibodyJointSet,
        placement: &RobotPlacement,
        config: &SimConfig,
    ) -> Result<PandaSim, String> {
        let kinematics = Panda::shared().clone();
        let model = &kinematics.model;
        let mut q = vec![0.0; model.dofs.len()];
        kinematics.arm.to_model_q(&placement.arm_joints, &mut q);
        let finger_dof = model
            .dof_index(model.joint_id(panda::FINGER_JOINT).expect("finger joint"))
            .expect("finger DoF");
        q[finger_dof] = placement.finger_opening.clamp(0.0, panda::FINGER_OPEN);
        let home = link_poses(model, &q).map_err(|e| e.to_string())?;

        // Which body each link lives on: a link behind a fixed joint joins its parent's body.
        let mut owner: Vec<LinkId> = (0..model.links.len()).collect();
        let mut offset = vec![Isometry3::identity(); model.links.len()];
        for &j in &model.topological_order {
            let joint = &model.joints[j];
            if joint.kind == JointKind::Fixed {
                owner[joint.child] = owner[joint.parent];
                offset[joint.child] = offset[joint.parent] * joint.origin;
            }
        }

        let mut handles: Vec<Option<RigidBodyHandle>> = vec![None; model.links.len()];
        let mut robot_bodies = Vec::new();
        for link in 0..model.links.len() {
            if owner[link] != link {
                continue;
            }
            let mass = merged_mass(model, &owner, &offset, link);
            let pose = pose_to_rapier(&(placement.base_pose * home[link]));
            let builder = if link == model.root {
                RigidBodyBuilder::fixed()
            } else {
                RigidBodyBuilder::dynamic()
                    .additional_mass_properties(mass)
                    .gravity_scale(0.0)
                    .can_sleep(false)
            };
            let handle = bodies.insert(builder.pose(pose));
            add_colliders(model, &owner, &offset, link, handle, bodies, colliders)?;
            handles[link] = Some(handle);
            robot_bodies.push(handle);
        }
        let link_bodies: Vec<(RigidBodyHandle, Isometry3<f64>)> = (0..model.links.len())
            .map(|l| (handles[owner[l]].expect("owner body"), offset[l]))
            .collect();

        // One multibody joint per movable URDF joint, joint frame x along the URDF axis.
        let mut slot_of = vec![None; model.joints.len()];
        for &j in &model.topological_order {
            let joint = &model.joints[j];
            if joint.kind == JointKind::Fixed {
                continue;
            }
            let (data, joint_axis, coord) = joint_data(joint, &offset)?;
            let parent = link_bodies[joint.parent].0;
            let child = handles[joint.child].expect("movable child has a body");
            let handle = multibody_joints
                .insert(parent, child, data, true)
                .ok_or_else(|| format!("rapier refused joint '{}'", joint.name))?;
            let link = multibody_joints.get(handle).expect("just inserted").1;
            slot_of[j] = Some(JointSlot {
                handle,
                link,
                axis: joint_axis,
                coord,
            });
        }
        let slot =
            |name: &str| slot_of[model.joint_id(name).expect("Panda joint")].expect("movable");
        let arm = panda::ARM_JOINTS.map(slot);
        let fingers = [slot(panda::FINGER_JOINT), slot("panda_finger_joint2")];

        let (mb, _) = multibody_joints
            .get_mut(arm[0].handle)
            .expect("arm multibody");
        mb.set_self_contacts_enabled(false);
        mb.forward_kinematics(bodies, true);
        let hand = model.link_id(panda::HAND_LINK).expect("hand");
        let tcp = model.link_id(panda::TCP_LINK).expect("tcp");
        let mut sim = PandaSim {
            base_pose: placement.base_pose,
            hand_body: link_bodies[hand].0,
            tcp_in_hand_body: link_bodies[tcp].1,
            link_bodies,
            arm,
            fingers,
            bodies: robot_bodies,
            kinematics,
        };
        sim.configure_dofs(multibody_joints, config);
        sim.set_configuration(
            bodies,
            multibody_joints,
            &placement.arm_joints,
            q[finger_dof],
        );
        Ok(sim)
    }

    /// Motors, limits on torque, armature, damping and the finger coupling.
    fn configure_dofs(&mut self, joints: &mut MultibodyJointSet, config: &SimConfig) {
        let model = &self.kinematics.model;
        let (left, right) = (self.fingers[0].link, self.fingers[1].link);
        let (mb, _) = joints.get_mut(self.arm[0].handle).expect("arm multibody");
        for (i, slot) in self.arm.iter().enumerate() {
            let link_id = slot.link;
            let effort = model.joints[model.joint_id(panda::ARM_JOINTS[i]).unwrap()]
                .limits
                .effort as f32;
            let link = mb.link_mut(link_id).expect("arm link");
            link.joint.data.set_motor_max_force(slot.axis, effort);
            let assembly = link.assembly_id();
            mb.armature_mut()[assembly] = config.arm_armature;
        }
        for slot in &self.fingers {
            let link_id = slot.link;
            let link = mb.link_mut(link_id).expect("finger link");
            link.joint
                .data
                .set_motor_max_force(slot.axis, config.finger_force);
            let assembly = link.assembly_id();
            mb.armature_mut()[assembly] = config.finger_armature;
        }
        mb.add_dof_coupling(MultibodyDofCoupling {
            link1: left,
            dof1: 0,
            axis1: 0,
            link2: right,
            dof2: 0,
            axis2: 0,
            coeff: 1.0,
            offset: 0.0,
        });
    }

    /// Teleports the robot to a configuration (before the first step: insertion zeroes every joint).
    pub fn set_configuration(
        &self,
        bodies: &mut RigidBodySet,
        joints: &mut MultibodyJointSet,
        arm: &[f64; 7],
        fingers: f64,
    ) {
        let (mb, _) = joints.get_mut(self.arm[0].handle).expect("arm multibody");
        mb.forward_kinematics(bodies, true);
        let mut displacement = vec![0.0f32; mb.ndofs()];
        let all: Vec<(JointSlot, f64)> = self
            .arm
            .iter()
            .copied()
            .zip(arm.iter().copied())
            .chain(self.fingers.iter().map(|s| (*s, fingers)))
            .collect();
        for (slot, target) in all {
            let link_id = slot.link;
            let link = mb.link(link_id).expect("robot link");
            let current = link.joint.coords()[slot.coord];
            displacement[link.assembly_id()] = target as f32 - current;
        }
        mb.apply_displacements(&displacement);
        mb.generalized_velocity_mut().fill(0.0);
        mb.forward_kinematics(bodies, true);
        mb.update_rigid_bodies(bodies, false);
    }

    /// Sets each arm motor to track `position` with feed-forward `velocity`, and the fingers to `finger`.
    pub fn drive(
        &self,
        joints: &mut MultibodyJointSet,
        config: &SimConfig,
        position: &[f64; 7],
        velocity: &[f64; 7],
        finger: f64,
    ) {
        let (mb, _) = joints.get_mut(self.arm[0].handle).expect("arm multibody");
        for (i, slot) in self.arm.iter().enumerate() {
            let link_id = slot.link;
            let link = mb.link_mut(link_id).expect("arm link");
            let limits = link.joint.data.limits[slot.axis as usize];
            let q = link.joint.coords()[slot.coord];
            let near_a_limit = q < limits.min + LIMIT_MARGIN || q > limits.max - LIMIT_MARGIN;
            link.joint
                .data
                .limit_axes
                .set(JointAxesMask::from(slot.axis), near_a_limit);
            link.joint.data.set_motor(
                slot.axis,
                position[i] as f32,
                velocity[i] as f32,
                config.arm_stiffness[i],
                config.arm_damping[i],
            );
        }
        for slot in &self.fingers {
            let link_id = slot.link;
            let link = mb.link_mut(link_id).expect("finger link");
            link.joint.data.set_motor_position(
                slot.axis,
                finger as f32,
                FINGER_STIFFNESS,
                FINGER_DAMPING,
            );
        }
    }

    /// Arm joint positions (rad).
    pub fn arm_positions(&self, joints: &MultibodyJointSet) -> [f64; 7] {
        let (mb, _) = joints.get(self.arm[0].handle).expect("arm multibody");
        self.arm
            .map(|slot| mb.link(slot.link).unwrap().joint.coords()[slot.coord] as f64)
    }

    /// Arm joint velocities (rad/s).
    pub fn arm_velocities(&self, joints: &MultibodyJointSet) -> [f64; 7] {
        let (mb, _) = joints.get(self.arm[0].handle).expect("arm multibody");
        self.arm.map(|slot| {
            let link = mb.link(slot.link).unwrap();
            mb.joint_velocity(link)[0] as f64
        })
    }

    /// Each finger's travel (m).
    pub fn finger_positions(&self, joints: &MultibodyJointSet) -> [f64; 2] {
        let (mb, _) = joints.get(self.arm[0].handle).expect("arm multibody");
        self.fingers
            .map(|slot| mb.link(slot.link).unwrap().joint.coords()[slot.coord] as f64)
    }

    /// A URDF link's world pose, from the simulated bodies.
    pub fn link_pose(&self, bodies: &RigidBodySet, link: LinkId) -> Isometry3<f64> {
        let (body, offset) = &self.link_bodies[link];
        pose_from_rapier(bodies[*body].position()) * offset
    }

    pub fn tcp_pose(&self, bodies: &RigidBodySet) -> Isometry3<f64> {
        pose_from_rapier(bodies[self.hand_body].position()) * self.tcp_in_hand_body
    }
}

/// A rapier shape for URDF geometry, with the rotation that maps rapier's axis conventions onto
/// URDF's (rapier cylinders stand along y, URDF's along z).
pub(crate) fn robot_shape(
    geometry: &RobotGeometry,
) -> Result<(SharedShape, Isometry3<f64>), String> {
    let z_up = super::convert::cylinder_z_up();
    Ok(match geometry {
        RobotGeometry::Box { size } => (
            SharedShape::cuboid(
                size.x as f32 / 2.0,
                size.y as f32 / 2.0,
                size.z as f32 / 2.0,
            ),
            Isometry3::identity(),
        ),
        RobotGeometry::Sphere { radius } => {
            (SharedShape::ball(*radius as f32), Isometry3::identity())
        }
        RobotGeometry::Capsule { radius, length } => (
            SharedShape::capsule_z(*length as f32 / 2.0, *radius as f32),
            Isometry3::identity(),
        ),
        RobotGeometry::Cylinder { radius, length } => (
            SharedShape::cylinder(*length as f32 / 2.0, *radius as f32),
            z_up,
        ),
        RobotGeometry::Mesh(mesh) => {
            let points: Vec<Vector> = mesh
                .vertices
                .iter()
                .map(|p| Vector::new(p.x as f32, p.y as f32, p.z as f32))
                .collect();
            let hull = SharedShape::convex_hull(&points)
                .ok_or_else(|| format!("mesh {} has no convex hull", mesh.filename))?;
            (hull, Isometry3::identity())
        }
    })
}
