//! Baselines that say what chance looks like: `zero` holds still, `random` is RLBench's random
//! agent carried over to every action mode. Both keep the gripper open, as RLBench's agent does.

use robots::random::{gaussian, ChaCha8Rng, SeedableRng};

use crate::action::ActionMode;
use crate::observation::Observation;
use crate::policy::{EpisodeStart, Policy, PolicyError};

/// Holds still: zero velocities or deltas, or the current command in the absolute modes.
#[derive(Debug, Clone, Default)]
pub struct Zero {
    mode: Option<ActionMode>,
}

impl Policy for Zero {
    fn name(&self) -> &str {
        "zero"
    }

    fn reset(&mut self, start: &EpisodeStart) -> Result<(), PolicyError> {
        self.mode = Some(start.action_mode);
        Ok(())
    }

    fn act(&mut self, observation: &Observation) -> Result<Vec<f64>, PolicyError> {
        let state = &observation.state;
        let mut action = match self.mode.unwrap_or(ActionMode::JointVelocity) {
            ActionMode::JointVelocity | ActionMode::JointPositionDelta => vec![0.0; 7],
            ActionMode::EeDelta => vec![0.0; 6],
            ActionMode::JointPosition => state.joint_command.to_vec(),
            ActionMode::EePose => state.tcp_command.to_vec(),
        };
        action.push(1.0);
        Ok(action)
    }

    fn uses_images(&self) -> bool {
        false
    }
}

/// Gaussian steps in the episode's action mode, seeded by the episode: RLBench's agent (joint
/// velocities of N(0, 0.1) rad/s) and its analogues: joint deltas of N(0, 0.005) rad, joint targets
/// and TCP keyframes jittered by N(0, 0.05) rad and N(0, 2 cm), TCP steps of N(0, 1 cm) with turns of
/// N(0, 0.05) rad.
#[derive(Debug, Clone)]
pub struct Random {
    mode: ActionMode,
    rng: ChaCha8Rng,
}

impl Default for Random {
    fn default() -> Random {
        Random {
            mode: ActionMode::JointVelocity,
            rng: ChaCha8Rng::seed_from_u64(0),
        }
    }
}

impl Policy for Random {
    fn name(&self) -> &str {
        "random"
    }

    fn reset(&mut self, start: &EpisodeStart) -> Result<(), PolicyError> {
        self.mode = start.action_mode;
        // Its own stream, not the task's: the same seed drives the scene and this policy.
        self.rng = ChaCha8Rng::seed_from_u64(start.seed ^ 0x5241_4e44_4f4d_2121);
        Ok(())
    }

    fn act(&mut self, observation: &Observation) -> Result<Vec<f64>, PolicyError> {
        let rng = &mut self.rng;
        let state = &observation.state;
        let mut action: Vec<f64> = match self.mode {
            ActionMode::JointVelocity => (0..7).map(|_| 0.1 * gaussian(rng)).collect(),
            ActionMode::JointPositionDelta => (0..7).map(|_| 0.005 * gaussian(rng)).collect(),
            ActionMode::JointPosition => state
                .joint_command
                .iter()
                .map(|q| q + 0.05 * gaussian(rng))
                .collect(),
            ActionMode::EeDelta => (0..6)
                .map(|i| if i < 3 { 0.01 } else { 0.05 } * gaussian(rng))
                .collect(),
            ActionMode::EePose => {
                let mut pose = state.tcp_command.to_vec();
                for p in pose.iter_mut().take(3) {
                    *p += 0.02 * gaussian(rng);
                }
                pose
            }
        };
        action.push(1.0);
        Ok(action)
    }

    fn uses_images(&self) -> bool {
        false
    }
}
