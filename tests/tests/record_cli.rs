//! `--record mcap` end to end: the file read back with the mcap crate (channels, schemas, counts,
//! timestamps, images, metadata), identical bytes for the same seed, `harness replay --verify`,
//! `--record failures`, and the official Python reader when CI provides it (`HARNESS_PYTHON`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use base64::Engine;
use e2e::{harness, stderr, stdout};

fn record(out: &Path, extra: &[&str]) {
    let mut args = vec![
        "--task",
        "unplug_charger",
        "--trials",
        "1",
        "--workers",
        "1",
        "--image-size",
        "64",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend(extra);
    let output = harness(&args);
    assert!(output.status.success(), "{}", stderr(&output));
}

fn recording(out: &Path) -> (PathBuf, usize) {
    let (records, _) = results::episodes_csv::read(&out.join("episodes.csv")).unwrap();
    assert_eq!(records.len(), 1);
    assert!(!records[0].recording.is_empty(), "no recording listed");
    (out.join(&records[0].recording), records[0].steps)
}

#[test]
fn a_recorded_episode_reads_back_reproduces_and_replays() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    record(&a, &["--record", "mcap"]);
    record(&b, &["--record", "mcap"]);
    let (file, steps) = recording(&a);
    let bytes = std::fs::read(&file).unwrap();
    assert_eq!(
        bytes,
        std::fs::read(recording(&b).0).unwrap(),
        "the same seed gave different bytes"
    );
    assert!(steps > 10);

    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    let mut last_time: BTreeMap<String, u64> = BTreeMap::new();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        let topic = message.channel.topic.clone();
        let schema = message
            .channel
            .schema
            .as_ref()
            .expect("every channel has a schema");
        assert_eq!(schema.encoding, "jsonschema");
        assert_eq!(message.channel.message_encoding, "json");
        let t = message.log_time;
        assert!(
            t >= last_time.get(&topic).copied().unwrap_or(0),
            "{topic}: time goes back"
        );
        last_time.insert(topic.clone(), t);
        *counts.entry(topic.clone()).or_default() += 1;
        let body: serde_json::Value = serde_json::from_slice(&message.data).unwrap();
        if schema.name == "foxglove.CompressedImage" {
            let png = base64::engine::general_purpose::STANDARD
                .decode(body["data"].as_str().unwrap())
                .unwrap();
            let decoder = png::Decoder::new(std::io::Cursor::new(png));
            let reader = decoder.read_info().unwrap();
            let info = reader.info();
            assert_eq!((info.width, info.height), (64, 64), "{topic}");
        }
    }
    let expected: [(&str, usize); 9] = [
        ("/scene", 1),
        ("/tf", steps),
        ("/robot/joint_states", steps),
        ("/policy/action", steps),
        ("/task/progress", steps),
        ("/camera/front/image", steps),
        ("/camera/front/calibration", steps),
        ("/camera/wrist/image", steps),
        ("/camera/wrist/calibration", steps),
    ];
    for (topic, n) in expected {
        assert_eq!(counts.get(topic).copied(), Some(n), "{topic}: {counts:?}");
    }
    let recorded = results::mcap_log::read(&bytes).unwrap();
    for key in [
        "task",
        "seed",
        "instruction",
        "policy",
        "success_once",
        "status",
    ] {
        assert!(recorded.metadata.contains_key(key), "metadata lacks {key}");
    }
    assert_eq!(recorded.metadata["task"], "unplug_charger");
    assert_eq!(recorded.metadata["success_once"], "true");

    let replay = harness(&["replay", file.to_str().unwrap(), "--verify"]);
    assert!(replay.status.success(), "{}", stderr(&replay));
    assert!(
        stdout(&replay).contains(&format!("verified: {steps} steps")),
        "{}",
        stdout(&replay)
    );

    // The official Python reader (CI installs the `mcap` package and names its interpreter).
    match std::env::var("HARNESS_PYTHON") {
        Ok(python) => {
            let script = concat!(env!("CARGO_MANIFEST_DIR"), "/python/read_mcap.py");
            let out = std::process::Command::new(python)
                .args([script, file.to_str().unwrap(), &steps.to_string(), "64"])
                .output()
                .unwrap();
            assert!(
                out.status.success(),
                "the Python mcap reader failed: {}{}",
                String::from_utf8_lossy(&out.stdout),
                String::from_utf8_lossy(&out.stderr)
            );
        }
        Err(_) => {
            eprintln!("HARNESS_PYTHON not set: the Python mcap check is skipped (CI sets it)")
        }
    }
}

#[test]
fn record_failures_keeps_only_the_episodes_that_failed() {
    let tmp = tempfile::tempdir().unwrap();
    let solved = tmp.path().join("solved");
    record(&solved, &["--record", "failures"]);
    let (records, _) = results::episodes_csv::read(&solved.join("episodes.csv")).unwrap();
    assert!(records[0].success_once && records[0].recording.is_empty());
    let empty = std::fs::read_dir(solved.join("episodes")).map_or(0, |d| d.count());
    assert_eq!(empty, 0, "a successful episode was kept");

    let failed = tmp.path().join("failed");
    record(
        &failed,
        &[
            "--record",
            "failures",
            "--policy",
            "zero",
            "--max-steps",
            "20",
        ],
    );
    let (file, steps) = recording(&failed);
    assert_eq!(steps, 20);
    let recorded = results::mcap_log::read(&std::fs::read(file).unwrap()).unwrap();
    assert_eq!(recorded.metadata["success_once"], "false");
    assert_eq!(recorded.actions.len(), 20);
}
