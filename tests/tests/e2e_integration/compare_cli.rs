//! `harness compare` on constructed runs: identical runs pass; five seeds flipped pass -> fail on a
//! task are flagged with McNemar's exact one-sided p = 1/32 and listed; a 10% FPS drop under a 20%
//! tolerance passes and a 30% drop does not; unpaired runs use Fisher; mismatched tasks or seeds
//! are refused with exit 2.

use std::path::{Path, PathBuf};

use e2e::{harness, stderr, stdout};
use results::EpisodeRecord;

fn base_run(dir: &Path, seed: &str) -> PathBuf {
    let out = dir.join(format!("base-{seed}"));
    let output = harness(&[
        "--task",
        "close_box",
        "--trials",
        "10",
        "--seed",
        seed,
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    out
}

/// A copy of `run` with its episodes changed by `edit`.
fn variant(run: &Path, name: &str, edit: impl Fn(&mut Vec<EpisodeRecord>)) -> PathBuf {
    let (mut records, _) = results::episodes_csv::read(&run.join("episodes.csv")).unwrap();
    records.sort_by_key(|r| r.key());
    edit(&mut records);
    let out = run.parent().unwrap().join(name);
    std::fs::create_dir_all(&out).unwrap();
    results::episodes_csv::write_all(&out.join("episodes.csv"), &records).unwrap();
    out
}

fn compare(base: &Path, current: &Path, extra: &[&str]) -> (Option<i32>, String, String) {
    let mut args = vec!["compare", base.to_str().unwrap(), current.to_str().unwrap()];
    args.extend_from_slice(extra);
    let output = harness(&args);
    (output.status.code(), stdout(&output), stderr(&output))
}

#[test]
fn compare_flags_real_regressions_and_not_noise() {
    let tmp = tempfile::tempdir().unwrap();
    let base = base_run(tmp.path(), "0");
    let all_pass = variant(&base, "all-pass", |rs| {
        rs.iter_mut().for_each(|r| r.success_once = true)
    });

    let (code, out, err) = compare(&all_pass, &all_pass, &["--json"]);
    assert_eq!(code, Some(0), "{err}");
    let report: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(report["regression"], false);
    assert_eq!(report["tasks"][0]["test"], "mcnemar");

    let flipped = variant(&all_pass, "five-flipped", |rs| {
        rs.iter_mut().take(5).for_each(|r| r.success_once = false)
    });
    let (code, out, _) = compare(&all_pass, &flipped, &["--json"]);
    assert_eq!(code, Some(1), "a regression exits 1");
    let report: serde_json::Value = serde_json::from_str(&out).unwrap();
    let task = &report["tasks"][0];
    assert!(
        (task["p_value"].as_f64().unwrap() - 0.03125).abs() < 1e-12,
        "{task}"
    );
    assert_eq!(task["pass_to_fail"].as_array().unwrap().len(), 5);
    assert_eq!(task["verdict"], "regression");
    let four = variant(&all_pass, "four-flipped", |rs| {
        rs.iter_mut().take(4).for_each(|r| r.success_once = false)
    });
    assert_eq!(
        compare(&all_pass, &four, &[]).0,
        Some(0),
        "p = 0.0625 is not flagged"
    );
    let (_, table, _) = compare(&all_pass, &flipped, &["--markdown"]);
    assert!(
        table.contains("| close_box |")
            && table.contains("regression (success)")
            && table.contains("REGRESSION"),
        "{table}"
    );

    let scale_fps = |factor: f64| {
        move |rs: &mut Vec<EpisodeRecord>| rs.iter_mut().for_each(|r| r.control_hz *= factor)
    };
    let slower10 = variant(&all_pass, "fps-90", scale_fps(0.9));
    let slower30 = variant(&all_pass, "fps-70", scale_fps(0.7));
    assert_eq!(
        compare(&all_pass, &slower10, &["--fps-tolerance", "0.2"]).0,
        Some(0)
    );
    let (code, out, _) = compare(&all_pass, &slower30, &["--fps-tolerance", "0.2", "--json"]);
    assert_eq!(code, Some(1));
    assert!(out.contains("\"speed_regression\": true"), "{out}");
    // A slower policy (20 -> 30 ms per action) is a speed regression too, and the table shows it.
    let timed = |ms: f64| {
        move |rs: &mut Vec<EpisodeRecord>| rs.iter_mut().for_each(|r| r.policy_ms_per_step = ms)
    };
    let (base20, slow30) = (
        variant(&all_pass, "policy-20ms", timed(20.0)),
        variant(&all_pass, "policy-30ms", timed(30.0)),
    );
    let (code, table, _) = compare(&base20, &slow30, &["--fps-tolerance", "0.2"]);
    assert_eq!(code, Some(1), "{table}");
    assert!(
        table.contains("20.0 -> 30.0") && table.contains("regression (speed)"),
        "{table}"
    );

    // Another base seed: no pairs, so Fisher.
    let other = base_run(tmp.path(), "7");
    // Two real runs' speeds differ with the load of the tests beside them; speed is checked above.
    let (code, out, err) = compare(&base, &other, &["--json", "--fps-tolerance", "10"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(out.contains("\"test\": \"fisher\""), "{out}");

    // Mismatched tasks, or seeds that half overlap: refused.
    let renamed = variant(&base, "renamed", |rs| {
        rs.iter_mut()
            .for_each(|r| r.task = "close_laptop_lid".into())
    });
    let (code, _, err) = compare(&base, &renamed, &[]);
    assert_eq!(code, Some(2));
    assert!(err.contains("different tasks"), "{err}");
    let half = variant(&base, "half", |rs| {
        rs.iter_mut().take(3).for_each(|r| r.seed ^= 1)
    });
    let (code, _, err) = compare(&base, &half, &[]);
    assert_eq!(code, Some(2));
    assert!(err.contains("share 7 of their seeds"), "{err}");
}

#[test]
fn nightly_reruns_a_baseline_and_writes_the_comparison_and_bmf() {
    let tmp = tempfile::tempdir().unwrap();
    let baseline = tmp.path().join("expert.json");
    let b = baseline.to_str().unwrap();
    let first = tmp.path().join("first");
    let output = harness(&[
        "nightly",
        "--update",
        "--suite",
        "close_box",
        "--trials",
        "5",
        "--appearance",
        "legacy",
        "--baseline",
        b,
        "--out",
        first.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&baseline).unwrap()).unwrap();
    assert_eq!(file["format"], "harness-baseline/1");
    assert_eq!(file["episodes"].as_array().unwrap().len(), 5);
    assert_eq!(file["config"]["appearance"], "legacy", "--appearance kept");
    assert!(
        file["made_on"]["cpu_model"].is_string(),
        "{}",
        file["made_on"]
    );
    assert!(
        file["made_on"]["adapter"].is_null(),
        "the expert renders nothing: {}",
        file["made_on"]
    );

    let night = tmp.path().join("night");
    // Outcomes only: the speed check's verdict is tested on fixed figures above, and two
    // 5-episode runs on a shared CI machine can differ in speed by more than 20%.
    let output = harness(&[
        "nightly",
        "--suite",
        "close_box",
        "--fps-tolerance",
        "10",
        "--baseline",
        b,
        "--out",
        night.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(
        stdout(&output).contains("no regression"),
        "{}",
        stdout(&output)
    );
    let comparison: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(night.join("comparison.json")).unwrap())
            .unwrap();
    assert_eq!(
        comparison["tasks"][0]["test"], "mcnemar",
        "same seeds: paired"
    );
    assert_eq!(
        comparison["notes"],
        serde_json::json!([]),
        "same machine, nothing rendered"
    );
    let bmf: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(night.join("bmf.json")).unwrap()).unwrap();
    let rate = &bmf["close_box"]["success_rate"];
    assert!(rate["lower_value"].as_f64().unwrap() <= rate["value"].as_f64().unwrap());
    assert!(bmf["close_box"]["fps"]["value"].as_f64().unwrap() > 0.0);

    let output = harness(&[
        "nightly",
        "--suite",
        "real",
        "--baseline",
        b,
        "--out",
        tmp.path().join("x").to_str().unwrap(),
    ]);
    assert_eq!(output.status.code(), Some(2));
    assert!(
        stderr(&output).contains("has no episodes of"),
        "{}",
        stderr(&output)
    );
}

#[test]
fn the_committed_expert_baseline_reads_and_covers_every_task() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../results/baselines/expert.json"
    );
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    assert_eq!(file["format"], "harness-baseline/1");
    assert_eq!(file["config"]["tasks"].as_array().unwrap().len(), 10);
    assert_eq!(file["episodes"].as_array().unwrap().len(), 275);
}

#[test]
fn the_committed_mind_baseline_is_of_the_shipped_checkpoint() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../results/baselines/mind-tiny.json"
    );
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    assert_eq!(file["format"], "harness-baseline/1");
    assert_eq!(file["config"]["policy"], "mind");
    assert_eq!(
        file["config"]["appearance"], "legacy",
        "the shipped MinD was trained on the legacy look"
    );
    assert!(
        file["config"]["checkpoint"].is_null(),
        "the shipped checkpoint, no path"
    );
    assert_eq!(file["config"]["tasks"].as_array().unwrap().len(), 10);
    // Nightly refuses a baseline whose weights are not the shipped ones; this keeps the two in
    // step when the checkpoint is retrained.
    let shipped = mind::model::Mind::checkpoint_hash(&mind::model::shipped_checkpoint()).unwrap();
    assert_eq!(file["config"]["checkpoint_hash"], shipped.as_str());
    let episodes = file["episodes"].as_array().unwrap();
    assert_eq!(episodes.len(), 275);
    assert!(episodes
        .iter()
        .all(|e| e["checkpoint_hash"] == shipped.as_str()));
    // What nightly's notes compare against: MinD reads images, so the adapter is recorded.
    assert!(
        file["made_on"]["adapter"]["name"].is_string(),
        "{}",
        file["made_on"]
    );
}

#[test]
fn nightly_refuses_a_mind_baseline_of_other_weights() {
    use mind::{config::MindConfig, model::Mind};
    let tmp = tempfile::tempdir().unwrap();
    let checkpoint = tmp.path().join("ckpt");
    let save = |seed| {
        let config = MindConfig::preset("tiny", policy::ActionMode::EePose).unwrap();
        Mind::random_init(config, seed)
            .unwrap()
            .save(&checkpoint)
            .unwrap();
    };
    save(1);
    let baseline = tmp.path().join("mind.json");
    let b = baseline.to_str().unwrap();
    let first = tmp.path().join("first");
    let update = [
        "nightly",
        "--update",
        "--policy",
        "mind",
        "--checkpoint",
        checkpoint.to_str().unwrap(),
        "--suite",
        "close_box",
        "--trials",
        "2",
        "--baseline",
        b,
        "--out",
        first.to_str().unwrap(),
    ];
    let output = harness(&update);
    assert!(output.status.success(), "{}", stderr(&output));
    // Other weights in the same folder: not a regression to measure but a different policy.
    save(2);
    let output = harness(&[
        "nightly",
        "--suite",
        "close_box",
        "--baseline",
        b,
        "--out",
        tmp.path().join("night").to_str().unwrap(),
    ]);
    assert_eq!(output.status.code(), Some(2));
    let err = stderr(&output);
    assert!(
        err.contains("was made with MinD weights") && err.contains("--update"),
        "{err}"
    );
    assert!(!tmp.path().join("night").exists(), "refused before running");
}
