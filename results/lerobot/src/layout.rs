//! Where LeRobot keeps each file, and its defaults for splitting them.

use crate::Version;

/// Files per chunk folder (LeRobot's `DEFAULT_CHUNK_SIZE`).
pub const CHUNK_SIZE: u64 = 1000;
/// A v3.0 data file is closed once it passes this size (`DEFAULT_DATA_FILE_SIZE_IN_MB`).
pub const DATA_FILE_MB: u64 = 100;
/// Likewise for a video file (`DEFAULT_VIDEO_FILE_SIZE_IN_MB`).
pub const VIDEO_FILE_MB: u64 = 200;

pub fn data_path_template(version: Version) -> &'static str {
    match version {
        Version::V30 => "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet",
        Version::V21 => "data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet",
    }
}

pub fn video_path_template(version: Version) -> &'static str {
    match version {
        Version::V30 => "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4",
        Version::V21 => {
            "videos/chunk-{episode_chunk:03d}/{video_key}/episode_{episode_index:06d}.mp4"
        }
    }
}

/// A v3.0 file's place: `chunk-{chunk:03}/file-{file:03}`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FileIndex {
    pub chunk: u64,
    pub file: u64,
}

impl FileIndex {
    pub fn next(self) -> FileIndex {
        if self.file + 1 >= CHUNK_SIZE {
            FileIndex {
                chunk: self.chunk + 1,
                file: 0,
            }
        } else {
            FileIndex {
                chunk: self.chunk,
                file: self.file + 1,
            }
        }
    }

    /// The v3.0 path of this data file, or of a video file of `video_key`.
    pub fn path(self, video_key: Option<&str>) -> String {
        let (chunk, file) = (self.chunk, self.file);
        match video_key {
            None => format!("data/chunk-{chunk:03}/file-{file:03}.parquet"),
            Some(key) => format!("videos/{key}/chunk-{chunk:03}/file-{file:03}.mp4"),
        }
    }
}

/// The v2.1 path of an episode's data file, or of its video of `video_key`.
pub fn episode_path(episode: u64, video_key: Option<&str>) -> String {
    let chunk = episode / CHUNK_SIZE;
    match video_key {
        None => format!("data/chunk-{chunk:03}/episode_{episode:06}.parquet"),
        Some(key) => format!("videos/chunk-{chunk:03}/{key}/episode_{episode:06}.mp4"),
    }
}
