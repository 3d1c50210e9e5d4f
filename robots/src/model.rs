//! The project's own robot description: plain data, independent of URDF and of any physics engine.

use std::path::PathBuf;
use std::sync::Arc;

use nalgebra::{Isometry3, Matrix3, Point3, Unit, Vector3};

pub type LinkId = usize;
pub type JointId = usize;

/// A robot as a tree of links connected by joints, rooted at [`RobotModel::root`].
#[derive(Debug, Clone)]
pub struct RobotModel {
    pub name: String,
    /// Where the description came from (a file path or `<built-in ...>`), for messages.
    pub origin: String,
    pub links: Vec<Link>,
    /// In document order. Joint values are indexed by [`RobotModel::dofs`], not by this order.
    pub joints: Vec<Joint>,
    pub root: LinkId,
    /// The parent joint of each link (`None` for the root).
    pub parent_joint: Vec<Option<JointId>>,
    /// Joints ordered so that a joint's parent link is always placed before it.
    pub topological_order: Vec<JointId>,
    /// The independent single-DoF joints (revolute, continuous, prismatic; not mimics), in document
    /// order. A joint vector `q` has one value per entry.
    pub dofs: Vec<JointId>,
}

#[derive(Debug, Clone)]
pub struct Link {
    pub name: String,
    pub inertial: Option<Inertial>,
    pub visuals: Vec<Visual>,
    pub collisions: Vec<Collision>,
}

/// Mass properties, with the inertia tensor about the centre of mass in the `origin` frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Inertial {
    pub origin: Isometry3<f64>,
    pub mass: f64,
    pub inertia: Matrix3<f64>,
}

#[derive(Debug, Clone)]
pub struct Visual {
    pub name: Option<String>,
    pub origin: Isometry3<f64>,
    pub geometry: Geometry,
    /// Linear RGBA in 0..=1; `None` when the URDF gives no colour.
    pub rgba: Option<[f64; 4]>,
}

#[derive(Debug, Clone)]
pub struct Collision {
    pub name: Option<String>,
    pub origin: Isometry3<f64>,
    pub geometry: Geometry,
}

/// Shapes in their URDF conventions: boxes by full size, cylinders and capsules along local z.
#[derive(Debug, Clone)]
pub enum Geometry {
    Box {
        size: Vector3<f64>,
    },
    Sphere {
        radius: f64,
    },
    Cylinder {
        radius: f64,
        length: f64,
    },
    /// `length` is the distance between the two sphere centres.
    Capsule {
        radius: f64,
        length: f64,
    },
    Mesh(Arc<MeshData>),
}

impl Geometry {
    /// A short human-readable description, e.g. `capsule r=0.060 l=0.283`.
    pub fn describe(&self) -> String {
        match self {
            Geometry::Box { size } => format!("box {:.4}x{:.4}x{:.4}", size.x, size.y, size.z),
            Geometry::Sphere { radius } => format!("sphere r={radius:.4}"),
            Geometry::Cylinder { radius, length } => {
                format!("cylinder r={radius:.4} l={length:.4}")
            }
            Geometry::Capsule { radius, length } => format!("capsule r={radius:.4} l={length:.4}"),
            Geometry::Mesh(mesh) => format!(
                "mesh {} ({} triangles)",
                mesh.filename,
                mesh.triangles.len()
            ),
        }
    }

    pub fn kind(&self) -> &'static str {
        match self {
            Geometry::Box { .. } => "box",
            Geometry::Sphere { .. } => "sphere",
            Geometry::Cylinder { .. } => "cylinder",
            Geometry::Capsule { .. } => "capsule",
            Geometry::Mesh(_) => "mesh",
        }
    }
}

/// A triangle mesh loaded from disk, already scaled, in the geometry's frame.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshData {
    /// The filename as written in the URDF.
    pub filename: String,
    /// The file it was resolved to.
    pub path: PathBuf,
    pub vertices: Vec<Point3<f64>>,
    pub triangles: Vec<[u32; 3]>,
}

impl MeshData {
    /// Axis-aligned bounds (min, max) of the vertices.
    pub fn bounds(&self) -> (Point3<f64>, Point3<f64>) {
        let mut min = Point3::from([f64::INFINITY; 3]);
        let mut max = Point3::from([f64::NEG_INFINITY; 3]);
        for v in &self.vertices {
            min = min.inf(v);
            max = max.sup(v);
        }
        (min, max)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    Fixed,
    Revolute,
    /// Revolute without position limits.
    Continuous,
    Prismatic,
    /// Multi-DoF joints are kept in the model but are locked at their origin by the kinematics.
    Floating,
    Planar,
    Spherical,
}

impl JointKind {
    pub fn as_str(self) -> &'static str {
        match self {
            JointKind::Fixed => "fixed",
            JointKind::Revolute => "revolute",
            JointKind::Continuous => "continuous",
            JointKind::Prismatic => "prismatic",
            JointKind::Floating => "floating",
            JointKind::Planar => "planar",
            JointKind::Spherical => "spherical",
        }
    }

    /// Whether the joint has one coordinate that kinematics moves.
    pub fn is_single_dof(self) -> bool {
        matches!(
            self,
            JointKind::Revolute | JointKind::Continuous | JointKind::Prismatic
        )
    }

    pub fn is_angular(self) -> bool {
        matches!(self, JointKind::Revolute | JointKind::Continuous)
    }
}

#[derive(Debug, Clone)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    pub parent: LinkId,
    pub child: LinkId,
    /// Child frame relative to the parent link frame at zero joint position.
    pub origin: Isometry3<f64>,
    /// Unit axis in the joint frame (the child frame at zero).
    pub axis: Unit<Vector3<f64>>,
    pub limits: JointLimits,
    pub mimic: Option<Mimic>,
    pub damping: f64,
    pub friction: f64,
}

/// Position limits in rad or m (infinite for continuous joints), velocity in rad/s or m/s, effort in
/// N*m or N.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    pub lower: f64,
    pub upper: f64,
    pub velocity: f64,
    pub effort: f64,
}

impl JointLimits {
    pub fn clamp(&self, value: f64) -> f64 {
        value.clamp(self.lower, self.upper)
    }

    pub fn contains(&self, value: f64) -> bool {
        value >= self.lower && value <= self.upper
    }
}

/// `q_this = multiplier * q_joint + offset`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mimic {
    pub joint: JointId,
    pub multiplier: f64,
    pub offset: f64,
}

impl RobotModel {
    pub fn link_id(&self, name: &str) -> Option<LinkId> {
        self.links.iter().position(|l| l.name == name)
    }

    pub fn joint_id(&self, name: &str) -> Option<JointId> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// The index of `joint` in a joint vector, if it is an independent DoF.
    pub fn dof_index(&self, joint: JointId) -> Option<usize> {
        self.dofs.iter().position(|&j| j == joint)
    }

    pub fn dof_names(&self) -> Vec<&str> {
        self.dofs
            .iter()
            .map(|&j| self.joints[j].name.as_str())
            .collect()
    }

    /// The position of every joint for the joint vector `q` (one value per [`RobotModel::dofs`]):
    /// mimics follow their leader, fixed and multi-DoF joints read zero.
    pub fn joint_positions(&self, q: &[f64]) -> Vec<f64> {
        assert_eq!(q.len(), self.dofs.len(), "joint vector length");
        let mut positions = vec![0.0; self.joints.len()];
        for (value, &joint) in q.iter().zip(&self.dofs) {
            positions[joint] = *value;
        }
        for (id, joint) in self.joints.iter().enumerate() {
            if let Some(mimic) = joint.mimic {
                positions[id] = mimic.multiplier * positions[mimic.joint] + mimic.offset;
            }
        }
        positions
    }

    /// The joints from the root down to `link`, root first.
    pub fn path_to(&self, link: LinkId) -> Vec<JointId> {
        let mut path = Vec::new();
        let mut current = link;
        while let Some(joint) = self.parent_joint[current] {
            path.push(joint);
            current = self.joints[joint].parent;
        }
        path.reverse();
        path
    }
}
