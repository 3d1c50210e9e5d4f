//! MinD's integration tests: the model (`model`) and its agreement across devices (`device`),
//! in one test binary.

mod device;
mod model;
