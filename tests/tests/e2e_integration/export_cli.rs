//! `harness export --format lerobot` through the binary: both layouts, AV1 and PNG frames, each
//! read back by Python's own libraries (pyarrow, pandas, PyAV) when CI provides them
//! (`HARNESS_PYTHON`); bad input; and the round trip of all four through `harness train --data`.

use std::path::Path;

use e2e::{harness, run_ok, stderr};

fn json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

fn lines(path: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// Runs the Python reader on an export; returns what it measured.
fn python_check(dataset: &Path, demos: &Path) -> Option<serde_json::Value> {
    let python = e2e::required_env("HARNESS_PYTHON", "the LeRobot export's Python check")?;
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/python/check_lerobot.py");
    let out = std::process::Command::new(python)
        .args([script, dataset.to_str().unwrap(), demos.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "the Python check of {} failed: {}{}",
        dataset.display(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    eprintln!("{}: {text}", dataset.display());
    Some(serde_json::from_str(text.trim()).unwrap())
}

#[test]
fn exports_read_back_in_python_and_train_after_import() {
    let tmp = tempfile::tempdir().unwrap();
    let demos = tmp.path().join("demos");
    let d = demos.to_str().unwrap();
    run_ok(&[
        "collect",
        "--task",
        "close_box",
        "--episodes",
        "2",
        "--cameras",
        "front,wrist",
        "--intermediate-every",
        "0",
        "--out",
        d,
    ]);
    let manifest = json(&demos.join("manifest.json"));
    let episodes = manifest["episodes"].as_array().unwrap();
    let frames: u64 = episodes.iter().map(|e| e["steps"].as_u64().unwrap()).sum();

    let export = |name: &str, extra: &[&str]| {
        let out = tmp.path().join(name);
        let args = [
            &[
                "export",
                d,
                "--format",
                "lerobot",
                "--out",
                out.to_str().unwrap(),
            ],
            extra,
        ]
        .concat();
        let said = run_ok(&args);
        assert!(
            said.contains(&format!("{frames} frames at 20 fps")),
            "{said}"
        );
        out
    };
    let v3_av1 = export("v3-av1", &[]);
    let info = json(&v3_av1.join("meta/info.json"));
    assert_eq!(info["codebase_version"], "v3.0");
    assert_eq!(info["total_frames"], frames);
    assert_eq!(
        info["features"]["observation.images.front"]["info"]["video.codec"],
        "av1"
    );
    for file in [
        "data/chunk-000/file-000.parquet",
        "meta/episodes/chunk-000/file-000.parquet",
        "meta/tasks.parquet",
        "meta/stats.json",
        "videos/observation.images.front/chunk-000/file-000.mp4",
        "videos/observation.images.wrist/chunk-000/file-000.mp4",
    ] {
        assert!(v3_av1.join(file).is_file(), "{file} missing");
    }
    let v3_png = export(
        "v3-png",
        &["--video", "none", "--action-mode", "joint_position"],
    );
    assert!(json(&v3_png.join("meta/info.json"))["video_path"].is_null());
    let v21_av1 = export("v21-av1", &["--lerobot-version", "2.1"]);
    let info = json(&v21_av1.join("meta/info.json"));
    assert_eq!(info["codebase_version"], "v2.1");
    assert_eq!(info["total_videos"], 4);
    assert!(v21_av1
        .join("videos/chunk-000/observation.images.wrist/episode_000001.mp4")
        .is_file());
    assert_eq!(lines(&v21_av1.join("meta/episodes.jsonl")).len(), 2);
    // Files rolled over after every episode (a size limit of 0 MB): two data files and two video
    // files per camera, each episode pointing into its own.
    let v3_split = export("v3-split", &["--data-file-mb", "0", "--video-file-mb", "0"]);
    for file in [
        "data/chunk-000/file-001.parquet",
        "videos/observation.images.wrist/chunk-000/file-001.mp4",
    ] {
        assert!(v3_split.join(file).is_file(), "{file} missing");
    }
    let v21_png = export("v21-png", &["--lerobot-version", "2.1", "--video", "none"]);
    assert!(v21_png
        .join("data/chunk-000/episode_000001.parquet")
        .is_file());

    for dataset in [&v3_av1, &v3_png, &v3_split, &v21_av1, &v21_png] {
        if let Some(measured) = python_check(dataset, &demos) {
            assert_eq!(measured["frames"], frames);
        }
    }

    // Bad input: a used --out, a folder that is no dataset, an unknown action mode.
    let again = harness(&["export", d, "--out", v3_av1.to_str().unwrap()]);
    assert_eq!(again.status.code(), Some(2), "{}", stderr(&again));
    assert!(stderr(&again).contains("--out") && stderr(&again).contains("not empty"));
    let nothing = harness(&[
        "export",
        tmp.path().join("nowhere").to_str().unwrap(),
        "--out",
        tmp.path().join("x").to_str().unwrap(),
    ]);
    assert_eq!(nothing.status.code(), Some(2), "{}", stderr(&nothing));
    assert!(
        stderr(&nothing).contains("manifest.json"),
        "{}",
        stderr(&nothing)
    );
    let mode = harness(&[
        "export",
        d,
        "--out",
        tmp.path().join("y").to_str().unwrap(),
        "--action-mode",
        "teleport",
    ]);
    assert_eq!(mode.status.code(), Some(2));
    assert!(
        stderr(&mode).contains("--action-mode teleport"),
        "{}",
        stderr(&mode)
    );

    // The round trip: train on the PNG exports; the imported steps are the collected ones.
    // PNG frames come back as the same bytes; AV1 frames (decoded by rav1d) within the codec's
    // tolerance of the originals: a mean absolute error of at most 4 levels per frame.
    for (dataset, mode, lossless) in [
        (&v3_png, "joint_position", true),
        (&v21_png, "ee_pose", true),
        (&v3_av1, "ee_pose", false),
        (&v3_split, "ee_pose", false),
        (&v21_av1, "ee_pose", false),
    ] {
        let ckpt = tmp.path().join(format!(
            "ckpt-{}",
            dataset.file_name().unwrap().to_str().unwrap()
        ));
        let train = [
            "train",
            "--data",
            dataset.to_str().unwrap(),
            "--out",
            ckpt.to_str().unwrap(),
            "--batch",
            "2",
            "--autoencoder-steps",
            "1",
            "--warmup",
            "1",
        ];
        let output = harness(&[&train[..], &["--steps", "2"]].concat());
        assert!(output.status.success(), "{}", stderr(&output));
        assert!(
            stderr(&output).contains("LeRobot dataset, 2 episodes"),
            "{}",
            stderr(&output)
        );
        assert!(ckpt.join("config.json").is_file());
        let imported = ckpt.join("lerobot-import");
        let back = json(&imported.join("manifest.json"));
        assert_eq!(back["cameras"], manifest["cameras"]);
        for (a, b) in episodes.iter().zip(back["episodes"].as_array().unwrap()) {
            assert_eq!(a["instruction"], b["instruction"]);
            assert_eq!(
                (&a["task"], &a["seed"], &a["steps"]),
                (&b["task"], &b["seed"], &b["steps"])
            );
            assert_eq!(b["action_mode"], mode);
            let original = lines(&demos.join(a["dir"].as_str().unwrap()).join("steps.jsonl"));
            let copy = lines(
                &imported
                    .join(b["dir"].as_str().unwrap())
                    .join("steps.jsonl"),
            );
            for (k, (x, y)) in original.iter().zip(&copy).enumerate() {
                let f32s = |v: &serde_json::Value| -> Vec<f32> {
                    v.as_array()
                        .unwrap()
                        .iter()
                        .map(|x| x.as_f64().unwrap() as f32)
                        .collect()
                };
                assert_eq!(f32s(&x[mode]), f32s(&y[mode]), "step {k}: {mode}");
                assert_eq!(f32s(&y["action"]), f32s(&x[mode]), "step {k}: action");
                for field in ["joints", "tcp_pose"] {
                    assert_eq!(
                        f32s(&x["state"][field]),
                        f32s(&y["state"][field]),
                        "step {k}: {field}"
                    );
                }
                for camera in ["front", "wrist"] {
                    let png = |root: &Path, e: &serde_json::Value, step: usize| {
                        std::fs::read(
                            root.join(e["dir"].as_str().unwrap())
                                .join(camera)
                                .join(format!("{step:06}.png")),
                        )
                        .unwrap()
                    };
                    let step = x["step"].as_u64().unwrap() as usize;
                    let (original, copy) = (png(&demos, a, step), png(&imported, b, k));
                    if lossless {
                        assert_eq!(original, copy, "step {k}: {camera} frame");
                    } else {
                        let pixels = |bytes: &[u8]| {
                            let path = tmp.path().join("frame.png");
                            std::fs::write(&path, bytes).unwrap();
                            results::png::read_rgb(&path).unwrap().2
                        };
                        let (p, q) = (pixels(&original), pixels(&copy));
                        assert_eq!(p.len(), q.len());
                        let error = p
                            .iter()
                            .zip(&q)
                            .map(|(a, b)| a.abs_diff(*b) as f64)
                            .sum::<f64>()
                            / p.len() as f64;
                        assert!(
                            error <= 4.0,
                            "step {k}: {camera} frame off by {error:.2} on average"
                        );
                    }
                }
            }
        }
        // --resume reuses the import rather than converting again (the same code for every
        // layout, so checked on the default one: a training run costs CI seconds).
        if dataset == &v3_av1 {
            let output = harness(&[&train[..], &["--steps", "3", "--resume"]].concat());
            assert!(output.status.success(), "{}", stderr(&output));
            assert!(
                !stderr(&output).contains("converted into"),
                "{}",
                stderr(&output)
            );
        }
    }
}
