//! `harness-demos/1` → LeRobot: the frames table, the videos, the episode index, the tasks, the
//! statistics, `info.json` last (a folder without it is an unfinished export).

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use policy::demos::read_manifest;
use policy::ActionMode;
use serde_json::{json, Map, Value};

use crate::episode::{self, Frames};
use crate::features::{features, image_key, Shape, STATE_NAMES, TCP_KEY};
use crate::layout::{self, FileIndex};
use crate::stats::{Numeric, Pixels, Stats};
use crate::table::{frame_batch, frame_schema, write_rows, Offsets, Table};
use crate::video::Av1File;
use crate::{io_error, Error, Version, Video};

pub const ROBOT_TYPE: &str = "franka_panda";

#[derive(Debug, Clone)]
pub struct ExportOptions {
    pub version: Version,
    pub video: Video,
    /// The action column's mode [default: the episodes' own, which must then agree].
    pub action_mode: Option<ActionMode>,
    /// v3.0's file sizes before rolling over to the next file (MB).
    pub data_file_mb: u64,
    pub video_file_mb: u64,
}

impl Default for ExportOptions {
    fn default() -> Self {
        ExportOptions {
            version: Version::V30,
            video: Video::AV1_DEFAULT,
            action_mode: None,
            data_file_mb: layout::DATA_FILE_MB,
            video_file_mb: layout::VIDEO_FILE_MB,
        }
    }
}

#[derive(Debug, Clone)]
pub struct ExportSummary {
    pub episodes: usize,
    pub frames: usize,
    pub cameras: usize,
    pub action_mode: ActionMode,
    pub fps: u32,
    /// Everything written under the output folder.
    pub bytes: u64,
    pub seconds: f64,
}

/// Every feature's values over a set of frames.
#[derive(Default, Clone)]
struct Accumulated {
    numeric: BTreeMap<&'static str, Numeric>,
    pixels: Vec<Pixels>,
}

impl Accumulated {
    fn of(frames: &Frames, at: Offsets) -> Accumulated {
        let mut acc = Accumulated {
            pixels: vec![Pixels::default(); frames.images.len()],
            ..Default::default()
        };
        let as_f64 = |v: &[f32]| v.iter().map(|&x| x as f64).collect::<Vec<_>>();
        for k in 0..frames.len() {
            let timestamp = (k as f64 / at.fps as f64) as f32 as f64;
            let rows: [(&'static str, Vec<f64>); 8] = [
                ("observation.state", as_f64(&frames.state[k])),
                (TCP_KEY, as_f64(&frames.tcp[k])),
                ("action", as_f64(&frames.action[k])),
                ("timestamp", vec![timestamp]),
                ("frame_index", vec![k as f64]),
                ("episode_index", vec![at.episode_index as f64]),
                ("index", vec![(at.first_index + k as i64) as f64]),
                ("task_index", vec![at.task_index as f64]),
            ];
            for (name, values) in rows {
                acc.numeric.entry(name).or_default().push(&values);
            }
        }
        for (pixels, images) in acc.pixels.iter_mut().zip(&frames.images) {
            for image in images {
                pixels.push(&image.rgb);
            }
        }
        acc
    }

    fn extend(&mut self, other: &Accumulated) {
        for (name, values) in &other.numeric {
            self.numeric.entry(name).or_default().extend(values);
        }
        if self.pixels.is_empty() {
            self.pixels = vec![Pixels::default(); other.pixels.len()];
        }
        for (a, b) in self.pixels.iter_mut().zip(&other.pixels) {
            a.extend(b);
        }
    }

    /// Feature name → statistics.
    fn stats(&self, cameras: &[String]) -> Vec<(String, Stats)> {
        let mut out: Vec<(String, Stats)> = self
            .numeric
            .iter()
            .map(|(name, values)| (name.to_string(), values.stats()))
            .collect();
        for (camera, pixels) in cameras.iter().zip(&self.pixels) {
            out.push((image_key(camera), pixels.stats()));
        }
        out
    }
}

fn stats_json(stats: &[(String, Stats)], with_quantiles: bool) -> Value {
    let map: Map<String, Value> = stats
        .iter()
        .map(|(name, s)| (name.clone(), s.to_json(with_quantiles)))
        .collect();
    Value::Object(map)
}

fn dir_bytes(dir: &Path) -> u64 {
    std::fs::read_dir(dir).map_or(0, |entries| {
        entries
            .flatten()
            .map(|e| match e.file_type() {
                Ok(t) if t.is_dir() => dir_bytes(&e.path()),
                _ => e.metadata().map_or(0, |m| m.len()),
            })
            .sum()
    })
}

/// The v3.0 files being filled: the frames table and one video per camera.
struct Open {
    data: Option<(FileIndex, Table)>,
    videos: Vec<Option<(FileIndex, Av1File)>>,
}

/// Converts the demonstrations in `demos` into a LeRobot dataset at `out` (which must not
/// exist or be empty). `progress` is called after each episode with (done, total).
pub fn export(
    demos: &Path,
    out: &Path,
    options: &ExportOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<ExportSummary, Error> {
    let started = Instant::now();
    let manifest = read_manifest(demos).map_err(Error::Input)?;
    if manifest.episodes.is_empty() {
        return Err(Error::Input(format!(
            "{}: the dataset has no finished episodes",
            demos.display()
        )));
    }
    let mode = match options.action_mode {
        Some(mode) => mode,
        None => {
            let mode = manifest.episodes[0].action_mode;
            if let Some(other) = manifest.episodes.iter().find(|e| e.action_mode != mode) {
                return Err(Error::Input(format!(
                    "{}: episodes act in {} and {}; a LeRobot dataset has one action column, \
                     so choose one with --action-mode",
                    demos.display(),
                    mode.name(),
                    other.action_mode.name()
                )));
            }
            mode
        }
    };
    if std::fs::read_dir(out).is_ok_and(|mut entries| entries.next().is_some()) {
        return Err(Error::Input(format!(
            "--out {}: the folder is not empty; give a new one",
            out.display()
        )));
    }
    let fps = (1.0 / manifest.control_dt).round() as u32;
    let shape = Shape {
        cameras: manifest.cameras.clone(),
        image_size: manifest.image_size,
        mode,
        fps,
    };
    let (version, video) = (options.version, options.video);
    let embedded: &[String] = match video {
        Video::None => &shape.cameras,
        Video::Av1 { .. } => &[],
    };
    let schema = Arc::new(frame_schema(STATE_NAMES.len(), mode.dim(), embedded));
    let meta = out.join("meta");
    std::fs::create_dir_all(&meta).map_err(|e| io_error(&meta, e))?;

    let mut tasks: Vec<String> = Vec::new();
    let mut episode_rows: Vec<Value> = Vec::new();
    let mut total = Accumulated::default();
    let mut open = Open {
        data: None,
        videos: shape.cameras.iter().map(|_| None).collect(),
    };
    let mut frames_done = 0usize;
    let count = manifest.episodes.len();
    for (index, episode) in manifest.episodes.iter().enumerate() {
        let frames = episode::read(demos, episode, &shape.cameras, shape.image_size, mode)?;
        let task_index = match tasks.iter().position(|t| *t == episode.instruction) {
            Some(i) => i,
            None => {
                tasks.push(episode.instruction.clone());
                tasks.len() - 1
            }
        };
        let at = Offsets {
            episode_index: index as i64,
            first_index: frames_done as i64,
            task_index: task_index as i64,
            fps,
        };
        let batch = frame_batch(&schema, &frames, video == Video::None, at)?;
        let accumulated = Accumulated::of(&frames, at);
        let episode_stats = accumulated.stats(&shape.cameras);
        total.extend(&accumulated);
        let mut row = json!({
            "episode_index": index,
            "tasks": [episode.instruction],
            "length": frames.len(),
        });
        match version {
            Version::V21 => {
                let mut table = Table::create(
                    &out.join(layout::episode_path(index as u64, None)),
                    schema.clone(),
                )?;
                table.write(&batch)?;
                table.close()?;
                if let Video::Av1 {
                    quantizer,
                    speed,
                    gop,
                } = video
                {
                    let settings = (quantizer, speed, gop);
                    encode_cameras(
                        &shape,
                        &frames,
                        |c| {
                            let key = image_key(&shape.cameras[c]);
                            let path = out.join(layout::episode_path(index as u64, Some(&key)));
                            Av1File::create(&path, shape.image_size, fps, settings).map(Some)
                        },
                        &mut vec_of_none(shape.cameras.len()),
                        true,
                    )?;
                }
                append_jsonl(&meta.join("episodes.jsonl"), &row)?;
                let stats = json!({"episode_index": index,
                                   "stats": stats_json(&episode_stats, false)});
                append_jsonl(&meta.join("episodes_stats.jsonl"), &stats)?;
            }
            Version::V30 => {
                let limit = options.data_file_mb * 1_000_000;
                let (data_index, table) = match open.data.take() {
                    Some((i, table)) if table.bytes() < limit => (i, table),
                    Some((i, table)) => {
                        table.close()?;
                        let next = i.next();
                        (
                            next,
                            Table::create(&out.join(next.path(None)), schema.clone())?,
                        )
                    }
                    None => {
                        let first = FileIndex::default();
                        (
                            first,
                            Table::create(&out.join(first.path(None)), schema.clone())?,
                        )
                    }
                };
                let mut table = table;
                table.write(&batch)?;
                open.data = Some((data_index, table));
                row["data/chunk_index"] = json!(data_index.chunk);
                row["data/file_index"] = json!(data_index.file);
                row["dataset_from_index"] = json!(frames_done);
                row["dataset_to_index"] = json!(frames_done + frames.len());
                if let Video::Av1 {
                    quantizer,
                    speed,
                    gop,
                } = video
                {
                    let settings = (quantizer, speed, gop);
                    let limit = options.video_file_mb * 1_000_000;
                    // Roll each camera's file over before the episode, as LeRobot does.
                    for (c, slot) in open.videos.iter_mut().enumerate() {
                        let key = image_key(&shape.cameras[c]);
                        let next = match slot.take() {
                            Some((i, file)) if file.bytes < limit => Some((i, file)),
                            Some((i, file)) => {
                                file.finish()?;
                                let next = i.next();
                                let path = out.join(next.path(Some(&key)));
                                Some((
                                    next,
                                    Av1File::create(&path, shape.image_size, fps, settings)?,
                                ))
                            }
                            None => {
                                let first = FileIndex::default();
                                let path = out.join(first.path(Some(&key)));
                                Some((
                                    first,
                                    Av1File::create(&path, shape.image_size, fps, settings)?,
                                ))
                            }
                        };
                        *slot = next;
                    }
                    let spans =
                        encode_cameras(&shape, &frames, |_| Ok(None), &mut open.videos, false)?;
                    for (c, (from, to)) in spans.into_iter().enumerate() {
                        let key = image_key(&shape.cameras[c]);
                        let (i, _) = open.videos[c].as_ref().expect("opened above");
                        row[format!("videos/{key}/chunk_index")] = json!(i.chunk);
                        row[format!("videos/{key}/file_index")] = json!(i.file);
                        row[format!("videos/{key}/from_timestamp")] = json!(from);
                        row[format!("videos/{key}/to_timestamp")] = json!(to);
                    }
                }
                for (name, stats) in &episode_stats {
                    for (stat, values) in stats.entries(true) {
                        let value = if stats.image {
                            json!(values.iter().map(|v| json!([[v]])).collect::<Vec<_>>())
                        } else {
                            json!(values)
                        };
                        row[format!("stats/{name}/{stat}")] = value;
                    }
                    row[format!("stats/{name}/count")] = json!([stats.count]);
                }
                row["meta/episodes/chunk_index"] = json!(0);
                row["meta/episodes/file_index"] = json!(0);
                episode_rows.push(row);
            }
        }
        frames_done += frames.len();
        progress(index + 1, count);
    }
    if let Some((_, table)) = open.data.take() {
        table.close()?;
    }
    for (_, file) in open.videos.into_iter().flatten() {
        file.finish()?;
    }

    let stats = total.stats(&shape.cameras);
    let with_quantiles = version == Version::V30;
    write_json(
        &meta.join("stats.json"),
        &stats_json(&stats, with_quantiles),
    )?;
    match version {
        Version::V30 => {
            write_rows(
                &meta.join("episodes/chunk-000/file-000.parquet"),
                &episode_rows,
                None,
            )?;
            let rows: Vec<Value> = tasks
                .iter()
                .enumerate()
                .map(|(i, task)| json!({"task_index": i, "task": task}))
                .collect();
            write_rows(&meta.join("tasks.parquet"), &rows, Some("task"))?;
        }
        Version::V21 => {
            for (i, task) in tasks.iter().enumerate() {
                append_jsonl(
                    &meta.join("tasks.jsonl"),
                    &json!({"task_index": i, "task": task}),
                )?;
            }
        }
    }
    let harness = json!({
        "format": "harness-lerobot/1",
        "source": demos.display().to_string(),
        "action_mode": mode.name(),
        "control_dt": manifest.control_dt,
        "appearance": manifest.appearance,
        "harness_version": env!("CARGO_PKG_VERSION"),
        "episodes": manifest.episodes.iter().enumerate().map(|(i, e)| json!({
            "episode_index": i, "task": e.task, "variation": e.variation,
            "variation_name": e.variation_name, "seed": e.seed, "success": e.success,
            "recorded_action_mode": e.action_mode.name(),
        })).collect::<Vec<_>>(),
    });
    write_json(&meta.join("harness.json"), &harness)?;
    let has_video = matches!(video, Video::Av1 { .. });
    let mut info = json!({
        "codebase_version": version.codebase_version(),
        "robot_type": ROBOT_TYPE,
        "total_episodes": count,
        "total_frames": frames_done,
        "total_tasks": tasks.len(),
    });
    match version {
        Version::V30 => {
            info["chunks_size"] = json!(layout::CHUNK_SIZE);
            info["data_files_size_in_mb"] = json!(options.data_file_mb);
            info["video_files_size_in_mb"] = json!(options.video_file_mb);
        }
        Version::V21 => {
            let videos = if has_video {
                count * shape.cameras.len()
            } else {
                0
            };
            info["total_videos"] = json!(videos);
            info["total_chunks"] = json!((count as u64).div_ceil(layout::CHUNK_SIZE));
            info["chunks_size"] = json!(layout::CHUNK_SIZE);
        }
    }
    info["fps"] = json!(fps);
    info["splits"] = json!({"train": format!("0:{count}")});
    info["data_path"] = json!(layout::data_path_template(version));
    info["video_path"] = match has_video {
        true => json!(layout::video_path_template(version)),
        false => Value::Null,
    };
    info["features"] = Value::Object(features(&shape, video, version));
    write_json(&meta.join("info.json"), &info)?;
    Ok(ExportSummary {
        episodes: count,
        frames: frames_done,
        cameras: shape.cameras.len(),
        action_mode: mode,
        fps,
        bytes: dir_bytes(out),
        seconds: started.elapsed().as_secs_f64(),
    })
}

fn vec_of_none(n: usize) -> Vec<Option<(FileIndex, Av1File)>> {
    (0..n).map(|_| None).collect()
}

/// Encodes each camera's frames into its file, the cameras side by side; `create` opens a
/// camera's file where `files` has none, and `finish` closes them after (v2.1's per-episode files).
fn encode_cameras(
    shape: &Shape,
    frames: &Frames,
    create: impl Fn(usize) -> Result<Option<Av1File>, Error> + Sync,
    files: &mut [Option<(FileIndex, Av1File)>],
    finish: bool,
) -> Result<Vec<(f64, f64)>, Error> {
    let results: Vec<Result<(f64, f64), Error>> = std::thread::scope(|scope| {
        let handles: Vec<_> = files
            .iter_mut()
            .enumerate()
            .map(|(c, slot)| {
                let images = &frames.images[c];
                let create = &create;
                scope.spawn(move || {
                    if slot.is_none() {
                        *slot = create(c)?.map(|file| (FileIndex::default(), file));
                    }
                    let (_, file) = slot.as_mut().expect("a file for every camera");
                    let span = file.append(images)?;
                    if finish {
                        let (_, file) = slot.take().expect("just used");
                        file.finish()?;
                    }
                    Ok(span)
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("an encoder thread panicked"))
            .collect()
    });
    debug_assert_eq!(results.len(), shape.cameras.len());
    results.into_iter().collect()
}

fn write_json(path: &Path, value: &Value) -> Result<(), Error> {
    let text = serde_json::to_string_pretty(value).expect("JSON serialises") + "\n";
    std::fs::write(path, text).map_err(|e| io_error(path, e))
}

fn append_jsonl(path: &Path, value: &Value) -> Result<(), Error> {
    use std::io::Write;
    let mut file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .map_err(|e| io_error(path, e))?;
    writeln!(file, "{value}").map_err(|e| io_error(path, e))
}
