//! How a command fails: the message for the user and the exit code that scripts can branch on.

use std::fmt;

/// Exit codes: 1 when the command ran but the answer is negative (an unreachable IK target),
/// 2 when the input is unusable (bad arguments, a malformed URDF), like clap's own usage errors,
/// 3 when an output cannot be written (disk full, permission denied), 128 + N when signal N
/// (SIGINT 130, SIGTERM 143) stopped a run.
#[derive(Debug)]
pub enum Failure {
    /// The input cannot be used; the message names it and says what to do.
    Input(String),
    /// Writing an output failed; the message names the path and the system's reason.
    Io(String),
    /// The command ran and the result is a failure (e.g. IK did not converge).
    Negative(String),
    /// The requested feature does not exist yet.
    NotYet(String),
    /// A signal stopped the command (its number, and what was kept).
    Interrupted(i32, String),
}

impl Failure {
    pub fn exit_code(&self) -> u8 {
        match self {
            Failure::Negative(_) | Failure::NotYet(_) => 1,
            Failure::Input(_) => 2,
            Failure::Io(_) => 3,
            Failure::Interrupted(signal, _) => (128 + signal).clamp(0, 255) as u8,
        }
    }
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Failure::Input(m)
            | Failure::Io(m)
            | Failure::Negative(m)
            | Failure::NotYet(m)
            | Failure::Interrupted(_, m) => f.write_str(m),
        }
    }
}

impl std::error::Error for Failure {}

impl Failure {
    /// A failure to write `path`.
    pub fn io(path: &std::path::Path, error: impl fmt::Display) -> Failure {
        Failure::Io(format!("cannot write {}: {error}", path.display()))
    }

    /// `what` needs cargo feature `feature`, which this build was made without (see the README's
    /// features table).
    pub fn not_built(what: &str, feature: &str) -> Failure {
        Failure::Input(format!(
            "{what}: this harness was built without cargo feature `{feature}`; rebuild with \
             `cargo build --release -p harness --features {feature}` (or run it with `cargo run \
             --release -p harness --features {feature} -- ...`)"
        ))
    }
}

/// Turns any error about the user's input into [`Failure::Input`].
pub fn input<E: fmt::Display>(err: E) -> Failure {
    Failure::Input(err.to_string())
}

#[cfg(test)]
mod tests {
    use super::Failure;

    #[test]
    fn a_missing_feature_is_an_input_error_that_names_it_and_the_rebuild() {
        let failure = Failure::not_built("harness export", "lerobot");
        assert_eq!(failure.exit_code(), 2);
        let message = failure.to_string();
        assert!(message.starts_with("harness export: "), "{message}");
        assert!(
            message.contains("cargo build --release -p harness --features lerobot"),
            "{message}"
        );
    }
}
