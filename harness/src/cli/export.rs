//! `harness export`: a `harness collect` dataset in another tool's format (LeRobot's, for
//! training ACT, Diffusion Policy, SmolVLA or pi0 on the harness's tasks). The writer is
//! `lerobot_format`.

use std::path::PathBuf;

use clap::{Args, ValueEnum};

use crate::failure::Failure;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// A LeRobotDataset (`LeRobotDataset(repo_id, root=DIR)` loads it).
    Lerobot,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum LerobotVersion {
    /// v3.0, the current layout: many episodes per parquet and MP4 file, an episode index.
    #[value(name = "3.0")]
    V30,
    /// v2.1: one parquet and one MP4 per episode (what openpi's training pipeline pins).
    #[value(name = "2.1")]
    V21,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum VideoCodec {
    /// AV1 in MP4, yuv420p (LeRobot's default codec), encoded by rav1e.
    Av1,
    /// No video: each frame as PNG inside the parquet files (LeRobot's `image` features);
    /// lossless and about 7x larger.
    None,
}

#[derive(Debug, Args)]
pub struct ExportArgs {
    /// The dataset folder `harness collect` wrote.
    #[arg(value_name = "DATA")]
    pub data: PathBuf,
    #[arg(long, value_enum, default_value = "lerobot")]
    pub format: Format,
    /// The new dataset's folder (must not exist or be empty).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    #[arg(long, value_enum, default_value = "3.0")]
    pub lerobot_version: LerobotVersion,
    /// How camera frames are stored.
    #[arg(long, value_enum, default_value = "av1")]
    pub video: VideoCodec,
    /// The action column's mode: joint_velocity, joint_position, joint_position_delta, ee_delta
    /// or ee_pose [default: the mode the episodes were collected in]. Every mode is derived from
    /// the commanded targets, so any can be chosen.
    #[arg(long)]
    pub action_mode: Option<String>,
    /// AV1 quantizer, 0 (best) to 255: rav1e's scale, not x264's CRF.
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u8))]
    pub quantizer: u8,
    /// rav1e speed preset, 0 (slowest, best) to 10 (fastest).
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u8).range(0..=10))]
    pub speed: u8,
    /// Frames between AV1 keyframes (LeRobot's default 2 keeps random access in training fast).
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u64).range(1..))]
    pub gop: u64,
    /// v3.0: a data file is closed and the next one started once it passes this size (MB;
    /// LeRobot's `data_files_size_in_mb`). An episode never spans two files.
    #[arg(long, default_value_t = 100, value_name = "MB")]
    pub data_file_mb: u64,
    /// v3.0: likewise for each camera's video files (LeRobot's `video_files_size_in_mb`).
    #[arg(long, default_value_t = 200, value_name = "MB")]
    pub video_file_mb: u64,
}

pub fn export(args: ExportArgs) -> Result<(), Failure> {
    #[cfg(feature = "lerobot")]
    return write(args);
    #[cfg(not(feature = "lerobot"))]
    {
        let _ = args;
        Err(Failure::not_built("harness export", "lerobot"))
    }
}

#[cfg(feature = "lerobot")]
fn write(args: ExportArgs) -> Result<(), Failure> {
    use lerobot_format::{ExportOptions, Version, Video};
    use std::io::IsTerminal;

    let Format::Lerobot = args.format;
    let action_mode = args
        .action_mode
        .as_deref()
        .map(|name| {
            crate::run::config::parse_action_mode(name)
                .map_err(|e| Failure::Input(format!("--action-mode {name}: {e}")))
        })
        .transpose()?;
    let options = ExportOptions {
        version: match args.lerobot_version {
            LerobotVersion::V30 => Version::V30,
            LerobotVersion::V21 => Version::V21,
        },
        video: match args.video {
            VideoCodec::None => Video::None,
            VideoCodec::Av1 => Video::Av1 {
                quantizer: args.quantizer,
                speed: args.speed,
                gop: args.gop,
            },
        },
        action_mode,
        data_file_mb: args.data_file_mb,
        video_file_mb: args.video_file_mb,
    };
    let bar = std::io::stderr().is_terminal().then(|| {
        let bar = indicatif::ProgressBar::new(0);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{elapsed_precise} [{bar:30}] {pos}/{len} episodes exported, eta {eta}",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        bar
    });
    let mut progress = |done: usize, total: usize| match &bar {
        Some(bar) => {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
        }
        None => tracing::info!("exported {done}/{total} episodes"),
    };
    let summary = lerobot_format::export(&args.data, &args.out, &options, &mut progress).map_err(
        |e| match e {
            lerobot_format::Error::Input(m) => Failure::Input(m),
            lerobot_format::Error::Io(m) => Failure::Io(m),
        },
    )?;
    if let Some(bar) = bar {
        bar.finish_and_clear();
    }
    let video = match args.video {
        VideoCodec::Av1 => format!(
            "AV1 (rav1e quantizer {}, speed {}, keyframe every {})",
            args.quantizer, args.speed, args.gop
        ),
        VideoCodec::None => "PNG frames in the parquet files".into(),
    };
    println!(
        "wrote LeRobot v{} dataset {}: {} episodes, {} frames at {} fps, {} camera(s) as {video}, \
         action {}",
        options.version.codebase_version().trim_start_matches('v'),
        args.out.display(),
        summary.episodes,
        summary.frames,
        summary.fps,
        summary.cameras,
        summary.action_mode.name(),
    );
    println!(
        "size {:.2} MB ({:.1} kB per episode); {:.1} s wall time, {:.0} frames/s exported (every \
         camera of a frame counts once)",
        summary.bytes as f64 / 1e6,
        summary.bytes as f64 / 1e3 / summary.episodes as f64,
        summary.seconds,
        summary.frames as f64 / summary.seconds,
    );
    Ok(())
}
