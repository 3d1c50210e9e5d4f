//! Episode records, the `episodes.csv` they are appended to, statistics for success rates and the
//! run summary.
//!
//! - [`record`]: one finished episode ([`EpisodeRecord`]) and its key;
//! - [`episodes_csv`]: appending, reading back (a cut-short last line tolerated) and rewriting;
//! - [`stats`]: Wilson score intervals, mean and standard deviation, medians;
//! - [`compare`]: two runs compared per task with verdicts;
//! - [`paired`]: exact McNemar and Fisher tests and Holm's correction, for comparing runs;
//! - [`robustness`]: a policy's runs under perturbations against its unperturbed run;
//! - [`summary`]: per task and overall rates, intervals, per-run means, speed medians;
//! - [`latents`]: a policy's features per planning call, one safetensors file per episode;
//! - [`mcap_log`]: one episode as an MCAP file for Foxglove; [`mcap_read`]: the bounded reader
//!   `harness replay` reads it back with.

pub mod compare;
pub mod episodes_csv;
pub mod latents;
pub mod mcap_log;
pub mod mcap_read;
mod mcap_schemas;
pub mod paired;
pub mod png;
pub mod record;
pub mod robustness;
pub mod stats;
pub mod summary;

pub use record::{EpisodeKey, EpisodeRecord, Status};
pub use summary::{Summary, SummaryRow};
