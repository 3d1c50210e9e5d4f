//! Merging (`harness merge DIR... --out DIR`): joins the shards (or resumed parts) of one run into one run
//! folder, after checking that they belong together: the same settings, no episode twice with
//! different outcomes, every planned episode present (unless `--allow-incomplete`).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use results::{EpisodeKey, EpisodeRecord};

use super::output;
use crate::failure::Failure;

/// What a merge produced.
pub struct Merged {
    pub summary: results::Summary,
    pub episodes: usize,
    /// Planned episodes in none of the folders (only with `allow_incomplete`).
    pub missing: usize,
}

/// Merges the run folders `dirs` into the new folder `out`.
pub fn merge(dirs: &[PathBuf], out: &Path, allow_incomplete: bool) -> Result<Merged, Failure> {
    let mut first: Option<output::RunFile> = None;
    let mut by_key: HashMap<EpisodeKey, EpisodeRecord> = HashMap::new();
    for dir in dirs {
        let file = output::load(dir)?;
        if let Some(f) = &first {
            if f.config != file.config {
                return Err(Failure::Input(format!(
                    "{} and {} are different runs: their settings differ ({})",
                    dirs[0].display(),
                    dir.display(),
                    differences(&f.config, &file.config)
                )));
            }
        } else {
            first = Some(file.clone());
        }
        for record in super::read_finished(dir)? {
            match by_key.get(&record.key()) {
                Some(existing) if existing.without_timing() != record.without_timing() => {
                    return Err(Failure::Input(format!(
                        "{} run {} trial {} appears in two folders with different outcomes; \
                         they are not parts of one run",
                        record.task, record.run, record.trial
                    )));
                }
                Some(_) => {}
                None => {
                    by_key.insert(record.key(), record);
                }
            }
        }
    }
    let first = first.expect("clap requires a folder");
    let planned = super::plan::plan(&first.config, None)?;
    let missing = planned
        .iter()
        .filter(|p| !by_key.contains_key(&p.key))
        .count();
    if missing > 0 && !allow_incomplete {
        return Err(Failure::Input(format!(
            "{missing} of {} planned episodes are in none of the folders (a shard missing or \
             unfinished? finish it with --resume); --allow-incomplete merges anyway",
            planned.len()
        )));
    }
    output::create(out)?;
    let records = super::in_plan_order(by_key.into_values().collect(), &planned);
    results::episodes_csv::write_all(&out.join("episodes.csv"), &records)
        .map_err(crate::failure::input)?;
    let merged = output::RunFile {
        shard: None,
        merged_from: dirs.to_vec(),
        machine: output::machine(),
        ..first
    };
    output::write_json(&out.join("run.json"), &merged)?;
    let summary = super::write_summary(out, &records)?;
    Ok(Merged {
        summary,
        episodes: records.len(),
        missing,
    })
}

/// The settings two runs disagree on, for the error message.
fn differences(a: &super::RunConfig, b: &super::RunConfig) -> String {
    let (a, b) = (
        serde_json::to_value(a).expect("serialisable"),
        serde_json::to_value(b).expect("serialisable"),
    );
    let (Some(a), Some(b)) = (a.as_object(), b.as_object()) else {
        return String::new();
    };
    a.iter()
        .filter(|(k, v)| b.get(*k) != Some(v))
        .map(|(k, v)| format!("{k}: {v} vs {}", b.get(k).cloned().unwrap_or_default()))
        .collect::<Vec<_>>()
        .join("; ")
}
