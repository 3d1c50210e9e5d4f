//! A video camera's frames for an import: each MP4 file decoded once, in order, and every frame
//! written as the PNG of the episode row whose timestamp it carries (within LeRobot's 1e-4 s).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use arrow_array::cast::AsArray;
use arrow_array::types::Float64Type;
use serde_json::Value;

use crate::av1_decode::{Decoder, Frame};
use crate::import::{batches, data_files, ints};
use crate::{input_error, io_error, mp4, Error};

/// LeRobot's `tolerance_s`: how far a frame's time may be from its row's timestamp.
const TOLERANCE_S: f64 = 1e-4;

pub struct Target<'a> {
    pub dst: &'a Path,
    pub fps: f64,
    pub side: u32,
    /// Episode index → frames, for the episodes being imported.
    pub lengths: &'a BTreeMap<i64, usize>,
}

fn png_path(dst: &Path, episode: i64, camera: &str, k: usize) -> PathBuf {
    dst.join(format!("e{episode:06}"))
        .join(camera)
        .join(format!("{k:06}.png"))
}

/// Where each episode's frames of `key` are: file → (episode, first frame's time in it).
fn placement(
    src: &Path,
    info: &Value,
    key: &str,
    lengths: &BTreeMap<i64, usize>,
) -> Result<BTreeMap<PathBuf, Vec<(i64, f64)>>, Error> {
    let mut files: BTreeMap<PathBuf, Vec<(i64, f64)>> = BTreeMap::new();
    if info["codebase_version"] == "v3.0" {
        for path in data_files(&src.join("meta/episodes"))? {
            for batch in batches(&path)? {
                let column = |name: String| {
                    batch
                        .column_by_name(&name)
                        .cloned()
                        .ok_or_else(|| input_error(&path, format!("no column {name:?}")))
                };
                let named = |e: String| input_error(&path, e);
                let episodes = ints(&column("episode_index".into())?).map_err(named)?;
                let chunks = ints(&column(format!("videos/{key}/chunk_index"))?).map_err(named)?;
                let files_ = ints(&column(format!("videos/{key}/file_index"))?).map_err(named)?;
                let from = column(format!("videos/{key}/from_timestamp"))?;
                let from = from
                    .as_primitive_opt::<Float64Type>()
                    .ok_or_else(|| input_error(&path, "from_timestamp is not float64"))?;
                for i in 0..batch.num_rows() {
                    if lengths.contains_key(&episodes[i]) {
                        let file = format!(
                            "videos/{key}/chunk-{:03}/file-{:03}.mp4",
                            chunks[i], files_[i]
                        );
                        files
                            .entry(src.join(file))
                            .or_default()
                            .push((episodes[i], from.value(i)));
                    }
                }
            }
        }
    } else {
        let chunk_size = info["chunks_size"].as_i64().unwrap_or(1000).max(1);
        for &episode in lengths.keys() {
            let chunk = episode / chunk_size;
            let file = format!("videos/chunk-{chunk:03}/{key}/episode_{episode:06}.mp4");
            files
                .entry(src.join(file))
                .or_default()
                .push((episode, 0.0));
        }
    }
    Ok(files)
}

/// Decodes `camera`'s videos into the imported episodes' folders.
pub fn frames(src: &Path, info: &Value, camera: &str, at: &Target) -> Result<(), Error> {
    let key = format!("observation.images.{camera}");
    for (path, episodes) in placement(src, info, &key, at.lengths)? {
        let track = mp4::video_track(&path).map_err(|e| input_error(&path, e))?;
        if track.codec != "av01" {
            return Err(input_error(
                &path,
                format!(
                    "{} video; the harness decodes AV1 (av01) only: re-encode, or export the \
                     frames as images",
                    track.codec
                ),
            ));
        }
        let mut decoder = Decoder::new().map_err(|e| input_error(&path, e))?;
        let mut decoded: Vec<Frame> = Vec::new();
        let mut next = 0usize;
        let mut place = |frames: &mut Vec<Frame>| -> Result<(), Error> {
            for frame in frames.drain(..) {
                let time = track
                    .samples
                    .get(next)
                    .map(|s| s.time)
                    .ok_or_else(|| input_error(&path, "more frames than samples"))?;
                next += 1;
                if (frame.width, frame.height) != (at.side as usize, at.side as usize) {
                    return Err(input_error(
                        &path,
                        format!(
                            "{}x{} frames; info.json says {}x{}",
                            frame.width, frame.height, at.side, at.side
                        ),
                    ));
                }
                for &(episode, from) in &episodes {
                    let k = ((time - from) * at.fps).round();
                    let length = at.lengths[&episode];
                    if k >= 0.0
                        && (k as usize) < length
                        && (time - from - k / at.fps).abs() <= TOLERANCE_S
                    {
                        let png = png_path(at.dst, episode, camera, k as usize);
                        let bytes = results::png::rgb_png(
                            frame.width as u32,
                            frame.height as u32,
                            &frame.rgb,
                        )
                        .map_err(|e| io_error(&png, e))?;
                        std::fs::write(&png, bytes).map_err(|e| io_error(&png, e))?;
                    }
                }
            }
            Ok(())
        };
        for (i, sample) in track.samples.iter().enumerate() {
            decoder
                .decode(track.sample(sample), &mut decoded)
                .map_err(|e| input_error(&path, format!("sample {i}: {e}")))?;
            place(&mut decoded)?;
        }
        decoder
            .drain(&mut decoded)
            .map_err(|e| input_error(&path, e))?;
        place(&mut decoded)?;
        for &(episode, from) in &episodes {
            for k in 0..at.lengths[&episode] {
                if !png_path(at.dst, episode, camera, k).is_file() {
                    return Err(input_error(
                        &path,
                        format!(
                            "episode {episode}: no frame at {:.4} s for row {k} (within {TOLERANCE_S} s)",
                            from + k as f64 / at.fps
                        ),
                    ));
                }
            }
        }
    }
    Ok(())
}
