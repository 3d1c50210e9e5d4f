//! Helpers for the end-to-end tests in `tests/tests/`: run the real `harness` binary.

use std::path::PathBuf;
use std::process::{Command, Output};
use std::sync::OnceLock;

/// The `harness` binary of this build profile, built first so that `cargo test -p e2e` alone never
/// tests a stale binary.
pub fn harness_bin() -> PathBuf {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| {
        // target/<profile>/deps/e2e-<hash> -> target/<profile>/harness
        let exe = std::env::current_exe().expect("test executable path");
        let profile_dir = exe
            .parent()
            .and_then(|d| d.parent())
            .expect("target/<profile>");
        let profile = profile_dir
            .file_name()
            .unwrap()
            .to_string_lossy()
            .to_string();
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_string());
        let mut build = Command::new(cargo);
        build.args(["build", "--quiet", "-p", "harness", "--bin", "harness"]);
        match profile.as_str() {
            "debug" => {}
            "release" => {
                build.arg("--release");
            }
            other => {
                build.args(["--profile", other]);
            }
        }
        let status = build
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .status()
            .expect("run cargo build -p harness");
        assert!(status.success(), "cargo build -p harness failed");
        let bin = profile_dir.join(format!("harness{}", std::env::consts::EXE_SUFFIX));
        assert!(bin.is_file(), "{} was not built", bin.display());
        bin
    })
    .clone()
}

/// Runs `harness ARGS...` and returns its output.
pub fn harness(args: &[&str]) -> Output {
    Command::new(harness_bin())
        .args(args)
        .env_remove("RUST_LOG")
        .output()
        .expect("run harness")
}

pub fn stdout(output: &Output) -> String {
    String::from_utf8_lossy(&output.stdout).into_owned()
}

pub fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}
