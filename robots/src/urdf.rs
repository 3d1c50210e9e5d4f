//! URDF -> [`RobotModel`], with every check that the URDF format leaves to the reader.
//!
//! urdf-rs does the XML; this module resolves names to ids, verifies that the joints form one tree,
//! rejects non-finite numbers, resolves mimics and loads meshes. Nothing is dropped silently: a mesh
//! that cannot be found or parsed is an error naming the file and the link.

use std::collections::{HashMap, VecDeque};
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};

use crate::error::UrdfError;
use crate::mesh::MeshCache;
use crate::model::*;

/// How to resolve what a URDF refers to.
#[derive(Debug, Clone, Default)]
pub struct LoadOptions {
    /// `package://NAME/rest` resolves to `package_root/NAME/rest`.
    pub package_root: Option<PathBuf>,
}

/// Loads a URDF file; relative mesh paths resolve against the file's folder.
pub fn load_urdf_file(path: &Path, options: &LoadOptions) -> Result<RobotModel, UrdfError> {
    let xml = std::fs::read_to_string(path).map_err(|source| UrdfError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let base_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    load_urdf_str(&xml, &path.display().to_string(), &base_dir, options)
}

/// Loads URDF text. `origin` names it in messages; relative mesh paths resolve against `base_dir`.
pub fn load_urdf_str(
    xml: &str,
    origin: &str,
    base_dir: &Path,
    options: &LoadOptions,
) -> Result<RobotModel, UrdfError> {
    let robot = parse_xml(xml, origin)?;
    Builder {
        origin,
        base_dir,
        options,
        meshes: MeshCache::default(),
    }
    .build(&robot)
}

fn parse_xml(xml: &str, origin: &str) -> Result<urdf_rs::Robot, UrdfError> {
    // urdf-rs has no documented panics, but it is third-party XML code fed user files: contain any.
    let parsed = std::panic::catch_unwind(|| urdf_rs::read_from_string(xml));
    match parsed {
        Ok(Ok(robot)) => Ok(robot),
        Ok(Err(err)) => Err(UrdfError::Parse {
            origin: origin.to_string(),
            message: err.to_string(),
        }),
        Err(_) => Err(UrdfError::Parse {
            origin: origin.to_string(),
            message: "the URDF parser failed on this input".to_string(),
        }),
    }
}

struct Tree {
    root: LinkId,
    parent_joint: Vec<Option<JointId>>,
    topological_order: Vec<JointId>,
}

struct Builder<'a> {
    origin: &'a str,
    base_dir: &'a Path,
    options: &'a LoadOptions,
    meshes: MeshCache,
}

impl Builder<'_> {
    fn invalid(&self, message: impl Into<String>) -> UrdfError {
        UrdfError::Invalid {
            origin: self.origin.to_string(),
            message: message.into(),
        }
    }

    fn build(mut self, robot: &urdf_rs::Robot) -> Result<RobotModel, UrdfError> {
        if robot.links.is_empty() {
            return Err(self.invalid("the robot has no <link>"));
        }
        let materials: HashMap<&str, [f64; 4]> = robot
            .materials
            .iter()
            .filter_map(|m| m.color.as_ref().map(|c| (m.name.as_str(), *c.rgba)))
            .collect();

        let mut link_ids = HashMap::new();
        let mut links = Vec::with_capacity(robot.links.len());
        for link in &robot.links {
            if link_ids.insert(link.name.as_str(), links.len()).is_some() {
                return Err(self.invalid(format!("two links are named '{}'", link.name)));
            }
            links.push(self.link(link, &materials)?);
        }

        let mut joint_ids = HashMap::new();
        for (id, joint) in robot.joints.iter().enumerate() {
            if joint_ids.insert(joint.name.as_str(), id).is_some() {
                return Err(self.invalid(format!("two joints are named '{}'", joint.name)));
            }
        }
        let mut joints = Vec::with_capacity(robot.joints.len());
        for joint in &robot.joints {
            joints.push(self.joint(joint, &link_ids)?);
        }
        for (id, joint) in robot.joints.iter().enumerate() {
            joints[id].mimic = self.mimic(joint, &joint_ids, &joints, &robot.joints)?;
        }

        let Tree {
            root,
            parent_joint,
            topological_order,
        } = self.tree(&links, &joints)?;
        let dofs = (0..joints.len())
            .filter(|&j| joints[j].kind.is_single_dof() && joints[j].mimic.is_none())
            .collect();
        Ok(RobotModel {
            name: robot.name.clone(),
            origin: self.origin.to_string(),
            links,
            joints,
            root,
            parent_joint,
            topological_order,
            dofs,
        })
    }

    fn link(
        &mut self,
        link: &urdf_rs::Link,
        materials: &HashMap<&str, [f64; 4]>,
    ) -> Result<Link, UrdfError> {
        let what = format!("link '{}'", link.name);
        let inertial = &link.inertial;
        let inertial = if inertial.mass.value == 0.0 {
            None
        } else {
            let i = &inertial.inertia;
            let values = [i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz];
            if !inertial.mass.value.is_finite() || inertial.mass.value < 0.0 {
                return Err(self.invalid(format!(
                    "{what}: mass must be a finite number >= 0, got {}",
                    inertial.mass.value
                )));
            }
            if values.iter().any(|v| !v.is_finite()) {
                return Err(self.invalid(format!("{what}: the inertia has a non-finite entry")));
            }
            Some(Inertial {
                origin: self.pose(&inertial.origin, &format!("{what} <inertial>"))?,
                mass: inertial.mass.value,
                inertia: Matrix3::new(
                    i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
                ),
            })
        };
        let mut visuals = Vec::new();
        for visual in &link.visual {
            let rgba = match &visual.material {
                Some(m) => match &m.color {
                    Some(c) => Some(*c.rgba),
                    None => materials.get(m.name.as_str()).copied(),
                },
                None => None,
            };
            visuals.push(Visual {
                name: visual.name.clone(),
                origin: self.pose(&visual.origin, &format!("{what} <visual>"))?,
                geometry: self.geometry(&visual.geometry, &link.name)?,
                rgba,
            });
        }
        let mut collisions = Vec::new();
        for collision in &link.collision {
            collisions.push(Collision {
                name: collision.name.clone(),
                origin: self.pose(&collision.origin, &format!("{what} <collision>"))?,
                geometry: self.geometry(&collision.geometry, &link.name)?,
            });
        }
        Ok(Link {
            name: link.name.clone(),
            inertial,
            visuals,
            collisions,
        })
    }

    fn pose(&self, pose: &urdf_rs::Pose, what: &str) -> Result<Isometry3<f64>, UrdfError> {
        let (xyz, rpy) = (*pose.xyz, *pose.rpy);
        if xyz.iter().chain(rpy.iter()).any(|v| !v.is_finite()) {
            return Err(self.invalid(format!(
                "{what}: <origin> has a non-finite value (xyz {xyz:?}, rpy {rpy:?})"
            )));
        }
        Ok(pose_from_xyz_rpy(xyz, rpy))
    }

    fn geometry(
        &mut self,
        geometry: &urdf_rs::Geometry,
        link: &str,
    ) -> Result<Geometry, UrdfError> {
        let positive = |name: &str, v: f64| -> Result<f64, UrdfError> {
            if v.is_finite() && v > 0.0 {
                Ok(v)
            } else {
                Err(self.invalid(format!(
                    "link '{link}': {name} must be a finite number > 0, got {v}"
                )))
            }
        };
        Ok(match geometry {
            urdf_rs::Geometry::Box { size } => Geometry::Box {
                size: Vector3::new(
                    positive("box size x", size[0])?,
                    positive("box size y", size[1])?,
                    positive("box size z", size[2])?,
                ),
            },
            urdf_rs::Geometry::Sphere { radius } => Geometry::Sphere {
                radius: positive("sphere radius", *radius)?,
            },
            urdf_rs::Geometry::Cylinder { radius, length } => Geometry::Cylinder {
                radius: positive("cylinder radius", *radius)?,
                length: positive("cylinder length", *length)?,
            },
            urdf_rs::Geometry::Capsule { radius, length } => Geometry::Capsule {
                radius: positive("capsule radius", *radius)?,
                length: if *length == 0.0 {
                    0.0
                } else {
                    positive("capsule length", *length)?
                },
            },
            urdf_rs::Geometry::Mesh { filename, scale } => {
                let scale = scale.map(|s| *s).unwrap_or([1.0; 3]);
                for (axis, s) in ["x", "y", "z"].iter().zip(scale) {
                    if !s.is_finite() || s == 0.0 {
                        return Err(self.invalid(format!(
                            "link '{link}': mesh '{filename}' scale {axis} must be finite and non-zero, got {s}"
                        )));
                    }
                }
                let path = self.resolve_mesh_path(filename, link)?;
                let mesh =
                    self.meshes
                        .load(&path, filename, scale)
                        .map_err(|reason| UrdfError::Mesh {
                            origin: self.origin.to_string(),
                            link: link.to_string(),
                            filename: filename.clone(),
                            path: path.clone(),
                            reason,
                        })?;
                Geometry::Mesh(mesh)
            }
        })
    }

    fn resolve_mesh_path(&self, filename: &str, link: &str) -> Result<PathBuf, UrdfError> {
        if let Some(rest) = filename.strip_prefix("package://") {
            let (package, inner) = rest.split_once('/').unwrap_or((rest, ""));
            let Some(root) = &self.options.package_root else {
                return Err(UrdfError::NoPackageRoot {
                    origin: self.origin.to_string(),
                    link: link.to_string(),
                    filename: filename.to_string(),
                    package: package.to_string(),
                });
            };
            return Ok(root.join(package).join(inner));
        }
        if let Some(path) = filename.strip_prefix("file://") {
            return Ok(PathBuf::from(path));
        }
        if filename.contains("://") {
            return Err(UrdfError::Mesh {
                origin: self.origin.to_string(),
                link: link.to_string(),
                filename: filename.to_string(),
                path: PathBuf::from(filename),
                reason: "only package://, file:// and plain paths are supported".to_string(),
            });
        }
        Ok(self.base_dir.join(filename))
    }

    fn joint(
        &self,
        joint: &urdf_rs::Joint,
        link_ids: &HashMap<&str, LinkId>,
    ) -> Result<Joint, UrdfError> {
        let what = format!("joint '{}'", joint.name);
        let find = |role: &str, name: &str| {
            link_ids.get(name).copied().ok_or_else(|| {
                self.invalid(format!("{what}: its {role} link '{name}' does not exist"))
            })
        };
        let parent = find("parent", &joint.parent.link)?;
        let child = find("child", &joint.child.link)?;
        let kind = match joint.joint_type {
            urdf_rs::JointType::Fixed => JointKind::Fixed,
            urdf_rs::JointType::Revolute => JointKind::Revolute,
            urdf_rs::JointType::Continuous => JointKind::Continuous,
            urdf_rs::JointType::Prismatic => JointKind::Prismatic,
            urdf_rs::JointType::Floating => JointKind::Floating,
            urdf_rs::JointType::Planar => JointKind::Planar,
            urdf_rs::JointType::Spherical => JointKind::Spherical,
        };
        let axis = Vector3::from(*joint.axis.xyz);
        let axis = if !axis.iter().all(|v| v.is_finite()) || axis.norm() < 1e-9 {
            if kind.is_single_dof() {
                return Err(self.invalid(format!(
                    "{what}: <axis xyz> must be a finite non-zero vector, got {:?}",
                    *joint.axis.xyz
                )));
            }
            Vector3::x_axis()
        } else {
            Unit::new_normalize(axis)
        };
        let l = &joint.limit;
        let limits = match kind {
            JointKind::Revolute | JointKind::Prismatic => {
                for (name, v) in [
                    ("lower", l.lower),
                    ("upper", l.upper),
                    ("velocity", l.velocity),
                    ("effort", l.effort),
                ] {
                    if !v.is_finite() {
                        return Err(self.invalid(format!(
                            "{what}: limit {name} must be a finite number, got {v} (a revolute joint \
                             without position limits is type=\"continuous\")"
                        )));
                    }
                }
                if l.lower > l.upper {
                    return Err(self.invalid(format!(
                        "{what}: limit lower {} is above upper {}",
                        l.lower, l.upper
                    )));
                }
                JointLimits {
                    lower: l.lower,
                    upper: l.upper,
                    velocity: l.velocity,
                    effort: l.effort,
                }
            }
            _ => {
                if l.velocity.is_nan() || l.effort.is_nan() {
                    return Err(
                        self.invalid(format!("{what}: limit velocity and effort must be numbers"))
                    );
                }
                JointLimits {
                    lower: f64::NEG_INFINITY,
                    upper: f64::INFINITY,
                    velocity: l.velocity,
                    effort: l.effort,
                }
            }
        };
        if limits.velocity < 0.0 || limits.effort < 0.0 {
            return Err(self.invalid(format!("{what}: limit velocity and effort must be >= 0")));
        }
        let (damping, friction) = joint
            .dynamics
            .as_ref()
            .map(|d| (d.damping, d.friction))
            .unwrap_or((0.0, 0.0));
        if !damping.is_finite() || !friction.is_finite() {
            return Err(self.invalid(format!("{what}: <dynamics> must be finite")));
        }
        Ok(Joint {
            name: joint.name.clone(),
            kind,
            parent,
            child,
            origin: self.pose(&joint.origin, &what)?,
            axis,
            limits,
            mimic: None,
            damping,
            friction,
        })
    }

    fn mimic(
        &self,
        joint: &urdf_rs::Joint,
        joint_ids: &HashMap<&str, JointId>,
        joints: &[Joint],
        urdf_joints: &[urdf_rs::Joint],
    ) -> Result<Option<Mimic>, UrdfError> {
        let Some(mimic) = &joint.mimic else {
            return Ok(None);
        };
        let what = format!("joint '{}'", joint.name);
        let Some(&leader) = joint_ids.get(mimic.joint.as_str()) else {
            return Err(self.invalid(format!(
                "{what}: <mimic joint=\"{}\"> names a joint that does not exist",
                mimic.joint
            )));
        };
        let this = &joints[joint_ids[joint.name.as_str()]];
        if !this.kind.is_single_dof() || !joints[leader].kind.is_single_dof() {
            return Err(self.invalid(format!(
                "{what}: a mimic joint and its leader '{}' must both be revolute, continuous or prismatic",
                mimic.joint
            )));
        }
        if joint.name == mimic.joint {
            return Err(self.invalid(format!("{what}: a joint cannot mimic itself")));
        }
        if urdf_joints[leader].mimic.is_some() {
            return Err(self.invalid(format!(
                "{what}: its leader '{}' is itself a mimic joint; mimic the leader's leader instead",
                mimic.joint
            )));
        }
        let (multiplier, offset) = (mimic.multiplier.unwrap_or(1.0), mimic.offset.unwrap_or(0.0));
        if !multiplier.is_finite() || !offset.is_finite() {
            return Err(self.invalid(format!(
                "{what}: mimic multiplier and offset must be finite"
            )));
        }
        Ok(Some(Mimic {
            joint: leader,
            multiplier,
            offset,
        }))
    }

    /// Checks that the joints form exactly one tree over all links and orders them root first.
    fn tree(&self, links: &[Link], joints: &[Joint]) -> Result<Tree, UrdfError> {
        let mut parent_joint: Vec<Option<JointId>> = vec![None; links.len()];
        let mut children: Vec<Vec<JointId>> = vec![Vec::new(); links.len()];
        for (id, joint) in joints.iter().enumerate() {
            if joint.parent == joint.child {
                return Err(self.invalid(format!(
                    "joint '{}' connects link '{}' to itself: a kinematic loop",
                    joint.name, links[joint.child].name
                )));
            }
            if let Some(other) = parent_joint[joint.child] {
                return Err(self.invalid(format!(
                    "link '{}' is the child of both joint '{}' and joint '{}': a kinematic loop \
                     (URDF describes a tree; each link has at most one parent joint)",
                    links[joint.child].name, joints[other].name, joint.name
                )));
            }
            parent_joint[joint.child] = Some(id);
            children[joint.parent].push(id);
        }
        let roots: Vec<LinkId> = (0..links.len())
            .filter(|&l| parent_joint[l].is_none())
            .collect();
        let root = match roots.as_slice() {
            [root] => *root,
            [] => {
                return Err(self.invalid(
                    "every link is the child of a joint, so the joints form a kinematic loop and there is no root link",
                ))
            }
            many => {
                let names: Vec<&str> = many.iter().map(|&l| links[l].name.as_str()).collect();
                return Err(self.invalid(format!(
                    "the robot has {} root links ({}); every link but one must be the child of a joint",
                    many.len(),
                    names.join(", ")
                )));
            }
        };
        let mut order = Vec::with_capacity(joints.len());
        let mut queue = VecDeque::from([root]);
        while let Some(link) = queue.pop_front() {
            for &joint in &children[link] {
                order.push(joint);
                queue.push_back(joints[joint].child);
            }
        }
        if order.len() != joints.len() {
            let unreached: Vec<&str> = joints
                .iter()
                .enumerate()
                .filter(|(id, _)| !order.contains(id))
                .map(|(_, j)| j.name.as_str())
                .collect();
            return Err(self.invalid(format!(
                "joints {} form a kinematic loop that is not connected to the root link '{}'",
                unreached.join(", "),
                links[root].name
            )));
        }
        Ok(Tree {
            root,
            parent_joint,
            topological_order: order,
        })
    }
}

/// URDF's fixed-axis roll-pitch-yaw: R = Rz(yaw) * Ry(pitch) * Rx(roll).
pub fn pose_from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}
