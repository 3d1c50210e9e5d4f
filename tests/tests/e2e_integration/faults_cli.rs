//! Faults during a run, injected for real: the disk filling up (a file-size limit, `ulimit -f`,
//! which fails writes with EFBIG as a full disk fails them with ENOSPC) and SIGTERM or SIGINT.
//! Each stops the run with its stated exit code and a message naming what happened, leaves
//! `episodes.csv` readable with every finished episode, and `--resume` then completes the run
//! with exactly the episodes of an uninterrupted one.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use e2e::{harness_bin, run_ok, stderr};
use results::EpisodeRecord;

/// A run of many short episodes: the zero policy for a few steps, no cameras.
const RUN: [&str; 12] = [
    "--task",
    "close_box",
    "--policy",
    "zero",
    "--max-steps",
    "4",
    "--cameras",
    "none",
    "--workers",
    "2",
    "--seed",
    "3",
];

fn run_args<'a>(trials: &'a str, out: &'a Path) -> Vec<&'a str> {
    let mut args = RUN.to_vec();
    args.extend(["--trials", trials, "--out", out.to_str().unwrap()]);
    args
}

fn records(dir: &Path) -> (Vec<EpisodeRecord>, bool) {
    let (mut records, truncated) =
        results::episodes_csv::read(&dir.join("episodes.csv")).expect("episodes.csv reads");
    records.sort_by_key(|r| r.key());
    (records, truncated)
}

fn without_timing(records: &[EpisodeRecord]) -> Vec<EpisodeRecord> {
    records.iter().map(EpisodeRecord::without_timing).collect()
}

fn resume(dir: &Path) -> String {
    run_ok(&["--resume", dir.to_str().unwrap()])
}

#[test]
fn a_full_disk_stops_the_run_with_the_io_code_and_resume_finishes_it() {
    let tmp = tempfile::tempdir().unwrap();
    let reference = tmp.path().join("reference");
    run_ok(&run_args("30", &reference));
    let (want, _) = records(&reference);
    assert_eq!(want.len(), 30);

    // 2 KiB per file: run.json (under 1 KiB) fits, episodes.csv (about 190 bytes a row) fills
    // up after a few rows.
    let full = tmp.path().join("full");
    let mut command = format!("ulimit -f 2; exec '{}'", harness_bin().display());
    for arg in run_args("30", &full) {
        command.push_str(&format!(" '{arg}'"));
    }
    let output = Command::new("bash")
        .args(["-c", &command])
        .output()
        .unwrap();
    let err = stderr(&output);
    assert_eq!(output.status.code(), Some(3), "the I/O exit code: {err}");
    let csv = full.join("episodes.csv");
    assert!(
        err.contains(&csv.display().to_string()),
        "the message names the file: {err}"
    );
    assert!(err.contains("--resume"), "and says how to go on: {err}");
    let (kept, _) = records(&full);
    assert!(
        !kept.is_empty() && kept.len() < 30,
        "{} episodes kept",
        kept.len()
    );
    let size = std::fs::metadata(&csv).unwrap().len();
    assert!(size <= 2 * 1024, "the limit held: {size} bytes");
    let by_key: std::collections::HashMap<_, _> = want.iter().map(|r| (r.key(), r)).collect();
    for r in &kept {
        assert_eq!(
            r.without_timing(),
            by_key[&r.key()].without_timing(),
            "a kept row is whole"
        );
    }

    // Space is back: --resume finishes the run.
    resume(&full);
    let (got, truncated) = records(&full);
    assert!(!truncated);
    assert_eq!(without_timing(&got), without_timing(&want));
}

/// Starts a run, waits until `episodes.csv` has at least `rows` episodes, sends `signal`, and
/// returns the exit code and stderr.
fn interrupt(out: &Path, signal: &str, rows: usize) -> (Option<i32>, String) {
    let child = Command::new(harness_bin())
        .args(run_args("400", out))
        .env_remove("RUST_LOG")
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let output = signal_when(child, signal, Duration::from_secs(120), || {
        std::fs::read_to_string(out.join("episodes.csv"))
            .map(|t| t.lines().count())
            .unwrap_or(0)
            > rows
    });
    (output.status.code(), stderr(&output))
}

/// Sends `signal` to `child` once `ready` holds (failing if it does not within `limit`, or if
/// the child ends first), then waits for the child to end.
pub(crate) fn signal_when(
    mut child: std::process::Child,
    signal: &str,
    limit: Duration,
    ready: impl Fn() -> bool,
) -> std::process::Output {
    let began = Instant::now();
    while !ready() {
        assert!(began.elapsed() < limit, "the child never got going");
        assert!(
            child.try_wait().unwrap().is_none(),
            "the child ended before the signal"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let sent = Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    child.wait_with_output().unwrap()
}

#[test]
fn sigterm_and_sigint_stop_the_run_cleanly_and_resume_finishes_it() {
    let tmp = tempfile::tempdir().unwrap();
    let reference = tmp.path().join("reference");
    run_ok(&run_args("400", &reference));
    let (want, _) = records(&reference);
    for (signal, code) in [("TERM", 143), ("INT", 130)] {
        let out = tmp.path().join(signal);
        let (status, err) = interrupt(&out, signal, 5);
        assert_eq!(status, Some(code), "SIG{signal}: {err}");
        assert!(
            err.contains(&format!("SIG{signal} stopped the run")),
            "{err}"
        );
        assert!(err.contains("--resume"), "{err}");
        let (kept, truncated) = records(&out);
        assert!(!truncated, "every row written whole");
        assert!(kept.len() >= 5 && kept.len() < 400, "{} rows", kept.len());
        assert!(
            !out.join("summary.json").exists(),
            "an unfinished run has no summary"
        );
        resume(&out);
        let (got, _) = records(&out);
        assert_eq!(without_timing(&got), without_timing(&want), "SIG{signal}");
    }
}

#[test]
fn sigint_stops_a_collection_with_every_finished_demonstration_listed_and_no_partial_folder() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("demos");
    let child = Command::new(harness_bin())
        .args(["collect", "--task", "close_box", "--episodes", "200"])
        .args(["--cameras", "front", "--image-size", "32", "--out"])
        .arg(&out)
        .env_remove("RUST_LOG")
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let listed = |out: &Path| -> Vec<String> {
        std::fs::read_to_string(out.join("manifest.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .map_or(Vec::new(), |m| {
                m["episodes"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|e| e["dir"].as_str().unwrap().to_string())
                    .collect()
            })
    };
    let output = signal_when(child, "INT", Duration::from_secs(180), || {
        listed(&out).len() >= 2
    });
    let err = stderr(&output);
    assert_eq!(output.status.code(), Some(130), "{err}");
    assert!(
        err.contains("SIGINT stopped the collection")
            && err.contains("; the one running was abandoned and its folder removed"),
        "{err}"
    );
    let listed = listed(&out);
    assert!(listed.len() >= 2 && listed.len() < 200, "{listed:?}");
    let mut folders: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap())
        .filter(|e| e.path().is_dir())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    folders.sort();
    assert_eq!(folders, listed, "a folder the manifest does not list");
    for dir in &listed {
        assert!(out.join(dir).join("episode.json").exists(), "{dir}");
    }
}
