//! MinD (issue #9), in progress: so far the diffusion schedules and the DDIM sampler both of its
//! diffusion models use ([`schedule`]). `--policy mind` is not available until the networks are.

pub mod schedule;
