//! The defects a code review found by reading (D1-D15 of `code-review-2026-12-23.md`), each driven
//! through the real binary the way a user meets it.

use e2e::{harness, run_ok, stderr};

fn refused(args: &[&str], says: &str) {
    let output = harness(args);
    assert_eq!(
        output.status.code(),
        Some(2),
        "harness {args:?}: {}",
        stderr(&output)
    );
    assert!(
        stderr(&output).contains(says),
        "harness {args:?} should say {says:?}: {}",
        stderr(&output)
    );
}

/// D1: the expert answers with ee_pose keyframes, so serving it in another mode is refused
/// instead of advertised.
#[test]
fn serve_refuses_the_expert_in_a_mode_it_does_not_answer_in() {
    refused(
        &[
            "serve",
            "--policy",
            "expert",
            "--action-mode",
            "joint_velocity",
            "--port",
            "0",
        ],
        "--action-mode joint_velocity: the expert answers with its plan's ee_pose keyframes only",
    );
}

/// D3: a camera listed twice, or more cameras than the renderer draws, is refused before any
/// episode runs.
#[test]
fn run_refuses_repeated_cameras_and_more_than_eight() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let o = out.to_str().unwrap();
    refused(
        &[
            "--task",
            "close_box",
            "--cameras",
            "front,wrist,front",
            "--out",
            o,
        ],
        "--cameras front,wrist,front: 'front' is listed twice",
    );
    let nine = ["front"; 9].join(",");
    refused(
        &["--task", "close_box", "--cameras", &nine, "--out", o],
        "'front' is listed twice",
    );
    assert!(!out.exists(), "a refused run leaves no folder");
}

/// D4: demonstrations without images need no GPU (a backend with no adapter here stands for a
/// machine without one).
#[test]
fn collect_without_cameras_needs_no_gpu() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("demos");
    let output = std::process::Command::new(e2e::harness_bin())
        .args([
            "collect",
            "--task",
            "close_box",
            "--episodes",
            "1",
            "--cameras",
            "none",
            "--out",
            out.to_str().unwrap(),
        ])
        .env("WGPU_BACKEND", "metal")
        .env_remove("RUST_LOG")
        .output()
        .unwrap();
    assert!(output.status.success(), "{}", stderr(&output));
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["episodes"].as_array().unwrap().len(), 1);
    assert_eq!(manifest["cameras"].as_array().unwrap().len(), 0);
}

/// D8: a scripted policy's rate is below the clock's resolution; the records say NaN (null in
/// JSON) instead of millions of Hz.
#[test]
fn the_experts_policy_rate_is_not_timer_noise() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    run_ok(&[
        "--task",
        "close_box",
        "--policy",
        "expert",
        "--trials",
        "1",
        "--cameras",
        "none",
        "--out",
        out.to_str().unwrap(),
    ]);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let rows = summary["rows"].as_array().expect("summary rows");
    assert!(!rows.is_empty());
    for row in rows {
        let hz = &row["median_policy_hz"];
        assert!(
            hz.is_null() || hz.as_f64().unwrap() <= 1e6,
            "median_policy_hz {hz} in {row}"
        );
    }
    let csv = std::fs::read_to_string(out.join("episodes.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let column = header.iter().position(|h| *h == "policy_hz").unwrap();
    for line in lines {
        let value = line.split(',').nth(column).unwrap();
        let hz: f64 = value.parse().unwrap_or(f64::NAN);
        assert!(!(hz > 1e6), "policy_hz {value}");
    }
}

/// D10: a run refused at preflight (the expert acts in ee_pose or ee_delta only) leaves no empty
/// folder behind.
#[test]
fn a_run_refused_before_its_first_episode_leaves_no_folder() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let output = harness(&[
        "--task",
        "close_box",
        "--policy",
        "expert",
        "--action-mode",
        "joint_velocity",
        "--trials",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(output.status.code(), Some(2), "{}", stderr(&output));
    assert!(!out.exists(), "{} was left behind", out.display());
}

/// D13: `bench policy` times MinD only, so it has no --policy flag that could only be wrong.
#[test]
fn bench_policy_has_no_policy_flag() {
    let help = run_ok(&["bench", "policy", "--help"]);
    assert!(!help.contains("--policy"), "{help}");
}

/// D14: `export --action-mode` checks the name with the one parser every command uses, which
/// lists the modes from the code.
#[test]
fn export_names_the_action_modes_as_every_command_does() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("lerobot");
    refused(
        &[
            "export",
            tmp.path().to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--action-mode",
            "joint_torque",
        ],
        "--action-mode joint_torque: unknown action mode 'joint_torque'; the modes are \
         joint_velocity, joint_position, joint_position_delta, ee_delta, ee_pose",
    );
}

/// D15: `serve --random-init` draws every connection's weights from seed 0, and says so.
#[test]
fn serve_says_which_seed_random_weights_come_from() {
    let help = run_ok(&["serve", "--help"]);
    assert!(help.contains("drawn from seed 0"), "{help}");
}

/// D2: an output that cannot be written exits 3 ("cannot write"), not 2 ("unusable input"), in
/// render, collect, checkpoint export and training.
#[test]
fn write_failures_exit_with_the_io_code() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("a-file");
    std::fs::write(&file, b"").unwrap();
    let under = file.join("out");
    let u = under.to_str().unwrap();
    let io = |args: &[&str]| {
        let output = harness(args);
        assert_eq!(
            output.status.code(),
            Some(3),
            "harness {args:?}: {}",
            stderr(&output)
        );
    };
    io(&["render", "--task", "close_box", "--out", u]);
    io(&[
        "collect",
        "--task",
        "close_box",
        "--episodes",
        "1",
        "--cameras",
        "none",
        "--out",
        u,
    ]);
    let checkpoint = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../policy/checkpoints/mind-tiny"
    );
    io(&["checkpoint", checkpoint, "--export", u]);
    let demos = tmp.path().join("demos");
    run_ok(&[
        "collect",
        "--task",
        "close_box",
        "--episodes",
        "1",
        "--cameras",
        "front",
        "--out",
        demos.to_str().unwrap(),
    ]);
    io(&[
        "train",
        "--data",
        demos.to_str().unwrap(),
        "--out",
        u,
        "--steps",
        "1",
        "--autoencoder-steps",
        "0",
    ]);
}

/// D9: the engine and the MinD library report progress through `tracing`, which a library user
/// (the Python package) or `RUST_LOG=off` silences; the command's own summary stays on stdout.
#[test]
fn the_libraries_progress_goes_through_tracing() {
    let quiet = |args: &[&str]| {
        let output = std::process::Command::new(e2e::harness_bin())
            .args(args)
            .env("RUST_LOG", "off")
            .output()
            .unwrap();
        assert!(output.status.success(), "{}", stderr(&output));
        (e2e::stdout(&output), stderr(&output))
    };
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    let (out, err) = quiet(&[
        "--task",
        "close_box",
        "--policy",
        "expert",
        "--trials",
        "1",
        "--cameras",
        "none",
        "--out",
        run.to_str().unwrap(),
    ]);
    assert!(err.is_empty(), "{err}");
    assert!(out.contains("close_box"), "{out}");
    let demos = tmp.path().join("demos");
    quiet(&[
        "collect",
        "--task",
        "close_box",
        "--episodes",
        "1",
        "--cameras",
        "front",
        "--out",
        demos.to_str().unwrap(),
    ]);
    let (out, err) = quiet(&[
        "train",
        "--data",
        demos.to_str().unwrap(),
        "--out",
        tmp.path().join("ckpt").to_str().unwrap(),
        "--steps",
        "1",
        "--batch",
        "2",
        "--autoencoder-steps",
        "0",
    ]);
    assert!(!err.contains("step 1/1"), "{err}");
    assert!(
        out.contains("trained 0 autoencoder steps and 1 co-training steps"),
        "{out}"
    );
}
