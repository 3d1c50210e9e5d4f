//! `harness checkpoint DIR`: what a MinD checkpoint holds (its models, their action modes,
//! parameter counts, provenance and hash), and `--export OUT` to write a copy for shipping, with
//! f16 weights (half the size; loading casts them back to f32) and the training records.

use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};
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
    /// How the copy stores its weights.
    #[arg(long, value_enum, default_value_t = Dtype::F16, requires = "export")]
    pub dtype: Dtype,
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
            if mind.config.video_pathway {
                "on"
            } else {
                "off (action only)"
            },
            if mind.config.previous_action {
                " and previous action"
            } else {
                ""
            },
            mind.provenance
        );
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
    let dtype = match args.dtype {
        Dtype::F32 => WeightsDtype::F32,
        Dtype::F16 => WeightsDtype::F16,
    };
    let single = dirs.len() == 1 && dirs[0] == args.dir;
    let mut total = 0;
    for (dir, mind) in dirs.iter().zip(&models) {
        let target = if single {
            out.clone()
        } else {
            out.join(dir.file_name().expect("a subfolder has a name"))
        };
        mind.save_as(&target, dtype).map_err(input)?;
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
            WeightsDtype::F16 => "f16",
        },
        Mind::checkpoint_hash(out).map_err(input)?
    );
    Ok(())
}

fn copy_records(from: &Path, to: &Path) -> Result<(), Failure> {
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
