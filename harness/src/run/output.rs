//! A run's folder: `run.json` (settings, versions, machine), `episodes.csv`, `summary.json`,
//! `summary.csv`; and what `--resume` and `merge` check before they touch one.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::config::{RunConfig, Shard};
use crate::failure::Failure;

/// Marks a folder's `run.json` as this harness's.
pub const FORMAT: &str = "harness-run/1";

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunFile {
    pub format: String,
    pub config: RunConfig,
    pub shard: Option<Shard>,
    /// Workers of the last invocation (results do not depend on it).
    pub workers: usize,
    pub started_utc: String,
    pub versions: Versions,
    pub git_commit: String,
    /// The renderer's adapter, when the run rendered.
    pub adapter: Option<Adapter>,
    pub machine: Machine,
    /// For a merged run: the folders it was merged from.
    #[serde(default)]
    pub merged_from: Vec<PathBuf>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Versions {
    pub harness: String,
    pub rapier3d: String,
    pub wgpu: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Adapter {
    pub name: String,
    pub backend: String,
    pub device_type: String,
    pub driver: String,
    /// For a software adapter: whether its code is the same on every x86-64 CPU (Mesa's CPU
    /// features capped; `harness doctor` says how), so its images do not depend on the CPU
    /// model. Absent for a GPU and in runs written before it was recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub portable_across_cpus: Option<bool>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Machine {
    pub os: String,
    pub arch: String,
    pub cpus: usize,
    pub cpu_model: String,
    pub memory_gib: f64,
    pub hostname: String,
}

/// The pinned versions of the engine's fast-moving dependencies (checked against Cargo.lock by a test).
pub const RAPIER_VERSION: &str = "0.36.1";
pub const WGPU_VERSION: &str = "30.0.2";

pub fn versions() -> Versions {
    Versions {
        harness: env!("CARGO_PKG_VERSION").to_string(),
        rapier3d: RAPIER_VERSION.to_string(),
        wgpu: WGPU_VERSION.to_string(),
    }
}

pub fn git_commit() -> String {
    env!("HARNESS_GIT_COMMIT").to_string()
}

pub fn machine() -> Machine {
    let read = |p: &str| std::fs::read_to_string(p).unwrap_or_default();
    let cpuinfo = read("/proc/cpuinfo");
    let cpu_model = cpuinfo
        .lines()
        .find(|l| l.starts_with("model name"))
        .and_then(|l| l.split_once(':'))
        .map(|(_, v)| v.trim().to_string())
        .unwrap_or_else(|| "unknown".to_string());
    let memory_gib = read("/proc/meminfo")
        .lines()
        .find(|l| l.starts_with("MemTotal:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|kb| kb.parse::<f64>().ok())
        .map_or(0.0, |kb| kb / (1024.0 * 1024.0));
    Machine {
        os: std::env::consts::OS.to_string(),
        arch: std::env::consts::ARCH.to_string(),
        cpus: std::thread::available_parallelism().map_or(1, |n| n.get()),
        cpu_model,
        memory_gib: (memory_gib * 10.0).round() / 10.0,
        hostname: read("/proc/sys/kernel/hostname").trim().to_string(),
    }
}

/// Now as `YYYYMMDDTHHMMSSZ` (for folder names) and as RFC 3339.
pub fn utc_now() -> (String, String) {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let (days, rest) = (secs / 86_400, secs % 86_400);
    let (h, m, s) = (rest / 3600, rest % 3600 / 60, rest % 60);
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let mo = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + if mo <= 2 { 1 } else { 0 };
    (
        format!("{y:04}{mo:02}{d:02}T{h:02}{m:02}{s:02}Z"),
        format!("{y:04}-{mo:02}-{d:02}T{h:02}:{m:02}:{s:02}Z"),
    )
}

/// `runs/<utc-time>-<tasks>-<policy>/`.
pub fn default_out(config: &RunConfig, task_args: &[String]) -> PathBuf {
    let tasks =
        if task_args.len() == 1 && ["all", "rlbench", "real"].contains(&task_args[0].as_str()) {
            task_args[0].clone()
        } else if config.tasks.len() <= 3 {
            config.tasks.join("+")
        } else {
            format!("{}-tasks", config.tasks.len())
        };
    PathBuf::from("runs").join(format!("{}-{tasks}-{}", utc_now().0, config.policy.name()))
}

/// Creates a fresh run folder; one that already holds a run is refused.
pub fn create(dir: &Path) -> Result<(), Failure> {
    if dir.join("run.json").exists() || dir.join("episodes.csv").exists() {
        return Err(Failure::Input(format!(
            "--out {} already holds a run; finish it with --resume {} or choose another --out",
            dir.display(),
            dir.display()
        )));
    }
    if dir.exists() && !dir.is_dir() {
        return Err(Failure::Input(format!(
            "--out {}: cannot create it: it is a file, not a folder",
            dir.display()
        )));
    }
    std::fs::create_dir_all(dir)
        .map_err(|e| Failure::Io(format!("--out {}: cannot create it: {e}", dir.display())))?;
    // Fail now, not after the first episode, if nothing can be written there.
    let probe = dir.join(".write-test");
    std::fs::write(&probe, b"")
        .map_err(|e| Failure::Io(format!("--out {}: cannot write there: {e}", dir.display())))?;
    let _ = std::fs::remove_file(probe);
    Ok(())
}

/// Reads a run folder's `run.json`; a folder that is not a harness run is an input error.
pub fn load(dir: &Path) -> Result<RunFile, Failure> {
    let path = dir.join("run.json");
    let text = std::fs::read_to_string(&path).map_err(|e| {
        Failure::Input(format!(
            "{} is not a harness run folder: cannot read {}: {e}",
            dir.display(),
            path.display()
        ))
    })?;
    let file: RunFile = serde_json::from_str(&text).map_err(|e| {
        Failure::Input(format!(
            "{} is not a harness run folder: {} does not describe a run ({e})",
            dir.display(),
            path.display()
        ))
    })?;
    if file.format != FORMAT {
        return Err(Failure::Input(format!(
            "{}: run.json has format '{}', this harness writes '{FORMAT}'",
            dir.display(),
            file.format
        )));
    }
    file.config
        .check()
        .map_err(|e| Failure::Input(format!("{}: {e}", path.display())))?;
    Ok(file)
}

pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), Failure> {
    let text = serde_json::to_string_pretty(value).expect("serialisable");
    // Write then rename, so a kill never leaves half a file.
    let tmp = path.with_extension("json.tmp");
    std::fs::write(&tmp, text + "\n")
        .and_then(|_| std::fs::rename(&tmp, path))
        .map_err(|e| Failure::io(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recorded_versions_are_the_locked_ones() {
        let lock = include_str!("../../../Cargo.lock");
        for (name, version) in [("rapier3d", RAPIER_VERSION), ("wgpu", WGPU_VERSION)] {
            let entry = format!("name = \"{name}\"\nversion = \"{version}\"");
            assert!(
                lock.contains(&entry),
                "Cargo.lock does not lock {name} {version}"
            );
        }
    }

    #[test]
    fn utc_times_are_well_formed() {
        let (compact, rfc) = utc_now();
        assert_eq!(compact.len(), 16, "{compact}");
        assert!(
            rfc.starts_with("20") && rfc.ends_with('Z') && rfc.len() == 20,
            "{rfc}"
        );
    }
}
