//! `harness run` end to end: the default command, identical results for any worker count and for
//! shards merged, a run killed with SIGKILL and resumed, and clear errors for bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use e2e::{harness, harness_bin, run_ok, stderr};
use results::EpisodeRecord;

/// The records of a run folder in key order, without their timing columns.
fn outcomes(dir: &Path) -> Vec<EpisodeRecord> {
    let (mut records, truncated) = results::episodes_csv::read(&dir.join("episodes.csv")).unwrap();
    assert!(!truncated, "{}: a cut-short line", dir.display());
    records.sort_by_key(|r| r.key());
    records.iter().map(|r| r.without_timing()).collect()
}

fn path(dir: &tempfile::TempDir, name: &str) -> PathBuf {
    dir.path().join(name)
}

#[test]
fn the_default_command_runs_25_trials_and_prints_a_table() {
    let tmp = tempfile::tempdir().unwrap();
    let out = path(&tmp, "run");
    let table = run_ok(&["--task", "close_box", "--out", out.to_str().unwrap()]);
    assert!(table.contains("close_box"), "{table}");
    assert!(table.contains("overall"), "{table}");
    assert!(table.contains("95% CI"), "{table}");
    for file in ["episodes.csv", "summary.json", "summary.csv", "run.json"] {
        assert!(out.join(file).is_file(), "{file} missing");
    }
    let records = outcomes(&out);
    assert_eq!(records.len(), 25);
    assert!(records
        .iter()
        .all(|r| r.policy == "expert" && r.action_mode == "ee_pose"));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let overall = &summary["rows"][1];
    assert_eq!(overall["task"], "overall");
    assert_eq!(overall["n"], 25);
    let rate = overall["rate"].as_f64().unwrap();
    let (lo, hi) = (
        overall["ci95_low"].as_f64().unwrap(),
        overall["ci95_high"].as_f64().unwrap(),
    );
    assert!(lo <= rate && rate <= hi && rate >= 0.96, "{overall}");
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(run["config"]["trials"], 25);
    assert!(run["git_commit"].as_str().unwrap().len() >= 7);
    assert!(run["machine"]["cpus"].as_u64().unwrap() >= 1);
}

const SMALL: [&str; 8] = [
    "--task",
    "close_box",
    "--task",
    "unplug_charger",
    "--trials",
    "3",
    "--runs",
    "2",
];

fn small_run(out: &Path, extra: &[&str]) {
    let mut args: Vec<&str> = SMALL.to_vec();
    args.extend(["--out", out.to_str().unwrap()]);
    args.extend(extra);
    run_ok(&args);
}

#[test]
fn worker_counts_and_shards_give_the_same_results() {
    let tmp = tempfile::tempdir().unwrap();
    let one = path(&tmp, "one");
    let two = path(&tmp, "two");
    small_run(&one, &["--workers", "1"]);
    small_run(&two, &["--workers", "2"]);
    let reference = outcomes(&one);
    assert_eq!(reference.len(), 12);
    assert_eq!(reference, outcomes(&two), "--workers 1 and 2 differ");

    let shards: Vec<PathBuf> = (0..3).map(|i| path(&tmp, &format!("shard{i}"))).collect();
    for (i, dir) in shards.iter().enumerate() {
        small_run(dir, &["--shard", &format!("{i}/3")]);
        assert_eq!(outcomes(dir).len(), 4);
    }
    let merged = path(&tmp, "merged");
    let mut args = vec!["merge"];
    args.extend(shards.iter().map(|d| d.to_str().unwrap()));
    args.extend(["--out", merged.to_str().unwrap()]);
    run_ok(&args);
    assert_eq!(reference, outcomes(&merged), "merged shards differ");

    // Two shards are not the whole run; a different run does not merge.
    let out = harness(&[
        "merge",
        shards[0].to_str().unwrap(),
        shards[1].to_str().unwrap(),
        "--out",
        path(&tmp, "partial").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("planned episodes are in none"),
        "{}",
        stderr(&out)
    );
    let other = path(&tmp, "other");
    run_ok(&[
        "--task",
        "close_box",
        "--trials",
        "2",
        "--seed",
        "7",
        "--out",
        other.to_str().unwrap(),
    ]);
    let out = harness(&[
        "merge",
        one.to_str().unwrap(),
        other.to_str().unwrap(),
        "--out",
        path(&tmp, "mixed").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("different runs"), "{}", stderr(&out));
}

fn data_lines(csv: &Path) -> usize {
    std::fs::read_to_string(csv)
        .map(|t| t.lines().count().saturating_sub(1))
        .unwrap_or(0)
}

#[test]
fn a_run_killed_mid_way_resumes_without_losing_or_repeating_episodes() {
    let tmp = tempfile::tempdir().unwrap();
    let args = |out: &Path| -> Vec<String> {
        [
            "--task",
            "wipe_whiteboard",
            "--trials",
            "5",
            "--workers",
            "1",
            "--out",
            out.to_str().unwrap(),
        ]
        .iter()
        .map(|s| s.to_string())
        .collect()
    };
    let whole = path(&tmp, "whole");
    run_ok(&args(&whole).iter().map(String::as_str).collect::<Vec<_>>());

    let killed = path(&tmp, "killed");
    let mut child = Command::new(harness_bin())
        .args(args(&killed))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let csv = killed.join("episodes.csv");
    let deadline = Instant::now() + Duration::from_secs(120);
    while data_lines(&csv) < 2 {
        assert!(Instant::now() < deadline, "no episode finished in 120 s");
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before it could be killed"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let before = outcomes(&killed);
    assert!(
        (2..5).contains(&before.len()),
        "killed after {} episodes",
        before.len()
    );

    let resumed = run_ok(&["--resume", killed.to_str().unwrap()]);
    assert!(resumed.contains("wipe_whiteboard"), "{resumed}");
    let after = outcomes(&killed);
    assert_eq!(after.len(), 5, "lost or repeated episodes");
    for r in &before {
        assert!(after.contains(r), "a finished episode changed on resume");
    }
    assert_eq!(
        after,
        outcomes(&whole),
        "resumed run differs from an uninterrupted one"
    );

    // Resuming a finished run runs nothing and changes nothing.
    run_ok(&["--resume", killed.to_str().unwrap()]);
    assert_eq!(outcomes(&killed), after);
}

#[test]
fn bad_input_is_a_clear_error_with_a_non_zero_exit() {
    let tmp = tempfile::tempdir().unwrap();
    let out = path(&tmp, "out");
    let o = out.to_str().unwrap();
    let file_not_dir = path(&tmp, "a_file");
    std::fs::write(&file_not_dir, "x").unwrap();
    let bad_config = path(&tmp, "bad.toml");
    std::fs::write(&bad_config, "trials = \"many\"\n").unwrap();
    let unknown_key = path(&tmp, "unknown.toml");
    std::fs::write(&unknown_key, "trails = 3\n").unwrap();
    let nowhere = path(&tmp, "nowhere");
    let nowhere_s = nowhere.to_str().unwrap();
    let foreign = path(&tmp, "foreign");
    std::fs::create_dir_all(&foreign).unwrap();
    std::fs::write(foreign.join("run.json"), "{\"hello\": 1}").unwrap();
    let cases: Vec<(Vec<&str>, i32, &str)> = vec![
        (
            vec!["--task", "open_fridge", "--out", o],
            2,
            "unknown task 'open_fridge'",
        ),
        (
            vec!["--task", "close_box", "--policy", "gpt", "--out", o],
            2,
            "unknown policy 'gpt'",
        ),
        (
            // Without --checkpoint MinD runs the shipped tiny weights; another preset needs
            // --random-init.
            vec![
                "--task",
                "close_box",
                "--policy",
                "mind",
                "--mind-config",
                "small",
                "--out",
                o,
            ],
            2,
            "goes with --random-init",
        ),
        (
            vec![
                "--task",
                "close_box",
                "--policy",
                "mind",
                "--checkpoint",
                nowhere_s,
                "--out",
                o,
            ],
            2,
            "config.json",
        ),
        (
            vec![
                "--task",
                "close_box",
                "--policy",
                "zero",
                "--random-init",
                "--out",
                o,
            ],
            2,
            "only --policy mind takes it",
        ),
        (
            vec![
                "--task",
                "close_box",
                "--policy",
                "mind",
                "--random-init",
                "--mind-config",
                "huge",
                "--out",
                o,
            ],
            2,
            "--mind-config 'huge'",
        ),
        (
            vec![
                "--task",
                "close_box",
                "--policy",
                "mind",
                "--random-init",
                "--intervention",
                "dream-harder",
                "--out",
                o,
            ],
            2,
            "unknown intervention",
        ),
        (
            vec!["--task", "close_box", "--policy", "remote", "--out", o],
            2,
            "--policy-url",
        ),
        (
            vec!["--task", "close_box", "--shard", "3/3", "--out", o],
            2,
            "--shard '3/3'",
        ),
        (
            vec!["--task", "close_box", "--shard", "x", "--out", o],
            2,
            "--shard 'x'",
        ),
        (
            vec![
                "--task",
                "close_box",
                "--out",
                file_not_dir.to_str().unwrap(),
            ],
            2,
            "--out",
        ),
        (
            vec!["--resume", foreign.to_str().unwrap()],
            2,
            "is not a harness run folder",
        ),
        (
            vec!["--resume", nowhere.to_str().unwrap()],
            2,
            "is not a harness run folder",
        ),
        (
            vec![
                "--task",
                "close_box",
                "--config",
                bad_config.to_str().unwrap(),
                "--out",
                o,
            ],
            2,
            "trials",
        ),
        (
            vec!["--config", unknown_key.to_str().unwrap(), "--out", o],
            2,
            "trails",
        ),
        (
            vec![
                "--task",
                "close_box",
                "--action-mode",
                "joint_velocity",
                "--out",
                o,
            ],
            2,
            "the scripted expert acts in ee_pose or ee_delta",
        ),
        (
            vec!["--task", "close_box", "--cameras", "top", "--out", o],
            2,
            "no camera 'top'",
        ),
        (
            vec!["--task", "close_box", "--variation", "7", "--out", o],
            2,
            "no variation '7'",
        ),
        (
            vec!["--task", "close_box", "--trials", "0", "--out", o],
            2,
            "--trials",
        ),
        (vec!["--out", o], 2, "no task given"),
    ];
    for (args, code, message) in cases {
        let output = harness(&args);
        let err = stderr(&output);
        assert_eq!(output.status.code(), Some(code), "harness {args:?}: {err}");
        assert!(
            err.contains(message),
            "harness {args:?}: expected '{message}' in: {err}"
        );
        assert!(
            !err.contains("panicked"),
            "harness {args:?} panicked: {err}"
        );
    }
    assert!(
        !out.join("episodes.csv").exists(),
        "a failed start wrote results"
    );
}

#[test]
fn a_config_file_sets_the_run_and_the_command_line_wins() {
    let tmp = tempfile::tempdir().unwrap();
    let config = path(&tmp, "run.toml");
    std::fs::write(
        &config,
        "tasks = [\"close_box\"]\ntrials = 4\nseed = 3\ncameras = \"none\"\n",
    )
    .unwrap();
    let out = path(&tmp, "out");
    run_ok(&[
        "--config",
        config.to_str().unwrap(),
        "--trials",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    let records = outcomes(&out);
    assert_eq!(records.len(), 2, "--trials on the command line wins");
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(run["config"]["seed"], 3);
    assert_eq!(run["config"]["cameras"], serde_json::json!([]));
}

/// An output that cannot be written is its own failure (exit 3, naming the path), not bad input.
#[cfg(target_os = "linux")]
#[test]
fn an_unwritable_out_is_an_io_failure_with_exit_3() {
    // Nothing, root included, can create a folder under /proc.
    let output = harness(&[
        "--task",
        "close_box",
        "--out",
        "/proc/harness-no-such-dir/run",
    ]);
    let err = stderr(&output);
    assert_eq!(output.status.code(), Some(3), "{err}");
    assert!(err.contains("/proc/harness-no-such-dir/run"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn perturbed_runs_record_their_factors_and_keep_the_experts_outcomes() {
    let tmp = tempfile::tempdir().unwrap();
    let (plain, perturbed) = (path(&tmp, "plain"), path(&tmp, "perturbed"));
    small_run(&plain, &[]);
    small_run(
        &perturbed,
        &["--perturb", "distractors,light_direction=0.5"],
    );
    let (a, b) = (outcomes(&plain), outcomes(&perturbed));
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.perturbation, "");
        assert_eq!(y.perturbation, "light_direction=0.5,distractors=1");
        assert_eq!(
            (x.seed, x.success_once, x.steps),
            (y.seed, y.success_once, y.steps)
        );
    }
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(perturbed.join("run.json")).unwrap())
            .unwrap();
    assert_eq!(
        run["config"]["perturb"],
        "light_direction=0.5,distractors=1"
    );
    assert_eq!(run["config"]["appearance"], "rlbench");
    let bad = harness(&["--task", "close_box", "--perturb", "fog"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(
        stderr(&bad).contains("unknown factor 'fog'"),
        "{}",
        stderr(&bad)
    );
}
