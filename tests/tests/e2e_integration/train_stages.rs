//! A training in stages, as a campaign longer than one working session runs it: `--time-limit`
//! and SIGTERM stop it with a checkpoint at the step reached, `harness checkpoint --snapshot`
//! makes the folder small enough to commit, `--resume` from the full state goes on with AdamW's
//! moments as if never stopped, and from the snapshot with a fresh AdamW whose learning rate
//! ramps back to the schedule (`--rewarm`).

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use e2e::{harness, harness_bin, run_ok, stderr, stdout};

use crate::faults_cli::signal_when;
use crate::train_cli::{copy_dir, log, tensors};

fn state_step(dir: &Path) -> usize {
    let state: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("train_state.json")).unwrap())
            .unwrap();
    state["step"].as_u64().unwrap() as usize
}

/// Each tensor's name and dtype in a safetensors file.
fn dtypes(path: &Path) -> Vec<(String, String)> {
    let bytes = std::fs::read(path).unwrap();
    let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    let header: serde_json::Map<String, serde_json::Value> =
        serde_json::from_slice(&bytes[8..8 + n]).unwrap();
    header
        .into_iter()
        .filter(|(name, _)| name != "__metadata__")
        .map(|(name, info)| (name, info["dtype"].as_str().unwrap().to_string()))
        .collect()
}

/// `train`: the options `train_cli` trained `ckpt` with (index 4 is the value of --out); `ckpt` is
/// at co-training step 28.
pub(crate) fn stages_and_snapshots(train: &[&str], ckpt: &Path, tmp: &Path) {
    let with_out = |out: &Path| -> Vec<String> {
        let mut args: Vec<String> = train.iter().map(|s| s.to_string()).collect();
        args[4] = out.to_str().unwrap().to_string();
        args
    };
    let args = |out: &Path, more: &[&str]| -> Vec<String> {
        let mut all = with_out(out);
        all.extend(more.iter().map(|s| s.to_string()));
        all
    };
    let call = |argv: &[String]| harness(&argv.iter().map(String::as_str).collect::<Vec<_>>());

    // --pause-at, then --resume: AdamW's moments carry over (burn's record of them is keyed by
    // parameter ids that each process draws anew), so a training paused and resumed logs the same
    // bits and ends with the same weights as one that went straight through.
    let straight = tmp.join("straight");
    let paused = tmp.join("paused");
    copy_dir(ckpt, &straight);
    copy_dir(ckpt, &paused);
    let output = call(&args(&straight, &["--steps", "36", "--resume"]));
    assert!(output.status.success(), "{}", stderr(&output));
    let output = call(&args(
        &paused,
        &["--steps", "36", "--resume", "--pause-at", "32"],
    ));
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(
        stdout(&output).contains(
            "paused (--pause-at reached) at autoencoder step 6/6 and co-training step 32/36"
        ),
        "{}",
        stdout(&output)
    );
    let output = call(&args(&paused, &["--steps", "36", "--resume"]));
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(
        stderr(&output).contains("AdamW's moments restored for"),
        "{}",
        stderr(&output)
    );
    let bits = |dir: &Path| -> Vec<Vec<u64>> {
        log(dir)[28..]
            .iter()
            .map(|r| r[1..8].iter().map(|v| v.to_bits()).collect())
            .collect()
    };
    assert_eq!(bits(&paused).len(), 8);
    assert_eq!(bits(&paused), bits(&straight), "steps 29 to 36");
    for file in ["model.safetensors", "resume/model.safetensors"] {
        assert!(
            tensors(&paused.join(file)) == tensors(&straight.join(file)),
            "{file} differs after the pause"
        );
    }

    // --time-limit: the invocation stops by itself with a checkpoint at the step it reached.
    let stage = tmp.join("stage");
    copy_dir(ckpt, &stage);
    // As a training killed between two checkpoints leaves it: a step logged past the checkpoint,
    // which the resumed run trains and logs again.
    let mut text = std::fs::read_to_string(stage.join("train_log.csv")).unwrap();
    text.push_str("29,1.000e-3,9.0,9.0,9.0,,,,1.00,2\n");
    std::fs::write(stage.join("train_log.csv"), text).unwrap();
    let output = call(&args(
        &stage,
        &["--steps", "400", "--resume", "--time-limit", "1s"],
    ));
    assert!(output.status.success(), "{}", stderr(&output));
    let reached = state_step(&stage);
    assert!((29..400).contains(&reached), "stopped at {reached}");
    let steps: Vec<f64> = log(&stage).iter().map(|r| r[0]).collect();
    let want: Vec<f64> = (1..=reached).map(|s| s as f64).collect();
    assert_eq!(steps, want, "every step logged once");
    assert!(
        log(&stage).iter().all(|r| r[2] != 9.0),
        "the stale row is gone"
    );
    assert!(
        stdout(&output).contains(&format!(
            "paused (--time-limit reached) at autoencoder step 6/6 and co-training step \
             {reached}/400"
        )),
        "{}",
        stdout(&output)
    );

    // SIGTERM: the step running finishes, the checkpoint is written there, exit 143.
    let argv = args(&stage, &["--steps", "100000", "--resume"]);
    let child = Command::new(harness_bin())
        .args(&argv)
        .env_remove("RUST_LOG")
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let log_rows = || {
        std::fs::read_to_string(stage.join("train_log.csv"))
            .map(|t| t.lines().count())
            .unwrap_or(0)
    };
    let before = log_rows();
    let output = signal_when(child, "TERM", Duration::from_secs(300), || {
        log_rows() > before + 2
    });
    let said = stderr(&output);
    assert_eq!(output.status.code(), Some(143), "{said}");
    assert!(
        said.contains("SIGTERM: training stopped with a checkpoint in")
            && said.contains("--resume"),
        "{said}"
    );
    let stopped = state_step(&stage);
    assert!(stopped > reached + 2, "{stopped} after {reached}");
    assert_eq!(
        log(&stage).len(),
        stopped,
        "the checkpoint is at the last logged step"
    );

    // The snapshot: f16 weights (the average and the raw ones), the records, no optimizer state
    // and no latent cache; a second snapshot replaces the first.
    let snap = tmp.join("snapshot");
    let c = ckpt.to_str().unwrap();
    for _ in 0..2 {
        let said = run_ok(&["checkpoint", c, "--snapshot", snap.to_str().unwrap()]);
        assert!(
            said.contains("wrote the snapshot") && said.contains("of step 28"),
            "{said}"
        );
    }
    for file in [
        "snapshot.json",
        "config.json",
        "model.safetensors",
        "resume/model.safetensors",
        "resume/config.json",
        "train_state.json",
        "train_log.csv",
        "data_manifest.json",
    ] {
        assert!(
            snap.join(file).is_file(),
            "{file} missing from the snapshot"
        );
    }
    assert!(!snap.join("optimizer.bpk").exists());
    assert!(!snap.join("resume/latents.bin").exists());
    // f16, but for the autoencoder: the latents a resume encodes again are the ones it learnt.
    for file in ["model.safetensors", "resume/model.safetensors"] {
        for (name, dtype) in dtypes(&snap.join(file)) {
            let want = if name.starts_with("autoencoder.") {
                "F32"
            } else {
                "F16"
            };
            assert_eq!(dtype, want, "{file}: {name}");
        }
    }
    let size = |p: &Path| std::fs::metadata(p).unwrap().len() as f64;
    let ratio = size(&snap.join("model.safetensors")) / size(&ckpt.join("model.safetensors"));
    assert!((0.5..0.6).contains(&ratio), "{ratio} of the f32 size");
    // A folder that is not a snapshot is never replaced; --dtype alone is refused.
    let output = harness(&["checkpoint", c, "--snapshot", stage.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(2), "{}", stderr(&output));
    assert!(
        stderr(&output).contains("is not a snapshot"),
        "{}",
        stderr(&output)
    );
    assert!(stage.join("optimizer.bpk").is_file(), "left as it was");
    let output = harness(&["checkpoint", c, "--dtype", "f32"]);
    assert_eq!(output.status.code(), Some(2), "{}", stderr(&output));

    // --resume from the snapshot: AdamW afresh, the learning rate ramped back over --rewarm steps
    // (the schedule: warmup 2, cosine from 1e-3 to a tenth over --steps 30), the latents encoded
    // again.
    let output = call(&args(
        &snap,
        &["--steps", "30", "--resume", "--rewarm", "4"],
    ));
    let said = stderr(&output);
    assert!(output.status.success(), "{said}");
    assert!(
        said.contains("has no optimizer state (a snapshot)"),
        "{said}"
    );
    assert!(said.contains("frame variants encoded"), "{said}");
    let rows = log(&snap);
    assert_eq!(rows.len(), 30);
    let schedule = |step: f64| {
        let progress = (step - 2.0) / 28.0;
        1e-3 * (0.1 + 0.45 * (1.0 + (std::f64::consts::PI * progress).cos()))
    };
    for (row, ramp) in [(28, 0.25), (29, 0.5)] {
        let want = schedule(row as f64) * ramp;
        let got = rows[row][1];
        assert!(
            (got / want - 1.0).abs() < 5e-3,
            "step {}: lr {got}, want {want}",
            row + 1
        );
        assert!(rows[row][2].is_finite() && rows[row][2] > 0.0);
    }
    assert!(
        stdout(&output).contains("trained 6 autoencoder steps and 30 co-training steps"),
        "{}",
        stdout(&output)
    );
}
