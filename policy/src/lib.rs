//! The policy interface (observation, action) and the policies: MinD, expert, remote, baselines.
//!
//! Empty for now: the interface arrives with the evaluation loop ([F], #7), MinD with [H] (#9) and
//! remote policies with [J] (#11). See the README's architecture section.
