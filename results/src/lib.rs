//! Episode records, CSV / JSON / MCAP writers, statistics and run comparison; committed baselines
//! live under `results/baselines/`.
//!
//! Empty for now: records and writers arrive with [F] (#7), MCAP with [G] (#8), comparison with
//! [K] (#12). See the README's architecture section.
