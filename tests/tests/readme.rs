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
