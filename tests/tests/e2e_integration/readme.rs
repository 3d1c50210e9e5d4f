//! The README's `harness robot` examples work as written.

use std::process::Command;

use e2e::{harness_bin, stderr};

#[test]
fn readme_robot_examples_run() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let readme = std::fs::read_to_string(format!("{root}/README.md")).unwrap();
    let examples: Vec<&str> = readme
        .lines()
        .filter_map(|l| l.trim().strip_prefix("cargo run -p harness -- robot "))
        .collect();
    assert!(examples.len() >= 5, "the README lost its robot examples");
    for example in examples {
        let output = Command::new(harness_bin())
            .arg("robot")
            .args(example.split_whitespace())
            .current_dir(root)
            .output()
            .unwrap();
        assert!(
            output.status.success(),
            "README example `robot {example}` failed: {}",
            stderr(&output)
        );
    }
}

/// The README's `cargo run --release -p harness [--features F] -- ...` examples that run MinD.
fn mind_examples(readme: &str) -> Vec<&str> {
    readme
        .lines()
        .filter_map(|l| {
            // The binary under test has every opt-in feature these examples ask for.
            let rest = l.trim().strip_prefix("cargo run --release -p harness ")?;
            let rest = match rest.strip_prefix("--features ") {
                Some(features) => features.split_once(' ')?.1,
                None => rest,
            };
            rest.strip_prefix("-- ")
        })
        .map(|l| l.split(" #").next().unwrap().trim())
        // `serve` runs until stopped (tested in remote_cli.rs); `--checkpoint DIR` examples need
        // a training run first (the shipped checkpoint, the default, is run).
        .filter(|l| {
            l.contains("--policy mind") && !l.contains("--checkpoint") && !l.starts_with("serve")
        })
        .collect()
}

const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/..");

#[test]
fn readme_mind_examples_run() {
    let readme = std::fs::read_to_string(format!("{ROOT}/README.md")).unwrap();
    let examples: Vec<&str> = mind_examples(&readme)
        .into_iter()
        .filter(|l| !l.contains("--device wgpu"))
        .collect();
    assert!(examples.len() >= 3, "the README lost its MinD examples");
    run_examples(&examples, ROOT);
}

/// The `--device wgpu` examples, in a test of their own so that they run beside the others. On
/// CI's software rasteriser burn's autotuner timing each new kernel is most of their time, so
/// they ask it for the fewest candidates (their point is that they run;
/// policy/mind/tests/mind_integration/device.rs checks what wgpu computes). Its results persist
/// in `target/environment/`, which a warm run reuses.
#[test]
fn readme_wgpu_examples_run() {
    let readme = std::fs::read_to_string(format!("{ROOT}/README.md")).unwrap();
    let examples: Vec<&str> = mind_examples(&readme)
        .into_iter()
        .filter(|l| l.contains("--device wgpu"))
        .collect();
    assert!(
        !examples.is_empty(),
        "the README lost its --device wgpu example"
    );
    run_examples(&examples, ROOT);
}

/// Runs each example shortened (one trial of a few steps, or one call of a benchmark) from `cwd`.
fn run_examples(examples: &[&str], cwd: &str) {
    let tmp = tempfile::tempdir().unwrap();
    for (i, example) in examples.iter().enumerate() {
        let mut args: Vec<String> = Vec::new();
        let mut words = example.split_whitespace();
        while let Some(word) = words.next() {
            // The size and place of a run are the test's to set.
            if ["--out", "--runs", "--trials", "--workers"].contains(&word) {
                words.next();
            } else {
                args.push(word.to_string());
            }
        }
        // A task set only multiplies the same code (and a robustness example's conditions): one
        // task of the set runs.
        let set = args.iter().position(|a| a == "--task").map(|i| i + 1);
        if let Some(value) = set.and_then(|i| args.get_mut(i)) {
            if ["rlbench", "real", "all"].contains(&value.as_str()) {
                *value = "close_box".to_string();
            }
        }
        // Shortened: one trial of a few steps each, but every other option as written.
        if args[0] == "bench" {
            args.extend(["--calls", "1", "--warmup", "0"].map(String::from));
        } else {
            let out = tmp.path().join(i.to_string());
            // One worker: a second would only load and warm up a second copy of the policy (on
            // `--device wgpu`, compiling every kernel again beside the first).
            args.extend(
                [
                    "--trials",
                    "1",
                    "--max-steps",
                    "3",
                    "--workers",
                    "1",
                    "--out",
                ]
                .map(String::from),
            );
            args.push(out.to_str().unwrap().to_string());
        }
        let mut command = Command::new(harness_bin());
        command.args(&args).current_dir(cwd);
        if example.contains("--device wgpu") && std::env::var_os("CUBECL_AUTOTUNE_LEVEL").is_none()
        {
            command.env("CUBECL_AUTOTUNE_LEVEL", "minimal");
        }
        let output = command.output().unwrap();
        assert!(
            output.status.success(),
            "README example `{example}` failed: {}",
            stderr(&output)
        );
    }
}
