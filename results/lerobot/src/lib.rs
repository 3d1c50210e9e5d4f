//! LeRobot datasets from the harness's demonstrations (`harness-demos/1`, `policy::demos`) and
//! back: `harness export --format lerobot` writes one, `harness train --data` reads one.
//!
//! Both layouts are written as LeRobot writes them (`lerobot/datasets/utils.py`): v3.0, the
//! current one, with the frames of many episodes concatenated per parquet and per MP4 file and an
//! episode index that points into them; and v2.1 (one parquet and one MP4 per episode), which
//! openpi's training pipeline pins. Frames go into AV1 MP4s (rav1e, pure Rust, and an MP4 muxer
//! in Rust: no ffmpeg) or, with [`Video::None`], into the parquet files as PNG bytes, as
//! LeRobot's `image` features store them.
//!
//! A frame's row holds `observation.state` (the 7 joints and the gripper opening: the Python
//! environments' `agent_pos`, so that a policy trained on the export runs in them),
//! `harness.tcp_pose` (the measured TCP pose, which MinD's state adds), `action` in one action
//! mode, and LeRobot's index columns. `meta/harness.json` keeps what LeRobot has no place for (each episode's
//! task name, variation, seed and outcome, the renderer's look); LeRobot ignores it and an import
//! restores it.

mod av1_decode;
mod episode;
mod export;
mod features;
mod import;
mod import_video;
mod layout;
mod mp4;
mod stats;
mod table;
mod video;

pub use export::{export, ExportOptions, ExportSummary};
pub use features::{action_names, STATE_NAMES, TCP_KEY, TCP_NAMES};
pub use import::{import, is_lerobot_dataset, ImportSummary};

/// Which of LeRobot's layouts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Version {
    V30,
    V21,
}

impl Version {
    pub fn codebase_version(self) -> &'static str {
        match self {
            Version::V30 => "v3.0",
            Version::V21 => "v2.1",
        }
    }
}

/// How camera frames are stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Video {
    /// AV1 in MP4 (LeRobot's default codec), yuv420p, a keyframe every `gop` frames.
    Av1 { quantizer: u8, speed: u8, gop: u64 },
    /// PNG bytes inside the parquet files (LeRobot's `image` dtype): lossless, no decoder needed.
    None,
}

impl Video {
    /// rav1e's quantizer 100 (its default) and speed 10 (its fastest), and LeRobot's GOP of 2.
    pub const AV1_DEFAULT: Video = Video::Av1 {
        quantizer: 100,
        speed: 10,
        gop: 2,
    };
}

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The input cannot be used: it names the file or option and what to do.
    #[error("{0}")]
    Input(String),
    /// Writing failed (disk full, permissions): it names the path.
    #[error("{0}")]
    Io(String),
}

pub(crate) fn io_error(path: &std::path::Path, e: impl std::fmt::Display) -> Error {
    Error::Io(format!("{}: {e}", path.display()))
}

pub(crate) fn input_error(path: &std::path::Path, e: impl std::fmt::Display) -> Error {
    Error::Input(format!("{}: {e}", path.display()))
}
