//! The benchmark tasks: scene descriptions, seeded randomisation, instructions, success conditions
//! over a world view, and scripted experts.
//!
//! Today this crate holds the two contracts between tasks and the engine: [`scene`], what a task
//! declares (bodies, articulated joints, sensor volumes, the robot's placement), and [`view`], what a
//! task may ask of the running world. The task interface and the seven RLBench tasks arrive with
//! issue [D] (#5), the three real-world Franka tasks with [E] (#6).

pub mod scene;
pub mod view;

pub use scene::*;
pub use view::WorldView;
