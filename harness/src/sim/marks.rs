//! Marks a wiper removes ([`tasks::Marks`]): which cells are gone, updated after every physics step.
//! A cell goes when the wiper touches the surface, its face turned toward the surface, and the cell's
//! centre lies under the face's rectangle.

use nalgebra::{Isometry3, Point3};
use rapier3d::prelude::*;

use super::convert::pose_from_rapier;
use super::world::{RenderPart, SimError, World, SCENE_SEGMENT_BASE};

/// The face must be within this angle of facing the surface straight on.
const MAX_FACE_TILT_COS: f64 = 0.94; // 20 degrees
/// A cell counts as under the face up to this far from the face's plane (m); contact is checked
/// separately, so this only rejects a face lifted on one edge.
const FACE_REACH: f64 = 0.006;

#[derive(Debug, Clone)]
pub(crate) struct MarksState {
    pub(crate) name: String,
    pub(crate) surface: RigidBodyHandle,
    pub(crate) wiper: RigidBodyHandle,
    pub(crate) face: Isometry3<f64>,
    pub(crate) face_half_extents: [f64; 2],
    pub(crate) cells: Vec<Point3<f64>>,
    pub(crate) cell_size: f64,
    pub(crate) color: [f32; 4],
    pub(crate) removed: Vec<bool>,
    pub(crate) removed_count: usize,
}

impl MarksState {
    pub(crate) fn fraction(&self) -> f64 {
        if self.cells.is_empty() {
            return 1.0;
        }
        self.removed_count as f64 / self.cells.len() as f64
    }
}

impl World {
    pub(crate) fn build_marks(
        marks: &[tasks::Marks],
        find: impl Fn(&str) -> Option<RigidBodyHandle>,
    ) -> Result<Vec<MarksState>, SimError> {
        marks
            .iter()
            .map(|m| {
                let body = |name: &str| {
                    find(name).ok_or_else(|| {
                        SimError::InvalidScene(format!(
                            "marks '{}' name a body '{name}' that does not exist",
                            m.name
                        ))
                    })
                };
                if !(m.cell_size.is_finite() && m.cell_size > 0.0) {
                    return Err(SimError::InvalidScene(format!(
                        "marks '{}': cell size must be > 0, got {}",
                        m.name, m.cell_size
                    )));
                }
                Ok(MarksState {
                    name: m.name.clone(),
                    surface: body(&m.surface)?,
                    wiper: body(&m.wiper)?,
                    face: m.face,
                    face_half_extents: m.face_half_extents,
                    cells: m.cells.clone(),
                    cell_size: m.cell_size,
                    color: m.color,
                    removed: vec![false; m.cells.len()],
                    removed_count: 0,
                })
            })
            .collect()
    }

    /// Removes the cells the wipers pass over this step.
    pub(crate) fn update_marks(&mut self) {
        for k in 0..self.marks.len() {
            let (surface, wiper) = (self.marks[k].surface, self.marks[k].wiper);
            if !self.bodies_touch(surface, wiper) {
                continue;
            }
            let surface_pose = pose_from_rapier(self.physics.bodies[surface].position());
            let wiper_pose = pose_from_rapier(self.physics.bodies[wiper].position());
            let marks = &mut self.marks[k];
            let face = wiper_pose * marks.face;
            let face_normal = face.rotation * nalgebra::Vector3::z();
            let surface_normal = surface_pose.rotation * nalgebra::Vector3::z();
            if -face_normal.dot(&surface_normal) < MAX_FACE_TILT_COS {
                continue;
            }
            let to_face = face.inverse() * surface_pose;
            let [hx, hy] = marks.face_half_extents;
            for (i, cell) in marks.cells.iter().enumerate() {
                if marks.removed[i] {
                    continue;
                }
                let p = to_face * cell;
                if p.x.abs() <= hx && p.y.abs() <= hy && p.z.abs() <= FACE_REACH {
                    marks.removed[i] = true;
                    marks.removed_count += 1;
                }
            }
        }
    }

    /// Whether any collider of `a` touches any collider of `b` now.
    fn bodies_touch(&self, a: RigidBodyHandle, b: RigidBodyHandle) -> bool {
        self.physics.bodies[a].colliders().iter().any(|&x| {
            self.physics.bodies[b].colliders().iter().any(|&y| {
                self.physics
                    .narrow_phase
                    .contact_pair(x, y)
                    .is_some_and(|pair| pair.has_any_active_contact())
            })
        })
    }

    /// The removed fraction of the named marks.
    pub fn marks_removed(&self, name: &str) -> Option<f64> {
        self.marks
            .iter()
            .find(|m| m.name == name)
            .map(MarksState::fraction)
    }

    /// Whether a mark cell is still drawn.
    pub fn mark_visible(&self, set: usize, cell: usize) -> bool {
        self.marks
            .get(set)
            .is_some_and(|m| !m.removed.get(cell).copied().unwrap_or(true))
    }
}

/// How far drawn marks stand off their surface (m): enough to win the depth test, too thin to see.
const MARK_THICKNESS: f32 = 0.0008;

impl World {
    /// Mark cells to draw: thin squares just above the surface, with the surface's segmentation id.
    pub(crate) fn mark_render_parts(&self) -> Vec<RenderPart> {
        let mut parts = Vec::new();
        for (k, marks) in self.marks.iter().enumerate() {
            let half = (marks.cell_size / 2.0) as f32;
            let shape = SharedShape::cuboid(half, half, MARK_THICKNESS / 2.0);
            let segment = self
                .bodies
                .iter()
                .position(|b| b.handle == marks.surface)
                .map_or(0, |j| SCENE_SEGMENT_BASE + j as u32);
            for (i, cell) in marks.cells.iter().enumerate() {
                parts.push(RenderPart {
                    body: marks.surface,
                    shape: shape.clone(),
                    local: Isometry3::translation(
                        cell.x,
                        cell.y,
                        cell.z + MARK_THICKNESS as f64 / 2.0,
                    ),
                    color: marks.color,
                    material: tasks::Material::Matte,
                    segment,
                    label: marks.name.clone(),
                    mark: Some((k, i)),
                    casts_shadow: true,
                });
            }
        }
        parts
    }
}
