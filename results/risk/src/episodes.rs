//! The episodes of a run recorded with `--record latents`: each one's outcome, length and the
//! features of its planning calls.

use std::path::Path;

use results::latents;
use results::Status;

/// The features the analysis reads, in the order the tables give them.
pub const LATENT_FEATURES: [&str; 2] = ["z_t", "lodiff_latent"];
pub const STATE_FEATURE: &str = "state";

#[derive(Debug, Clone)]
pub struct Call {
    /// The action index the planning call was made before.
    pub step: usize,
    /// One value vector per name in [`LATENT_FEATURES`] (empty where the model has none), then
    /// the robot state.
    pub latents: Vec<Vec<f64>>,
    pub state: Vec<f64>,
}

#[derive(Debug, Clone)]
pub struct Episode {
    pub task: String,
    pub seed: u64,
    pub success: bool,
    /// Actions the episode took.
    pub steps: usize,
    pub calls: Vec<Call>,
}

/// What a run holds: its episodes with latents, and how many it had without (errors, episodes
/// whose recording was dropped by `failures`).
#[derive(Debug, Clone)]
pub struct Recorded {
    pub episodes: Vec<Episode>,
    pub skipped: usize,
    /// The policy's name as the run recorded it.
    pub policy: String,
}

pub fn load(run: &Path) -> Result<Recorded, String> {
    let records = results::episodes_csv::read_run(run)?;
    if records.iter().all(|r| r.latents.is_empty()) {
        return Err(format!(
            "{}: no episode has latents; record them with `harness run --policy mind --record \
             latents ...`",
            run.display()
        ));
    }
    let mut episodes = Vec::new();
    let mut skipped = 0;
    for r in &records {
        if r.latents.is_empty() || r.status == Status::Error {
            skipped += 1;
            continue;
        }
        let (log, _) = latents::read(&run.join(&r.latents))?;
        let arrays: Vec<Option<&latents::FeatureArray>> =
            LATENT_FEATURES.iter().map(|name| log.get(name)).collect();
        let state = log.get(STATE_FEATURE);
        let calls = (0..log.calls())
            .map(|i| Call {
                step: log.steps[i] as usize,
                latents: arrays
                    .iter()
                    .map(|a| a.map_or_else(Vec::new, |a| to_f64(a.row(i))))
                    .collect(),
                state: state.map_or_else(Vec::new, |a| to_f64(a.row(i))),
            })
            .collect();
        episodes.push(Episode {
            task: r.task.clone(),
            seed: r.seed,
            success: r.success_once,
            steps: r.steps,
            calls,
        });
    }
    let policy = records
        .first()
        .map(|r| r.policy.clone())
        .unwrap_or_default();
    Ok(Recorded {
        episodes,
        skipped,
        policy,
    })
}

fn to_f64(values: Vec<f32>) -> Vec<f64> {
    values.into_iter().map(f64::from).collect()
}
