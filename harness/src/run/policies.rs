//! The policy instances a run's workers act with, built from the resolved [`PolicySpec`].

use mind::policy::{Intervention, MindPolicy, Weights};
use policy::Policy;

use super::config::{MindSpec, PolicySpec};
use crate::failure::Failure;

/// A fresh policy for one worker (MinD loads its checkpoint, or draws its random weights from the
/// run's base seed `seed`).
pub fn make(spec: &PolicySpec, seed: u64) -> Result<Box<dyn Policy>, Failure> {
    Ok(match spec {
        PolicySpec::Expert => Box::new(policy::expert::Expert::new()),
        PolicySpec::Random => Box::new(policy::baselines::Random::default()),
        PolicySpec::Uniform => Box::new(policy::baselines::Uniform::new(
            crate::engine::action_bounds,
        )),
        PolicySpec::Zero => Box::new(policy::baselines::Zero::default()),
        PolicySpec::Remote(remote) => Box::new(
            policy::remote::client::RemotePolicy::new(remote.clone()).map_err(Failure::Input)?,
        ),
        PolicySpec::Mind(spec) => {
            let weights = mind_weights(spec, seed);
            let intervention = spec
                .intervention
                .as_deref()
                .map(Intervention::parse)
                .transpose()
                .map_err(|e| Failure::Input(format!("--intervention: {e}")))?;
            let mind = MindPolicy::new(weights, intervention, spec.device)
                .map_err(|e| Failure::Input(format!("--policy mind: {e}")))?;
            Box::new(mind)
        }
    })
}

/// MinD's weights: the checkpoint (the shipped one by default), or random weights of the preset
/// drawn from `seed`.
pub fn mind_weights(spec: &MindSpec, seed: u64) -> Weights {
    match (&spec.checkpoint, &spec.random_init) {
        (Some(dir), _) => Weights::Checkpoint(dir.clone()),
        (None, Some(preset)) => Weights::RandomInit {
            preset: preset.clone(),
            seed,
        },
        (None, None) => Weights::Checkpoint(mind::model::shipped_checkpoint()),
    }
}
