//! MCAP recordings as `harness replay` reads them: the harness's own zstd-compressed file, and
//! the same records uncompressed so that mutations reach the JSON messages too.

use std::collections::BTreeMap;

use harness::cli::replay::load;
use results::mcap_log::{Calibration, EpisodeLog, StepLog, Transform};

use super::{mentions, Scratch, Target};

fn recording(scratch: &Scratch) -> Vec<u8> {
    let path = scratch.path("seed.mcap");
    let camera = Calibration {
        width: 4,
        height: 4,
        fx: 4.0,
        fy: 4.0,
        cx: 2.0,
        cy: 2.0,
    };
    let png = results::png::rgb_png(4, 4, &[128u8; 4 * 4 * 3]).expect("a PNG");
    let mut log =
        EpisodeLog::create(&path, &[("front".into(), camera)], "ee_pose").expect("created");
    for step in 0..3usize {
        log.step(&StepLog {
            time_ns: step as u64 * 50_000_000,
            step,
            images: vec![("front".into(), png.clone())],
            transforms: vec![(
                "world".into(),
                "panda_hand".into(),
                Transform {
                    translation: [0.3, 0.0, 0.5 + 0.01 * step as f64],
                    rotation_xyzw: [0.0, 1.0, 0.0, 0.0],
                },
            )],
            joint_names: vec!["panda_joint1".into(), "panda_joint2".into()],
            joint_positions: vec![0.1, -0.7],
            joint_velocities: vec![0.0, 0.01],
            action: vec![0.3, 0.0, 0.5, 0.0, 1.0, 0.0, 0.0, 1.0],
            after_ns: (step as u64 + 1) * 50_000_000,
            success: step == 2,
            progress: None,
            state_hash: 0x1234_5678_9abc_def0 + step as u64,
        })
        .expect("a step");
    }
    let metadata: BTreeMap<String, String> = [
        ("task", "close_box"),
        ("variation", "0"),
        ("seed", "7"),
        ("policy", "expert"),
        ("action_mode", "ee_pose"),
        ("success_once", "true"),
        ("grasp", "attach"),
        ("perturbation", "object_mass=1"),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v.to_string()))
    .collect();
    log.finish(metadata).expect("finished");
    std::fs::read(path).expect("the recording reads back")
}

/// The same records without compression.
fn uncompressed(bytes: &[u8]) -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    let mut writer = mcap::WriteOptions::new()
        .compression(None)
        .profile("")
        .library("mind-harness")
        .create(&mut out)
        .expect("a writer");
    let mut channels = BTreeMap::new();
    for message in mcap::MessageStream::new(bytes).expect("a recording") {
        let message = message.expect("a message");
        let id = *channels.entry(message.channel.id).or_insert_with(|| {
            let schema = message.channel.schema.as_ref().expect("a schema");
            let schema_id = writer
                .add_schema(&schema.name, &schema.encoding, &schema.data)
                .expect("schema");
            writer
                .add_channel(schema_id, &message.channel.topic, "json", &BTreeMap::new())
                .expect("channel")
        });
        writer
            .write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: id,
                    sequence: message.sequence,
                    log_time: message.log_time,
                    publish_time: message.publish_time,
                },
                &message.data,
            )
            .expect("a message");
    }
    for record in mcap::read::LinearReader::new(bytes).expect("a recording") {
        if let mcap::records::Record::Metadata(m) = record.expect("a record") {
            writer.write_metadata(&m).expect("metadata");
        }
    }
    writer.finish().expect("finished");
    drop(writer);
    out.into_inner()
}

fn replay_target() -> Target {
    let scratch = Scratch::new();
    let compressed = recording(&scratch);
    let plain = uncompressed(&compressed);
    let path = scratch.path("episode.mcap");
    let named = path.clone();
    Target {
        name: &"mcap_replay",
        reads: "an MCAP recording (`harness replay`)",
        seeds: vec![compressed, plain],
        decode: Box::new(move |bytes| {
            let _keep = &scratch;
            std::fs::write(&path, bytes).expect("a scratch file");
            load(&path).map(|_| ()).map_err(|e| e.to_string())
        }),
        names_input: Box::new(move |m| mentions(m, &named)),
    }
}

pub(super) fn targets() -> Vec<Target> {
    vec![replay_target()]
}
