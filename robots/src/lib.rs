//! Robot descriptions, URDF loading, forward kinematics, Jacobians and inverse kinematics.
//!
//! - [`panda`]: the project's own Franka Panda (URDF under `assets/franka_panda/`);
//! - [`urdf`]: any URDF (with STL / OBJ / COLLADA meshes) into a [`RobotModel`];
//! - [`kinematics`]: poses of every link, serial chains and their geometric Jacobian;
//! - [`ik`]: damped-least-squares IK with limits, null-space pull and seeded restarts;
//! - [`action`]: the action modes, what one command vector to the arm and gripper means (here,
//!   the lowest crate, because tasks declare theirs and policies produce them).
//!
//! Everything here is `f64` and engine-free; the simulator converts to its own types.

pub mod action;
pub mod error;
pub mod ik;
pub mod kinematics;
pub mod mesh;
pub mod model;
pub mod panda;
pub mod path;
pub mod pose;
pub mod random;
pub mod urdf;

pub use action::ActionMode;
pub use error::{KinematicsError, UrdfError};
pub use ik::{IkError, IkOptions, IkSolution};
pub use kinematics::{link_poses, SerialChain};
pub use model::*;
pub use panda::Panda;
pub use urdf::{load_urdf_file, load_urdf_str, LoadOptions};
