//! Benchmarks the `harness bench` commands print: the measurements themselves, over the engine
//! (the anchor scene of `../shared/anchors/README.md`, timed the way the PyBullet and MuJoCo
//! anchors are).

pub mod episode;
pub mod networks;
pub mod policy;
pub mod render;
pub mod sim;

use std::time::Instant;

use serde::Serialize;

/// The anchors' joint-target sinusoid, q(t) = Q0 + A sin(2 pi F t + phase): it sweeps the hand
/// through the cubes.
const Q0: [f64; 7] = [0.0, 0.46, 0.0, -2.20, 0.0, 2.62, 0.785];
const QA: [f64; 7] = [0.45, 0.10, 0.10, 0.15, 0.10, 0.10, 0.40];
const QF: [f64; 7] = [0.20, 0.35, 0.30, 0.25, 0.40, 0.35, 0.50];
const QP: [f64; 7] = [
    0.0,
    -std::f64::consts::FRAC_PI_2,
    0.0,
    0.0,
    0.0,
    -std::f64::consts::FRAC_PI_2,
    0.0,
];

pub fn q_target(t: f64) -> [f64; 7] {
    std::array::from_fn(|i| Q0[i] + QA[i] * (2.0 * std::f64::consts::PI * QF[i] * t + QP[i]).sin())
}

#[derive(Debug, Serialize)]
pub struct Spread {
    pub min: f64,
    pub median: f64,
    pub max: f64,
}

impl Spread {
    pub fn of(mut values: Vec<f64>) -> Spread {
        values.sort_by(f64::total_cmp);
        Spread {
            min: values[0],
            median: values[values.len() / 2],
            max: values[values.len() - 1],
        }
    }
}

/// Calls of `work` per wall-clock second over `seconds`.
pub fn timed(seconds: f64, mut work: impl FnMut() -> Result<(), String>) -> Result<f64, String> {
    let started = Instant::now();
    let mut count = 0u64;
    while started.elapsed().as_secs_f64() < seconds {
        work()?;
        count += 1;
    }
    Ok(count as f64 / started.elapsed().as_secs_f64())
}

/// VmHWM from /proc (Linux only).
pub fn peak_rss_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}
