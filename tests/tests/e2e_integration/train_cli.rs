//! `harness collect` then `harness train` through the binary: the dataset format, a short
//! co-training run whose loss goes down, checkpoints, `--resume`, an ablation, and the trained
//! checkpoint evaluated by `--policy mind`.

use std::path::Path;

use e2e::{harness, run_ok, stderr};

/// The co-training (stage 2) rows of train_log.csv: step, lr, total, video, action, align,
/// reconstruction, kl, samples/s, stage.
pub(crate) fn log(dir: &Path) -> Vec<Vec<f64>> {
    log_all(dir).into_iter().filter(|r| r[9] == 2.0).collect()
}

pub(crate) fn log_all(dir: &Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(dir.join("train_log.csv"))
        .unwrap()
        .lines()
        .skip(1)
        // An empty field: a term that step did not compute.
        .map(|l| {
            l.split(',')
                .map(|v| {
                    if v.is_empty() {
                        f64::NAN
                    } else {
                        v.parse().unwrap()
                    }
                })
                .collect()
        })
        .collect()
}

/// The tensors of a safetensors file by name, as their raw bytes (the header's order, and so the
/// file's bytes, change from one save to the next).
pub(crate) fn tensors(path: &Path) -> std::collections::BTreeMap<String, Vec<u8>> {
    let bytes = std::fs::read(path).unwrap();
    let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    let header: serde_json::Map<String, serde_json::Value> =
        serde_json::from_slice(&bytes[8..8 + n]).unwrap();
    let data = &bytes[8 + n..];
    header
        .into_iter()
        .filter(|(name, _)| name != "__metadata__")
        .map(|(name, info)| {
            let offsets = info["data_offsets"].as_array().unwrap();
            let (start, end) = (
                offsets[0].as_u64().unwrap() as usize,
                offsets[1].as_u64().unwrap() as usize,
            );
            (name, data[start..end].to_vec())
        })
        .collect()
}

pub(crate) fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let path = entry.unwrap().path();
        let target = to.join(path.file_name().unwrap());
        match path.is_dir() {
            true => copy_dir(&path, &target),
            false => {
                std::fs::copy(&path, &target).unwrap();
            }
        }
    }
}

fn mean(rows: &[Vec<f64>], column: usize) -> f64 {
    rows.iter().map(|r| r[column]).sum::<f64>() / rows.len() as f64
}

#[test]
fn collect_then_train_lowers_the_loss_and_resumes() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("demos");
    let d = data.to_str().unwrap();
    run_ok(&[
        "collect",
        "--task",
        "close_box",
        "--episodes",
        "2",
        "--cameras",
        "front",
        "--out",
        d,
    ]);
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(data.join("manifest.json")).unwrap())
            .unwrap();
    assert_eq!(manifest["format"], "harness-demos/1");
    let episodes = manifest["episodes"].as_array().unwrap();
    assert_eq!(episodes.len(), 2);
    let first = data.join(episodes[0]["dir"].as_str().unwrap());
    let steps = std::fs::read_to_string(first.join("steps.jsonl")).unwrap();
    let line: serde_json::Value = serde_json::from_str(steps.lines().next().unwrap()).unwrap();
    for mode in [
        "joint_velocity",
        "joint_position",
        "joint_position_delta",
        "ee_delta",
        "ee_pose",
    ] {
        assert!(line[mode].is_array(), "{mode} missing from {line}");
    }
    assert_eq!(line["keyframe"], true, "every ee_pose action is a keyframe");
    assert!(first.join("front/000000.png").is_file());
    // The keyframe motions' intermediate moments (every 4 control periods by default).
    assert_eq!(manifest["intermediate_every"], 4);
    let moments = std::fs::read_to_string(first.join("intermediate.jsonl")).unwrap();
    let moments: Vec<serde_json::Value> = moments
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let actions = steps.lines().count();
    assert!(
        moments.len() > 2 * actions,
        "{} moments over {actions} keyframes",
        moments.len()
    );
    assert!(first.join("front/000000_000.png").is_file());
    assert!(moments.iter().all(|m| m["state"]["joints"].is_array()));

    let ckpt = tmp.path().join("ckpt");
    let c = ckpt.to_str().unwrap();
    let train = [
        "train",
        "--data",
        d,
        "--out",
        c,
        "--batch",
        "2",
        "--lr",
        "1e-3",
        "--warmup",
        "2",
        "--autoencoder-steps",
        "6",
        // Two variants of each frame (the default is 4): the augmentation path at half the
        // encoding time, which three of the runs below pay.
        "--latent-variants",
        "2",
    ];
    let output = harness(
        &[
            &train[..],
            &[
                "--steps",
                "24",
                "--checkpoint-every",
                "12",
                "--keep-every",
                "8",
            ],
        ]
        .concat(),
    );
    assert!(output.status.success(), "{}", stderr(&output));
    let out = String::from_utf8_lossy(&output.stdout);
    assert!(out.contains("samples/s"), "{out}");
    let said = stderr(&output);
    assert!(
        said.contains("intermediate moments") && !said.contains("and 0 intermediate"),
        "the moments are samples: {said}"
    );
    let first_stage: Vec<Vec<f64>> = log_all(&ckpt).into_iter().filter(|r| r[9] == 1.0).collect();
    assert_eq!(first_stage.len(), 6, "the autoencoder trains alone first");
    assert!(
        first_stage.iter().all(|r| r[6] > 0.0 && r[4].is_nan()),
        "the first stage has only the autoencoder's terms"
    );
    let rows = log(&ckpt);
    assert_eq!(rows.len(), 24);
    assert!(
        rows.iter()
            .all(|r| r[3] > 0.0 && r[4] > 0.0 && r[6].is_nan() && r[7].is_nan()),
        "co-training on frozen latents: no autoencoder terms"
    );
    let (early, late) = (mean(&rows[..6], 2), mean(&rows[18..], 2));
    assert!(late < early, "the loss went from {early} to {late}");
    for file in [
        "config.json",
        "model.safetensors",
        "optimizer.bpk",
        "train_state.json",
        "train_loss.png",
        "resume/model.safetensors",
    ] {
        assert!(ckpt.join(file).is_file(), "{file} missing");
    }
    // The checkpoint holds the weights' moving average; the raw weights are for --resume.
    assert_ne!(
        std::fs::read(ckpt.join("model.safetensors")).unwrap(),
        std::fs::read(ckpt.join("resume/model.safetensors")).unwrap()
    );
    let config: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(ckpt.join("config.json")).unwrap()).unwrap();
    let actions = &config["config"]["actions"];
    assert_eq!(actions["rotation"], "six-d");
    assert_eq!(
        actions["low"].as_array().unwrap().len(),
        10,
        "xyz, 6-D, gripper"
    );
    let png = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(ckpt.join("train_loss.png")).unwrap(),
    ));
    let info = png.read_info().unwrap();
    assert_eq!((info.info().width, info.info().height), (720, 400));

    // --keep-every 8: the evaluation checkpoints of steps 8, 16 and 24 (the last one's is the
    // checkpoint itself).
    let kept: Vec<String> = std::fs::read_dir(ckpt.join("steps"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    assert_eq!(kept, ["000008", "000016", "000024"]);
    assert_eq!(
        std::fs::read(ckpt.join("steps/000024/model.safetensors")).unwrap(),
        std::fs::read(ckpt.join("model.safetensors")).unwrap()
    );
    assert_ne!(
        std::fs::read(ckpt.join("steps/000008/model.safetensors")).unwrap(),
        std::fs::read(ckpt.join("model.safetensors")).unwrap()
    );
    assert!(said.contains("frame variants encoded"), "{said}");
    assert!(ckpt.join("resume/latents.bin").is_file());

    // --resume reads the latents instead of encoding again, and trains exactly as if it had
    // encoded them: a copy resumed without the file logs the same losses.
    let encoding = tmp.path().join("ckpt-encoding");
    copy_dir(&ckpt, &encoding);
    std::fs::remove_file(encoding.join("resume/latents.bin")).unwrap();
    let output = harness(&[&train[..], &["--steps", "28", "--resume"]].concat());
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(
        stderr(&output).contains("frame variants read"),
        "{}",
        stderr(&output)
    );
    let resumed = log(&ckpt);
    assert_eq!(resumed.len(), 28);
    assert_eq!(resumed[24][0], 25.0, "resumed at step 25");
    // The moving average goes on after a resume: every DiT tensor of the step-28 checkpoint
    // differs from step 24's (the average loaded from the checkpoint once kept its own parameter
    // ids, matched none of the trained ones and was never updated again).
    let (before, after) = (
        tensors(&ckpt.join("steps/000024/model.safetensors")),
        tensors(&ckpt.join("model.safetensors")),
    );
    let dit: Vec<&String> = before.keys().filter(|k| k.starts_with("dit.")).collect();
    assert!(dit.len() > 20, "{} DiT tensors", dit.len());
    let unchanged: Vec<&&String> = dit.iter().filter(|k| before[**k] == after[**k]).collect();
    assert!(
        unchanged.is_empty(),
        "unchanged after --resume: {unchanged:?}"
    );
    let mut again = train.to_vec();
    again[4] = encoding.to_str().unwrap();
    let output = harness(&[&again[..], &["--steps", "28", "--resume"]].concat());
    assert!(
        stderr(&output).contains("frame variants encoded"),
        "{}",
        stderr(&output)
    );
    // Columns 1..8: lr and the loss terms (not the samples/s).
    let losses = |rows: &[Vec<f64>]| -> Vec<Vec<u64>> {
        rows.iter()
            .map(|r| r[1..8].iter().map(|v| v.to_bits()).collect())
            .collect()
    };
    assert_eq!(losses(&log(&encoding)[24..]), losses(&resumed[24..]));
    // A resumed run continues the same training: another --lr is refused, naming both values.
    let mut other_lr = train.to_vec();
    other_lr[8] = "5e-4";
    let output = harness(&[&other_lr[..], &["--steps", "30", "--resume"]].concat());
    assert_eq!(output.status.code(), Some(2), "{}", stderr(&output));
    assert!(
        stderr(&output).contains("--lr 0.001 (now 0.0005)"),
        "{}",
        stderr(&output)
    );
    assert_eq!(log(&ckpt).len(), 28, "nothing trained");
    crate::train_stages::stages_and_snapshots(&train, &ckpt, tmp.path());

    // The trained checkpoint drives episodes; results carry its hash.
    let run = tmp.path().join("run");
    run_ok(&[
        "--task",
        "close_box",
        "--policy",
        "mind",
        "--checkpoint",
        c,
        "--trials",
        "1",
        "--max-steps",
        "3",
        "--cameras",
        "front",
        "--out",
        run.to_str().unwrap(),
    ]);
    let csv = std::fs::read_to_string(run.join("episodes.csv")).unwrap();
    assert!(csv.contains(",mind,"), "{csv}");

    // The action-only ablation (Table 3 row A) trains DiffMatcher and HiDiff on the frozen
    // autoencoder's latent of the current frame: no video or alignment term is computed.
    let ablation = tmp.path().join("action-only");
    run_ok(&[
        "train",
        "--data",
        d,
        "--out",
        ablation.to_str().unwrap(),
        "--steps",
        "3",
        "--batch",
        "2",
        "--autoencoder-steps",
        "2",
        "--latent-variants",
        "1",
        "--ablation",
        "action-only",
    ]);
    assert_eq!(log_all(&ablation).iter().filter(|r| r[9] == 1.0).count(), 2);
    assert!(log(&ablation)
        .iter()
        .all(|r| r[3].is_nan() && r[5].is_nan() && r[4] > 0.0));
    let config: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(ablation.join("config.json")).unwrap())
            .unwrap();
    assert_eq!(config["config"]["video_pathway"], false);
    assert_eq!(config["config"]["observation_tokens"], true);
    assert!(run_ok(&["checkpoint", ablation.to_str().unwrap()])
        .contains("DiffMatcher on the current frame"));

    // Its plans against the recorded keyframes: one row for the task, one for all, in
    // millimetres and degrees, with the stay-put distance beside them.
    let report = run_ok(&[
        "checkpoint",
        ablation.to_str().unwrap(),
        "--keyframe-error",
        d,
        "--chunk-positions",
        "2",
    ]);
    let rows: Vec<Vec<&str>> = report
        .lines()
        .filter(|l| l.trim_start().starts_with("close_box") || l.contains("all tasks"))
        .map(|l| l.split_whitespace().collect())
        .collect();
    assert_eq!(rows.len(), 4, "{report}");
    for row in &rows {
        let n = row.len();
        let numbers: Vec<f64> = [n - 5, n - 4, n - 3, n - 1]
            .iter()
            .map(|&i| row[i].parse().unwrap())
            .collect();
        assert!(
            numbers.iter().all(|v| v.is_finite() && *v >= 0.0),
            "{report}"
        );
        assert!(row[n - 2].ends_with('%'), "{report}");
    }
    let missing = harness(&[
        "checkpoint",
        ablation.to_str().unwrap(),
        "--keyframe-error",
        tmp.path().join("nowhere").to_str().unwrap(),
    ]);
    assert!(!missing.status.success());
    assert!(stderr(&missing).contains("nowhere"), "{}", stderr(&missing));

    // A model conditioned on its previous action trains and drives an episode.
    let previous = tmp.path().join("previous-action");
    let p = previous.to_str().unwrap();
    run_ok(&[
        "train",
        "--data",
        d,
        "--out",
        p,
        "--steps",
        "3",
        "--batch",
        "2",
        "--autoencoder-steps",
        "2",
        "--latent-variants",
        "1",
        "--previous-action",
        "--video-every",
        "2",
    ]);
    // The video loss on steps 1 and 3 only; the others train the action pathway alone.
    let skipped: Vec<bool> = log(&previous).iter().map(|r| r[3].is_nan()).collect();
    assert_eq!(skipped, [false, true, false]);
    assert!(log(&previous)
        .iter()
        .all(|r| r[4] > 0.0 && r[5] >= 0.0 && r[2] > 0.0));
    let config: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(previous.join("config.json")).unwrap())
            .unwrap();
    assert_eq!(config["config"]["previous_action"], true);
    let run = tmp.path().join("run-previous");
    run_ok(&[
        "--task",
        "close_box",
        "--policy",
        "mind",
        "--checkpoint",
        p,
        "--trials",
        "1",
        "--max-steps",
        "3",
        "--cameras",
        "front",
        "--out",
        run.to_str().unwrap(),
    ]);

    // Bad input names itself.
    for (flag, value) in [
        ("--ema-decay", "1.5"),
        ("--latent-variants", "0"),
        ("--micro-batches", "0"),
        ("--micro-batches", "17"),
        ("--video-every", "0"),
    ] {
        let output = harness(&["train", "--data", d, "--out", c, flag, value]);
        assert_eq!(output.status.code(), Some(2), "{flag} {value}");
        assert!(stderr(&output).contains(flag), "{}", stderr(&output));
    }
    let output = harness(&[
        "train",
        "--data",
        tmp.path().join("nothing").to_str().unwrap(),
        "--out",
        c,
    ]);
    assert_eq!(output.status.code(), Some(2));
    assert!(
        stderr(&output).contains("manifest.json"),
        "{}",
        stderr(&output)
    );
}
