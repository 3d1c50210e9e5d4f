//! `--policy mind` through the binary: random weights say so everywhere, checkpoints are hashed
//! and reproduce, results do not depend on the worker count, interventions are recorded, and
//! `harness bench policy` reports every stage.

use std::path::Path;

use e2e::{harness, run_ok, stderr};
use mind::config::MindConfig;
use mind::model::Mind;
use policy::ActionMode;
use results::EpisodeRecord;

fn records(dir: &Path) -> Vec<EpisodeRecord> {
    let (mut records, truncated) = results::episodes_csv::read(&dir.join("episodes.csv")).unwrap();
    assert!(!truncated);
    records.sort_by_key(|r| r.key());
    records
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

const MIND: [&str; 10] = [
    "--task",
    "close_box",
    "--policy",
    "mind",
    "--trials",
    "3",
    "--cameras",
    "front",
    "--max-steps",
    "6",
];

#[test]
fn random_weights_run_reproducibly_and_say_so() {
    let tmp = tempfile::tempdir().unwrap();
    let (one, two) = (tmp.path().join("one"), tmp.path().join("two"));
    let table = run_ok(
        &[
            &MIND[..],
            &[
                "--random-init",
                "--workers",
                "1",
                "--out",
                one.to_str().unwrap(),
            ],
        ]
        .concat(),
    );
    assert!(table.contains("policy: mind-tiny (random init)"), "{table}");
    run_ok(
        &[
            &MIND[..],
            &[
                "--random-init",
                "--workers",
                "2",
                "--out",
                two.to_str().unwrap(),
            ],
        ]
        .concat(),
    );
    let (a, b) = (records(&one), records(&two));
    assert_eq!(a.len(), 3);
    let plain = |r: &[EpisodeRecord]| r.iter().map(|e| e.without_timing()).collect::<Vec<_>>();
    assert_eq!(plain(&a), plain(&b), "worker count changes nothing");
    for r in &a {
        assert_eq!(r.policy, "mind-tiny (random init)");
        // Random weights may close the box by chance (keyframes inside the workspace); what
        // matters is that the episode ran, not how it ended.
        assert_ne!(r.status, results::Status::Error, "{}", r.error);
        assert!(
            r.policy_notes.contains("random_init=true"),
            "{}",
            r.policy_notes
        );
        assert!(
            r.policy_notes.contains("lodiff_calls=1 hidiff_calls=1"),
            "{}",
            r.policy_notes
        );
        assert!(
            r.policy_timing.contains("hidiff_ms="),
            "{}",
            r.policy_timing
        );
    }
    let summary = json(&one.join("summary.json"));
    assert_eq!(summary["policies"][0], "mind-tiny (random init)");
    assert_eq!(json(&one.join("run.json"))["config"]["random_init"], "tiny");
}

#[test]
fn a_checkpoint_is_hashed_and_an_intervention_recorded() {
    let tmp = tempfile::tempdir().unwrap();
    let checkpoint = tmp.path().join("ckpt");
    let config = MindConfig::preset("tiny", ActionMode::EePose).unwrap();
    Mind::random_init(config, 5)
        .unwrap()
        .save(&checkpoint)
        .unwrap();
    let ckpt = checkpoint.to_str().unwrap();
    let out = tmp.path().join("run");
    run_ok(
        &[
            &MIND[..],
            &[
                "--checkpoint",
                ckpt,
                "--intervention",
                "mask-latent",
                "--out",
                out.to_str().unwrap(),
            ],
        ]
        .concat(),
    );
    let rs = records(&out);
    let hash = &rs[0].checkpoint_hash;
    assert_eq!(hash.len(), 64, "SHA-256 hex: {hash}");
    assert_eq!(hash, &Mind::checkpoint_hash(&checkpoint).unwrap());
    assert_eq!(
        rs[0].policy, "mind-tiny (random init) [mask-latent]",
        "saved random weights say so"
    );
    assert!(rs[0].policy_notes.contains("intervention=mask-latent"));
    let run = json(&out.join("run.json"));
    assert_eq!(run["config"]["intervention"], "mask-latent");
    // The checkpoint predicts ee_pose actions; asking for another mode is refused up front.
    let output = harness(
        &[
            &MIND[..],
            &[
                "--checkpoint",
                ckpt,
                "--action-mode",
                "ee_delta",
                "--out",
                tmp.path().join("x").to_str().unwrap(),
            ],
        ]
        .concat(),
    );
    assert_eq!(output.status.code(), Some(2), "{}", stderr(&output));
    assert!(
        stderr(&output).contains("--action-mode ee_pose"),
        "{}",
        stderr(&output)
    );
}

#[test]
fn bench_policy_splits_the_stages() {
    let out = run_ok(&[
        "bench", "policy", "--config", "tiny", "--calls", "2", "--warmup", "1", "--json",
    ]);
    let report: serde_json::Value = serde_json::from_str(&out).unwrap();
    let names: Vec<&str> = report["stages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["LoDiff-Visual", "DiffMatcher", "HiDiff-Policy"]);
    for stage in report["stages"].as_array().unwrap() {
        assert!(stage["parameters"].as_u64().unwrap() > 0);
        assert!(stage["median_ms"].as_f64().unwrap() > 0.0);
    }
    assert!(report["full_replan_hz"].as_f64().unwrap() > 0.0);
    assert_eq!(report["random_init"], true);
}

/// A checkpoint folder of random tiny models, `ee_pose/` and `ee_delta/`.
fn random_checkpoint_per_mode(checkpoint: &Path) {
    for (mode, seed) in [(ActionMode::EePose, 1), (ActionMode::EeDelta, 2)] {
        let config = MindConfig::preset("tiny", mode).unwrap();
        Mind::random_init(config, seed)
            .unwrap()
            .save(&checkpoint.join(mode.name()))
            .unwrap();
    }
}

#[test]
fn a_checkpoint_folder_with_one_model_per_mode_covers_both_suites() {
    let tmp = tempfile::tempdir().unwrap();
    let checkpoint = tmp.path().join("ckpt");
    random_checkpoint_per_mode(&checkpoint);
    let out = tmp.path().join("run");
    run_ok(&[
        "--task",
        "close_box",
        "--task",
        "unplug_charger",
        "--policy",
        "mind",
        "--checkpoint",
        checkpoint.to_str().unwrap(),
        "--trials",
        "1",
        "--max-steps",
        "3",
        "--cameras",
        "front",
        "--out",
        out.to_str().unwrap(),
    ]);
    let rs = records(&out);
    let modes: Vec<&str> = rs.iter().map(|r| r.action_mode.as_str()).collect();
    assert_eq!(modes, ["ee_pose", "ee_delta"]);
    assert!(
        rs.iter().all(|r| r.status != results::Status::Error),
        "{:?}",
        rs.iter().map(|r| &r.error).collect::<Vec<_>>()
    );
    assert_eq!(
        rs[0].checkpoint_hash,
        Mind::checkpoint_hash(&checkpoint).unwrap()
    );
    // Neither model acts in joint_velocity: refused before any episode, with the modes named.
    let output = harness(
        &[
            &MIND[..],
            &[
                "--checkpoint",
                checkpoint.to_str().unwrap(),
                "--action-mode",
                "joint_velocity",
                "--out",
                tmp.path().join("x").to_str().unwrap(),
            ],
        ]
        .concat(),
    );
    assert_eq!(output.status.code(), Some(2));
    assert!(
        stderr(&output).contains("ee_delta and ee_pose"),
        "{}",
        stderr(&output)
    );
}

#[test]
fn checkpoint_export_halves_the_weights_and_keeps_the_layout() {
    let tmp = tempfile::tempdir().unwrap();
    let checkpoint = tmp.path().join("ckpt");
    random_checkpoint_per_mode(&checkpoint);
    std::fs::write(checkpoint.join("ee_pose/train_log.csv"), "step\n").unwrap();
    std::fs::write(checkpoint.join("ee_pose/optimizer.bpk"), "state").unwrap();
    let shipped = tmp.path().join("shipped");
    let text = run_ok(&[
        "checkpoint",
        checkpoint.to_str().unwrap(),
        "--export",
        shipped.to_str().unwrap(),
    ]);
    assert!(
        text.contains("2 model(s)") && text.contains("f16"),
        "{text}"
    );
    let size = |p: &Path| {
        std::fs::metadata(p.join("model.safetensors"))
            .unwrap()
            .len() as f64
    };
    for mode in ["ee_pose", "ee_delta"] {
        let ratio = size(&shipped.join(mode)) / size(&checkpoint.join(mode));
        assert!(ratio < 0.56, "{mode}: f16 / f32 = {ratio}");
    }
    assert!(shipped.join("ee_pose/train_log.csv").is_file());
    assert!(
        !shipped.join("ee_pose/optimizer.bpk").exists(),
        "no optimizer state is shipped"
    );
    let models = Mind::load_all(&shipped).unwrap();
    assert_eq!(models.len(), 2);
    // Exporting over a folder that has files is refused, and nothing is overwritten.
    let output = harness(&[
        "checkpoint",
        checkpoint.to_str().unwrap(),
        "--export",
        shipped.to_str().unwrap(),
    ]);
    assert_eq!(output.status.code(), Some(2));
    assert!(stderr(&output).contains("not empty"), "{}", stderr(&output));
    // Not a checkpoint: exit 2 naming the file that is missing.
    let output = harness(&["checkpoint", tmp.path().to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(2));
    assert!(
        stderr(&output).contains("config.json"),
        "{}",
        stderr(&output)
    );
}

#[test]
fn policy_mind_runs_the_shipped_checkpoint_by_default() {
    let shipped = mind::model::shipped_checkpoint();
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    run_ok(
        &[
            &MIND[..],
            &["--record", "latent-frames", "--out", out.to_str().unwrap()],
        ]
        .concat(),
    );
    let rs = records(&out);
    assert_eq!(rs.len(), 3);
    latents_are_recorded_and_analysed(&out, &rs);
    assert_eq!(
        rs[0].checkpoint_hash,
        Mind::checkpoint_hash(&shipped).unwrap()
    );
    assert!(
        rs.iter().all(|r| r.policy == "mind-tiny (shipped)"),
        "{:?}",
        rs[0].policy
    );
    let run = json(&out.join("run.json"));
    assert!(
        run["config"]["checkpoint"].is_null(),
        "no machine path is recorded: {run}"
    );
    // Every shipped model is a trained one, in f16, within the size the repository allows.
    let models = Mind::load_all(&shipped).unwrap();
    let modes: Vec<&str> = models
        .iter()
        .map(|m| m.config.actions.mode.name())
        .collect();
    assert_eq!(modes, ["ee_delta", "ee_pose"]);
    assert!(models
        .iter()
        .all(|m| !m.random_init && m.provenance.starts_with("trained")));
    let bytes: u64 = Mind::checkpoint_dirs(&shipped)
        .unwrap()
        .iter()
        .map(|d| {
            std::fs::metadata(d.join("model.safetensors"))
                .unwrap()
                .len()
        })
        .sum();
    assert!(bytes < 50_000_000, "{bytes} bytes");
}

/// `--record latent-frames`: each episode's file holds one row per HiDiff call of every feature
/// and the decoded frames; `harness risk` plots them (three episodes of one outcome are too few
/// to predict from, which it says) and `harness report` shows the plots inline.
fn latents_are_recorded_and_analysed(out: &Path, rs: &[EpisodeRecord]) {
    for r in rs {
        let (log, meta) = results::latents::read(&out.join(&r.latents)).unwrap();
        assert_eq!(meta["task"], "close_box");
        assert_eq!(meta["seed"], r.seed.to_string());
        assert!(log.calls() >= 1);
        assert_eq!(log.steps[0], 0);
        for name in ["z_t", "lodiff_latent", "state", "latent_step", "frames"] {
            assert!(log.get(name).is_some(), "{name} missing in {}", r.latents);
        }
        let frames = log.get("frames").unwrap();
        assert_eq!(frames.shape[1..], [128, 128, 3], "{:?}", frames.shape);
    }
    let text = run_ok(&["risk", out.to_str().unwrap(), "--resamples", "50"]);
    assert!(text.contains("paper: humans judging"), "{text}");
    let risk = out.join("risk");
    for file in [
        "risk.json",
        "risk.md",
        "pca-z_t-all.png",
        "pca-lodiff_latent-close_box.png",
    ] {
        assert!(risk.join(file).is_file(), "{file} missing: {text}");
    }
    run_ok(&["report", out.to_str().unwrap()]);
    let page = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(page.contains("<h2>Risk analysis</h2>") && page.contains("data:image/png;base64,"));
    let refused = harness(&[
        "--task",
        "close_box",
        "--record",
        "latents",
        "--trials",
        "1",
    ]);
    assert_eq!(refused.status.code(), Some(2), "{}", stderr(&refused));
    assert!(
        stderr(&refused).contains("only mind"),
        "{}",
        stderr(&refused)
    );
}

/// A device this build lacks is refused before any episode runs, naming the cargo feature that
/// brings it (the default build, which the README's test command makes, has no `tch`).
#[test]
fn a_device_not_compiled_in_is_refused_naming_its_feature() {
    let tmp = tempfile::tempdir().unwrap();
    let output = harness(&[
        "--task",
        "close_box",
        "--policy",
        "mind",
        "--random-init",
        "--device",
        "libtorch",
        "--trials",
        "1",
        "--out",
        tmp.path().join("x").to_str().unwrap(),
    ]);
    assert_ne!(output.status.code(), Some(0), "{}", stderr(&output));
    assert!(
        stderr(&output).contains("--device libtorch") && stderr(&output).contains("--features tch"),
        "{}",
        stderr(&output)
    );
    assert!(!tmp.path().join("x").join("episodes.csv").exists());
}
