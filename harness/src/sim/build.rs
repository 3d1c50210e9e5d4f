//! Scene bodies and shapes as rapier bodies and colliders.

use nalgebra::Isometry3;
use rapier3d::prelude::*;
use tasks::{BodyKind, Geometry, ObjectJointKind, SensorVolume};

use super::config::SimConfig;
use super::convert::{pose_to_rapier, vec_to_rapier};
use super::world::SimError;

/// Collision groups: the robot's colliders are members of `ROBOT_GROUP` only, fixed scene bodies'
/// of `FIXED_SCENE_GROUP` only, everything else of all; see `robot::collision_filter` for the pairs
/// this leaves out.
pub(crate) const ROBOT_GROUP: Group = Group::GROUP_1;
pub(crate) const FIXED_SCENE_GROUP: Group = Group::GROUP_2;

/// `solver_iterations` is the world's count: a body that asks for more gets the difference as
/// rapier's additional iterations.
pub(crate) fn insert_body(
    physics: &mut PhysicsWorld,
    body: &tasks::Body,
    solver_iterations: usize,
) -> Result<RigidBodyHandle, SimError> {
    let invalid = |m: String| SimError::InvalidScene(format!("body '{}': {m}", body.name));
    if body.shapes.is_empty() {
        return Err(invalid("has no shape".into()));
    }
    let builder = match body.kind {
        BodyKind::Fixed => RigidBodyBuilder::fixed(),
        // No sleeping: a lid left resting on the fingers must fall when they leave, and rapier only
        // wakes a sleeping body on contact changes.
        BodyKind::Dynamic => RigidBodyBuilder::dynamic().can_sleep(false),
        BodyKind::Kinematic => RigidBodyBuilder::kinematic_position_based(),
    };
    let extra = body.min_solver_iterations.saturating_sub(solver_iterations);
    let handle = physics.bodies.insert(
        builder
            .pose(pose_to_rapier(&body.pose))
            .additional_solver_iterations(extra),
    );
    let mut shapes = Vec::with_capacity(body.shapes.len());
    for shape in &body.shapes {
        let (shared, fix) = scene_shape(&shape.geometry).map_err(invalid)?;
        if matches!(shape.geometry, Geometry::TriMesh { .. }) && body.kind == BodyKind::Dynamic {
            return Err(invalid(
                "a triangle mesh cannot be dynamic; use a convex hull".into(),
            ));
        }
        shapes.push((shared, shape.local_pose * fix));
    }
    let volume: f32 = shapes
        .iter()
        .map(|(s, _)| s.mass_properties(1.0).mass())
        .sum();
    let density = if body.kind == BodyKind::Dynamic {
        if !(body.mass.is_finite() && body.mass > 0.0) {
            return Err(invalid(format!(
                "a dynamic body needs a mass > 0, got {}",
                body.mass
            )));
        }
        if volume <= 0.0 {
            return Err(invalid("its shapes have no volume".into()));
        }
        body.mass as f32 / volume
    } else {
        0.0
    };
    for (shape, pose) in shapes {
        let collider = ColliderBuilder::new(shape)
            .position(pose_to_rapier(&pose))
            .density(density)
            .friction(body.friction as f32)
            .restitution(body.restitution as f32)
            // A non-colliding body keeps its shape for rendering and sensor queries only.
            .sensor(!body.collides);
        let collider = if body.kind == BodyKind::Fixed {
            collider.collision_groups(InteractionGroups::new(
                FIXED_SCENE_GROUP,
                Group::ALL,
                InteractionTestMode::And,
            ))
        } else {
            collider
        };
        physics
            .colliders
            .insert_with_parent(collider, handle, &mut physics.bodies);
    }
    Ok(handle)
}

/// The decor that collides (the room's floor, walls and table legs) as colliders without a body,
/// in the fixed scene's collision group: an object knocked off the table lands on the floor, as
/// in RLBench's room, instead of falling until it leaves the workspace. Inserted after every
/// other collider, so that the bodies' handles do not depend on the decor.
pub(crate) fn insert_decor_colliders(
    physics: &mut PhysicsWorld,
    decor: &[tasks::Body],
) -> Result<(), SimError> {
    for body in decor.iter().filter(|b| b.collides) {
        for shape in &body.shapes {
            let (shared, fix) = scene_shape(&shape.geometry)
                .map_err(|m| SimError::InvalidScene(format!("decor '{}': {m}", body.name)))?;
            let collider = ColliderBuilder::new(shared)
                .position(pose_to_rapier(&(body.pose * shape.local_pose * fix)))
                .friction(body.friction as f32)
                .restitution(body.restitution as f32)
                .collision_groups(InteractionGroups::new(
                    FIXED_SCENE_GROUP,
                    Group::ALL,
                    InteractionTestMode::And,
                ));
            physics.colliders.insert(collider);
        }
    }
    Ok(())
}

/// The decor's shapes placed in the world; a shape that cannot be built is an error naming it.
pub(crate) fn decor_parts(decor: &[tasks::Body]) -> Result<Vec<super::world::DecorPart>, SimError> {
    let mut parts = Vec::new();
    for body in decor {
        for shape in &body.shapes {
            let (shared, fix) = scene_shape(&shape.geometry)
                .map_err(|m| SimError::InvalidScene(format!("decor '{}': {m}", body.name)))?;
            parts.push(super::world::DecorPart {
                shape: shared,
                pose: body.pose * shape.local_pose * fix,
                color: body.color,
                material: body.material,
                label: body.name.clone(),
            });
        }
    }
    Ok(parts)
}

fn scene_shape(geometry: &Geometry) -> Result<(SharedShape, Isometry3<f64>), String> {
    let z_up = super::convert::cylinder_z_up();
    let positive = |v: f64, what: &str| {
        if v.is_finite() && v > 0.0 {
            Ok(v as f32)
        } else {
            Err(format!("{what} must be > 0, got {v}"))
        }
    };
    Ok(match geometry {
        Geometry::Cuboid { half_extents: h } => (
            SharedShape::cuboid(
                positive(h.x, "half extent")?,
                positive(h.y, "half extent")?,
                positive(h.z, "half extent")?,
            ),
            Isometry3::identity(),
        ),
        Geometry::Sphere { radius } => (
            SharedShape::ball(positive(*radius, "radius")?),
            Isometry3::identity(),
        ),
        Geometry::Cylinder {
            radius,
            half_height,
        } => (
            SharedShape::cylinder(
                positive(*half_height, "half height")?,
                positive(*radius, "radius")?,
            ),
            z_up,
        ),
        Geometry::Capsule {
            radius,
            half_height,
        } => (
            SharedShape::capsule_z(
                positive(*half_height, "half height")?,
                positive(*radius, "radius")?,
            ),
            Isometry3::identity(),
        ),
        Geometry::ConvexHull { points } => {
            let points: Vec<rapier3d::math::Vector> = points
                .iter()
                .map(|p| rapier3d::math::Vector::new(p.x as f32, p.y as f32, p.z as f32))
                .collect();
            (
                SharedShape::convex_hull(&points).ok_or("the convex hull is degenerate")?,
                Isometry3::identity(),
            )
        }
        Geometry::TriMesh {
            vertices,
            triangles,
        } => {
            let vertices: Vec<rapier3d::math::Vector> = vertices
                .iter()
                .map(|p| rapier3d::math::Vector::new(p.x as f32, p.y as f32, p.z as f32))
                .collect();
            let n = vertices.len() as u32;
            if triangles.iter().any(|t| t.iter().any(|&i| i >= n)) {
                return Err("a triangle refers to a vertex that does not exist".into());
            }
            (
                SharedShape::trimesh(vertices, triangles.clone()).map_err(|e| e.to_string())?,
                Isometry3::identity(),
            )
        }
    })
}

/// An empty rapier world with the configuration's gravity, time step, solver iterations and
/// contact softness.
pub(crate) fn physics_world(config: &SimConfig) -> PhysicsWorld {
    let mut physics = PhysicsWorld::new();
    physics.gravity = rapier3d::math::Vector::new(0.0, 0.0, -9.81);
    let params = &mut physics.integration_parameters;
    params.dt = config.physics_dt() as f32;
    params.num_solver_iterations = config.solver_iterations;
    params.contact_softness = SpringCoefficients::new(
        config.contact_natural_frequency,
        config.contact_damping_ratio,
    );
    physics
}

/// A scene's object joint as a multibody joint between `parent` and `child`, with its damping,
/// friction and initial position applied; the joint's handle and the coordinate that moves.
pub(crate) fn insert_joint(
    physics: &mut PhysicsWorld,
    joint: &tasks::ObjectJoint,
    parent: RigidBodyHandle,
    child: RigidBodyHandle,
) -> Result<(MultibodyJointHandle, usize), SimError> {
    let axis = vec_to_rapier(&joint.axis.normalize());
    let align = GenericJoint::complete_ang_frame(axis);
    let frame1 = pose_to_rapier(&joint.frame_in_parent) * align;
    let child_pose = *physics.bodies[child].position();
    let parent_pose = *physics.bodies[parent].position();
    // The child's frame relative to the joint frame at position 0, from the declared poses.
    let frame2 = child_pose.inverse() * parent_pose * frame1;
    let limits = [joint.limits[0] as f32, joint.limits[1] as f32];
    let (mut data, coord): (GenericJoint, usize) = match joint.kind {
        ObjectJointKind::Revolute => (
            RevoluteJointBuilder::new(rapier3d::math::Vector::X)
                .limits(limits)
                .build()
                .into(),
            3,
        ),
        ObjectJointKind::Prismatic => (
            PrismaticJointBuilder::new(rapier3d::math::Vector::X)
                .limits(limits)
                .build()
                .into(),
            0,
        ),
    };
    // A hinge sits where its two bodies meet (a lid on its box's wall): they must not collide.
    data.set_local_frame1(frame1)
        .set_local_frame2(frame2)
        .set_contacts_enabled(false);
    let handle = physics
        .multibody_joints
        .insert(parent, child, data, true)
        .ok_or_else(|| {
            SimError::InvalidScene(format!("joint '{}' would close a loop", joint.name))
        })?;
    let (mb, link_id) = physics
        .multibody_joints
        .get_mut(handle)
        .expect("just inserted");
    // Multibody links ignore the joint's contacts flag; the joint limit is what stops a lid
    // on its base, as in RLBench.
    mb.set_self_contacts_enabled(false);
    mb.forward_kinematics(&physics.bodies, true);
    let assembly = mb.link(link_id).expect("link").assembly_id();
    mb.damping_mut()[assembly] = joint.damping as f32;
    mb.frictions_mut()[assembly] = joint.friction as f32;
    let mut displacement = vec![0.0f32; mb.ndofs()];
    displacement[assembly] = joint.initial_position as f32;
    mb.apply_displacements(&displacement);
    mb.forward_kinematics(&physics.bodies, true);
    mb.update_rigid_bodies(&mut physics.bodies, false);
    Ok((handle, coord))
}

/// A sensor volume's shape and its pose relative to what it is attached to (rapier's cylinders
/// stand along y, the scene's along z).
pub(crate) fn sensor_shape(sensor: &tasks::Sensor) -> (SharedShape, Isometry3<f64>) {
    let shape = match sensor.volume {
        SensorVolume::Box { half_extents: h } => {
            SharedShape::cuboid(h.x as f32, h.y as f32, h.z as f32)
        }
        SensorVolume::Cylinder {
            radius,
            half_height,
        } => SharedShape::cylinder(half_height as f32, radius as f32),
    };
    let z_up = super::convert::cylinder_z_up();
    let pose = match sensor.volume {
        SensorVolume::Cylinder { .. } => sensor.pose * z_up,
        SensorVolume::Box { .. } => sensor.pose,
    };
    (shape, pose)
}
