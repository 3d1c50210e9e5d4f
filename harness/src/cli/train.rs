//! `harness train`: MinD co-trained on demonstrations (the loop is `mind::training`). A `--data`
//! folder may also be a LeRobot dataset: it is converted once into the harness's format under
//! `--out` (`lerobot-import/`), and reused on `--resume` while its `meta/info.json` is unchanged.

use std::path::{Path, PathBuf};

use mind::training::{TrainArgs, TrainEnd, TrainError};

use crate::failure::Failure;

pub fn train(mut args: TrainArgs) -> Result<(), Failure> {
    let count = args.data.len();
    for (i, dir) in args.data.iter_mut().enumerate() {
        // The same test as `lerobot_format::is_lerobot_dataset`, so that a build without the
        // feature can say what is missing instead of calling the dataset malformed.
        if dir.join("meta/info.json").is_file() {
            let name = match count {
                1 => PathBuf::from("lerobot-import"),
                _ => PathBuf::from(format!("lerobot-import-{i}")),
            };
            *dir = import(dir, &args.out.join(name))?;
        }
    }
    // SIGINT or SIGTERM: the training stops after the step it is in, with a checkpoint there.
    let _signals = crate::interrupt::on_signals_stop_the_run();
    let stop = || crate::interrupt::requested().is_some();
    let out = args.out.clone();
    let trained = mind::training::train(args, &stop).map_err(|e| match e {
        TrainError::Input(m) => Failure::Input(m),
        TrainError::Io(m) => Failure::Io(m),
        TrainError::Negative(m) => Failure::Negative(m),
    })?;
    for line in &trained.summary {
        println!("{line}");
    }
    match (trained.end, crate::interrupt::requested()) {
        (TrainEnd::Stopped, Some(signal)) => Err(Failure::Interrupted(
            signal,
            format!(
                "{}: training stopped with a checkpoint in {}; continue it with the same options \
                 and --resume",
                crate::interrupt::name(signal),
                out.display()
            ),
        )),
        _ => Ok(()),
    }
}

#[cfg(feature = "lerobot")]
const STAMP: &str = "imported-from.json";

#[cfg(not(feature = "lerobot"))]
fn import(src: &Path, _dst: &Path) -> Result<PathBuf, Failure> {
    Err(Failure::not_built(
        &format!("--data {} (a LeRobot dataset)", src.display()),
        "lerobot",
    ))
}

#[cfg(feature = "lerobot")]
fn import(src: &Path, dst: &Path) -> Result<PathBuf, Failure> {
    let info_path = src.join("meta/info.json");
    let info = std::fs::read_to_string(&info_path)
        .map_err(|e| Failure::Input(format!("--data {}: {e}", info_path.display())))?;
    let stamp = serde_json::json!({"source": src.display().to_string(), "info": info}).to_string();
    if std::fs::read_to_string(dst.join(STAMP)).is_ok_and(|s| s == stamp) {
        tracing::info!(
            "--data {}: reusing its import in {}",
            src.display(),
            dst.display()
        );
        return Ok(dst.to_path_buf());
    }
    if dst.exists() {
        std::fs::remove_dir_all(dst).map_err(|e| Failure::io(dst, e))?;
    }
    let started = std::time::Instant::now();
    let summary = lerobot_format::import(src, dst).map_err(|e| match e {
        lerobot_format::Error::Input(m) => Failure::Input(format!("--data: {m}")),
        lerobot_format::Error::Io(m) => Failure::Io(m),
    })?;
    std::fs::write(dst.join(STAMP), stamp).map_err(|e| Failure::io(&dst.join(STAMP), e))?;
    eprintln!(
        "--data {}: LeRobot dataset, {} episodes and {} frames ({}, cameras {}) converted into {} \
         in {:.1} s",
        src.display(),
        summary.episodes,
        summary.frames,
        summary.action_mode.name(),
        summary.cameras.join(","),
        dst.display(),
        started.elapsed().as_secs_f64()
    );
    Ok(dst.to_path_buf())
}
