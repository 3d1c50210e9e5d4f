//! Scene bodies and shapes as rapier bodies and colliders.

use nalgebra::Isometry3;
use rapier3d::prelude::*;
use tasks::{BodyKind, Geometry};

use super::convert::pose_to_rapier;
use super::world::SimError;

pub(crate) fn insert_body(
    physics: &mut PhysicsWorld,
    body: &tasks::Body,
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
    let handle = physics
        .bodies
        .insert(builder.pose(pose_to_rapier(&body.pose)));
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
        physics
            .colliders
            .insert_with_parent(collider, handle, &mut physics.bodies);
    }
    Ok(handle)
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
