//! `harness checkpoint DIR --snapshot OUT`: a training folder made small enough to commit, so that
//! a training longer than one working session survives a change of machine. It keeps what
//! `harness train --resume` needs to go on with the same schedule (the weight average, the raw
//! weights, `train_state.json` with the step and the recipe, the loss log, the data manifest)
//! and drops what is regenerated or rebuilt: the latent cache (encoded again from the data) and
//! AdamW's moments (re-warmed by `--rewarm` on the resume). f16 weights halve the size again; the
//! autoencoder's stay f32, so that the latents encoded again are the ones the training learnt from.

use std::path::Path;

use mind::model::{Mind, WeightsDtype, WEIGHTS_FILE};
use serde_json::{json, Value};

use crate::cli::checkpoint::copy_records;
use crate::failure::Failure;

/// The file that marks a folder as a snapshot (and lets the next snapshot replace it).
pub const SNAPSHOT_FILE: &str = "snapshot.json";
const FORMAT: &str = "mind-snapshot/1";
/// Where a training folder keeps its raw weights (`mind::training`'s layout).
const RESUME_DIR: &str = "resume";

/// `dtype`: F32 keeps every weight whole; otherwise f16 but for the autoencoder.
pub fn snapshot(dir: &Path, out: &Path, dtype: WeightsDtype) -> Result<(), Failure> {
    let dtype = match dtype {
        WeightsDtype::F32 => WeightsDtype::F32,
        _ => WeightsDtype::F16WithF32Autoencoder,
    };
    let state_path = dir.join("train_state.json");
    let state: Value = std::fs::read_to_string(&state_path)
        .map_err(|e| e.to_string())
        .and_then(|text| serde_json::from_str(&text).map_err(|e| e.to_string()))
        .map_err(|e| {
            Failure::Input(format!(
                "--snapshot: {}: {e} (a snapshot is made from a folder `harness train --out` \
                 wrote)",
                state_path.display()
            ))
        })?;
    let raw_dir = dir.join(RESUME_DIR);
    if !raw_dir.join(WEIGHTS_FILE).is_file() {
        return Err(Failure::Input(format!(
            "--snapshot: {} has no raw weights ({}); it is not a training folder of this harness",
            dir.display(),
            raw_dir.join(WEIGHTS_FILE).display()
        )));
    }
    if out.exists() && !out.join(SNAPSHOT_FILE).is_file() && !is_empty(out) {
        return Err(Failure::Input(format!(
            "--snapshot {}: exists and is not a snapshot; give a new folder or an earlier \
             snapshot to replace",
            out.display()
        )));
    }
    let input = |e: mind::model::MindError| Failure::Input(format!("--snapshot: {e}"));
    let average = Mind::load(dir).map_err(input)?;
    let raw = Mind::load(&raw_dir).map_err(input)?;
    // Written beside OUT and swapped in at the end: a failure leaves the earlier snapshot whole.
    let name = out
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_else(|| "snapshot".into());
    let partial = out.with_file_name(format!(".{name}.partial"));
    if partial.exists() {
        std::fs::remove_dir_all(&partial).map_err(|e| Failure::io(&partial, e))?;
    }
    average.save_as(&partial, dtype).map_err(input)?;
    raw.save_as(&partial.join(RESUME_DIR), dtype)
        .map_err(input)?;
    copy_records(dir, &partial)?;
    let record = json!({
        "format": FORMAT,
        "step": state.get("step"),
        "autoencoder_step": state.get("autoencoder_step"),
        "weights": match dtype {
            WeightsDtype::F32 => "f32",
            _ => "f16, the autoencoder's in f32 (the latents are encoded again with it)",
        },
        "optimizer": "not stored: `harness train --resume` starts AdamW afresh and re-warms the \
                      learning rate (--rewarm)",
        "latent_cache": "not stored: encoded again from the data on the resume",
        "from": dir.display().to_string(),
    });
    let record_path = partial.join(SNAPSHOT_FILE);
    std::fs::write(
        &record_path,
        serde_json::to_string_pretty(&record).expect("json") + "\n",
    )
    .map_err(|e| Failure::io(&record_path, e))?;
    if out.exists() {
        std::fs::remove_dir_all(out).map_err(|e| Failure::io(out, e))?;
    }
    std::fs::rename(&partial, out).map_err(|e| Failure::io(out, e))?;
    println!(
        "wrote the snapshot {} of step {} ({:.1} MB); continue the training with `harness train \
         ... --out {} --resume` (its own options)",
        out.display(),
        state.get("step").and_then(Value::as_u64).unwrap_or(0),
        folder_bytes(out) as f64 / 1e6,
        out.display()
    );
    Ok(())
}

fn is_empty(dir: &Path) -> bool {
    std::fs::read_dir(dir).is_ok_and(|mut d| d.next().is_none())
}

fn folder_bytes(dir: &Path) -> u64 {
    std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .filter_map(Result::ok)
        .map(|entry| match entry.file_type() {
            Ok(t) if t.is_dir() => folder_bytes(&entry.path()),
            _ => entry.metadata().map(|m| m.len()).unwrap_or(0),
        })
        .sum()
}
