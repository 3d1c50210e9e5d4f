//! The simulation world: rapier physics with the Panda, action modes, grasping and world queries.
//!
//! - [`world`]: builds a rapier world from a [`tasks::Scene`], steps it, checks its health, answers
//!   [`tasks::WorldView`] queries and hashes its state;
//! - [`robot`]: the Panda as one multibody with motors, a finger coupling and gravity compensation;
//! - [`control`]: joint and finger targets moved smoothly at the physics rate;
//! - [`actions`]: the five action modes and the sanitising rule;
//! - [`grasp`]: RLBench's attach grasp;
//! - `marks` and `sockets`: wipeable marks and plugs in sockets, updated every physics step;
//! - [`config`]: rates, solver, contacts, gains.

pub mod actions;
mod build;
pub mod config;
pub mod control;
pub mod convert;
pub mod grasp;
mod marks;
mod queries;
pub mod robot;
pub mod scenes;
mod sockets;
pub mod world;

pub use actions::StepReport;
pub use config::{GraspMode, SimConfig};
pub use world::{SimError, World};
