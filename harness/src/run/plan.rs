//! Which episodes a run holds and their seeds. An episode's seed is a pure function of (base seed,
//! task, variation, run, trial), so outcomes do not depend on worker count, order or sharding.

use policy::ActionMode;
use results::EpisodeKey;

use super::config::{RunConfig, Shard};
use crate::failure::Failure;

#[derive(Debug, Clone, PartialEq)]
pub struct PlannedEpisode {
    pub key: EpisodeKey,
    pub variation_name: String,
    pub seed: u64,
    pub action_mode: ActionMode,
    pub max_steps: usize,
}

/// The run index of the hash that demonstrations (`harness collect`) draw their seeds from.
pub const DEMONSTRATION_RUN: usize = 1000;

/// The seed of demonstration attempt `attempt` of `task`'s `variation`.
pub fn demonstration_seed(base: u64, task: &str, variation: usize, attempt: usize) -> u64 {
    seed_hash(base, task, variation, DEMONSTRATION_RUN, attempt)
}

/// The seed of one evaluation episode. Runs from [`DEMONSTRATION_RUN`] on skip that index, so
/// that no evaluation (`--runs 1001` or more) replays a training demonstration's seed; runs
/// below it keep the seeds they always had.
pub fn episode_seed(base: u64, task: &str, variation: usize, run: usize, trial: usize) -> u64 {
    let run = if run >= DEMONSTRATION_RUN {
        run + 1
    } else {
        run
    };
    seed_hash(base, task, variation, run, trial)
}

/// FNV-1a over an episode's coordinates, finished with SplitMix64.
fn seed_hash(base: u64, task: &str, variation: usize, run: usize, trial: usize) -> u64 {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    let mut feed = |bytes: &[u8]| {
        for &b in bytes {
            hash ^= b as u64;
            hash = hash.wrapping_mul(0x0100_0000_01b3);
        }
    };
    feed(&base.to_le_bytes());
    feed(task.as_bytes());
    feed(&[0]);
    for v in [variation, run, trial] {
        feed(&(v as u64).to_le_bytes());
    }
    let mut z = hash.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The most episodes one run plans: about 28 hours at 10 episodes a second, and 150 MB of plan.
/// A run.json or config file asking for more is refused before anything is allocated.
pub const MAX_EPISODES: usize = 1_000_000;

/// Every episode of the run in its canonical order (task, variation, run, trial), or the shard's
/// slice of them.
pub fn plan(config: &RunConfig, shard: Option<Shard>) -> Result<Vec<PlannedEpisode>, Failure> {
    let mut total: usize = 0;
    for name in &config.tasks {
        let task = tasks::lookup(name).map_err(Failure::Input)?;
        let variations = if config.variation.is_some() {
            1
        } else {
            task.variations()
        };
        total = [variations, config.runs, config.trials]
            .iter()
            .try_fold(1usize, |n, &k| n.checked_mul(k))
            .and_then(|n| n.checked_add(total))
            .unwrap_or(usize::MAX);
    }
    if total > MAX_EPISODES {
        return Err(Failure::Input(format!(
            "the run plans {} episodes (--trials {} x --runs {} x the variations of {} task(s));              at most {MAX_EPISODES} fit in one run: split it into several runs or shards",
            if total == usize::MAX { "more than 2^64".to_string() } else { total.to_string() },
            config.trials,
            config.runs,
            config.tasks.len()
        )));
    }
    let mut all = Vec::with_capacity(total);
    for name in &config.tasks {
        let task = tasks::lookup(name).map_err(Failure::Input)?;
        let variations: Vec<usize> = match &config.variation {
            Some(v) => vec![tasks::find_variation(task.as_ref(), v).map_err(Failure::Input)?],
            None => (0..task.variations()).collect(),
        };
        let action_mode = config
            .action_mode
            .unwrap_or_else(|| task.default_action_mode());
        let max_steps = config
            .max_steps
            .unwrap_or_else(|| task.step_limit(action_mode));
        for &variation in &variations {
            for run in 0..config.runs {
                for trial in 0..config.trials {
                    all.push(PlannedEpisode {
                        key: EpisodeKey {
                            task: name.clone(),
                            variation_index: variation,
                            run,
                            trial,
                        },
                        variation_name: task.variation_name(variation),
                        seed: episode_seed(config.seed, name, variation, run, trial),
                        action_mode,
                        max_steps,
                    });
                }
            }
        }
    }
    Ok(match shard {
        None => all,
        Some(s) => all
            .into_iter()
            .enumerate()
            .filter(|(i, _)| i % s.count == s.index)
            .map(|(_, e)| e)
            .collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_evaluation_episode_replays_a_demonstration_seed() {
        let demos: Vec<u64> = (0..50)
            .map(|attempt| demonstration_seed(0, "close_box", 0, attempt))
            .collect();
        for run in 0..1100 {
            for trial in 0..50 {
                let seed = episode_seed(0, "close_box", 0, run, trial);
                assert!(!demos.contains(&seed), "run {run} trial {trial}");
            }
        }
        // The seeds of runs below the demonstrations' index are the ones they always were.
        assert_eq!(
            episode_seed(7, "close_box", 1, 999, 3),
            seed_hash(7, "close_box", 1, 999, 3)
        );
    }

    #[test]
    fn seeds_depend_on_every_coordinate_and_nothing_else() {
        let s = episode_seed(0, "close_box", 0, 0, 0);
        assert_eq!(s, episode_seed(0, "close_box", 0, 0, 0));
        for other in [
            episode_seed(1, "close_box", 0, 0, 0),
            episode_seed(0, "close_laptop_lid", 0, 0, 0),
            episode_seed(0, "close_box", 1, 0, 0),
            episode_seed(0, "close_box", 0, 1, 0),
            episode_seed(0, "close_box", 0, 0, 1),
        ] {
            assert_ne!(s, other);
        }
        // Run and trial are not interchangeable.
        assert_ne!(
            episode_seed(0, "close_box", 0, 1, 2),
            episode_seed(0, "close_box", 0, 2, 1)
        );
    }

    /// The committed baselines (`results/baselines/`) hold these seeds: a change to the derivation
    /// re-seeds every baseline and must be made on purpose, with the baselines rewritten.
    #[test]
    fn seeds_match_the_committed_baselines() {
        assert_eq!(episode_seed(0, "close_box", 0, 0, 0), 5428567710338103090);
        assert_eq!(episode_seed(0, "close_box", 0, 0, 1), 4063613873225424908);
        assert_eq!(
            episode_seed(0, "pick_and_place", 0, 0, 0),
            11955906174369799935
        );
        assert_eq!(
            episode_seed(0, "pick_and_place", 0, 0, 1),
            1112155122361927000
        );
    }
}
