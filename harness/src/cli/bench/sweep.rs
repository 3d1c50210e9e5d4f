//! `harness bench sweep`: whole evaluation sweeps as users run them (`harness run --task all`
//! with N workers), each in its own process so that its wall time and peak RSS are its own. Given
//! other binaries (`--binary`, an older build), every mode runs on each in turn, interleaved, so
//! that before and after come from the same run of the benchmark.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use clap::{Args, ValueEnum};
use serde::Serialize;

use crate::failure::Failure;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SweepMode {
    /// The scripted expert; it reads no images, so nothing is rendered.
    Expert,
    /// The expert recording every episode to MCAP: the cameras rendered every step and written.
    Record,
    /// The shipped MinD checkpoint on the CPU, in the default look: the run's cameras (front and
    /// wrist) rendered every step, the policy's inference on top.
    Mind,
}

impl SweepMode {
    fn run_args(self) -> &'static [&'static str] {
        match self {
            SweepMode::Expert => &["--policy", "expert"],
            SweepMode::Record => &["--policy", "expert", "--record", "mcap"],
            SweepMode::Mind => &["--policy", "mind"],
        }
    }
}

#[derive(Debug, Args)]
pub struct SweepBenchArgs {
    /// What each sweep runs, comma-separated.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "expert,record,mind"
    )]
    pub modes: Vec<SweepMode>,
    /// Tasks, as `harness run --task` takes them.
    #[arg(long, default_value = "all")]
    pub task: String,
    /// Trials per task variation (the paper's protocol: 25).
    #[arg(long, default_value_t = 25)]
    pub trials: usize,
    /// Worker threads of each sweep.
    #[arg(long, default_value_t = 2)]
    pub workers: usize,
    /// Harness binaries to time, in turn for every mode (repeatable) [default: this one]. Give an
    /// older build beside this one to measure a change: `--binary old/harness --binary
    /// target/release/harness`.
    #[arg(long = "binary", value_name = "PATH")]
    pub binaries: Vec<PathBuf>,
    /// Where the sweeps' run folders go (kept, to inspect) [default: a temporary folder, removed].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Serialize)]
pub struct SweepResult {
    pub binary: String,
    pub mode: SweepMode,
    pub workers: usize,
    pub episodes: usize,
    pub successes: usize,
    /// Wall-clock seconds of the whole `harness run` process (start-up and writing included).
    pub wall_s: f64,
    pub episodes_per_hour: f64,
    /// Peak resident memory of the process (its N worker threads share it), MiB.
    pub peak_rss_mib: f64,
    /// `peak_rss_mib / workers`: the memory a worker costs if the process's is spread evenly.
    pub peak_rss_per_worker_mib: f64,
}

/// Runs `binary run ...` to completion, its stderr into `log`: wall seconds and the child's peak
/// RSS (KiB). A failed run is an error that quotes the end of its log.
fn timed_child(binary: &Path, args: &[String], log: &Path) -> Result<(f64, u64), Failure> {
    let stderr = std::fs::File::create(log).map_err(|e| Failure::io(log, e))?;
    let began = Instant::now();
    let mut child = Command::new(binary)
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(stderr)
        .spawn()
        .map_err(|e| Failure::Input(format!("--binary {}: {e}", binary.display())))?;
    let (status, max_rss_kib) = wait_with_rusage(&mut child)
        .map_err(|e| Failure::Negative(format!("waiting for {}: {e}", binary.display())))?;
    let wall = began.elapsed().as_secs_f64();
    if !status {
        let text = std::fs::read_to_string(log).unwrap_or_default();
        let tail: Vec<&str> = text.lines().rev().take(5).collect();
        return Err(Failure::Negative(format!(
            "{} {} failed:\n{}",
            binary.display(),
            args.join(" "),
            tail.into_iter().rev().collect::<Vec<_>>().join("\n")
        )));
    }
    Ok((wall, max_rss_kib))
}

/// Waits for `child`; whether it exited with 0, and its peak RSS in KiB (Linux's `ru_maxrss`).
#[cfg(unix)]
fn wait_with_rusage(child: &mut std::process::Child) -> std::io::Result<(bool, u64)> {
    let pid = child.id() as libc::pid_t;
    let mut status: libc::c_int = 0;
    // SAFETY: rusage is plain data that wait4 fills; pid is our own unwaited child.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let got = unsafe { libc::wait4(pid, &mut status, 0, &mut usage) };
    if got != pid {
        return Err(std::io::Error::last_os_error());
    }
    let ok = libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0;
    Ok((ok, usage.ru_maxrss.max(0) as u64))
}

#[cfg(not(unix))]
fn wait_with_rusage(child: &mut std::process::Child) -> std::io::Result<(bool, u64)> {
    Ok((child.wait()?.success(), 0))
}

pub fn bench_sweep(args: &SweepBenchArgs) -> Result<(), Failure> {
    if args.trials == 0 || args.workers == 0 || args.modes.is_empty() {
        return Err(Failure::Input(
            "--trials and --workers must be at least 1, and --modes must name one".into(),
        ));
    }
    let binaries = if args.binaries.is_empty() {
        vec![std::env::current_exe()
            .map_err(|e| Failure::Negative(format!("cannot find this binary: {e}")))?]
    } else {
        args.binaries.clone()
    };
    let temporary;
    let root = match &args.out {
        Some(dir) => {
            std::fs::create_dir_all(dir).map_err(|e| Failure::io(dir, e))?;
            dir.clone()
        }
        None => {
            temporary = tempfile_dir()?;
            temporary.clone()
        }
    };
    let mut results = Vec::new();
    for &mode in &args.modes {
        for (b, binary) in binaries.iter().enumerate() {
            let out = root.join(format!("{}-{b}", mode_name(mode)));
            let mut run: Vec<String> = ["run", "--task", &args.task]
                .iter()
                .chain(mode.run_args())
                .map(|s| s.to_string())
                .collect();
            run.extend([
                "--trials".to_string(),
                args.trials.to_string(),
                "--workers".to_string(),
                args.workers.to_string(),
                "--out".to_string(),
                out.display().to_string(),
            ]);
            eprintln!("{} {}", binary.display(), run.join(" "));
            let log = root.join(format!("{}-{b}.log", mode_name(mode)));
            let timed = timed_child(binary, &run, &log);
            if timed.is_err() && args.out.is_none() {
                let _ = std::fs::remove_dir_all(&root);
            }
            let (wall, rss_kib) = timed?;
            let records = results::episodes_csv::read_run(&out)
                .map_err(|e| Failure::Negative(format!("{}: {e}", out.display())))?;
            let peak = rss_kib as f64 / 1024.0;
            results.push(SweepResult {
                binary: binary.display().to_string(),
                mode,
                workers: args.workers,
                episodes: records.len(),
                successes: records.iter().filter(|r| r.success_once).count(),
                wall_s: wall,
                episodes_per_hour: records.len() as f64 * 3600.0 / wall,
                peak_rss_mib: peak,
                peak_rss_per_worker_mib: peak / args.workers as f64,
            });
        }
    }
    if args.out.is_none() {
        let _ = std::fs::remove_dir_all(&root);
    }
    if args.json {
        let out = serde_json::json!({ "results": results });
        println!(
            "{}",
            serde_json::to_string_pretty(&out).expect("serialisable")
        );
        return Ok(());
    }
    println!(
        "harness bench sweep: `harness run --task {} --trials {} --workers {}` per mode, one process \
         each (wall clock and peak RSS of that process)",
        args.task, args.trials, args.workers
    );
    println!(
        "{:<8} {:>9} {:>9} {:>12} {:>14} {:>10} {:>12}  binary",
        "mode", "episodes", "success", "wall (s)", "episodes/hour", "peak MiB", "MiB/worker"
    );
    for r in &results {
        println!(
            "{:<8} {:>9} {:>9} {:>12.1} {:>14.0} {:>10.0} {:>12.0}  {}",
            mode_name(r.mode),
            r.episodes,
            r.successes,
            r.wall_s,
            r.episodes_per_hour,
            r.peak_rss_mib,
            r.peak_rss_per_worker_mib,
            r.binary
        );
    }
    Ok(())
}

fn mode_name(mode: SweepMode) -> &'static str {
    match mode {
        SweepMode::Expert => "expert",
        SweepMode::Record => "record",
        SweepMode::Mind => "mind",
    }
}

/// A fresh folder under the system's temporary directory.
fn tempfile_dir() -> Result<PathBuf, Failure> {
    let dir = std::env::temp_dir().join(format!(
        "harness-bench-sweep-{}-{}",
        std::process::id(),
        crate::run::output::utc_now().0
    ));
    std::fs::create_dir_all(&dir).map_err(|e| Failure::io(&dir, e))?;
    Ok(dir)
}
