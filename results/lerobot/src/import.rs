//! LeRobot → `harness-demos/1`, so that `harness train` reads a LeRobot dataset as it reads its
//! own: v3.0 or v2.1, a `front` camera stored as images (PNG) in the parquet files
//! (or as AV1 video, decoded by `import_video`),
//! `observation.state` in the harness's layout (7 joints and the gripper opening) and `action` in
//! one of the harness's modes, recognised by the features' names (what `harness export` writes).
//! The TCP pose MinD also reads comes from `harness.tcp_pose` where the dataset has it, and
//! otherwise from the Panda's forward kinematics in the robot's base frame.

use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};

use arrow_array::cast::AsArray;
use arrow_array::types::{Float32Type, Float64Type, Int64Type};
use arrow_array::{Array, ArrayRef, RecordBatch};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use policy::demos::{write_manifest, DemoEpisode, DemoStep, Manifest, FORMAT};
use policy::{ActionMode, RobotState};
use serde_json::Value;

use crate::features::{mode_from_action_names, STATE_NAMES, TCP_KEY, TCP_NAMES};
use crate::{input_error, io_error, Error};

#[derive(Debug, Clone)]
pub struct ImportSummary {
    pub episodes: usize,
    pub frames: usize,
    pub action_mode: ActionMode,
    pub cameras: Vec<String>,
}

/// A LeRobot dataset is a folder with `meta/info.json`.
pub fn is_lerobot_dataset(dir: &Path) -> bool {
    dir.join("meta/info.json").is_file()
}

struct Row {
    frame_index: i64,
    task_index: i64,
    state: Vec<f64>,
    tcp: Vec<f64>,
    action: Vec<f64>,
    /// PNG bytes per camera.
    images: Vec<Vec<u8>>,
}

fn strings(value: &Value) -> Vec<String> {
    value
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|v| v.as_str().map(String::from))
                .collect()
        })
        .unwrap_or_default()
}

/// Converts the LeRobot dataset at `src` into a harness dataset at `dst` (created; must not
/// hold one already).
pub fn import(src: &Path, dst: &Path) -> Result<ImportSummary, Error> {
    let info_path = src.join("meta/info.json");
    let text = std::fs::read_to_string(&info_path).map_err(|e| input_error(&info_path, e))?;
    let info: Value = serde_json::from_str(&text).map_err(|e| input_error(&info_path, e))?;
    let bad = |what: String| input_error(&info_path, what);
    let version = info["codebase_version"].as_str().unwrap_or("");
    if !matches!(version, "v3.0" | "v2.1" | "v2.0") {
        return Err(bad(format!(
            "codebase_version {version:?}; the harness reads v3.0 and v2.1"
        )));
    }
    let fps = info["fps"]
        .as_f64()
        .filter(|f| *f > 0.0)
        .ok_or_else(|| bad("no positive fps".into()))?;
    let features = info["features"]
        .as_object()
        .ok_or_else(|| bad("no features".into()))?;
    let state_names = strings(
        &features
            .get("observation.state")
            .cloned()
            .unwrap_or_default()["names"],
    );
    if state_names != STATE_NAMES {
        return Err(bad(format!(
            "observation.state is named {state_names:?}; the harness reads its own layout {STATE_NAMES:?} \
             (the 7 arm joints in rad, the gripper opening in m)"
        )));
    }
    if let Some(tcp) = features.get(TCP_KEY) {
        if strings(&tcp["names"]) != TCP_NAMES {
            return Err(bad(format!("{TCP_KEY} is not named {TCP_NAMES:?}")));
        }
    }
    let action_names = strings(&features.get("action").cloned().unwrap_or_default()["names"]);
    let mode = mode_from_action_names(&action_names).ok_or_else(|| {
        bad(format!(
            "action is named {action_names:?}, which is none of the harness's action modes \
             (see `lerobot_format::action_names`)"
        ))
    })?;
    let mut cameras = Vec::new();
    let mut video_cameras = Vec::new();
    let mut side = 0u32;
    for (key, feature) in features {
        let Some(camera) = key.strip_prefix("observation.images.") else {
            continue;
        };
        match feature["dtype"].as_str() {
            Some("image") => {}
            Some("video") => video_cameras.push(camera.to_string()),
            other => return Err(bad(format!("{key} has dtype {other:?}"))),
        }
        let shape: Vec<u64> = feature["shape"]
            .as_array()
            .map(|a| a.iter().filter_map(Value::as_u64).collect())
            .unwrap_or_default();
        if shape.len() != 3 || shape[0] != shape[1] || shape[2] != 3 {
            return Err(bad(format!(
                "{key} has shape {shape:?}; square RGB frames are needed"
            )));
        }
        side = shape[0] as u32;
        cameras.push(camera.to_string());
    }
    if !cameras.iter().any(|c| c == "front") {
        return Err(bad(format!(
            "no observation.images.front; MinD trains on the front camera (the dataset has {cameras:?})"
        )));
    }
    let image_cameras: Vec<String> = cameras
        .iter()
        .filter(|c| !video_cameras.contains(c))
        .cloned()
        .collect();
    let tasks = read_tasks(src)?;
    let harness_meta: Option<Value> = std::fs::read_to_string(src.join("meta/harness.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());

    let mut episodes: BTreeMap<i64, Vec<Row>> = BTreeMap::new();
    for path in data_files(&src.join("data"))? {
        read_rows(&path, &image_cameras, &mut episodes)?;
    }
    if episodes.is_empty() {
        return Err(input_error(&src.join("data"), "no frames"));
    }
    std::fs::create_dir_all(dst).map_err(|e| io_error(dst, e))?;
    let mut manifest = Manifest {
        format: FORMAT.into(),
        cameras: cameras.clone(),
        image_size: side,
        control_dt: 1.0 / fps,
        harness_version: env!("CARGO_PKG_VERSION").into(),
        intermediate_every: 0,
        appearance: harness_meta
            .as_ref()
            .and_then(|m| m["appearance"].as_str())
            .unwrap_or("rlbench")
            .to_string(),
        episodes: Vec::new(),
    };
    let mut frames = 0;
    let mut lengths = BTreeMap::new();
    for (episode_index, mut rows) in episodes {
        rows.sort_by_key(|r| r.frame_index);
        let about = harness_meta.as_ref().and_then(|m| {
            m["episodes"]
                .as_array()?
                .iter()
                .find(|e| e["episode_index"].as_i64() == Some(episode_index))
                .cloned()
        });
        let instruction = tasks.get(&rows[0].task_index).cloned().ok_or_else(|| {
            input_error(
                src,
                format!(
                    "episode {episode_index}: task_index {} is not in the tasks",
                    rows[0].task_index
                ),
            )
        })?;
        let field = |key: &str| {
            about
                .as_ref()
                .map(|a| a[key].clone())
                .unwrap_or(Value::Null)
        };
        let episode = DemoEpisode {
            dir: format!("e{episode_index:06}"),
            task: field("task").as_str().unwrap_or("lerobot").to_string(),
            variation: field("variation").as_u64().unwrap_or(0) as usize,
            variation_name: field("variation_name").as_str().unwrap_or("").to_string(),
            seed: field("seed").as_u64().unwrap_or(episode_index as u64),
            instruction,
            action_mode: mode,
            steps: rows.len(),
            // A demonstration dataset holds successes unless it says otherwise.
            success: field("success").as_bool().unwrap_or(true),
        };
        write_episode(
            &dst.join(&episode.dir),
            &cameras,
            &image_cameras,
            &rows,
            mode,
            fps,
            episode.success,
        )?;
        frames += rows.len();
        lengths.insert(episode_index, rows.len());
        manifest.episodes.push(episode);
    }
    for camera in &video_cameras {
        let at = crate::import_video::Target {
            dst,
            fps,
            side,
            lengths: &lengths,
        };
        crate::import_video::frames(src, &info, camera, &at)?;
    }
    write_manifest(dst, &manifest).map_err(|e| io_error(&dst.join("manifest.json"), e))?;
    Ok(ImportSummary {
        episodes: manifest.episodes.len(),
        frames,
        action_mode: mode,
        cameras,
    })
}

fn read_tasks(src: &Path) -> Result<BTreeMap<i64, String>, Error> {
    let mut tasks = BTreeMap::new();
    let jsonl = src.join("meta/tasks.jsonl");
    if jsonl.is_file() {
        let text = std::fs::read_to_string(&jsonl).map_err(|e| input_error(&jsonl, e))?;
        for (i, line) in text.lines().filter(|l| !l.trim().is_empty()).enumerate() {
            let v: Value = serde_json::from_str(line)
                .map_err(|e| input_error(&jsonl, format!("line {}: {e}", i + 1)))?;
            match (v["task_index"].as_i64(), v["task"].as_str()) {
                (Some(index), Some(task)) => tasks.insert(index, task.to_string()),
                _ => {
                    return Err(input_error(
                        &jsonl,
                        format!("line {}: no task_index and task", i + 1),
                    ))
                }
            };
        }
        return Ok(tasks);
    }
    let path = src.join("meta/tasks.parquet");
    for batch in batches(&path)? {
        let index = batch.column_by_name("task_index");
        // pandas keeps the task strings as the index: a column named `task` (or unnamed).
        let task = batch
            .column_by_name("task")
            .or_else(|| batch.column_by_name("__index_level_0__"));
        let (Some(index), Some(task)) = (index, task) else {
            return Err(input_error(&path, "no task_index and task columns"));
        };
        let index = ints(index).map_err(|e| input_error(&path, e))?;
        let task = task
            .as_string_opt::<i32>()
            .ok_or_else(|| input_error(&path, "the task column is not text"))?;
        for (i, &k) in index.iter().enumerate() {
            tasks.insert(k, task.value(i).to_string());
        }
    }
    Ok(tasks)
}

/// Every parquet file under `data/`, in path order (chunk, then file or episode).
pub(crate) fn data_files(dir: &Path) -> Result<Vec<PathBuf>, Error> {
    let mut files = Vec::new();
    let chunks = std::fs::read_dir(dir).map_err(|e| input_error(dir, e))?;
    for chunk in chunks.flatten() {
        if let Ok(entries) = std::fs::read_dir(chunk.path()) {
            for entry in entries.flatten() {
                if entry.path().extension().is_some_and(|e| e == "parquet") {
                    files.push(entry.path());
                }
            }
        }
    }
    files.sort();
    Ok(files)
}

pub(crate) fn batches(path: &Path) -> Result<Vec<RecordBatch>, Error> {
    let file = File::open(path).map_err(|e| input_error(path, e))?;
    // parquet 60 panics on some corrupt files instead of returning an error (a negative column
    // offset in the footer, a dictionary page missing before its data; both found by the
    // fuzz campaign), so a damaged dataset would end `harness train` with a backtrace.
    let read = std::panic::catch_unwind(move || {
        ParquetRecordBatchReaderBuilder::try_new(file)
            .and_then(|b| b.build())
            .map_err(|e| e.to_string())?
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| e.to_string())
    });
    match read {
        Ok(batches) => batches.map_err(|e| input_error(path, e)),
        Err(panic) => Err(input_error(
            path,
            format!(
                "not a readable parquet file (the parquet reader failed: {})",
                panic_message(panic.as_ref())
            ),
        )),
    }
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> &str {
    payload
        .downcast_ref::<&str>()
        .copied()
        .or_else(|| payload.downcast_ref::<String>().map(String::as_str))
        .unwrap_or("no message")
}

pub(crate) fn ints(array: &ArrayRef) -> Result<Vec<i64>, String> {
    array
        .as_primitive_opt::<Int64Type>()
        .map(|a| a.values().to_vec())
        .ok_or_else(|| format!("expected int64, found {}", array.data_type()))
}

/// A float vector column (fixed-size or variable lists of float32 or float64) as rows.
fn vectors(array: &ArrayRef) -> Result<Vec<Vec<f64>>, String> {
    let values_of = |values: &ArrayRef| -> Result<Vec<f64>, String> {
        if let Some(v) = values.as_primitive_opt::<Float32Type>() {
            Ok(v.values().iter().map(|&x| x as f64).collect())
        } else if let Some(v) = values.as_primitive_opt::<Float64Type>() {
            Ok(v.values().to_vec())
        } else {
            Err(format!("expected floats, found {}", values.data_type()))
        }
    };
    if let Some(list) = array.as_fixed_size_list_opt() {
        let n = list.value_length() as usize;
        let flat = values_of(list.values())?;
        let start = list.offset() * n;
        return Ok((0..list.len())
            .map(|i| flat[start + i * n..start + (i + 1) * n].to_vec())
            .collect());
    }
    if let Some(list) = array.as_list_opt::<i32>() {
        return (0..list.len()).map(|i| values_of(&list.value(i))).collect();
    }
    Err(format!(
        "expected a list of floats, found {}",
        array.data_type()
    ))
}

fn read_rows(
    path: &Path,
    cameras: &[String],
    episodes: &mut BTreeMap<i64, Vec<Row>>,
) -> Result<(), Error> {
    for batch in batches(path)? {
        let column = |name: &str| {
            batch
                .column_by_name(name)
                .ok_or_else(|| input_error(path, format!("no column {name:?}")))
        };
        let named = |name: &str, e: String| input_error(path, format!("{name}: {e}"));
        let episode = ints(column("episode_index")?).map_err(|e| named("episode_index", e))?;
        let frame = ints(column("frame_index")?).map_err(|e| named("frame_index", e))?;
        let task = ints(column("task_index")?).map_err(|e| named("task_index", e))?;
        let state =
            vectors(column("observation.state")?).map_err(|e| named("observation.state", e))?;
        let action = vectors(column("action")?).map_err(|e| named("action", e))?;
        let tcp = match batch.column_by_name(TCP_KEY) {
            Some(c) => vectors(c).map_err(|e| named(TCP_KEY, e))?,
            None => state.iter().map(|s| tcp_from_joints(s)).collect(),
        };
        let mut images = Vec::new();
        for camera in cameras {
            let key = format!("observation.images.{camera}");
            let bytes = column(&key)?
                .as_struct_opt()
                .and_then(|s| s.column_by_name("bytes"))
                .and_then(|b| b.as_binary_opt::<i32>().cloned())
                .ok_or_else(|| named(&key, "expected a struct of PNG bytes and a path".into()))?;
            images.push(bytes);
        }
        for i in 0..batch.num_rows() {
            let mut pngs = Vec::with_capacity(cameras.len());
            for (bytes, camera) in images.iter().zip(cameras) {
                let png = bytes.value(i);
                if bytes.is_null(i) || !png.starts_with(b"\x89PNG") {
                    return Err(input_error(
                        path,
                        format!("row {i}: observation.images.{camera} is not a PNG image"),
                    ));
                }
                pngs.push(png.to_vec());
            }
            episodes.entry(episode[i]).or_default().push(Row {
                frame_index: frame[i],
                task_index: task[i],
                state: state[i].clone(),
                tcp: tcp[i].clone(),
                action: action[i].clone(),
                images: pngs,
            });
        }
    }
    Ok(())
}

/// The TCP pose in the Panda's base frame for a state row (a dataset without `harness.tcp_pose`).
fn tcp_from_joints(state: &[f64]) -> Vec<f64> {
    if state.len() < 7 {
        return Vec::new();
    }
    let pose = robots::panda::Panda::shared().arm.forward(&state[..7]);
    let (t, q) = (pose.translation.vector, pose.rotation.into_inner());
    vec![t.x, t.y, t.z, q.w, q.i, q.j, q.k]
}

fn robot_state(row: &Row, gripper_open: bool) -> RobotState {
    let joints: [f64; 7] = std::array::from_fn(|i| row.state[i]);
    let tcp: [f64; 7] = std::array::from_fn(|i| row.tcp[i]);
    RobotState {
        joints,
        joint_velocities: [0.0; 7],
        joint_command: joints,
        tcp_pose: tcp,
        tcp_command: tcp,
        gripper_opening: row.state[7],
        gripper_open,
    }
}

/// Writes an episode's steps and the frames of `image_cameras` (the parquet's own), and a folder
/// for every camera.
fn write_episode(
    dir: &Path,
    cameras: &[String],
    image_cameras: &[String],
    rows: &[Row],
    mode: ActionMode,
    fps: f64,
    success: bool,
) -> Result<(), Error> {
    use std::io::Write;
    for camera in cameras {
        let d = dir.join(camera);
        std::fs::create_dir_all(&d).map_err(|e| io_error(&d, e))?;
    }
    let mut lines = String::new();
    let mut gripper_open = true;
    for (k, row) in rows.iter().enumerate() {
        if row.state.len() != STATE_NAMES.len()
            || row.tcp.len() != TCP_NAMES.len()
            || row.action.len() != mode.dim()
        {
            return Err(input_error(
                dir,
                format!(
                    "frame {k}: {} state, {} TCP and {} action values",
                    row.state.len(),
                    row.tcp.len(),
                    row.action.len()
                ),
            ));
        }
        for (camera, png) in image_cameras.iter().zip(&row.images) {
            let path = dir.join(camera).join(format!("{k:06}.png"));
            std::fs::write(&path, png).map_err(|e| io_error(&path, e))?;
        }
        let open = policy::action::gripper_open(*row.action.last().expect("checked length"));
        let last = k + 1 == rows.len();
        let mut step = DemoStep {
            step: k,
            time: k as f64 / fps,
            state: robot_state(row, gripper_open),
            action: row.action.clone(),
            joint_velocity: Vec::new(),
            joint_position: Vec::new(),
            joint_position_delta: Vec::new(),
            ee_delta: Vec::new(),
            ee_pose: Vec::new(),
            // The harness's own rule, as far as the data tells: every `ee_pose` action, a change
            // of the gripper, the last step.
            keyframe: mode == ActionMode::EePose || open != gripper_open || last,
            success: success && last,
        };
        let slot = match mode {
            ActionMode::JointVelocity => &mut step.joint_velocity,
            ActionMode::JointPosition => &mut step.joint_position,
            ActionMode::JointPositionDelta => &mut step.joint_position_delta,
            ActionMode::EeDelta => &mut step.ee_delta,
            ActionMode::EePose => &mut step.ee_pose,
        };
        *slot = row.action.clone();
        gripper_open = open;
        lines += &serde_json::to_string(&step).expect("a step serialises");
        lines.push('\n');
    }
    let path = dir.join("steps.jsonl");
    let mut file = File::create(&path).map_err(|e| io_error(&path, e))?;
    file.write_all(lines.as_bytes())
        .map_err(|e| io_error(&path, e))
}
