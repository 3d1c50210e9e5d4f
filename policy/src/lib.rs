//! The policy interface (observation, action) and the policies: MinD, expert, remote, baselines.
//!
//! Today: [`action`], the action modes every policy and the engine agree on. Observations and the
//! policy trait arrive with the evaluation loop ([F], #7), MinD with [H] (#9), remote policies with
//! [J] (#11).

pub mod action;

pub use action::ActionMode;
