//! The task interface: a task is one file that declares its scene, randomises it per episode, states
//! success as conditions and scripts an expert; the engine does the rest.

use nalgebra::Isometry3;
use robots::random::{ChaCha8Rng, SeedableRng};
use robots::ActionMode;

use crate::conditions::Condition;
use crate::scene::Scene;

/// One episode of a task, a pure function of (task, variation, seed).
#[derive(Debug, Clone)]
pub struct Episode {
    /// The task root's world pose this episode (RLBench's placement randomisation).
    pub frame: Isometry3<f64>,
    pub scene: Scene,
    /// The instruction given to the policy, chosen by seed among the variation's instructions.
    pub instruction: String,
    pub success: Vec<Condition>,
    /// The scripted expert's keyframes: TCP poses in the world frame, each followed by a gripper
    /// command, executed as `ee_pose` actions.
    pub expert: Vec<Keyframe>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Keyframe {
    pub pose: Isometry3<f64>,
    pub gripper_open: bool,
}

impl Keyframe {
    /// The `ee_pose` action: x, y, z, qw, qx, qy, qz, gripper.
    pub fn action(&self) -> [f64; 8] {
        let t = self.pose.translation.vector;
        let q = self.pose.rotation.quaternion();
        [
            t.x,
            t.y,
            t.z,
            q.w,
            q.i,
            q.j,
            q.k,
            if self.gripper_open { 1.0 } else { 0.0 },
        ]
    }
}

/// Which benchmark of the paper a task belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Suite {
    /// The seven RLBench tasks (Table 1): keyframe actions, RLBench's five cameras.
    Rlbench,
    /// The three real-world Franka tasks (Table 2, Appendix D): `ee_delta` actions, front and wrist
    /// cameras.
    Real,
}

impl Suite {
    pub fn name(self) -> &'static str {
        match self {
            Suite::Rlbench => "rlbench",
            Suite::Real => "real",
        }
    }
}

pub trait Task: Send + Sync {
    fn name(&self) -> &'static str;
    fn suite(&self) -> Suite {
        Suite::Rlbench
    }
    /// The action mode the paper evaluates the task in.
    fn default_action_mode(&self) -> ActionMode {
        match self.suite() {
            Suite::Rlbench => ActionMode::EePose,
            Suite::Real => ActionMode::EeDelta,
        }
    }
    /// Names of the variations, for the command line and the results.
    fn variation_name(&self, variation: usize) -> String {
        format!("{variation}")
    }
    /// RLBench's variation count.
    fn variations(&self) -> usize {
        1
    }
    /// Every instruction of a variation; the episode's is chosen by seed.
    fn instructions(&self, variation: usize) -> &'static [&'static str];
    /// Builds the episode's scene, conditions and expert plan from its random stream; an error
    /// (a message) when this draw cannot be built, for [`episode`] to name the task and seed.
    fn build(&self, rng: &mut ChaCha8Rng, variation: usize) -> Result<Episode, String>;
    /// Most actions an episode may take in `mode`: the paper's 15 keyframes in `ee_pose`.
    fn step_limit(&self, mode: ActionMode) -> usize {
        match mode {
            ActionMode::EePose => 15,
            _ => 200,
        }
    }
}

/// The episode of `task` for (variation, seed); the same arguments always give the same episode.
/// An error names the task, the variation and the seed.
pub fn episode(task: &dyn Task, variation: usize, seed: u64) -> Result<Episode, String> {
    if variation >= task.variations() {
        return Err(format!(
            "{} has {} variation(s); variation {variation} does not exist",
            task.name(),
            task.variations()
        ));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    task.build(&mut rng, variation).map_err(|e| {
        format!(
            "{} variation {variation} seed {seed}: the scene cannot be built: {e}",
            task.name()
        )
    })
}
