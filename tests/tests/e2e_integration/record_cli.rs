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
        "checkpoint_hash",
        "success_once",
        "status",
    ] {
        assert!(recorded.metadata.contains_key(key), "metadata lacks {key}");
    }
    assert_eq!(recorded.metadata["task"], "unplug_charger");
    assert_eq!(recorded.metadata["success_once"], "true");

    // A crash mid-episode: the chunks written so far still read (every step closes one).
    let cut = &bytes[..bytes.len() * 6 / 10];
    let mut survived = 0;
    for message in
        mcap::MessageStream::new_with_options(cut, mcap::read::Options::IgnoreEndMagic.into())
            .unwrap()
    {
        match message {
            Ok(m) => {
                survived += (m.channel.topic == "/policy/action") as usize;
            }
            Err(_) => break,
        }
    }
    assert!(
        survived > steps / 3 && survived < steps,
        "{survived} of {steps} actions readable from 60% of the file"
    );

    let replay = harness(&["replay", file.to_str().unwrap(), "--verify"]);
    assert!(replay.status.success(), "{}", stderr(&replay));
    assert!(
        stdout(&replay).contains(&format!("verified: {steps} steps")),
        "{}",
        stdout(&replay)
    );

    // The official Python reader (CI installs the `mcap` package and names its interpreter).
    match e2e::required_env("HARNESS_PYTHON", "the Python mcap reader check") {
        Some(python) => {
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
        None => {}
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

#[test]
fn videos_and_the_report_page_show_each_episode() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    record(&out, &["--record", "mcap,video"]);
    let (records, _) = results::episodes_csv::read(&out.join("episodes.csv")).unwrap();
    let r = &records[0];
    assert!(r.video.ends_with("-success.gif"), "{}", r.video);
    let file = std::fs::File::open(out.join(&r.video)).unwrap();
    let mut options = gif::DecodeOptions::new();
    options.set_color_output(gif::ColorOutput::RGBA);
    let mut decoder = options.read_info(file).unwrap();
    assert_eq!(
        (decoder.width(), decoder.height()),
        (128, 64),
        "front and wrist side by side"
    );
    let mut frames = 0;
    while decoder.read_next_frame().unwrap().is_some() {
        frames += 1;
    }
    assert_eq!(frames, r.steps, "one frame per action");

    let output = harness(&["report", out.to_str().unwrap()]);
    assert!(output.status.success(), "{}", stderr(&output));
    let page = out.join("report.html");
    let html = std::fs::read_to_string(&page).unwrap();
    for needle in [
        "unplug_charger",
        "Wilson 95%",
        &r.video,
        &r.recording,
        "overall",
    ] {
        assert!(html.contains(needle), "the report lacks {needle}");
    }
    assert!(
        !html.contains("<script"),
        "the page is meant to need no scripts"
    );
    assert!(
        !html.contains("http://") && !html.contains("https://"),
        "no network"
    );

    // Headless Chromium (CI installs Debian's package and names it): the page loads without
    // console errors and renders to a screenshot.
    match e2e::required_env("HARNESS_CHROMIUM", "the report page check in Chromium") {
        Some(chromium) => {
            let shot = tmp.path().join("report.png");
            let run = std::process::Command::new(chromium)
                .args([
                    "--headless",
                    "--no-sandbox",
                    "--disable-gpu",
                    "--enable-logging=stderr",
                    "--v=0",
                    "--window-size=1280,800",
                    &format!("--screenshot={}", shot.display()),
                    &format!("file://{}", page.display()),
                ])
                .output()
                .unwrap();
            let log = String::from_utf8_lossy(&run.stderr);
            assert!(run.status.success(), "chromium failed: {log}");
            let console: Vec<&str> = log
                .lines()
                .filter(|l| l.contains("CONSOLE") || l.contains("Uncaught"))
                .collect();
            assert!(console.is_empty(), "console messages: {console:?}");
            assert!(
                std::fs::metadata(&shot).unwrap().len() > 1000,
                "no screenshot"
            );
        }
        None => {}
    }
}

#[test]
fn a_physically_perturbed_recording_replays_with_its_perturbation() {
    let tmp = tempfile::tempdir().unwrap();
    let (plain, perturbed) = (tmp.path().join("plain"), tmp.path().join("perturbed"));
    record(&plain, &["--record", "mcap", "--cameras", "front"]);
    record(
        &perturbed,
        &[
            "--record",
            "mcap",
            "--cameras",
            "front",
            "--perturb",
            "object_mass=2,robot_pose=2",
        ],
    );
    let (file, steps) = recording(&perturbed);
    // Another world: the state hashes differ from the first step on.
    assert_ne!(
        std::fs::read(&file).unwrap(),
        std::fs::read(recording(&plain).0).unwrap()
    );
    let replay = harness(&["replay", file.to_str().unwrap(), "--verify"]);
    assert!(replay.status.success(), "{}", stderr(&replay));
    assert!(
        stdout(&replay).contains(&format!("verified: {steps} steps")),
        "{}",
        stdout(&replay)
    );
}
