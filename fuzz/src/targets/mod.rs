//! The decoders of outside input, each as a [`Target`] with valid inputs to mutate. A target
//! decodes the way the harness does: through the same function, from a file where the harness
//! reads a file, so that the error a user would see is the one checked.

mod checkpoint;
mod demos;
mod lerobot;
mod recording;
mod remote;
mod robot;
mod run;

use std::path::{Path, PathBuf};

pub use crate::drive::Target;

/// Every target, in the order of the README's table.
pub fn all() -> Vec<Target> {
    let mut targets = Vec::new();
    targets.extend(robot::targets());
    targets.extend(run::targets());
    targets.extend(remote::targets());
    targets.extend(checkpoint::targets());
    targets.extend(recording::targets());
    targets.extend(demos::targets());
    targets.extend(lerobot::targets());
    targets
}

/// The names of every target.
pub fn names() -> Vec<&'static str> {
    all().iter().map(|t| *t.name).collect()
}

/// A folder of its own for one target's files (removed when the target is dropped).
pub(crate) struct Scratch {
    dir: tempfile::TempDir,
}

impl Scratch {
    pub(crate) fn new() -> Scratch {
        Scratch {
            dir: tempfile::Builder::new()
                .prefix("fuzz-decoders-")
                .tempdir()
                .expect("a temporary folder"),
        }
    }

    pub(crate) fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    /// Writes `bytes` to `name` (folders created) and returns its path.
    pub(crate) fn write(&self, name: &str, bytes: &[u8]) -> PathBuf {
        let path = self.path(name);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).expect("a scratch folder");
        }
        std::fs::write(&path, bytes).expect("a scratch file");
        path
    }
}

/// An error names `path` when it holds the path or the file's name in its folder.
pub(crate) fn mentions(message: &str, path: &Path) -> bool {
    message.contains(&path.display().to_string())
}
