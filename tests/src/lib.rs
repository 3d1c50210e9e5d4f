//! Helpers for the end-to-end tests in `tests/tests/e2e_integration/`: run the real `harness` binary.

use std::path::PathBuf;
use std::process::{Command, Output};
use std::sync::OnceLock;

/// The `harness` binary of this build profile, as `cargo test --workspace` builds it (the harness
/// package has integration tests, so cargo builds its binary in the same run). Building it from here
/// would resolve the workspace's features differently and rebuild every dependency.
pub fn harness_bin() -> PathBuf {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| {
        // target/<profile>/deps/e2e-<hash> -> target/<profile>/harness
        let exe = std::env::current_exe().expect("test executable path");
        let profile_dir = exe.parent().and_then(|d| d.parent()).expect("target/<profile>");
        let bin = profile_dir.join(format!("harness{}", std::env::consts::EXE_SUFFIX));
        assert!(
            bin.is_file(),
            "{} is missing: run the end-to-end tests with `cargo test --workspace`, which builds it",
            bin.display()
        );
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

/// Runs `harness ARGS...`, fails the test with its stderr unless it succeeded, and returns stdout.
pub fn run_ok(args: &[&str]) -> String {
    let output = harness(args);
    assert!(
        output.status.success(),
        "harness {args:?} failed: {}",
        stderr(&output)
    );
    stdout(&output)
}

/// The value of an environment variable a check needs (`HARNESS_PYTHON`, `HARNESS_CHROMIUM`).
/// Unset, the check is skipped and says so on the terminal (past the test harness's output
/// capture, so that `cargo test` shows it); under CI (`CI` set) an unset one fails the test, so
/// that nothing is skipped there.
pub fn required_env(name: &str, check: &str) -> Option<String> {
    if let Ok(value) = std::env::var(name) {
        return Some(value);
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "{name} is not set under CI: .ci/run sets it for {check}"
    );
    use std::io::Write;
    let _ = writeln!(
        std::io::stderr(),
        "SKIPPED {check}: {name} is not set (CI sets it)"
    );
    None
}
