//! The end-to-end tests: each module drives the real `harness` binary (`e2e::harness_bin`) through
//! one command or concern. One test binary instead of one per file: one link, and libtest's
//! threads keep both cores busy across modules.

mod compare_cli;
mod cross_cpu;
mod export_cli;
mod faults_cli;
mod mind_cli;
mod readme;
mod record_cli;
mod remote_cli;
mod review_defects;
mod robot_cli;
mod robustness_cli;
mod run_cli;
mod schedulers;
mod serve_load;
mod train_cli;
mod train_stages;
mod urdf_cli;
