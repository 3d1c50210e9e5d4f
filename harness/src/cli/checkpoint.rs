//! `harness checkpoint DIR`: what a MinD checkpoint holds (its models, their action modes,
//! parameter counts, provenance and hash), and `--export OUT` to write a copy for shipping, with
//! f16 weights (half the size; loading casts them back to f32) and the training records.

use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};
use mind::keyframe_error::{keyframe_errors, median, ActionError};
use mind::model::{Mind, WeightsDtype, WEIGHTS_FILE};

use crate::failure::Failure;

#[derive(Debug, Args)]
pub struct CheckpointArgs {
    /// A MinD checkpoint folder, or a folder of them (one per action mode).
    #[arg(value_name = "DIR")]
    pub dir: PathBuf,
    /// Write a copy here (the same layout), with the training records (train_log.csv,
    /// train_loss.png, train_state.json, data_manifest*.json) but no optimizer state.
    #[arg(long, value_name = "OUT")]
    pub export: Option<PathBuf>,
    /// Write a compact resumable snapshot of a training folder (what `harness train --out`
    /// wrote) here, replacing an earlier snapshot: the weight average and the raw weights, the
    /// training state, log and data manifest; no optimizer state (`harness train --resume` on
    /// the snapshot re-warms it: see its --rewarm) and no latent cache (encoded again).
    #[arg(long, value_name = "OUT", conflicts_with = "export")]
    pub snapshot: Option<PathBuf>,
    /// How the copy (--export or --snapshot) stores its weights [default: f16].
    #[arg(long, value_enum)]
    pub dtype: Option<Dtype>,
    /// Plan from every recorded step of this `harness collect` folder (ee_pose) and print, per
    /// task, how far the plans land from the recorded actions: no simulator, the same inference as
    /// an episode. On the training data it shows what the model fitted; on held-out demos what it
    /// learnt.
    #[arg(long, value_name = "DATA")]
    pub keyframe_error: Option<PathBuf>,
    /// With --keyframe-error: the first N episodes of each task (default: all).
    #[arg(long, value_name = "N", requires = "keyframe_error")]
    pub episodes_per_task: Option<usize>,
    /// With --keyframe-error: compare chunk positions 0..K (0: the action taken at once).
    #[arg(
        long,
        value_name = "K",
        default_value_t = 1,
        requires = "keyframe_error"
    )]
    pub chunk_positions: usize,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum Dtype {
    F32,
    F16,
}

/// What a training run leaves beside the weights and a shipped checkpoint keeps.
const RECORDS: [&str; 3] = ["train_log.csv", "train_loss.png", "train_state.json"];

pub fn checkpoint(args: CheckpointArgs) -> Result<(), Failure> {
    let input = |e: mind::model::MindError| Failure::Input(format!("{e}"));
    let dirs = Mind::checkpoint_dirs(&args.dir).map_err(input)?;
    let models = Mind::load_all(&args.dir).map_err(input)?;
    println!(
        "{}: {} model(s), sha256 {}",
        args.dir.display(),
        models.len(),
        Mind::checkpoint_hash(&args.dir).map_err(input)?
    );
    for (dir, mind) in dirs.iter().zip(&models) {
        let counts = mind.parameter_counts();
        let bytes = std::fs::metadata(dir.join(WEIGHTS_FILE))
            .map(|m| m.len())
            .unwrap_or(0);
        println!(
            "  {}: {} actions, preset {}, {:.2} M parameters, {:.1} MB of weights, video pathway \
             {}, condition: state{}\n    provenance: {}",
            dir.display(),
            mind.config.actions.mode.name(),
            mind.config.name,
            counts.total() as f64 / 1e6,
            bytes as f64 / 1e6,
            match (mind.config.video_pathway, mind.config.observation_tokens) {
                (true, _) => "on",
                (false, true) => "off (action only, DiffMatcher on the current frame)",
                (false, false) => "off (action only, no image)",
            },
            if mind.config.previous_action {
                " and previous action"
            } else {
                ""
            },
            mind.provenance
        );
    }
    if let Some(data) = &args.keyframe_error {
        let mind = models
            .iter()
            .find(|m| m.config.actions.mode == policy::ActionMode::EePose)
            .ok_or_else(|| {
                Failure::Input(format!(
                    "--keyframe-error: {} has no ee_pose model",
                    args.dir.display()
                ))
            })?;
        let errors = keyframe_errors(
            mind,
            data,
            args.episodes_per_task,
            args.chunk_positions.max(1),
        )
        .map_err(|e| Failure::Input(format!("--keyframe-error: {e}")))?;
        print_keyframe_errors(data, &errors, args.chunk_positions.max(1));
    }
    let dtype = match (args.dtype, args.export.is_some() || args.snapshot.is_some()) {
        (Some(_), false) => {
            return Err(Failure::Input(
                "--dtype: says how --export or --snapshot stores its weights; give one of them"
                    .into(),
            ))
        }
        (Some(Dtype::F32), true) => WeightsDtype::F32,
        _ => WeightsDtype::F16,
    };
    if let Some(out) = &args.snapshot {
        return crate::cli::snapshot::snapshot(&args.dir, out, dtype);
    }
    let Some(out) = &args.export else {
        return Ok(());
    };
    if out.exists()
        && std::fs::read_dir(out)
            .map(|mut d| d.next().is_some())
            .unwrap_or(true)
    {
        return Err(Failure::Input(format!(
            "--export {}: exists and is not empty; give a new folder",
            out.display()
        )));
    }
    let single = dirs.len() == 1 && dirs[0] == args.dir;
    let mut total = 0;
    for (dir, mind) in dirs.iter().zip(&models) {
        let target = if single {
            out.clone()
        } else {
            out.join(dir.file_name().expect("a subfolder has a name"))
        };
        mind.save_as(&target, dtype)
            .map_err(|e| Failure::Io(e.to_string()))?;
        copy_records(dir, &target)?;
        total += std::fs::metadata(target.join(WEIGHTS_FILE))
            .map(|m| m.len())
            .unwrap_or(0);
    }
    println!(
        "wrote {} ({:.1} MB of {} weights), sha256 {}",
        out.display(),
        total as f64 / 1e6,
        match dtype {
            WeightsDtype::F32 => "f32",
            _ => "f16",
        },
        Mind::checkpoint_hash(out).map_err(input)?
    );
    Ok(())
}

pub(crate) fn copy_records(from: &Path, to: &Path) -> Result<(), Failure> {
    let entries =
        std::fs::read_dir(from).map_err(|e| Failure::Input(format!("{}: {e}", from.display())))?;
    for entry in entries.filter_map(Result::ok) {
        let name = entry.file_name().to_string_lossy().to_string();
        let keep = RECORDS.contains(&name.as_str())
            || (name.starts_with("data_manifest") && name.ends_with(".json"));
        if keep {
            std::fs::copy(entry.path(), to.join(&name))
                .map_err(|e| Failure::Input(format!("{}: {e}", entry.path().display())))?;
        }
    }
    Ok(())
}

/// Medians per task and chunk position, then over every task.
fn print_keyframe_errors(data: &Path, errors: &[ActionError], positions: usize) {
    println!(
        "plans against the recorded actions of {} (medians; 'stay put' is the error of a policy \
         that keeps the gripper where it is):",
        data.display()
    );
    println!(
        "  {:<38} {:>5} {:>6} {:>12} {:>12} {:>9} {:>13}",
        "task", "chunk", "plans", "position mm", "rotation deg", "gripper", "stay put mm"
    );
    let mut tasks: Vec<&str> = errors.iter().map(|e| e.task.as_str()).collect();
    tasks.dedup();
    tasks.sort();
    tasks.dedup();
    let row = |name: &str, k: usize, rows: Vec<&ActionError>| {
        if rows.is_empty() {
            return;
        }
        let agree = rows.iter().filter(|e| e.gripper_agrees).count();
        println!(
            "  {:<38} {:>5} {:>6} {:>12.0} {:>12.1} {:>8.0}% {:>13.0}",
            name,
            k,
            rows.len(),
            median(rows.iter().map(|e| e.position_mm).collect()),
            median(rows.iter().map(|e| e.rotation_deg).collect()),
            100.0 * agree as f64 / rows.len() as f64,
            median(rows.iter().map(|e| e.stay_put_mm).collect()),
        );
    };
    for k in 0..positions {
        for task in &tasks {
            row(
                task,
                k,
                errors
                    .iter()
                    .filter(|e| e.task == *task && e.chunk_position == k)
                    .collect(),
            );
        }
        row(
            "all tasks",
            k,
            errors.iter().filter(|e| e.chunk_position == k).collect(),
        );
    }
}
