//! Mutation fuzzing of every decoder of outside input (URDF and meshes, run configs, run folders,
//! the remote-policy protocol on both sides, checkpoints, recordings, datasets, option parsers).
//!
//! - [`mutate`]: a case's input, a pure function of (campaign seed, case number);
//! - [`drive`]: runs a target's cases and reports panics, hangs, errors that do not name their
//!   input and the memory each case used;
//! - [`alloc`]: the global allocator that refuses an unbounded allocation and counts the peak;
//! - [`targets`]: the decoders, each with valid inputs to mutate.
//!
//! `cargo test -p fuzz-decoders` runs a few thousand cases per target (CI);
//! `scripts/fuzz_campaign.sh` runs the long campaign (a million per target).

pub mod alloc;
pub mod drive;
pub mod mutate;
pub mod targets;

pub use alloc::GuardedAlloc;
pub use drive::{run, Limits, Problem, Report, Target};
