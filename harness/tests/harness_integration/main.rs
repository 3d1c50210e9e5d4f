//! The engine's integration tests (world, renderer, tasks' experts and baselines), one module per
//! concern in one test binary.

mod appearance;
mod common;
mod contacts;
mod random_actions;
mod real_world;
mod render;
mod sim_world;
mod task_baselines;
mod task_experts;
