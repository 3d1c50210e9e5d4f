//! `harness robot ...` and the top-level CLI, through the real binary.

use e2e::{harness, harness_bin, stderr, stdout};
use serde_json::Value;

const READY: &str =
    "0,-0.7853981633974483,0,-2.356194490192345,0,1.5707963267948966,0.7853981633974483";

fn json(args: &[&str]) -> Value {
    let output = harness(args);
    assert!(
        output.status.success(),
        "harness {args:?} failed: {}",
        stderr(&output)
    );
    serde_json::from_str(&stdout(&output)).expect("valid JSON on stdout")
}

fn position(v: &Value) -> [f64; 3] {
    let p = v["position"].as_array().unwrap();
    [0, 1, 2].map(|i| p[i].as_f64().unwrap())
}

#[test]
fn help_lists_the_subcommands_and_the_run_options() {
    let output = harness(&["--help"]);
    assert!(output.status.success());
    let text = stdout(&output);
    for needle in ["run", "robot", "--task"] {
        assert!(text.contains(needle), "--help lacks {needle}:\n{text}");
    }
    let robot = stdout(&harness(&["robot", "--help"]));
    for needle in ["info", "fk", "ik"] {
        assert!(
            robot.contains(needle),
            "robot --help lacks {needle}:\n{robot}"
        );
    }
    for sub in [
        &["robot", "fk", "--help"][..],
        &["robot", "ik", "--help"],
        &["robot", "info", "--help"],
    ] {
        let output = harness(sub);
        assert!(output.status.success(), "{sub:?}");
        assert!(stdout(&output).contains("--urdf"), "{sub:?} lacks --urdf");
    }
}

#[test]
fn fk_of_the_built_in_panda_matches_franka() {
    let tcp = json(&["robot", "fk", "--joints", READY, "--json"]);
    assert_eq!(tcp["frame"], "panda_hand_tcp");
    let want = [0.30689, 0.0, 0.48688];
    for (got, want) in position(&tcp).iter().zip(want) {
        assert!((got - want).abs() < 1e-5, "tcp {:?}", position(&tcp));
    }
    let flange = json(&[
        "robot", "fk", "--joints", READY, "--frame", "flange", "--json",
    ]);
    for (got, want) in position(&flange).iter().zip([0.30689, 0.0, 0.59028]) {
        assert!((got - want).abs() < 1e-5, "flange {:?}", position(&flange));
    }
    let zero = json(&[
        "robot",
        "fk",
        "--joints",
        "0,0,0,0,0,0,0",
        "--frame",
        "panda_link8",
        "--json",
    ]);
    for (got, want) in position(&zero).iter().zip([0.088, 0.0, 0.926]) {
        assert!(
            (got - want).abs() < 1e-5,
            "flange at zero {:?}",
            position(&zero)
        );
    }
    let text = stdout(&harness(&["robot", "fk", "--joints", READY]));
    assert!(
        text.contains("position (m): 0.306891 0.000000 0.486882"),
        "{text}"
    );
}

#[test]
fn ik_round_trips_through_fk() {
    let q = "0.3,-0.2,0.1,-2.0,0.2,1.9,0.5";
    let pose = json(&["robot", "fk", "--joints", q, "--json"]);
    let p = position(&pose);
    let quat: Vec<String> = pose["quaternion_wxyz"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.to_string())
        .collect();
    let target = format!("{},{},{},{}", p[0], p[1], p[2], quat.join(","));
    let solution = json(&["robot", "ik", "--pose", &target, "--json"]);
    assert_eq!(solution["converged"], true);
    assert!(solution["position_error_m"].as_f64().unwrap() <= 1e-4);
    let joints: Vec<String> = solution["joints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|j| j["value"].to_string())
        .collect();
    let reached = json(&["robot", "fk", "--joints", &joints.join(","), "--json"]);
    for (a, b) in position(&reached).iter().zip(p) {
        assert!((a - b).abs() < 2e-4);
    }
}

#[test]
fn unreachable_ik_fails_with_the_residual_and_exit_code_1() {
    let output = harness(&["robot", "ik", "--pose", "3,0,0.5,1,0,0,0"]);
    assert_eq!(output.status.code(), Some(1));
    let message = stderr(&output);
    assert!(
        message.contains("unreachable") && message.contains("mm"),
        "{message}"
    );
    assert!(!message.contains("panicked"));
    let output = harness(&["robot", "ik", "--pose", "3,0,0.5,1,0,0,0", "--json"]);
    assert_eq!(output.status.code(), Some(1));
    let report: Value = serde_json::from_str(&stdout(&output)).unwrap();
    assert_eq!(report["converged"], false);
    assert!(report["position_error_m"].as_f64().unwrap() > 1.0);
}

#[test]
fn bad_arguments_name_the_input_and_exit_2() {
    let cases: &[(&[&str], &str)] = &[
        (
            &["robot", "fk", "--joints", "1,2"],
            "--joints takes 7 values",
        ),
        (
            &["robot", "fk", "--joints", "0,0,0,nan,0,0,0"],
            "panda_joint4",
        ),
        (
            &["robot", "fk", "--joints", READY, "--frame", "elbow"],
            "no frame 'elbow'",
        ),
        (&["robot", "ik", "--pose", "0.4,0,0.3"], "--pose takes 7"),
        (
            &["robot", "ik", "--pose", "0.4,0,0.3,0,0,0,0"],
            "non-zero quaternion",
        ),
        (
            &[
                "robot",
                "ik",
                "--pose",
                "0.4,0,0.3,0,1,0,0",
                "--start-joints",
                "0,0",
            ],
            "--start-joints takes 7",
        ),
        (
            &["robot", "info", "--urdf", "/nonexistent/robot.urdf"],
            "/nonexistent/robot.urdf",
        ),
        (&["robot", "fk", "--joints", "a,b"], "invalid value"),
        (&["--task"], "--task"),
        (&["--task", "make_coffee"], "unknown task 'make_coffee'"),
    ];
    for (args, needle) in cases {
        let output = harness(args);
        assert_eq!(
            output.status.code(),
            Some(2),
            "harness {args:?}: {}",
            stderr(&output)
        );
        let message = stderr(&output);
        assert!(
            message.contains(needle),
            "harness {args:?}: {message:?} lacks {needle:?}"
        );
        assert!(
            !message.contains("panicked"),
            "harness {args:?} panicked: {message}"
        );
    }
}

#[test]
fn info_lists_links_joints_limits_and_collision_shapes() {
    let text = stdout(&harness(&["robot", "info"]));
    for needle in [
        "8 DoF",
        "panda_joint4",
        "-3.0718",
        "mimic 1 * panda_finger_joint1",
        "capsule r=0.0600 l=0.2830",
        "box 0.0175x0.0152x0.0185",
    ] {
        assert!(text.contains(needle), "info lacks {needle:?}:\n{text}");
    }
    let info = json(&["robot", "info", "--json"]);
    assert_eq!(info["dof"].as_array().unwrap().len(), 8);
    assert_eq!(info["links"].as_array().unwrap().len(), 13);
}

#[test]
fn bench_sim_reports_rates_with_their_settings() {
    let report = json(&[
        "bench",
        "sim",
        "--repeats",
        "1",
        "--seconds",
        "0.5",
        "--json",
    ]);
    let results = report["results"].as_array().unwrap();
    assert_eq!(results.len(), 2);
    for r in results {
        assert!(r["physics_steps_per_s"]["median"].as_f64().unwrap() > 0.0);
        assert!(r["control_steps_per_s"]["median"].as_f64().unwrap() > 0.0);
        assert!(r["physics_dt_s"].as_f64().unwrap() > 0.0);
        assert!(r["substeps_per_control_step"].as_u64().unwrap() >= 1);
    }
    assert_eq!(results[0]["substeps_per_control_step"], 25);
    assert_eq!(results[0]["solver_iterations"], 1);
    let output = harness(&["bench", "sim", "--repeats", "0"]);
    assert_eq!(output.status.code(), Some(2));
    // --solver-iterations adds the anchor setting at each count.
    let report = json(&[
        "bench",
        "sim",
        "--repeats",
        "1",
        "--seconds",
        "0.2",
        "--solver-iterations",
        "2,3",
        "--json",
    ]);
    let results = report["results"].as_array().unwrap();
    assert_eq!(results.len(), 4);
    assert_eq!(results[2]["solver_iterations"], 2);
    assert_eq!(results[3]["solver_iterations"], 3);
    assert_eq!(results[3]["physics_dt_s"], results[0]["physics_dt_s"]);
    let output = harness(&["bench", "sim", "--solver-iterations", "0"]);
    assert_eq!(output.status.code(), Some(2));
}

#[test]
fn bench_sweep_times_whole_runs_in_their_own_processes() {
    let tmp = tempfile::tempdir().unwrap();
    let report = json(&[
        "bench",
        "sweep",
        "--modes",
        "expert,record",
        "--task",
        "close_box",
        "--trials",
        "2",
        "--workers",
        "2",
        "--out",
        tmp.path().join("sweeps").to_str().unwrap(),
        "--json",
    ]);
    let results = report["results"].as_array().unwrap();
    assert_eq!(results.len(), 2);
    for r in results {
        assert_eq!(r["episodes"], 2);
        assert_eq!(r["successes"], 2, "the expert solves close_box: {r}");
        assert!(r["wall_s"].as_f64().unwrap() > 0.0);
        assert!(r["peak_rss_mib"].as_f64().unwrap() > 1.0, "{r}");
    }
    assert_eq!(results[1]["mode"], "record");
    // The recording sweep wrote its MCAP files: it really rendered and recorded.
    let recorded = std::fs::read_dir(tmp.path().join("sweeps/record-0/episodes"))
        .unwrap()
        .filter(|e| e.as_ref().unwrap().path().extension() == Some("mcap".as_ref()))
        .count();
    assert_eq!(recorded, 2);
    // A run that fails is an error quoting the run's own message.
    let output = harness(&["bench", "sweep", "--modes", "expert", "--task", "nope"]);
    assert_eq!(output.status.code(), Some(1));
    assert!(
        stderr(&output).contains("unknown task 'nope'"),
        "{}",
        stderr(&output)
    );
}

#[test]
fn doctor_names_the_adapter_and_times_a_render() {
    let output = harness(&["doctor", "--json"]);
    if !output.status.success() {
        // No adapter here: the message must say what to install, and CI (which has Mesa) must not.
        assert!(
            std::env::var("HARNESS_RENDER_BACKENDS").is_err(),
            "doctor failed on CI: {}",
            stderr(&output)
        );
        assert!(
            stderr(&output).contains("mesa-vulkan-drivers"),
            "{}",
            stderr(&output)
        );
        return;
    }
    let report: Value = serde_json::from_str(&stdout(&output)).unwrap();
    assert!(!report["adapter"]["name"].as_str().unwrap().is_empty());
    assert!(report["render_ms_median_of_20"].as_f64().unwrap() > 0.0);
    assert!(
        report["image"].as_str().unwrap().starts_with("ok"),
        "{report}"
    );
}

#[test]
fn doctor_says_whether_software_renders_are_the_same_on_every_cpu() {
    let report = |setting: Option<(&str, &str)>| -> Option<Value> {
        let mut command = std::process::Command::new(harness_bin());
        command
            .args(["doctor", "--json"])
            .env_remove("RUST_LOG")
            .env_remove("GALLIUM_OVERRIDE_CPU_CAPS")
            .env_remove("GALLIUM_NOSSE");
        if let Some((name, value)) = setting {
            command.env(name, value);
        }
        let output = command.output().unwrap();
        output
            .status
            .success()
            .then(|| serde_json::from_str(&stdout(&output)).unwrap())
    };
    let Some(default) = report(None) else {
        // No adapter here; doctor_names_the_adapter... checks the message (and that CI has one).
        assert!(std::env::var("HARNESS_RENDER_BACKENDS").is_err());
        return;
    };
    if default["adapter"]["device_type"] != "Cpu" {
        assert!(default["portable_across_cpus"].is_null(), "{default}");
        return;
    }
    assert_eq!(default["portable_across_cpus"], false, "{default}");
    // What Mesa reads: "sse4.1" and GALLIUM_NOSSE=1 cap it (the adapter reports 128-bit
    // vectors), "avx" and GALLIUM_NOSSE=no do not (256 bits on an AVX2 CPU).
    for (name, value, portable) in [
        ("GALLIUM_OVERRIDE_CPU_CAPS", "sse4.1", true),
        ("GALLIUM_OVERRIDE_CPU_CAPS", "avx", false),
        ("GALLIUM_NOSSE", "1", true),
        ("GALLIUM_NOSSE", "no", false),
    ] {
        let got = report(Some((name, value))).unwrap();
        assert_eq!(
            got["portable_across_cpus"], portable,
            "{name}={value}: {got}"
        );
    }
}

#[test]
fn render_writes_rgb_depth_and_segmentation_pngs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("renders");
    let output = harness(&[
        "render",
        "--scene",
        "anchor",
        "--camera",
        "all",
        "--size",
        "96",
        "--out",
        out.to_str().unwrap(),
    ]);
    if !output.status.success() && std::env::var("HARNESS_RENDER_BACKENDS").is_err() {
        return; // no adapter on this machine; doctor_names_the_adapter... checks the message
    }
    assert!(output.status.success(), "{}", stderr(&output));
    for camera in ["front", "wrist"] {
        for kind in ["rgb", "depth", "segmentation"] {
            let path = out.join(format!("{camera}_{kind}.png"));
            assert!(
                path.metadata().map(|m| m.len() > 100).unwrap_or(false),
                "{} missing",
                path.display()
            );
        }
    }
    let meta: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("scene.json")).unwrap()).unwrap();
    assert_eq!(meta["segmentation_ids"]["64"], "table");
    assert_eq!(meta["cameras"][0]["intrinsics"]["width"], 96);
    let bad = harness(&[
        "render",
        "--camera",
        "ceiling",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(stderr(&bad).contains("front, wrist"), "{}", stderr(&bad));
}

#[test]
fn bench_render_reports_renders_per_second() {
    let output = harness(&[
        "bench",
        "render",
        "--repeats",
        "1",
        "--seconds",
        "0.2",
        "--json",
    ]);
    if !output.status.success() && std::env::var("HARNESS_RENDER_BACKENDS").is_err() {
        return;
    }
    assert!(output.status.success(), "{}", stderr(&output));
    let report: Value = serde_json::from_str(&stdout(&output)).unwrap();
    for key in [
        "front_rgb_renders_per_s",
        "front_and_wrist_renders_per_s",
        "control_steps_with_render_per_s",
    ] {
        assert!(
            report[key]["median"].as_f64().unwrap() > 1.0,
            "{key}: {report}"
        );
    }
}
