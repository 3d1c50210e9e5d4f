//! A scene as a task declares it: plain data, in metres, kilograms and radians, poses in the world
//! frame (z up). The engine (`harness`) builds its physics world from this and nothing else.

use nalgebra::{Isometry3, Point3, Vector3};

/// Everything the engine needs to build a world for one episode.
#[derive(Debug, Clone)]
pub struct Scene {
    pub robot: RobotPlacement,
    pub bodies: Vec<Body>,
    /// Revolute and prismatic joints between bodies (lids, doors, seats, drawers, plugs).
    pub joints: Vec<ObjectJoint>,
    pub sensors: Vec<Sensor>,
    /// The cameras a policy may observe through.
    pub cameras: Vec<CameraSpec>,
    /// Marks a wiper body removes (wipe_whiteboard's marker strokes).
    pub marks: Vec<Marks>,
    /// The room and the table's legs: fixed, never a body of their own; what collides is in the
    /// physics as colliders without a body. The `legacy` appearance does not draw them.
    pub decor: Vec<Body>,
    pub light: Light,
}

/// The main light: directional, from above. RLBench's light placement is in its unpublished
/// `task_design.ttt`; the default is this project's estimate (from above, behind the front camera's
/// right shoulder), the light every render used before perturbations existed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Light {
    /// The direction the light travels (world, need not be unit length).
    pub direction: [f64; 3],
    /// Scales the direct and ambient light (1 = the default brightness).
    pub intensity: f64,
    /// Linear RGB of the light (the legacy appearance draws it white).
    pub color: [f32; 3],
}

impl Default for Light {
    fn default() -> Light {
        Light {
            direction: [-0.35, 0.25, -1.0],
            intensity: 1.0,
            color: [1.0, 0.98, 0.95],
        }
    }
}

/// How a surface reflects light. The renderer draws each with a procedural pattern of its own
/// (nothing is read from image files) and a specular highlight of its own strength.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Material {
    /// Diffuse with a soft highlight: most objects.
    #[default]
    Plastic,
    /// Wood grain and planks along the body's x axis (the table).
    Wood,
    /// A strong, tight highlight (handles, the charger's prongs).
    Metal,
    /// Smooth paint with a highlight (the robot's links, walls of appliances).
    Paint,
    /// No highlight, a fine grain (floor tiles, walls, cloth).
    Matte,
    /// Large square tiles (the floor).
    Tiles,
}

/// Marks drawn on a surface body as square cells; a cell is removed once the wiper's wiping face
/// passes over it while the wiper touches the surface, face down. The engine keeps which cells are
/// gone, reports the removed fraction every step and stops drawing removed cells.
#[derive(Debug, Clone)]
pub struct Marks {
    pub name: String,
    /// The body the marks are drawn on.
    pub surface: String,
    /// The body that removes them.
    pub wiper: String,
    /// The wiping face's centre in the wiper's frame; its local z points out of the face.
    pub face: Isometry3<f64>,
    /// Half sizes of the rectangular face along its local x and y (m).
    pub face_half_extents: [f64; 2],
    /// Cell centres on the surface's top, in the surface body's frame.
    pub cells: Vec<Point3<f64>>,
    /// Edge of a square cell (m).
    pub cell_size: f64,
    pub color: [f32; 4],
}

/// What a camera is fixed to.
#[derive(Debug, Clone, PartialEq)]
pub enum CameraMount {
    World,
    /// A robot link by its URDF name (the wrist camera rides on `panda_hand_tcp`).
    RobotLink(String),
}

/// A pinhole camera. Its frame follows the OpenCV convention: x right, y down, z along the view.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraSpec {
    pub name: String,
    pub mount: CameraMount,
    /// The camera frame in the mount's frame.
    pub pose: Isometry3<f64>,
    /// Vertical field of view (rad).
    pub fov_y: f64,
    /// Clipping range (m).
    pub near: f64,
    pub far: f64,
}

impl CameraSpec {
    /// A world-fixed camera at `eye` looking at `target`, image up as close to world +z as possible.
    pub fn looking_at(name: &str, eye: Point3<f64>, target: Point3<f64>, fov_y: f64) -> CameraSpec {
        let forward = (target - eye).normalize();
        let up = if forward.cross(&Vector3::z()).norm() < 1e-6 {
            Vector3::x()
        } else {
            Vector3::z()
        };
        let right = forward.cross(&up).normalize();
        let down = forward.cross(&right);
        let rotation = nalgebra::Rotation3::from_basis_unchecked(&[right, down, forward]);
        CameraSpec {
            name: name.to_string(),
            mount: CameraMount::World,
            pose: Isometry3::from_parts(
                eye.into(),
                nalgebra::UnitQuaternion::from_rotation_matrix(&rotation),
            ),
            fov_y,
            near: 0.01,
            far: 10.0,
        }
    }
}

/// Where the Franka Panda stands and how it starts.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotPlacement {
    /// The pose of `panda_link0` in the world.
    pub base_pose: Isometry3<f64>,
    /// Arm joints 1..7 (rad) before the first step.
    pub arm_joints: [f64; 7],
    /// Finger travel per finger (m, 0..0.04) before the first step.
    pub finger_opening: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BodyKind {
    /// Never moves (tables, walls, bases).
    Fixed,
    /// Moved by physics.
    Dynamic,
    /// Moved only by the engine's user, pushes dynamic bodies without being pushed back.
    Kinematic,
}

/// A rigid body: one or more shapes (a compound) at a pose.
#[derive(Debug, Clone)]
pub struct Body {
    /// Unique within the scene; success conditions and experts refer to bodies by name.
    pub name: String,
    pub kind: BodyKind,
    pub pose: Isometry3<f64>,
    pub shapes: Vec<Shape>,
    /// Total mass (kg) of a dynamic body, spread over its shapes by volume. Ignored for others.
    pub mass: f64,
    /// Coulomb friction coefficient.
    pub friction: f64,
    pub restitution: f64,
    /// Linear RGBA in 0..=1, for rendering.
    pub color: [f32; 4],
    pub material: Material,
    /// Whether the gripper's `attach` grasp may hold it (RLBench's registered graspables).
    pub graspable: bool,
    /// Whether it collides at all; RLBench's non-respondable shapes (e.g. put_rubbish_in_bin's
    /// tomatoes) are seen but pass through everything.
    pub collides: bool,
    /// Solver substeps per physics step this body needs while it touches others, where more than
    /// the world's (0: the world's). rapier runs the body's whole contact group at that count, so
    /// a light body pushed by a heavy one (sweep_to_dustpan's dirt) costs more only while pushed.
    pub min_solver_iterations: usize,
    /// Whether it is drawn into the main light's shadow map. It always receives shadows.
    pub casts_shadow: bool,
}

/// A shape placed in its body's frame.
#[derive(Debug, Clone)]
pub struct Shape {
    pub geometry: Geometry,
    pub local_pose: Isometry3<f64>,
}

/// Primitive and mesh geometry. Cylinders and capsules stand along their local z axis.
#[derive(Debug, Clone)]
pub enum Geometry {
    Cuboid {
        half_extents: Vector3<f64>,
    },
    Sphere {
        radius: f64,
    },
    Cylinder {
        radius: f64,
        half_height: f64,
    },
    Capsule {
        radius: f64,
        half_height: f64,
    },
    /// The convex hull of the points.
    ConvexHull {
        points: Vec<Point3<f64>>,
    },
    /// A triangle mesh; only for fixed or kinematic bodies (trimeshes have no volume).
    TriMesh {
        vertices: Vec<Point3<f64>>,
        triangles: Vec<[u32; 3]>,
    },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObjectJointKind {
    Revolute,
    Prismatic,
}

/// A one-DoF joint between two bodies of the scene. `parent` may be fixed; `child` is dynamic.
#[derive(Debug, Clone)]
pub struct ObjectJoint {
    pub name: String,
    pub kind: ObjectJointKind,
    pub parent: String,
    pub child: String,
    /// The joint frame (origin on the hinge or slide line) in the parent body's frame. The child
    /// body's declared `pose` is its pose at joint position 0.
    pub frame_in_parent: Isometry3<f64>,
    /// Unit axis in the joint frame.
    pub axis: Vector3<f64>,
    /// Position limits (rad or m).
    pub limits: [f64; 2],
    /// Position at the start of the episode (rad or m).
    pub initial_position: f64,
    /// Viscous damping (N*m*s/rad or N*s/m).
    pub damping: f64,
    /// Dry friction (N*m or N); with a `socket`, only while the plug is engaged.
    pub friction: f64,
    /// A plug in its socket: the joint's friction and a detent act only near the lower limit.
    pub socket: Option<Socket>,
}

/// A prismatic plug's fit in its socket: over the first `engaged_travel` from the lower limit (the
/// prongs' length) the joint's dry friction applies, and over the first `detent_travel` a detent
/// spring pulls the plug back to the lower limit with up to `detent_force`; farther out the plug
/// slides freely (gravity drops a released plug back in).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Socket {
    pub engaged_travel: f64,
    pub detent_travel: f64,
    /// Force needed to pull the plug past the detent (N), on top of friction.
    pub detent_force: f64,
}

/// A volume that detects bodies overlapping it, like RLBench's proximity sensors.
#[derive(Debug, Clone)]
pub struct Sensor {
    pub name: String,
    pub volume: SensorVolume,
    /// Pose of the volume's centre, in the frame of `attached_to` (or the world when `None`).
    pub pose: Isometry3<f64>,
    /// A body the sensor moves with.
    pub attached_to: Option<String>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SensorVolume {
    Box {
        half_extents: Vector3<f64>,
    },
    /// Along the sensor's local z.
    Cylinder {
        radius: f64,
        half_height: f64,
    },
}

impl Shape {
    /// A cuboid of full size `size` (m) centred at `centre` in the body frame.
    pub fn cuboid(size: [f64; 3], centre: [f64; 3]) -> Shape {
        Shape {
            geometry: Geometry::Cuboid {
                half_extents: Vector3::new(size[0] / 2.0, size[1] / 2.0, size[2] / 2.0),
            },
            local_pose: Isometry3::translation(centre[0], centre[1], centre[2]),
        }
    }

    pub fn at(geometry: Geometry, centre: [f64; 3]) -> Shape {
        Shape {
            geometry,
            local_pose: Isometry3::translation(centre[0], centre[1], centre[2]),
        }
    }
}

impl Body {
    /// A single-cuboid body, the commonest case.
    pub fn cuboid(
        name: &str,
        kind: BodyKind,
        pose: Isometry3<f64>,
        half_extents: Vector3<f64>,
    ) -> Body {
        Body {
            name: name.to_string(),
            kind,
            pose,
            shapes: vec![Shape {
                geometry: Geometry::Cuboid { half_extents },
                local_pose: Isometry3::identity(),
            }],
            mass: 0.1,
            friction: 0.5,
            restitution: 0.0,
            color: [0.6, 0.6, 0.6, 1.0],
            material: Material::Plastic,
            graspable: false,
            collides: true,
            min_solver_iterations: 0,
            casts_shadow: true,
        }
    }

    /// A fixed body made of several shapes (a compound), in the body's frame at `pose`.
    pub fn compound(name: &str, kind: BodyKind, pose: Isometry3<f64>, shapes: Vec<Shape>) -> Body {
        Body {
            shapes,
            ..Body::cuboid(name, kind, pose, Vector3::new(0.01, 0.01, 0.01))
        }
    }

    /// Drawn and shadowed by others, but left out of the shadow map.
    pub fn casting_no_shadow(mut self) -> Body {
        self.casts_shadow = false;
        self
    }

    /// Seen by the cameras, ignored by physics.
    pub fn without_collisions(mut self) -> Body {
        self.collides = false;
        self
    }

    pub fn with_mass(mut self, mass: f64) -> Body {
        self.mass = mass;
        self
    }

    pub fn with_friction(mut self, friction: f64) -> Body {
        self.friction = friction;
        self
    }

    pub fn with_color(mut self, color: [f32; 4]) -> Body {
        self.color = color;
        self
    }

    pub fn with_material(mut self, material: Material) -> Body {
        self.material = material;
        self
    }

    pub fn graspable(mut self) -> Body {
        self.graspable = true;
        self
    }

    /// At least `n` solver substeps per physics step while it touches others.
    pub fn with_min_solver_iterations(mut self, n: usize) -> Body {
        self.min_solver_iterations = n;
        self
    }
}
