//! The policy instances a run's workers act with, built from the resolved settings.

use policy::mind::policy::{Intervention, MindPolicy, Weights};
use policy::Policy;

use super::config::RunConfig;
use crate::failure::Failure;

/// A fresh policy for one worker (MinD loads its checkpoint, or draws its random weights from the
/// run's base seed).
pub fn make(config: &RunConfig) -> Result<Box<dyn Policy>, Failure> {
    if config.policy == "remote" {
        let remote = config
            .remote
            .clone()
            .ok_or_else(|| Failure::Input("--policy remote needs --policy-url".into()))?;
        let policy = policy::remote::client::RemotePolicy::new(remote).map_err(Failure::Input)?;
        return Ok(Box::new(policy));
    }
    if config.policy != "mind" {
        return policy::built_in(&config.policy)
            .ok_or_else(|| Failure::Input(format!("unknown policy '{}'", config.policy)));
    }
    let weights = match (&config.checkpoint, &config.random_init) {
        (Some(dir), _) => Weights::Checkpoint(dir.clone()),
        (None, Some(preset)) => Weights::RandomInit {
            preset: preset.clone(),
            seed: config.seed,
        },
        (None, None) => Weights::Checkpoint(policy::mind::model::shipped_checkpoint()),
    };
    let intervention = config
        .intervention
        .as_deref()
        .map(Intervention::parse)
        .transpose()
        .map_err(|e| Failure::Input(format!("--intervention: {e}")))?;
    let mind = MindPolicy::new(weights, intervention)
        .map_err(|e| Failure::Input(format!("--policy mind: {e}")))?;
    Ok(Box::new(mind))
}

/// Whether the run's policy reads camera images (without building it: MinD does).
pub fn uses_images(config: &RunConfig) -> bool {
    config.policy == "mind"
        || config.policy == "remote"
        || policy::built_in(&config.policy).is_none_or(|p| p.uses_images())
}
