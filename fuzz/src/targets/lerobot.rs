//! LeRobot datasets as `harness train --data` imports them: `meta/info.json` and a data parquet
//! file of a v3.0 export with PNG frames (the MP4 reader has its own mutation test in
//! `lerobot-format`).

use lerobot_format::{export, import, ExportOptions, Video};

use super::{demos, mentions, Scratch, Target};

const INFO: &str = "meta/info.json";
const DATA: &str = "data/chunk-000/file-000.parquet";

/// A two-episode export of 8-px frames: (its folder's files by relative path).
fn exported(scratch: &Scratch) -> Vec<(String, Vec<u8>)> {
    scratch.write("demos/manifest.json", &demos::manifest_of(2, &["front"], 8));
    let png = results::png::rgb_png(8, 8, &[90u8; 8 * 8 * 3]).expect("a PNG");
    for (episode, steps) in [("close_box-e000", 3), ("close_box-e001", 3)] {
        scratch.write(
            &format!("demos/{episode}/steps.jsonl"),
            &demos::steps(steps),
        );
        for step in 0..steps {
            scratch.write(&format!("demos/{episode}/front/{step:06}.png"), &png);
        }
    }
    let options = ExportOptions {
        video: Video::None,
        ..ExportOptions::default()
    };
    export(
        &scratch.path("demos"),
        &scratch.path("lerobot"),
        &options,
        &mut |_, _| {},
    )
    .expect("the export");
    let root = scratch.path("lerobot");
    let mut files = Vec::new();
    let mut stack = vec![root.clone()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(dir).expect("the export's folder") {
            let path = entry.expect("an entry").path();
            if path.is_dir() {
                stack.push(path);
            } else {
                let name = path
                    .strip_prefix(&root)
                    .expect("inside")
                    .display()
                    .to_string();
                files.push((name, std::fs::read(&path).expect("a file")));
            }
        }
    }
    files
}

fn target(name: &'static &'static str, reads: &'static str, file: &'static str) -> Target {
    let scratch = Scratch::new();
    let files = exported(&scratch);
    let seed = files
        .iter()
        .find(|(n, _)| n == file)
        .map(|(_, bytes)| bytes.clone())
        .expect("the export has the file");
    let (src, dst) = (scratch.path("dataset"), scratch.path("import"));
    let named = src.clone();
    for (n, bytes) in &files {
        scratch.write(&format!("dataset/{n}"), bytes);
    }
    Target {
        name,
        reads,
        seeds: vec![seed],
        decode: Box::new(move |bytes| {
            let _folder = &scratch;
            std::fs::write(src.join(file), bytes).expect("a scratch file");
            let _ = std::fs::remove_dir_all(&dst);
            import(&src, &dst).map(|_| ()).map_err(|e| e.to_string())
        }),
        names_input: Box::new(move |m| mentions(m, &named)),
    }
}

pub(super) fn targets() -> Vec<Target> {
    vec![
        target(
            &"lerobot_info",
            "a LeRobot dataset's `meta/info.json` (`harness train --data`)",
            INFO,
        ),
        target(
            &"lerobot_data",
            "a LeRobot dataset's data parquet file (`harness train --data`)",
            DATA,
        ),
    ]
}
