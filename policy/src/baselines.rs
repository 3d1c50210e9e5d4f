//! Baselines that say what chance looks like: `zero` holds still, `random` is RLBench's random
//! agent carried over to every action mode (both keep the gripper open, as RLBench's agent does),
//! and `uniform` samples the whole action space, as gymnasium's `action_space.sample()` does.

use robots::random::{gaussian, uniform, ChaCha8Rng, SeedableRng};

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

/// The box of each action mode's actions (low, high), gripper included.
pub type ActionBounds = fn(ActionMode) -> (Vec<f64>, Vec<f64>);

/// Every action drawn uniformly from the mode's whole box, gripper included, from the episode's
/// seed: what an RL user's first `env.action_space.sample()` loop does. The box is the engine's
/// (passed in: the bounds come from the robot and the table, which this crate does not know).
#[derive(Debug, Clone)]
pub struct Uniform {
    bounds: ActionBounds,
    box_: (Vec<f64>, Vec<f64>),
    rng: ChaCha8Rng,
}

impl Uniform {
    pub fn new(bounds: ActionBounds) -> Uniform {
        Uniform {
            bounds,
            box_: bounds(ActionMode::JointVelocity),
            rng: ChaCha8Rng::seed_from_u64(0),
        }
    }
}

impl Policy for Uniform {
    fn name(&self) -> &str {
        "uniform"
    }

    fn reset(&mut self, start: &EpisodeStart) -> Result<(), PolicyError> {
        self.box_ = (self.bounds)(start.action_mode);
        self.rng = ChaCha8Rng::seed_from_u64(start.seed ^ 0x554e_4946_4f52_4d21);
        Ok(())
    }

    fn act(&mut self, _observation: &Observation) -> Result<Vec<f64>, PolicyError> {
        let (low, high) = &self.box_;
        Ok(low
            .iter()
            .zip(high)
            .map(|(&l, &h)| uniform(&mut self.rng, l, h))
            .collect())
    }

    fn uses_images(&self) -> bool {
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_box(mode: ActionMode) -> (Vec<f64>, Vec<f64>) {
        let n = if mode == ActionMode::EeDelta { 7 } else { 8 };
        (vec![-2.0; n], vec![3.0; n])
    }

    fn draws(seed: u64) -> Vec<Vec<f64>> {
        let start = EpisodeStart {
            task: "any".into(),
            variation: 0,
            seed,
            instruction: String::new(),
            action_mode: ActionMode::EeDelta,
            control_dt: 0.05,
            gripper_travel_time: 0.4,
            expert_plan: Vec::new(),
        };
        let observation = Observation {
            step: 0,
            time: 0.0,
            instruction: String::new(),
            images: Vec::new(),
            state: crate::observation::RobotState {
                joints: [0.0; 7],
                joint_velocities: [0.0; 7],
                joint_command: [0.0; 7],
                tcp_pose: [0.0; 7],
                tcp_command: [0.0; 7],
                gripper_opening: 0.0,
                gripper_open: true,
            },
        };
        let mut policy = Uniform::new(unit_box);
        policy.reset(&start).unwrap();
        (0..200)
            .map(|_| policy.act(&observation).unwrap())
            .collect()
    }

    #[test]
    fn uniform_draws_fill_the_box_of_the_episodes_mode_and_repeat_with_its_seed() {
        let actions = draws(5);
        assert!(actions.iter().all(|a| a.len() == 7));
        let flat: Vec<f64> = actions.concat();
        assert!(flat.iter().all(|v| (-2.0..3.0).contains(v)));
        // The whole box, not a corner of it.
        let (lo, hi) = flat
            .iter()
            .fold((f64::MAX, f64::MIN), |(l, h), &v| (l.min(v), h.max(v)));
        assert!(lo < -1.9 && hi > 2.9, "{lo} {hi}");
        assert_eq!(actions, draws(5));
        assert_ne!(actions, draws(6));
    }
}
